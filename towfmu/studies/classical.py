"""The classical criteria (the trailing ship alone) on a study's grid, and against the coupled 8x8."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from towfmu.scenario import Scenario
from towfmu.studies.crossing import DIRECTIONS, crossings
from towfmu.studies.parameters import AnalyticModel, parameter

# --------------------------------------------------------------------------- classical criteria


def classical_stable(base: Scenario, values: Mapping[str, ArrayLike]) -> NDArray[np.bool_]:
    """The classical criteria's verdict (True: both hold) at a batch of points (broadcast).

    The criteria depend on T, l, xp2 and the trailing ship only; other parameters are ignored.
    A chain's: every towed ship's criteria hold (:func:`towfmu.linear.chain_criteria.chain_classical_criteria`,
    each ship between its line ahead and its line astern).
    """
    from towfmu.linear.criteria import classical_criteria_arrays

    if base.n_ships > 2:
        from towfmu.linear.chain_criteria import chain_classical_criteria
        from towfmu.studies.parameters import closed_form_inputs

        inputs = closed_form_inputs(base, values)
        rows = chain_classical_criteria(inputs["ships"], inputs["tensions"], inputs["lengths"], inputs["xa"],
                                        inputs["xf"])  # fmt: skip
        stable = np.logical_and.reduce(np.broadcast_arrays(*(np.asarray(c.stable) for c in rows)))
        shape = np.broadcast_shapes(*(np.shape(v) for v in values.values())) if values else ()
        return np.broadcast_to(stable, np.broadcast_shapes(shape, np.shape(stable)))

    trail: dict[str, Any] = dict(base.trailing.coefficients(), name="trailing")
    geo = {"tension": base.towline.tension, "length": base.towline.length, "xp2": base.towline.attachment_trailing}
    for name, v in values.items():
        p = parameter(name)
        if p.ship == "trailing":
            trail[p.coefficient or ""] = np.asarray(v, dtype=float)
        elif p.name in geo:
            geo[p.name] = np.asarray(v, dtype=float)
    shape = np.broadcast_shapes(*(np.shape(v) for v in values.values())) if values else ()
    r = classical_criteria_arrays(trail, geo["tension"], geo["length"], geo["xp2"])
    return np.broadcast_to(r.stable, np.broadcast_shapes(shape, r.stable.shape))


# --------------------------------------------------------------------------- classical vs coupled


def classical_vs_coupled(
    scenario: Scenario,
    tc_range: tuple[float, float, float] = (0.1, 2.0, 0.01),
    e1: str = "thesis",
) -> dict[str, Any]:
    """The classical criteria (trailing ship alone) against the coupled 8x8 for one scenario.

    Returns a JSON-able dict: ``classical`` (xp2, nv_over_yv, attachment_ok, alpha1, alpha2,
    critical_tension, tension_ok, stable), ``coupled`` (degree_of_stability [per nondimensional
    time], critical_frequency, verdict "stable"/"unstable"/"marginal" with a 1e-9 band, stable),
    ``agree``, ``kind`` ("agree", "classical misses the instability", "classical is pessimistic"),
    ``critical_tc``: every crossing of the coupled degree of stability in TC over ``tc_range``
    (start, stop, step) at this T, l, xp1, xp2, as [{"tc": ..., "direction": ...}], and ``text``: a
    few lines to print.
    """
    from towfmu.linear.criteria import classical_criteria

    cl = classical_criteria(scenario.trailing, scenario.towline.tension, scenario.towline.length,
                            scenario.towline.attachment_trailing, e1=e1)  # type: ignore[arg-type]  # fmt: skip
    model = AnalyticModel(scenario)
    degree, freq = model.spectrum({})
    degree, freq = float(degree), float(freq)
    verdict = "stable" if degree < -1e-9 else "unstable" if degree > 1e-9 else "marginal"
    coupled_stable = verdict == "stable"
    start, stop, step = tc_range
    tc = np.round(start + step * np.arange(int(np.floor((stop - start) / step + 1e-9)) + 1), 12)
    _, _, roots, sign, _ = crossings(model, {"length": np.array([scenario.towline.length])}, "tc", tc)
    crit = [{"tc": float(r), "direction": DIRECTIONS[int(s)]} for r, s in zip(roots, sign, strict=False)]
    if cl.stable == coupled_stable:
        kind = "agree"
    elif cl.stable:
        kind = "classical misses the instability"
    else:
        kind = "classical is pessimistic"
    ctrl = scenario.controller
    how = f"TC = {ctrl.time_constant:g}" if ctrl.time_constant is not None else "fixed gains"
    crit_text = ", ".join(f"{c['tc']:.6f} ({c['direction']})" for c in crit) or (
        f"none in [{start:g}, {stop:g}] ({'stable' if model.degree({'tc': tc[0]}) < 0 else 'unstable'} throughout)"
    )
    text = "\n".join([
        cl.describe(),
        f"coupled 8x8 ({how}): degree of stability {degree:.6g} ({verdict}), critical frequency {freq:.4g}",
        f"  critical TC at T = {scenario.towline.tension:g}, l = {scenario.towline.length:g}: {crit_text}",
        f"comparison: {kind}",
    ])  # fmt: skip
    return {
        "classical": {
            "xp2": cl.xp2, "nv_over_yv": cl.nv_over_yv, "attachment_ok": cl.attachment_ok, "alpha1": cl.alpha1,
            "alpha2": cl.alpha2, "critical_tension": cl.critical_tension, "tension_ok": cl.tension_ok,
            "stable": cl.stable, "e1": e1,
        },
        "coupled": {"degree_of_stability": degree, "critical_frequency": freq, "verdict": verdict,
                    "stable": coupled_stable},
        "agree": kind == "agree",
        "kind": kind,
        "critical_tc": crit,
        "text": text,
    }  # fmt: skip

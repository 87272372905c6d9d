"""``report.html``: one self-contained page (no network, figures as PNG data URIs) per run or study.

Rendered with Jinja2 from the package's template ``templates/report.html.j2``: the scenario, the
verdict and the margins in words, the eigenvalue table, the sensitivity ranking, the time-series
plot (a run), the stability region with the operating point marked, and the uncertainty figures
(the uncertainty command). In the scenario's units (:mod:`towfmu.presentation`): the thesis' ship
lengths L and time units L/U, or SI for an SI scenario.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Optional, Union

from towfmu.physics.units import GAIN_KINDS, NONDIMENSIONAL_UNITS, Units
from towfmu.presentation import number, units_description
from towfmu.presentation.analyses import classical_text, format_change, hopf_text, mode_text
from towfmu.report import figures
from towfmu.report.trust import clarke_sentence

__all__ = ["render_report", "write_report"]

UNITS = units_description(NONDIMENSIONAL_UNITS)


def _g(x: Optional[float], digits: int = 6) -> str:
    return "" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}g}"


def _u(units: Units, kind: str) -> str:
    """`` [m]``: a row's unit in brackets, in the scenario's units."""
    return f" [{units.unit(kind)}]"


def _chain_rows(sc: Any) -> list[tuple[str, str]]:
    """A chain's ships and lines (0-based as the study parameters address them)."""
    units = sc.user_units
    f = units.factor
    rows = []
    for k, ship in enumerate(sc.ships):
        role = "leading, towing" if k == 0 else "towed" if k == sc.n_ships - 1 else "towed, towing"
        own = f", {sc.ship_lengths[k]:g} m" if units.si else ""
        rows.append((f"ships[{k}] ({role})", f"{ship.name}{own}"))
    if units.si:
        rows += [("speed [m/s]", f"{sc.scale.speed:.6g}"), ("water density [kg/m3]", f"{sc.scale.density:g}")]
    for j, t in enumerate(sc.towlines):
        rows.append((
            f"towlines[{j}]: tension{_u(units, 'force') if units.si else ''}, length, xa on ships[{j}], "
            f"xf on ships[{j + 1}]{_u(units, 'length')}",
            ", ".join(_g(v) for v in (t.tension * f("force"), t.length * f("length"),
                                      t.attachment_leading * f("length"), t.attachment_trailing * f("length"))),
        ))  # fmt: skip
    return rows


def _scenario_rows(sc: Any) -> list[tuple[str, str]]:
    ctrl = sc.controller
    units = sc.user_units
    f = units.factor
    if sc.n_ships > 2:
        rows = _chain_rows(sc)
    else:
        tow = sc.towline
        rows = [
            ("leading ship (towing)", sc.leading.name),
            ("trailing ship (towed)", sc.trailing.name),
        ]
        if units.si:
            L1, L2 = sc.ship_lengths
            rows += [("ship lengths [m]", f"{L1:g} (leading), {L2:g} (trailing)"),
                     ("speed [m/s]", f"{sc.scale.speed:.6g}"), ("water density [kg/m3]", f"{sc.scale.density:g}")]  # fmt: skip
        rows += [
            (f"towline tension T{_u(units, 'force') if units.si else ''}", _g(tow.tension * f("force"))),
            (f"towline length l{_u(units, 'length')}", _g(tow.length * f("length"))),
            (f"attachment xp1, aft of amidships on the leading ship{_u(units, 'length')}",
             _g(tow.attachment_leading * f("length"))),
            (f"attachment xp2, forward of amidships on the trailing ship{_u(units, 'length')}",
             _g(tow.attachment_trailing * f("length"))),
        ]  # fmt: skip
    if ctrl.time_constant is not None:
        rows.append((f"autopilot time constant TC{_u(units, 'time')}", _g(ctrl.time_constant * f("time"))))
    gains = ctrl.resolved_gains(sc.leading)
    if units.si:
        text = ", ".join(f"{n} = {_g(float(k) * f(GAIN_KINDS[n]), 5)} {units.unit(GAIN_KINDS[n])}"
                         for n, k in zip(GAIN_KINDS, gains, strict=True))  # fmt: skip
        rows.append(("gains", text.replace(" 1,", " rad/rad,")))
    else:
        rows.append(("gains (k_psi, k_v, k_r, k_y)", ", ".join(_g(float(k), 5) for k in gains)))
    rows.append(("rudder limit [rad]", _g(ctrl.rudder_limit)))
    sim = sc.simulation
    t = " s" if units.si else " L/U"
    rows.append(("simulation", f"{sim.master}, step {sim.step_size:g}{t}, to t = {sim.stop_time:g}{t}"))
    return rows


def _margin_rows(margins: Any) -> list[dict[str, str]]:
    units = margins.units
    out = []
    for m in margins.margins.values():
        d = m.to_json_dict(units)

        def side(c: Any, text: Optional[str]) -> str:
            if c is None:
                return text or ""
            kind = "Hopf" if c["kind"] == "hopf" else "divergence"
            return f"{number(c['value'], 6) if units.si else _g(c['value'])} ({format_change(c['relative_change'])}, {kind})"

        value = number(d["value"], 6) if units.si else _g(d["value"])
        out.append({"name": f"{m.parameter} [{d['unit'] or '-'}]", "value": value,
                    "below": side(d["below"], d["below_text"]), "above": side(d["above"], d["above_text"])})  # fmt: skip
    return out


def _eigen_rows(analysis: Any, units: Units) -> list[dict[str, str]]:
    r, t = units.factor("rate"), units.factor("time")
    rows = []
    for m in analysis.modes:
        z = m.eigenvalue
        rows.append({"re": f"{z.real * r:.6e}", "im": f"{z.imag * r:.6e}", "zeta": _g(m.damping_ratio, 4),
                     "period": _g(2 * math.pi / abs(z.imag) * t, 5) if z.imag != 0 else "",
                     "share": f"ship {m.dominant_ship} {m.ship_share[m.dominant_ship - 1]:.0%}"
                     if hasattr(m, "ship_share") else f"{m.share.get('leading', 0.0):.0%}"})  # fmt: skip
    return rows


def _classical(stability: Any, units: Units) -> str:
    """The classical criteria in words: the pair's, or each towed ship's of a chain."""
    if stability is None:
        return ""
    if isinstance(stability.classical, list):
        from towfmu.presentation.chain import _criteria_text

        return "\n".join(_criteria_text(c, units) for c in stability.classical)
    return classical_text(stability.classical, units)


def _uncertainty_context(unc: Any) -> dict[str, Any]:
    lo, hi = unc.wilson
    headline = (f"Probability of instability {unc.probability:.4g} ({unc.unstable} of {unc.valid} valid samples; "
                f"95 % Wilson interval [{lo:.4g}, {hi:.4g}])")  # fmt: skip
    if unc.failed:
        headline += f". Left out of the statistics: {unc.failure_sentence()}"
    figs = [{"src": figures.degree_histogram(unc), "caption": "Degree of stability of the samples"}]
    tc = figures.tc_histogram(unc)
    if tc:
        figs.append({"src": tc, "caption": "Critical TC of the samples"})
    for key, what in (("degree", "the degree of stability D"), ("unstable", "the instability indicator 1[D > 0]")):
        sob = figures.sobol_figure(unc.sobol[key] if unc.sobol else None, what)
        if sob:
            figs.append({"src": sob, "caption": f"Sobol indices of {what}"})
    if unc.region is not None:
        figs.append({"src": figures.probability_region_figure(unc.region, unc.user_units),
                     "caption": "Probability of instability with its 5/50/95 % contours"})  # fmt: skip
    sobol_rows = []
    if unc.sobol:
        s = unc.sobol["unstable"]
        order = sorted(range(len(s["names"])), key=lambda i: -s["ST"][i])
        sobol_rows = [{"name": s["names"][i], "S1": f"{s['S1'][i]:.3f}", "S1_conf": f"{s['S1_conf'][i]:.3f}",
                       "ST": f"{s['ST'][i]:.3f}", "ST_conf": f"{s['ST_conf'][i]:.3f}"} for i in order]  # fmt: skip
    return {"headline": headline, "text": unc.describe(), "figures": figs, "sobol": sobol_rows}


def render_report(
    scenario: Any,
    stability: Any = None,
    margins: Any = None,
    sens: Any = None,
    result: Any = None,
    run_text: str = "",
    uncertainty: Any = None,
    clarke: Any = None,
) -> str:
    """The HTML text of the report.

    scenario: the :class:`~towfmu.scenario.Scenario`; stability: a
    :class:`~towfmu.linear.stability.StabilityReport` (its margins and sensitivities are used when
    ``margins``/``sens`` are not given); margins / sens: computed from the closed form if still
    missing; result: a simulation result (time series plot); run_text: the run's summary lines;
    uncertainty: an :class:`~towfmu.studies.uncertainty.UncertaintyResult`; clarke: the probability of
    instability under Clarke's scatter (:func:`towfmu.studies.clarke_trust.clarke_probability`,
    computed here if not given; None for a scenario without a ship from Clarke).
    """
    from jinja2 import Environment, PackageLoader, select_autoescape

    from towfmu._version import __version__

    if margins is None and stability is not None:
        margins = stability.margins
    if sens is None and stability is not None:
        sens = stability.sensitivities
    if margins is None:
        from towfmu.nonlinear.margins import compute_margins

        margins = compute_margins(scenario)
    if sens is None:
        from towfmu.studies.sensitivity import sensitivities

        sens = sensitivities(scenario)
    chain = scenario.n_ships > 2
    analysis = stability.analysis if stability is not None else None
    if analysis is None and chain:
        from towfmu.linear.chain_eigen import chain_eigen_analysis
        from towfmu.linear.chain_stability import chain_analytic_jacobian

        analysis = chain_eigen_analysis(chain_analytic_jacobian(scenario))
    elif analysis is None:
        from towfmu.linear.eigen import eigen_analysis
        from towfmu.linear.stability import analytic_jacobian

        analysis = eigen_analysis(analytic_jacobian(scenario))
    units = scenario.user_units
    if clarke is None:
        from towfmu.studies.clarke_trust import clarke_probability

        clarke = clarke_probability(scenario)
    figs = []
    if result is not None and len(getattr(result, "time", [])) > 1:
        figs.append({"src": figures.timeseries_figure(result, scenario.name, units), "caption": "Time run"})
    reg = figures.region_figure(scenario)
    if reg:
        what = "the first towline's length" if chain else "l"
        figs.append({"src": reg, "caption": f"Stability region over ({what}, TC), the operating point marked"})
    figs.append({"src": figures.sensitivity_figure(sens), "caption": "Sensitivity ranking (elasticities)"})
    env = Environment(loader=PackageLoader("towfmu.report", "templates"), autoescape=select_autoescape(["html", "j2"]))
    ctx = {
        "scenario": scenario,
        "units": units_description(units),
        "rate_unit": units.unit("rate"),
        "time_unit": units.unit("time"),
        "version": __version__,
        "scenario_rows": _scenario_rows(scenario),
        "verdict": margins.verdict,
        "sentence": margins.sentence,
        "margins": _margin_rows(margins),
        "mode": mode_text(margins.mode, margins.units),
        "hopf": hopf_text(margins.hopf, margins.units) if margins.hopf is not None else "",
        "margin_notes": margins.notes,
        "warnings": [str(w) for w in scenario.warnings],
        "classical": _classical(stability, units),
        "share_heading": "ship that moves most" if chain else "leading ship share",
        "method": stability.method if stability is not None else "closed form",
        "eigenvalues": _eigen_rows(analysis, units),
        "degree": f"{analysis.degree_of_stability * units.factor('rate'):.6e} {units.unit('rate')}",
        "sensitivities": [
            {
                "name": s.name + (f" [{j['unit']}]" if "unit" in j and not j["unit"].startswith("prime") else ""),
                "value": _g(j["value"], 5),
                "derivative": f"{j['d_degree_d_parameter']:.4e}",
                "elasticity": _g(s.elasticity, 4),
                "effect": s.effect(),
            }
            for s, j in ((s, s.to_json_dict(units)) for s in sens.ranked)
        ],  # fmt: skip
        "figures": figs,
        "run_lines": run_text,
        "uncertainty": _uncertainty_context(uncertainty) if uncertainty is not None else None,
        "clarke": clarke_sentence(clarke) if clarke is not None else "",
    }
    return env.get_template("report.html.j2").render(**ctx)


def write_report(path: Union[str, Path], scenario: Any, **parts: Any) -> Path:
    """Write :func:`render_report` to ``path`` (UTF-8); returns the path."""
    path = Path(path)
    from towfmu.outdir import write_text

    path.parent.mkdir(parents=True, exist_ok=True)
    return write_text(path, render_report(scenario, **parts))  # a new file renamed over path: never through a link

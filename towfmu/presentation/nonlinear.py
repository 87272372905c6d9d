"""The nonlinear analyses in the scenario's units: a long run's motion, the linear prediction, a Hopf
point, ``towfmu limit-cycle``'s report and JSON, the Hopf diagram's table and CSV rows.

The objects come from :mod:`towfmu.nonlinear` (read by their attributes), computed in the model's
units (times in L/U, offsets in L, rates per L/U); every number leaves here through the scenario's
:class:`~towfmu.physics.units.Units` by its kind. A nondimensional scenario reads as it always has.
"""

from __future__ import annotations

import math
import re
from typing import Any, Optional

from towfmu.physics.units import NONDIMENSIONAL_UNITS, SIGNAL_KINDS, Units

__all__ = [
    "basin_edge_text",
    "edge_row",
    "hopf_diagram_text",
    "hopf_point_text",
    "hopf_row",
    "limit_cycle_json",
    "limit_cycle_text",
    "linear_text",
    "motion_json",
    "motion_text",
    "signal_factor",
]

#: How much the perturbed runs are scaled (towfmu.nonlinear.motion.PERTURBATION, restated for the text).
_PERTURBATION_TEXT = "1 +- {p:g}"


def signal_factor(name: str, units: Units) -> float:
    """User value per model value of a signal (y1, psi2, delta, ...; 1 for unknown names)."""
    return units.factor(SIGNAL_KINDS.get(name, "dimensionless"))


def _t(units: Units) -> str:
    return " s" if units.si else ""


def _per_time(units: Units) -> str:
    return " 1/s" if units.si else "/time unit"


def _pct(x: Optional[float]) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{100 * x:+.3g}%"


def _opt(x: Optional[float], f: float) -> Optional[float]:
    return None if x is None else x * f


def _times_in(text: str, units: Units) -> str:
    """A run's message with its times ``t = 217.3`` (the model's L/U) in seconds for an SI scenario."""
    if not units.si or not text:
        return text
    f = units.factor("time")
    return re.sub(r"\bt = ([-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)", lambda m: f"t = {float(m.group(1)) * f:.6g} s", text)


def motion_text(v: Any, units: Units = NONDIMENSIONAL_UNITS, perturbation: float = 0.01) -> str:
    """A :class:`~towfmu.nonlinear.motion.MotionVerdict` in a few lines."""
    t, r = units.factor("time"), units.factor("rate")
    head = f"{v.verdict}{'' if v.settled else ' (not settled)'}"
    lines = [f"motion of {v.signal}: {head}"]
    if v.verdict == "diverges":
        lines.append(f"  the run stopped at t = {v.stop_time * t:.6g}{_t(units)}: {_times_in(v.message, units)}")
    if v.period is not None:
        lines.append(
            f"  period {v.period * t:.6g}{_t(units)} (relative change over the window {_pct(v.period_change)})"
        )
    if v.change_per_period is not None:
        lines.append(
            f"  envelope: {_pct(v.change_per_period)} per period (tolerance {v.tolerance:g}); "
            f"rate {v.growth_rate * r:+.4g}{_per_time(units)} (first half {v.early_rate * r:+.4g}, "
            f"second half {v.late_rate * r:+.4g})"
        )
    unit = " (m, rad)" if units.si else ""
    amp = ", ".join(f"{k} {x * signal_factor(k, units):.4g}" for k, x in v.amplitude.items())
    lines.append(f"  amplitudes (max - min)/2 over the last period{unit}: {amp}")
    if v.verdict == "diverges":
        pk = ", ".join(f"{k} {x * signal_factor(k, units):.4g}" for k, x in v.peak.items())
        lines.append(f"  largest magnitudes over the last period{unit}: {pk}")
    if v.rudder_limit is not None:
        sat = "yes" if v.saturated else "no"
        first = "never" if v.first_saturation is None else f"t = {v.first_saturation * t:.6g}{_t(units)}"
        lines.append(
            f"  rudder saturates (+-{v.rudder_limit:g} rad) on the last period: {sat}"
            f" ({100 * (v.saturated_fraction or 0.0):.0f}% of it); first at its limit: {first}"
        )
    if v.max_gamma is not None:
        lines.append(f"  largest towline angle of the run: {math.degrees(v.max_gamma):.1f} deg")
    model = " (amplitudes in L, rates per L/U: the model's)" if units.si else ""
    lines.append(f"  evidence{model}: {_times_in(v.evidence, units)}")
    if v.stability is not None:
        exponent = ""
        ratio, ct = v.perturbation_ratio, v.check_time
        if ratio is not None and ct is not None and math.isfinite(ratio) and ratio > 0.0 and ct > 0.0:
            exponent = f": Floquet exponent ~ {math.log(ratio) / ct * r:+.3g}{_per_time(units)}"
        span = f"{v.check_time * t:.6g} s" if units.si else f"{v.check_time:.6g} time units"
        lines.append(
            f"  stability check: {v.stability} (the gap to runs from the final state scaled by "
            f"{_PERTURBATION_TEXT.format(p=perturbation)} changed by x{v.perturbation_ratio:.4g} in {span}{exponent})"
        )
    return "\n".join(lines)


#: The kind of each numeric field of a MotionVerdict (its JSON).
MOTION_KINDS = {
    "stop_time": "time", "divergence_time": "time", "period": "time", "first_saturation": "time",
    "check_time": "time", "growth_rate": "rate", "early_rate": "rate", "late_rate": "rate",
}  # fmt: skip


def motion_json(v: Any, units: Units = NONDIMENSIONAL_UNITS) -> dict[str, Any]:
    """A MotionVerdict, JSON-ready, in the scenario's units (nan becomes None)."""
    out = v.to_json_dict()
    out["message"] = _times_in(out.get("message") or "", units)
    out["evidence"] = _times_in(out.get("evidence") or "", units)
    for k, kind in MOTION_KINDS.items():
        if out.get(k) is not None:
            out[k] = out[k] * units.factor(kind)
    for k in ("amplitude", "offset", "peak"):
        out[k] = {s: (None if x is None else x * signal_factor(s, units)) for s, x in out[k].items()}
    if out.get("extrapolated_amplitude") is not None:
        out["extrapolated_amplitude"] *= signal_factor(v.signal, units)
    if out.get("final_amplitude") is not None:
        out["final_amplitude"] *= signal_factor(v.signal, units)
    return out


def linear_text(lin: Any, units: Units = NONDIMENSIONAL_UNITS) -> str:
    """The linear prediction in one line."""
    r, t = units.factor("rate"), units.factor("time")
    z = lin.eigenvalue
    per = f", period 2 pi/Im = {lin.period * t:.6g}{_t(units)}" if lin.period else ""
    unit = " 1/s" if units.si else ""
    return (
        f"linear: critical eigenvalue {z.real * r:+.6g} {z.imag * r:+.6g}i{unit} "
        f"(degree of stability {lin.degree * r:+.4g}{unit}){per}"
    )


def hopf_point_text(hp: Any, units: Units = NONDIMENSIONAL_UNITS) -> str:
    """A Hopf point in TC in one line."""
    t = units.factor("time")
    side = "below" if (hp.l1 > 0) == (hp.direction > 0) else "above"
    what = "an unstable" if hp.l1 > 0 else "a stable"
    return (
        f"Hopf point TC_crit = {hp.tc * t:.6g}{_t(units)} (period {hp.period * t:.5g}{_t(units)}): {hp.kind}, first "
        f"Lyapunov coefficient l1 = {hp.l1:+.4g}; {what} cycle {side} TC_crit"
    )


def _amplitudes(amp: dict[str, float], keys: tuple[str, ...], units: Units) -> str:
    return ", ".join(f"{k} {amp[k] * signal_factor(k, units):.3g}" for k in keys)


def _normal_form_keys(amp: dict[str, float]) -> tuple[str, ...]:
    """The normal form's amplitudes the text gives: the last ship's offset, the leader's, delta and
    the towline angle(s) (a pair: y2, y1, delta, gamma)."""
    if "gamma" in amp:
        return ("y2", "y1", "delta", "gamma")
    n = sum(1 for k in amp if k.startswith("y"))
    return (f"y{n}", "y1", "delta", *(k for k in amp if k.startswith("gamma")))


def limit_cycle_text(r: Any, units: Units = NONDIMENSIONAL_UNITS, perturbation: float = 0.01) -> str:
    """The report of ``towfmu limit-cycle SCENARIO``."""
    t = units.factor("time")
    v = r.verdict
    runs = " -> ".join(f"{s * t:g}" for s in r.segments)
    tc = "given gains" if r.tc is None else f"{r.tc * t:g} s" if units.si else f"{r.tc}"
    lines = [
        f"{r.scenario}: TC = {tc}, {r.engine} (step {r.step_size * t:g}{_t(units)}), run to t = {runs}{_t(units)} "
        f"({r.wall_time:.1f} s)",
        motion_text(v, units, perturbation),
        linear_text(r.linear, units),
    ]
    if v.period is not None and r.linear.period:
        lines.append(f"  simulated period / linear period = {v.period / r.linear.period:.4f}")
    if r.hopf is not None:
        lines.append(hopf_point_text(r.hopf, units))
        if r.normal_form is not None:
            amp, per = r.normal_form
            side = "unstable" if r.hopf.l1 > 0 else "stable"
            lines.append(
                f"  normal form: an {side} cycle at this TC, period {per * t:.5g}{_t(units)}, amplitudes "
                f"{_amplitudes(amp, _normal_form_keys(amp), units)}"
            )
        else:
            lines.append("  normal form: no cycle at this TC (on the other side of TC_crit)")
    return "\n".join(lines)


def limit_cycle_json(r: Any, units: Units = NONDIMENSIONAL_UNITS) -> dict[str, Any]:
    """``motion.json`` of ``towfmu limit-cycle SCENARIO --out DIR``, in the scenario's units."""
    t, rate = units.factor("time"), units.factor("rate")
    lin = r.linear
    doc = {
        "scenario": r.scenario,
        "tc": _opt(r.tc, t),
        "initial": {k: x * units.factor(_state_kind(k)) for k, x in r.initial.items()},
        "engine": r.engine,
        "step_size": r.step_size * t,
        "segments": [s * t for s in r.segments],
        "wall_time_s": r.wall_time,
        "verdict": motion_json(r.verdict, units),
        "linear": {"eigenvalue": [lin.eigenvalue.real * rate, lin.eigenvalue.imag * rate],
                   "degree_of_stability": lin.degree * rate, "period": _opt(lin.period, t)},
        "hopf": None if r.hopf is None else {"tc_crit": r.hopf.tc * t, "kind": r.hopf.kind, "l1": r.hopf.l1,
                                             "period": r.hopf.period * t},
    }  # fmt: skip
    if units.si:
        doc["units"] = "SI: times in s, offsets in m, angles in rad, rates in 1/s"
    return doc


def _state_kind(name: str) -> str:
    from towfmu.physics.units import STATE_KINDS

    return STATE_KINDS.get(name.rstrip("12"), "dimensionless")


def basin_edge_text(e: Any, units: Units = NONDIMENSIONAL_UNITS) -> str:
    """A basin edge in one line."""
    t, fl = units.factor("time"), signal_factor(e.state, units)
    tc = f"{e.tc}" if e.tc is None or not units.si else f"{e.tc * t:g} s"
    if not e.found:
        return f"TC = {tc}: every start up to {e.state}(0) = {e.outside * fl:g} returns (no edge found)"
    cyc = "; the motion does not linger near it (< 3 periods): no unstable cycle measured"
    if e.cycle_amplitude is not None:
        linger = f"~{e.linger * t:.0f} s" if units.si else f"~{e.linger:.0f} time units"
        cyc = (
            f"; near it the motion lingers on the unstable cycle: A({e.signal}) = "
            f"{e.cycle_amplitude * signal_factor(e.signal, units):.4g}, period {e.cycle_period * t:.5g}{_t(units)}, "
            f"for {linger}"
        )
    tc = f"{e.tc * t:g}{_t(units)}"
    return (
        f"TC = {tc}: basin edge {e.state}(0) in [{e.inside * fl:.5g}, {e.outside * fl:.5g}]{cyc} "
        f"({len(e.runs)} runs, {e.engine}, {e.wall_time:.1f} s)"
    )


def _line_text(d: Any) -> str:
    """A chain's "N ships, first line: " (the diagram's T, l, xp1, xp2 are its first line's)."""
    n = getattr(d, "n_ships", 2)
    return "" if n == 2 else f"{n} ships, first line: "


def hopf_diagram_text(d: Any, units: Units = NONDIMENSIONAL_UNITS) -> str:
    """What a Hopf diagram shows, in a few lines (its table in the scenario's units)."""
    f = units.factor
    t, r, fl = f("time"), f("rate"), f("length")
    fs = signal_factor(d.signal, units)
    unit_n = " N" if units.si else ""
    unit_m = " m" if units.si else ""
    lines = [
        f"Hopf diagram of {d.name}: {_line_text(d)}T = {d.tension * f('force'):g}{unit_n}, l = {d.length * fl:g}{unit_m}, "
        f"xp1 = {d.xp1 * fl:g}{unit_m}, xp2 = {d.xp2 * fl:g}{unit_m}, rudder limit {d.rudder_limit:g} rad; "
        f"{d.engine} step {d.step_size * t:g}{_t(units)}, runs up to t = {d.max_time * t:g}{_t(units)}; "
        f"{len(d.rows)} runs in {d.elapsed:.1f} s ({d.executor})"
    ]
    hp = d.point()
    lines.append(hopf_point_text(hp, units) if hp is not None else "no Hopf point in TC found")
    head = "(TC [s], degree [1/s], y1(0), A, period and t_end in m, rad, s)" if units.si else ""
    lines.append(f"{'TC':>8} {'degree':>10} {'y1(0)':>7}  {'verdict':<12} {f'A({d.signal})':>9} {'A(delta)':>9} "
                 f"{'max|delta|':>10} {'period':>8} {'sat':>4} {'t_end':>8} {head}".rstrip())  # fmt: skip
    for row in d.rows:
        v = row.verdict
        tag = v.verdict + ("" if v.settled else "?")
        lines.append(
            f"{row.tc * t:8.5g} {row.degree * r:+10.3e} {row.start * fl:7.3g}  {tag:<12} "
            f"{v.amplitude.get(d.signal, math.nan) * fs:9.4g} {v.amplitude.get('delta', math.nan):9.4g} "
            f"{v.peak.get('delta', math.nan):10.4g} {(v.period or math.nan) * t:8.4g} "
            f"{'yes' if v.saturated else 'no':>4} {v.stop_time * t:8.5g}"
        )
    lines.append(
        "(verdict?: not settled at the end of the run; A: (max - min)/2 and max|delta| over the last period; "
        "sat: the rudder at its limit then)"
    )
    for e in d.edges:
        lines.append(basin_edge_text(e, units))
        nf = hp.cycle(e.eigenvalue) if hp is not None and e.eigenvalue else None
        if nf is not None:
            lines.append(
                f"  normal form there: A({e.signal}) = {nf[0].get(e.signal, math.nan) * signal_factor(e.signal, units):.4g}, "
                f"A(delta) = {nf[0]['delta']:.4g}, period {nf[1] * t:.5g}{_t(units)}"
            )
    return "\n".join(lines)


def _x(x: Optional[float], f: float = 1.0) -> Optional[float]:
    return None if x is None or not math.isfinite(x) else x * f


def hopf_row(d: Any, row: Any, signals: tuple[str, ...], units: Units = NONDIMENSIONAL_UNITS, last: str = "y2") -> list:
    """One row of hopf.csv (towfmu.nonlinear.output.hopf_csv_columns) in the scenario's units;
    ``last`` the last ship's offset (peak and normal-form columns)."""
    t, r, fl = units.factor("time"), units.factor("rate"), units.factor("length")
    hp = d.point()
    v = row.verdict
    nf = hp.cycle(complex(row.degree, row.frequency)) if hp is not None else None
    a = v.amplitude
    return [
        _x(row.tc, t), _x(row.start, fl), _x(row.degree, r), _x(2 * math.pi / row.frequency if row.frequency else None, t),
        v.verdict, v.settled, _x(v.stop_time, t), _x(v.divergence_time, t), _x(v.period, t), _x(v.change_per_period),
        *(_x(a.get(k), signal_factor(k, units)) for k in signals), _x(v.peak.get(last), fl), _x(v.peak.get("delta")),
        "" if v.saturated is None else v.saturated,
        _x(v.saturated_fraction), _x(v.first_saturation, t),
        _x(math.degrees(v.max_gamma) if v.max_gamma is not None else None),
        _x(nf[0][last] if nf else None, fl), _x(nf[0]["delta"] if nf else None), _x(row.wall_time),
    ]  # fmt: skip


def edge_row(d: Any, e: Any, signals: tuple[str, ...], units: Units = NONDIMENSIONAL_UNITS, last: str = "y2") -> list:
    """One row of hopf_edges.csv (towfmu.nonlinear.output.edge_csv_columns) in the scenario's units."""
    t, r, fl = units.factor("time"), units.factor("rate"), units.factor("length")
    hp = d.point()
    nf = hp.cycle(e.eigenvalue) if hp is not None and e.eigenvalue else None
    return [
        _x(e.tc, t), _x(e.eigenvalue.real if e.eigenvalue else None, r), _x(e.inside, fl), _x(e.outside, fl), e.found,
        _x(e.cycle_period, t), _x(e.linger, t), *(_x(e.cycle_amplitudes.get(k), signal_factor(k, units)) for k in signals),
        _x(nf[0][last] if nf else None, fl), _x(nf[0]["delta"] if nf else None), _x(nf[1] if nf else None, t),
        len(e.runs), _x(e.wall_time),
    ]  # fmt: skip

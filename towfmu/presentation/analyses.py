"""Margins, sensitivities and the stability verdict in the scenario's units: text and JSON.

The objects come from :mod:`towfmu.nonlinear.margins`, :mod:`towfmu.studies.sensitivity` and
:mod:`towfmu.linear.stability` (read by their attributes, nondimensional); every number leaves
through the scenario's :class:`~towfmu.physics.units.Units` by its kind.
"""

from __future__ import annotations

import math
from typing import Any, Optional

from towfmu.physics.units import NONDIMENSIONAL_UNITS, SIGNAL_KINDS, Units
from towfmu.presentation.quantities import (
    SYMBOLS,
    number,
    parameter_unit_text,
    parameter_value_text,
    quantity,
    unit_suffix,
    units_description,
)

__all__ = [
    "crossing_json",
    "format_change",
    "hopf_json",
    "hopf_text",
    "margin_json",
    "margin_text",
    "margins_json",
    "margins_sentence",
    "margins_text",
    "mode_json",
    "mode_text",
    "phrases",
    "sensitivities_json",
    "sensitivities_text",
    "sensitivity_json",
]

#: How a change of each parameter reads: (increasing past, decreasing below).
PHRASES = {
    "tc": ("slowing the autopilot past {}", "quickening the autopilot below {}"),
    "tension": ("raising the tension past {}", "lowering the tension below {}"),
    "length": ("lengthening the towline past {}", "shortening the towline below {}"),
    "xp1": ("moving the leading ship's towing point aft past {}", "moving the leading ship's towing point forward past {}"),
    "xp2": ("moving the trailing ship's towing point forward past {}", "moving the trailing ship's towing point aft past {}"),
}  # fmt: skip


def _ordinal(k: int) -> str:
    words = ("first", "second", "third", "fourth", "fifth", "sixth", "seventh", "eighth", "ninth", "tenth")
    return words[k] if k < len(words) else f"{k + 1}th"


def phrases(name: str, n_ships: int = 2) -> tuple[str, str]:
    """How a change of a margin's parameter reads, (increasing past, decreasing below): the pair's
    :data:`PHRASES`; on a chain every line and ship said by its place ("lengthening the second
    towline past {}", "moving the third ship's towing point forward past {}"). Indexed names
    ``towlines[j].<field>`` (0-based) as :mod:`towfmu.studies.parameters` shows them."""
    from towfmu.physics.units import indexed_name

    pair_field = {"tension": "tension", "length": "length", "xp1": "attachment_leading", "xp2": "attachment_trailing"}
    parsed = indexed_name(name)
    if parsed is None and (n_ships <= 2 or name not in pair_field):
        return PHRASES[name]
    j, line_field = (parsed[1], parsed[2]) if parsed is not None else (0, pair_field[name])
    line = f"the {_ordinal(j)} towline"
    if line_field == "tension":
        return f"raising {line}'s tension past {{}}", f"lowering {line}'s tension below {{}}"
    if line_field == "length":
        return f"lengthening {line} past {{}}", f"shortening {line} below {{}}"
    if line_field == "attachment_leading":  # xa aft of amidships on ship j: the towing hook
        ship = f"the {_ordinal(j)} ship's towing hook"
        return f"moving {ship} aft past {{}}", f"moving {ship} forward past {{}}"
    ship = f"the {_ordinal(j + 1)} ship's towing point"  # xf forward of amidships on ship j + 1
    return f"moving {ship} forward past {{}}", f"moving {ship} aft past {{}}"


def format_change(x: Optional[float]) -> str:
    """A relative change in percent with two significant digits: ``+8.4 %``, ``-17 %``, ``+0.026 %``
    (``from 0`` for a parameter whose scenario value is 0)."""
    if x is None:
        return "from 0"
    v = 100.0 * x
    return f"{v:+.0f} %" if abs(v) >= 100.0 else f"{v:+.2g} %"


def _opt(x: Optional[float], factor: float) -> Optional[float]:
    return None if x is None else float(x) * factor


# --------------------------------------------------------------------------- margins


def _range_text(name: str, lo: float, hi: float, units: Units, digits: int) -> str:
    f = units.parameter_factor(name)
    unit = parameter_unit_text(name, units) if units.si else ""
    if not units.si:
        return f"none in [{lo * f:.{digits}g}, {hi * f:.{digits}g}]"
    text = f"none in [{number(lo * f, digits)}, {number(hi * f, digits)}]"
    return f"{text} {unit}" if unit else text


def margin_text(m: Any, units: Units = NONDIMENSIONAL_UNITS) -> str:
    """One line, e.g. ``TC = 1: below none in [0.05, 1]; above 1.0835 (+8.4 %, Hopf)``."""
    f = units.parameter_factor(m.parameter)
    unit = parameter_unit_text(m.parameter, units) if units.si else ""

    def side(c: Any, lo: float, hi: float) -> str:
        if c is None:
            return _range_text(m.parameter, lo, hi, units, 4)
        kind = "Hopf" if c.frequency > 0.0 else "divergence"
        value = f"{c.value * f:.10g} {unit}" if unit else f"{c.value * f:.10g}"
        return f"{value} ({format_change(c.change)}, {kind})"

    lo, hi = m.range
    return (
        f"{parameter_value_text(m.parameter, m.value, units)}: below {side(m.below, lo, m.value)}; "
        f"above {side(m.above, m.value, hi)}"
    )


def crossing_json(c: Any, name: str, units: Units = NONDIMENSIONAL_UNITS) -> dict[str, Any]:
    """A crossing of the stability boundary, JSON-ready, in the scenario's units."""
    return {
        "value": c.value * units.parameter_factor(name),
        "direction": "stable->unstable" if c.direction > 0 else "unstable->stable",
        "frequency": c.frequency * units.factor("rate"),
        "relative_change": c.change,
        "kind": "hopf" if c.frequency > 0.0 else "divergence",
    }


def margin_json(m: Any, units: Units = NONDIMENSIONAL_UNITS) -> dict[str, Any]:
    """One parameter's margin, JSON-ready; a missing side is ``null`` with ``below_text``/``above_text``."""
    lo, hi = m.range
    f = units.parameter_factor(m.parameter)
    unit = (
        units.parameter_unit(m.parameter)
        if units.si
        else {"tc": "T", "length": "L", "xp1": "L", "xp2": "L"}.get(m.parameter, parameter_unit_text(m.parameter))
    )
    return {
        "parameter": m.parameter,
        "unit": unit,
        "value": m.value * f,
        "range": [lo * f, hi * f],
        "below": None if m.below is None else crossing_json(m.below, m.parameter, units),
        "above": None if m.above is None else crossing_json(m.above, m.parameter, units),
        "below_text": None if m.below is not None else _range_text(m.parameter, lo, m.value, units, 6),
        "above_text": None if m.above is not None else _range_text(m.parameter, m.value, hi, units, 6),
        "crossings": [crossing_json(c, m.parameter, units) for c in m.crossings],
    }


def _eigenvalue_text(z: complex, units: Units) -> str:
    r = units.factor("rate")
    text = f"{z.real * r:+.4g} {z.imag * r:+.4g}i"
    return f"({text}) 1/s" if units.si else text


def _who(ship: str) -> str:
    """``"the leading ship"`` (a pair's role) or ``"ship 2"`` (a chain's, 1 = leading)."""
    return f"the {ship} ship" if ship in ("leading", "trailing") else ship


def mode_text(mode: Any, units: Units = NONDIMENSIONAL_UNITS) -> str:
    """The least-damped mode in one line."""
    per = (
        f", period {quantity(mode.period, 'time', units) if units.si else f'{mode.period:.4g} T'}"
        if mode.period
        else (" (real: no oscillation)")
    )
    return (
        f"least-damped mode {_eigenvalue_text(mode.eigenvalue, units)}: damping ratio {mode.damping_ratio:.4g}{per}; "
        f"{_who(mode.ship)} moves most ({mode.share.get(mode.ship, 0.0):.0%} of the mode)"
    )


def mode_json(mode: Any, units: Units = NONDIMENSIONAL_UNITS, min_periods: float = 4.0) -> dict[str, Any]:
    """The least-damped mode, JSON-ready: eigenvalue [rate], period and time constant [time]."""
    r, t = units.factor("rate"), units.factor("time")
    return {
        "eigenvalue": [mode.eigenvalue.real * r, mode.eigenvalue.imag * r],
        "damping_ratio": mode.damping_ratio,
        "period": _opt(mode.period, t),
        "time_constant": _opt(mode.time_constant, t),
        "ship": mode.ship,
        "share": dict(mode.share),
        "min_run_for_envelope": None if mode.period is None else min_periods * mode.period * t,
    }


def _edge_user(edge: dict[str, float], units: Units) -> dict[str, float]:
    return {k: float(v) * units.factor(SIGNAL_KINDS.get(k, "dimensionless")) for k, v in edge.items()}


def hopf_text(h: Any, units: Units = NONDIMENSIONAL_UNITS) -> str:
    """The nearest Hopf point in one line."""
    if units.si:
        text = (
            f"nearest Hopf point TC = {quantity(h.tc, 'time', units, 6)} ({h.kind}, l1 = {h.l1:+.4g} on the "
            f"nondimensional normal form, period {quantity(h.period, 'time', units)})"
        )
    else:
        text = f"nearest Hopf point TC = {h.tc:.6g} ({h.kind}, l1 = {h.l1:+.4g}, period {h.period:.4g} T)"
    if h.basin_edge is not None:
        y1 = quantity(h.basin_edge["y1"], "length", units, 3) if units.si else f"{h.basin_edge['y1']:.3g} L"
        text += f"; normal-form basin edge y1 = {y1} (unstable cycle" + (
            ", rudder saturates on it: an overestimate)" if h.saturates else ")"
        )
    return text


def hopf_json(h: Any, units: Units = NONDIMENSIONAL_UNITS) -> dict[str, Any]:
    """The nearest Hopf point, JSON-ready (TC and period [time], the basin edge's amplitudes by signal)."""
    t = units.factor("time")
    edge = None if h.basin_edge is None else _edge_user(h.basin_edge, units)
    return {
        "tc": h.tc * t,
        "kind": h.kind,
        "l1": h.l1,
        "period": h.period * t,
        "basin_edge": edge,
        "basin_edge_y1": None if edge is None else edge["y1"],
        "rudder_saturates_on_edge": h.saturates,
    }


def margins_sentence(m: Any, units: Units = NONDIMENSIONAL_UNITS) -> str:
    """The margins in one sentence."""
    said = []
    n_ships = getattr(m, "n_ships", 2)
    for g in m.margins.values():
        up, down = phrases(g.parameter, n_ships)
        for c, phrase in ((g.above, up), (g.below, down)):
            if c is not None:
                text = parameter_value_text(g.parameter, c.value, units)
                if n_ships > 2:  # the phrase names the line or ship: the value alone
                    text = text.split(" = ", 1)[1]
                said.append(phrase.format(f"{text} ({format_change(c.change)})"))
    if m.verdict == "marginal":
        return "marginal: the tow sits on the stability boundary (degree of stability within 1e-9 of zero)"
    target = "unstable" if m.verdict == "stable" else "stable"
    names = ", ".join(SYMBOLS.get(n, n) for n in m.margins)
    if not said:
        return f"{m.verdict}; no change of {names} alone within the ranges scanned makes it {target}"
    body = said[0] if len(said) == 1 else ", ".join(said[:-1]) + " or " + said[-1]
    return f"{m.verdict}; {body} makes it {target}"


def margins_text(m: Any, units: Units = NONDIMENSIONAL_UNITS) -> str:
    """The lines ``towfmu run`` prints."""
    lines = ["margins (closed form; each parameter alone, the others held):"]
    lines += [f"  {margin_text(g, units)}" for g in m.margins.values()]
    lines.append(f"  {mode_text(m.mode, units)}")
    if m.hopf is not None:
        lines.append(f"  {hopf_text(m.hopf, units)}")
    lines += [f"  note: {n}" for n in m.notes]
    lines.append(f"=> {margins_sentence(m, units)}")
    return "\n".join(lines)


def margins_json(m: Any, units: Units = NONDIMENSIONAL_UNITS, min_periods: float = 4.0) -> dict[str, Any]:
    """``linear.json``'s ``margins``, in the scenario's units."""
    return {
        "degree_of_stability": m.degree_of_stability * units.factor("rate"),
        "verdict": m.verdict,
        "parameters": {k: margin_json(g, units) for k, g in m.margins.items()},
        "least_damped_mode": mode_json(m.mode, units, min_periods),
        "hopf": None if m.hopf is None else hopf_json(m.hopf, units),
        "sentence": margins_sentence(m, units),
        "notes": list(m.notes),
        "units": units_description(units) if units.si else "nondimensional (L ship lengths, T = L/U time units)",
    }


# --------------------------------------------------------------------------- sensitivities


def _derivative_factor(name: str, units: Units) -> float:
    """User units of dD/dp per model units: (1/s per unit of p) / (per L/U per model unit of p)."""
    return units.factor("rate") / units.parameter_factor(name)


def _param_unit(name: str, units: Units) -> str:
    u = units.parameter_unit(name)
    return "-" if u.startswith("prime") else u


def sensitivity_json(s: Any, units: Units = NONDIMENSIONAL_UNITS) -> dict[str, Any]:
    """One parameter's sensitivity, JSON-ready, in the scenario's units."""
    k = _derivative_factor(s.name, units)
    out = {
        "parameter": s.name,
        "value": s.value * units.parameter_factor(s.name),
        "d_degree_d_parameter": s.derivative * k,
        "elasticity": s.elasticity if math.isfinite(s.elasticity) else None,
        "d_eigenvalue_d_parameter": [s.eigenvalue_derivative.real * k, s.eigenvalue_derivative.imag * k],
        "increase_is": s.effect(),
    }
    if units.si:
        out["unit"] = units.parameter_unit(s.name)
    return out


def sensitivities_text(sens: Any, units: Units = NONDIMENSIONAL_UNITS, top: Optional[int] = None) -> str:
    """A text table of the ``top`` most influential parameters (all if None)."""
    rows = sens.ranked if top is None else sens.ranked[:top]
    w = max([18] + [len(s.name) for s in rows])
    D = sens.degree_of_stability * units.factor("rate")
    head = f"D = {D:.6g}{unit_suffix('rate', units)}" if units.si else f"D = {D:.6g}"
    lines = [
        f"sensitivity of the degree of stability {head} "
        f"({'top ' + str(top) if top else 'all'}; elasticity = % change of |D| per % change):",
    ]
    if units.si:
        lines.append(
            f"  {'parameter':<{w}} {'value':>12} {'unit':<8} {'dD/dp':>13} {'elasticity':>11}  increasing it is"
        )
        for s in rows:
            v = s.value * units.parameter_factor(s.name)
            d = s.derivative * _derivative_factor(s.name, units)
            lines.append(
                f"  {s.name:<{w}} {v:12.5g} {_param_unit(s.name, units):<8} {d:13.5e} {s.elasticity:11.4g}  {s.effect()}"
            )
    else:
        lines.append(f"  {'parameter':<{w}} {'value':>12} {'dD/dp':>13} {'elasticity':>11}  increasing it is")
        for s in rows:
            lines.append(f"  {s.name:<{w}} {s.value:12.5g} {s.derivative:13.5e} {s.elasticity:11.4g}  {s.effect()}")
    lines += [f"  note: {n}" for n in sens.notes]
    return "\n".join(lines)


def sensitivities_json(sens: Any, units: Units = NONDIMENSIONAL_UNITS) -> dict[str, Any]:
    """``linear.json``'s ``sensitivities``, in the scenario's units."""
    r = units.factor("rate")
    out = {
        "degree_of_stability": sens.degree_of_stability * r,
        "critical_eigenvalue": [sens.eigenvalue.real * r, sens.eigenvalue.imag * r],
        "method": "d lambda = w* dA v / (w* v), dA by a 4th-order central difference of the closed-form matrix",
        "elasticity": "(p / D) dD/dp: % change of |D| per % change of p",
        "ranked": [sensitivity_json(s, units) for s in sens.ranked],
        "notes": list(sens.notes),
    }
    if units.si:
        out["units"] = (
            "d_degree_d_parameter in 1/s per the parameter's unit; the speed is the tow's (both ships), "
            "every other dimensional quantity (tension [N], TC [s], gains) held in SI"
        )
    return out


# --------------------------------------------------------------------------- the stability verdict


def eigen_table(analysis: Any, units: Units = NONDIMENSIONAL_UNITS) -> str:
    """The eigenvalue table: per L/U (the thesis' form, :func:`towfmu.linear.eigen.format_table`'s
    layout) or in 1/s for an SI scenario."""
    r = units.factor("rate")
    re, im, om = ("real [1/s]", "imag [1/s]", "omega_n [1/s]") if units.si else ("real", "imag", "omega_n")
    lines = [
        f"{'#':>2}  {re:>13}  {im:>13}  {'damping':>9}  {om:>11}  {'leading':>7}",
        "-" * 64,
    ]
    for i, m in enumerate(analysis.modes, 1):
        zeta = "nan" if math.isnan(m.damping_ratio) else f"{m.damping_ratio:9.4f}"
        lines.append(
            f"{i:>2}  {m.eigenvalue.real * r:13.6e}  {m.eigenvalue.imag * r:13.6e}  {zeta:>9}  "
            f"{m.natural_frequency * r:11.5e}  {m.share['leading']:7.1%}"
        )
    lines.append("-" * 64)
    band = f"+-{analysis.tolerance:g} per L/U" if units.si else f"+-{analysis.tolerance:g}"
    lines.append(
        f"degree of stability {analysis.degree_of_stability * r:.6e}{' 1/s' if units.si else ''}: {analysis.verdict} "
        f"(marginal band {band})"
    )
    return "\n".join(lines)


def classical_text(c: Any, units: Units = NONDIMENSIONAL_UNITS) -> str:
    """The classical criteria in a few lines (the thesis' form, or SI with the critical tension in N)."""
    if not units.si:
        return c.describe()
    f_n, f_m = units.factor("force"), units.factor("length")
    rel = ">" if c.attachment_ok else "<="
    crit = (
        f"T > -alpha2/alpha1 = {c.critical_tension * f_n:.6g} N"
        if c.alpha1 > 0
        else f"T < -alpha2/alpha1 = {c.critical_tension * f_n:.6g} N (alpha1 <= 0)"
    )
    note = " (negative: always satisfied)" if c.alpha1 > 0 and c.critical_tension < 0 else ""
    return "\n".join(
        [
            f"classical criteria (trailing ship alone), T = {c.tension * f_n:g} N, l = {c.length * f_m:g} m:",
            f"  1. xp2 = {c.xp2 * f_m:g} m {rel} Nv/Yv = {c.nv_over_yv * f_m:.6g} m: "
            f"{'holds' if c.attachment_ok else 'fails'}",
            f"  2. alpha1 = {c.alpha1:.6g}, alpha2 = {c.alpha2:.6g} (nondimensional); {crit}{note}: "
            f"{'holds' if c.tension_ok else 'fails'}",
            f"  verdict: {'stable' if c.stable else 'unstable'}",
        ]
    )


def classical_json(c: Any, units: Units = NONDIMENSIONAL_UNITS) -> dict[str, Any]:
    """``linear.json``'s ``classical_criteria``: xp2 and Nv/Yv [length], the critical tension [force]."""
    f_n, f_m = units.factor("force"), units.factor("length")
    out = {
        "xp2": c.xp2 * f_m,
        "nv_over_yv": c.nv_over_yv * f_m,
        "attachment_ok": c.attachment_ok,
        "alpha1": c.alpha1,
        "alpha2": c.alpha2,
        "critical_tension": c.critical_tension * f_n,
        "tension_ok": c.tension_ok,
        "stable": c.stable,
    }
    if units.si:
        out["units"] = "xp2, nv_over_yv in m; critical_tension in N; alpha1, alpha2 nondimensional"
    return out


def stability_text(report: Any, units: Units = NONDIMENSIONAL_UNITS) -> str:
    """What ``towfmu run`` prints of a :class:`~towfmu.linear.stability.StabilityReport`."""
    lines = [f"linearised at straight-line towing ({report.method}):", eigen_table(report.analysis, units)]
    if units.si:
        sc = units.scale
        lines.append(
            f"rates in 1/s: per L/U = {sc.time:.6g} s (L = {sc.length:g} m, U = {sc.speed:g} m/s); degree of "
            f"stability {report.analysis.degree_of_stability:.6e} per L/U"
        )
    if report.max_abs_difference is not None:
        lines.append(f"co-simulation vs closed-form Jacobian: largest difference {report.max_abs_difference:.3e}")
        if units.si:
            lines.append(
                "co-simulation vs closed-form eigenvalues: largest difference "
                f"{report.eigenvalue_difference() * units.factor('rate'):.3e} 1/s"
            )
    if report.extraction is not None:
        for w in report.extraction.warnings:
            lines.append(f"warning: {w}")
    lines.append(classical_text(report.classical, units))
    coupled = report.analysis.verdict
    if report.classical.stable and coupled == "unstable":
        lines.append("=> the classical criteria call this case stable; the coupled pair is UNSTABLE")
    else:
        lines.append(
            f"=> coupled verdict: {coupled}; classical verdict: {'stable' if report.classical.stable else 'unstable'}"
        )
    if report.sensitivities is not None:
        lines.append(sensitivities_text(report.sensitivities, units, top=6))
    if report.margins is not None:
        lines.append(margins_text(report.margins, units))
    return "\n".join(lines)


def stability_json(report: Any, units: Units = NONDIMENSIONAL_UNITS) -> dict[str, Any]:
    """``linear.json``: the Jacobian and eigenvalues per L/U (the model's), and, for an SI scenario,
    the eigenvalues and degree per second; the classical criteria, margins and sensitivities in the
    scenario's units."""
    a = report.analysis
    out: dict[str, Any] = {
        "state_order": list(report.state_order),
        "jacobian": report.jacobian.tolist(),
        "eigenvalues": [[float(z.real), float(z.imag)] for z in a.eigenvalues],
        "degree_of_stability": float(a.degree_of_stability),
        "stable": bool(a.stable),
        "verdict": a.verdict,
        "method": report.method,
        "analytic_jacobian": None if report.analytic_jacobian is None else report.analytic_jacobian.tolist(),
        "max_abs_difference": report.max_abs_difference,
        "modes": [m.to_json_dict() for m in a.modes],
        "classical_criteria": classical_json(report.classical, units),
    }
    if units.si:
        r = units.factor("rate")
        sc = units.scale
        out["units"] = units_description(units)
        out["reference_length_m"] = sc.length
        out["speed_m_s"] = sc.speed
        out["water_density_kg_m3"] = sc.density
        out["eigenvalues_per_second"] = [[float(z.real) * r, float(z.imag) * r] for z in a.eigenvalues]
        out["degree_of_stability_per_second"] = float(a.degree_of_stability) * r
        if report.analytic_jacobian is not None and report.extraction is not None:
            out["max_eigenvalue_difference_per_second"] = report.eigenvalue_difference() * r
    if report.extraction is not None:
        x = report.extraction
        out["extraction"] = {
            "method": x.method,
            "perturbation": x.perturbation,
            "error_estimate": x.error_estimate,
            "perturbation_disagreement": x.perturbation_disagreement,
            "warnings": list(x.warnings),
            "wall_time_s": x.wall_time,
        }
    out["warnings"] = [w.to_json_dict() for w in getattr(report, "warnings", ())]
    if report.margins is not None:
        out["margins"] = margins_json(report.margins, units)
    if report.sensitivities is not None:
        out["sensitivities"] = sensitivities_json(report.sensitivities, units)
    return out

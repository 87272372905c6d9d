"""A chain's numbers in the scenario's units (issue 20): the verdict of
:class:`towfmu.linear.chain_stability.ChainStabilityReport` (text and ``linear.json``) and the run's
summary. Eigenvalues per L/U or in 1/s, tensions in N, periods in s for an SI scenario; the thesis'
nondimensional form otherwise.
"""

from __future__ import annotations

import math
from typing import Any

from towfmu.physics.units import NONDIMENSIONAL_UNITS, Units
from towfmu.presentation.quantities import units_description

__all__ = ["chain_eigen_table", "chain_stability_json", "chain_stability_text", "chain_summary_text"]

#: What a chain's run does not analyse yet (said in the text and in linear.json).
PAIR_ONLY = "margins and sensitivities are computed for a pair only for now (not for a chain)"

_TREND_TEXT = {
    "decays": "decays (the offsets' envelope shrinks: stable)",
    "grows": "grows (the offsets' envelope widens: unstable)",
    "steady": "steady (the offsets' envelope neither shrinks nor widens by 10%)",
    "too short": "too short a run to tell",
}


def chain_eigen_table(analysis: Any, units: Units = NONDIMENSIONAL_UNITS) -> str:
    """The eigenvalues with the ship that moves most in each mode and its share; rates per L/U or in
    1/s, periods in L/U or s (a :class:`towfmu.linear.chain_eigen.ChainEigenAnalysis`)."""
    r, t = units.factor("rate"), units.factor("time")
    re, im, per = ("real [1/s]", "imag [1/s]", "period [s]") if units.si else ("real", "imag", "period")
    head = f"{'#':>2}  {re:>13}  {im:>13}  {'damping':>9}  {per:>10}  {'ship':>4}  {'share':>6}"
    lines = [head, "-" * len(head)]
    for i, m in enumerate(analysis.modes, 1):
        zeta = "nan" if math.isnan(m.damping_ratio) else f"{m.damping_ratio:9.4f}"
        period = "-" if m.period is None else f"{m.period * t:10.4g}"
        lam = m.eigenvalue
        lines.append(
            f"{i:>2}  {lam.real * r:13.6e}  {lam.imag * r:13.6e}  {zeta:>9}  {period:>10}  "
            f"{m.dominant_ship:>4}  {m.ship_share[m.dominant_ship - 1]:6.1%}"
        )
    lines.append("-" * len(head))
    a = analysis.analysis
    band = f"+-{a.tolerance:g} per L/U" if units.si else f"+-{a.tolerance:g}"
    lines.append(
        f"degree of stability {a.degree_of_stability * r:.6e}{' 1/s' if units.si else ''}: {a.verdict} "
        f"(marginal band {band})"
    )
    return "\n".join(lines)


def _criteria_text(c: Any, units: Units) -> str:
    """One towed ship's criteria (:class:`towfmu.linear.chain_criteria.TowedShipCriteria`)."""
    if not units.si:
        return c.describe()
    f_n, f_m = units.factor("force"), units.factor("length")
    t = float(c.critical_tension)
    tension = (
        "for no tension of the line ahead"
        if t == math.inf
        else "for any tension of the line ahead"
        if t <= 0
        else f"for a line-ahead tension above {t * f_n:.6g} N"
    )
    where = "between its line ahead and its line astern" if c.line_astern else "behind its line"
    m = c.appendix_m
    return "\n".join(
        [
            f"ship {c.ship} ({where}, neighbours on the track): attachment "
            f"{'holds' if c.attachment_ok else 'fails'}; tension {'holds' if c.tension_ok else 'fails'} ({tension}); "
            f"{'stable' if c.stable else 'unstable'}",
            f"  Appendix M (line astern left out): xf = {float(m.xp2) * f_m:.4g} m vs Nv/Yv = "
            f"{float(m.nv_over_yv) * f_m:.6g} m, critical tension {float(m.critical_tension) * f_n:.6g} N: "
            f"{'stable' if m.stable else 'unstable'}",
        ]
    )


def chain_stability_text(report: Any, units: Units = NONDIMENSIONAL_UNITS) -> str:
    """What ``towfmu run`` prints of a chain's stability report."""
    a = report.analysis
    lines = [
        f"linearised the chain of {a.n_ships} ships at straight-line towing ({report.method}; {4 * a.n_ships} "
        "states; 'ship' = the ship that moves most in each mode, 1 = leading):",
        chain_eigen_table(a, units),
    ]
    if units.si:
        sc = units.scale
        lines.append(
            f"rates in 1/s: per L/U = {sc.time:.6g} s (L = {sc.length:g} m, U = {sc.speed:g} m/s); degree of "
            f"stability {a.degree_of_stability:.6e} per L/U"
        )
    if report.max_abs_difference is not None:
        lines.append(f"co-simulation vs closed-form Jacobian: largest difference {report.max_abs_difference:.3e}")
    if report.extraction is not None:
        lines += [f"warning: {w}" for w in report.extraction.warnings]
    lines += [_criteria_text(c, units) for c in report.classical]
    crit = a.critical_mode
    lines.append(
        f"least-damped mode: ship {crit.dominant_ship} moves most ({crit.ship_share[crit.dominant_ship - 1]:.0%} "
        "of the mode)"
    )
    if report.classical_stable and a.verdict == "unstable":
        lines.append("=> the classical criteria call every towed ship stable; the coupled chain is UNSTABLE")
    else:
        classical = "stable" if report.classical_stable else "unstable"
        lines.append(f"=> coupled verdict: {a.verdict}; classical verdict (every towed ship): {classical}")
    sens, margins = getattr(report, "sensitivities", None), getattr(report, "margins", None)
    if sens is not None:
        from towfmu.presentation.analyses import sensitivities_text

        lines.append(sensitivities_text(sens, units, top=8))
    if margins is not None:
        from towfmu.presentation.analyses import margins_text

        lines.append(margins_text(margins, units))
    else:
        lines.append(f"note: {PAIR_ONLY}")
    return "\n".join(lines)


def chain_stability_json(report: Any, units: Units = NONDIMENSIONAL_UNITS) -> dict[str, Any]:
    """A chain's ``linear.json``: the Jacobian and eigenvalues per L/U (the model's), per-ship modes,
    each towed ship's criteria (the critical tension in the scenario's force unit); for an SI
    scenario the eigenvalues and degree per second too."""
    from towfmu.names import chain_state_order

    a = report.analysis
    f_n = units.factor("force")
    out: dict[str, Any] = {
        "n_ships": a.n_ships,
        "state_order": list(chain_state_order(a.n_ships)),
        "jacobian": report.jacobian.tolist(),
        "eigenvalues": [[float(m.eigenvalue.real), float(m.eigenvalue.imag)] for m in a.modes],
        "degree_of_stability": float(a.degree_of_stability),
        "stable": bool(a.analysis.stable),
        "verdict": a.verdict,
        "method": report.method,
        "analytic_jacobian": None if report.analytic_jacobian is None else report.analytic_jacobian.tolist(),
        "max_abs_difference": report.max_abs_difference,
        "modes": [m.to_json_dict() for m in a.modes],
        "critical_mode": a.critical_mode.to_json_dict(),
        "classical_criteria": [
            {
                "ship": c.ship,
                "line_astern": c.line_astern,
                "attachment_ok": bool(c.attachment_ok),
                "hurwitz": float(c.hurwitz),
                "tension_ok": bool(c.tension_ok),
                "critical_tension_ahead": float(c.critical_tension) * f_n,
                "stable": bool(c.stable),
                "appendix_m_stable": bool(c.appendix_m.stable),
            }
            for c in report.classical
        ],
        "classical_stable": report.classical_stable,
    }
    if getattr(report, "margins", None) is None:
        out["not_analysed"] = PAIR_ONLY
    if units.si:
        r, sc = units.factor("rate"), units.scale
        out["units"] = units_description(units)
        out["reference_length_m"] = sc.length
        out["speed_m_s"] = sc.speed
        out["water_density_kg_m3"] = sc.density
        out["eigenvalues_per_second"] = [[z[0] * r, z[1] * r] for z in out["eigenvalues"]]
        out["degree_of_stability_per_second"] = float(a.degree_of_stability) * r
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
    out["warnings"] = [w.to_json_dict() for w in report.warnings]
    if getattr(report, "margins", None) is not None:
        from towfmu.presentation.analyses import margins_json

        out["margins"] = margins_json(report.margins, units)
    if getattr(report, "sensitivities", None) is not None:
        from towfmu.presentation.analyses import sensitivities_json

        out["sensitivities"] = sensitivities_json(report.sensitivities, units)
    return out


def chain_summary_text(s: Any) -> str:
    """A chain's run in a few lines (:class:`towfmu.output.chain_results.ChainSummary`: its numbers in
    the run's own units, m and s for an SI run, ship lengths and L/U otherwise)."""
    t = " s" if s.si else ""
    offset = "m" if s.si else "ship lengths"
    lines = [
        f"scenario     {s.name} (a chain of {len(s.peak_y)} ships: {', '.join(s.ship_names)})",
        f"master       {s.algorithm}, step {s.step_size:g}{t}, to t = {s.stop_time:g}{t}",
        f"run          completed to t = {s.t_end:g}{t}"
        if s.completed
        else f"run          STOPPED EARLY at t = {s.t_end:g}{t}: {s.message}",
    ]
    for k, (final, peak) in enumerate(zip(s.final_y, s.peak_y, strict=True), start=1):
        lines.append(f"{f'|y{k}|':<13}final {final:.4g}, peak {peak:.4g} {offset}")
    sat = f" (saturated at the {s.rudder_limit_deg:.3g} deg limit)" if s.rudder_saturated else ""
    lines.append(f"|delta|      peak {s.peak_delta_deg:.4g} deg{sat}")
    for name, peak in s.peak_gamma_deg.items():
        lines.append(f"{f'|{name}|':<13}peak {peak:.4g} deg")
    note = ""
    if s.mode_period is not None and s.mode_period > 0:
        n = s.t_end / s.mode_period
        note = f" ({n:.3g} periods of the least-damped mode, period {s.mode_period:.4g}{t})"
    lines.append(f"motion       {_TREND_TEXT.get(s.trend, s.trend)}{note}")
    return "\n".join(lines)

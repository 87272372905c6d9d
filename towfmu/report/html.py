"""``report.html``: one self-contained page (no network, figures as PNG data URIs) per run or study.

Rendered with Jinja2 from the package's template ``templates/report.html.j2``: the scenario, the
verdict and the margins in words, the eigenvalue table, the sensitivity ranking, the time-series
plot (a run), the stability region with the operating point marked, and the uncertainty figures
(the uncertainty command). Nondimensional units (ship lengths L, time units L/U).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Optional, Union

from towfmu.nonlinear.margins import format_change
from towfmu.report import figures
from towfmu.report.trust import clarke_sentence

__all__ = ["render_report", "write_report"]

UNITS = "nondimensional: lengths in ship lengths L, time in L/U (U the towing speed), angles in radians"


def _g(x: Optional[float], digits: int = 6) -> str:
    return "" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}g}"


def _scenario_rows(sc: Any) -> list[tuple[str, str]]:
    tow, ctrl = sc.towline, sc.controller
    rows = [
        ("leading ship (towing)", sc.leading.name),
        ("trailing ship (towed)", sc.trailing.name),
        ("towline tension T", _g(tow.tension)),
        ("towline length l [L]", _g(tow.length)),
        ("attachment xp1, aft of amidships on the leading ship [L]", _g(tow.attachment_leading)),
        ("attachment xp2, forward of amidships on the trailing ship [L]", _g(tow.attachment_trailing)),
    ]
    if ctrl.time_constant is not None:
        rows.append(("autopilot time constant TC [L/U]", _g(ctrl.time_constant)))
    gains = ctrl.resolved_gains(sc.leading)
    rows.append(("gains (k_psi, k_v, k_r, k_y)", ", ".join(_g(float(k), 5) for k in gains)))
    rows.append(("rudder limit [rad]", _g(ctrl.rudder_limit)))
    sim = sc.simulation
    rows.append(("simulation", f"{sim.master}, step {sim.step_size:g}, to t = {sim.stop_time:g} L/U"))
    return rows


def _margin_rows(margins: Any) -> list[dict[str, str]]:
    out = []
    for m in margins.margins.values():
        d = m.to_json_dict()

        def side(c: Any, text: Optional[str]) -> str:
            if c is None:
                return text or ""
            kind = "Hopf" if c.frequency > 0 else "divergence"
            change = format_change(c.change)
            return f"{c.value:.6g} ({change}, {kind})"

        out.append({"name": f"{m.parameter} [{m.unit or '-'}]", "value": _g(m.value),
                    "below": side(m.below, d["below_text"]), "above": side(m.above, d["above_text"])})  # fmt: skip
    return out


def _eigen_rows(analysis: Any) -> list[dict[str, str]]:
    rows = []
    for m in analysis.modes:
        z = m.eigenvalue
        rows.append({"re": f"{z.real:.6e}", "im": f"{z.imag:.6e}", "zeta": _g(m.damping_ratio, 4),
                     "period": _g(2 * math.pi / abs(z.imag), 5) if z.imag != 0 else "",
                     "share": f"{m.share.get('leading', 0.0):.0%}"})  # fmt: skip
    return rows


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
        figs.append({"src": figures.probability_region_figure(unc.region),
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
    analysis = stability.analysis if stability is not None else None
    if analysis is None:
        from towfmu.linear.eigen import eigen_analysis
        from towfmu.linear.stability import analytic_jacobian

        analysis = eigen_analysis(analytic_jacobian(scenario))
    if clarke is None:
        from towfmu.studies.clarke_trust import clarke_probability

        clarke = clarke_probability(scenario)
    figs = []
    if result is not None and len(getattr(result, "time", [])) > 1:
        figs.append({"src": figures.timeseries_figure(result, scenario.name), "caption": "Time run"})
    reg = figures.region_figure(scenario)
    if reg:
        figs.append({"src": reg, "caption": "Stability region over (l, TC), the operating point marked"})
    figs.append({"src": figures.sensitivity_figure(sens), "caption": "Sensitivity ranking (elasticities)"})
    env = Environment(loader=PackageLoader("towfmu.report", "templates"), autoescape=select_autoescape(["html", "j2"]))
    ctx = {
        "scenario": scenario,
        "units": UNITS,
        "version": __version__,
        "scenario_rows": _scenario_rows(scenario),
        "verdict": margins.verdict,
        "sentence": margins.sentence,
        "margins": _margin_rows(margins),
        "mode": margins.mode.describe(),
        "hopf": margins.hopf.describe() if margins.hopf is not None else "",
        "margin_notes": margins.notes,
        "warnings": [str(w) for w in scenario.warnings],
        "classical": stability.classical.describe() if stability is not None else "",
        "method": stability.method if stability is not None else "closed form",
        "eigenvalues": _eigen_rows(analysis),
        "degree": f"{analysis.degree_of_stability:.6e}",
        "sensitivities": [
            {
                "name": s.name,
                "value": _g(s.value, 5),
                "derivative": f"{s.derivative:.4e}",
                "elasticity": _g(s.elasticity, 4),
                "effect": s.effect(),
            }
            for s in sens.ranked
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

"""A scenario's stability verdict: the Jacobian from the co-simulation and/or the
closed form, the eigen-analysis, the classical criteria, and DIR/linear.json.

This is what ``python -m towfmu.run --linearize`` prints and writes.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

import numpy as np

from towfmu.linear.closed_form import STATE_ORDER, coupled_matrix
from towfmu.linear.criteria import ClassicalVerdict, classical_criteria
from towfmu.linear.eigen import EigenAnalysis, eigen_analysis, format_table
from towfmu.physics.units import Scale
from towfmu.scenario import Scenario

LINEARIZE_CHOICES = ("cosim", "analytic", "both")


@dataclass
class StabilityReport:
    """jacobian: the one the verdict uses (co-simulation's when extracted);
    analytic_jacobian: the closed form's (None for 'cosim' alone)."""

    scenario: str
    method: str
    jacobian: np.ndarray
    analysis: EigenAnalysis
    analytic_jacobian: Optional[np.ndarray]
    max_abs_difference: Optional[float]
    classical: ClassicalVerdict
    extraction: Optional[object] = None  # towfmu.extract.LinearModel
    margins: Optional[object] = None  # towfmu.nonlinear.margins.Margins, attached by the caller
    sensitivities: Optional[object] = None  # towfmu.studies.sensitivity.Sensitivities, attached by the caller
    scale: Optional[Scale] = None  # an SI scenario's (L, U, rho); None for a nondimensional one
    warnings: tuple = ()  # the scenario's sanity warnings (towfmu.scenario.sanity.ScenarioWarning)

    def to_json_dict(self) -> dict:
        a = self.analysis
        out = {
            "state_order": list(STATE_ORDER),
            "jacobian": self.jacobian.tolist(),
            "eigenvalues": [[float(z.real), float(z.imag)] for z in a.eigenvalues],
            "degree_of_stability": float(a.degree_of_stability),
            "stable": bool(a.stable),
            "verdict": a.verdict,
            "method": self.method,
            "analytic_jacobian": None if self.analytic_jacobian is None else self.analytic_jacobian.tolist(),
            "max_abs_difference": self.max_abs_difference,
            "modes": [m.to_json_dict() for m in a.modes],
            "classical_criteria": {
                "xp2": self.classical.xp2,
                "nv_over_yv": self.classical.nv_over_yv,
                "attachment_ok": self.classical.attachment_ok,
                "alpha1": self.classical.alpha1,
                "alpha2": self.classical.alpha2,
                "critical_tension": self.classical.critical_tension,
                "tension_ok": self.classical.tension_ok,
                "stable": self.classical.stable,
            },
        }
        if self.scale is not None:
            per_second = self.scale.factor("1/s")  # a rate per L/U, in 1/s
            out["reference_length_m"] = self.scale.length
            out["speed_m_s"] = self.scale.speed
            out["water_density_kg_m3"] = self.scale.density
            out["eigenvalues_per_second"] = [
                [float(z.real) * per_second, float(z.imag) * per_second] for z in a.eigenvalues
            ]
            out["degree_of_stability_per_second"] = float(a.degree_of_stability) * per_second
            if self.analytic_jacobian is not None and self.extraction is not None:
                out["max_eigenvalue_difference_per_second"] = self.eigenvalue_difference() * per_second
        if self.extraction is not None:
            x = self.extraction
            out["extraction"] = {
                "method": x.method,
                "perturbation": x.perturbation,
                "error_estimate": x.error_estimate,
                "perturbation_disagreement": x.perturbation_disagreement,
                "warnings": list(x.warnings),
                "wall_time_s": x.wall_time,
            }
        out["warnings"] = [w.to_json_dict() for w in self.warnings]
        if self.margins is not None:
            out["margins"] = self.margins.to_json_dict()
        if self.sensitivities is not None:
            out["sensitivities"] = self.sensitivities.to_json_dict()
        return out

    def eigenvalue_difference(self) -> float:
        """The largest distance from an eigenvalue of the verdict's Jacobian to the nearest one of the
        closed form's [per nondimensional time] (0 without the closed form)."""
        if self.analytic_jacobian is None:
            return 0.0
        ref = np.linalg.eigvals(self.analytic_jacobian)
        return float(max(np.min(np.abs(ref - z)) for z in self.analysis.eigenvalues))

    def format(self) -> str:
        lines = [f"linearised at straight-line towing ({self.method}):", format_table(self.analysis)]
        if self.scale is not None:
            per_second = self.scale.factor("1/s")
            lines.append(
                f"rates above per L/U = {self.scale.time:.6g} s (L = {self.scale.length:g} m, U = "
                f"{self.scale.speed:g} m/s): degree of stability "
                f"{self.analysis.degree_of_stability * per_second:.6e} 1/s"
            )
        if self.max_abs_difference is not None:
            lines.append(f"co-simulation vs closed-form Jacobian: largest difference {self.max_abs_difference:.3e}")
            if self.scale is not None:
                lines.append(
                    "co-simulation vs closed-form eigenvalues: largest difference "
                    f"{self.eigenvalue_difference() * self.scale.factor('1/s'):.3e} 1/s"
                )
        if self.extraction is not None:
            for w in self.extraction.warnings:
                lines.append(f"warning: {w}")
        lines.append(self.classical.describe())
        coupled = self.analysis.verdict
        if self.classical.stable and coupled == "unstable":
            lines.append("=> the classical criteria call this case stable; the coupled pair is UNSTABLE")
        else:
            lines.append(
                f"=> coupled verdict: {coupled}; classical verdict: {'stable' if self.classical.stable else 'unstable'}"
            )
        if self.sensitivities is not None:
            lines.append(self.sensitivities.format(top=6))
        if self.margins is not None:
            lines.append(self.margins.format())
        return "\n".join(lines)


def analytic_jacobian(scenario: Scenario) -> np.ndarray:
    """The closed-form 8x8 (thesis state order) at the scenario's parameters and gains."""
    tow = scenario.towline
    gains = np.asarray(scenario.controller.resolved_gains(scenario.leading), dtype=float)
    return coupled_matrix(
        scenario.leading,
        scenario.trailing,
        tow.tension,
        tow.length,
        tow.attachment_leading,
        tow.attachment_trailing,
        gains,
    )


def stability_report(
    scenario: Scenario, method: str = "both", fmu_dir: Optional[Path] = None, system=None
) -> StabilityReport:
    """Linearise the scenario by `method` in LINEARIZE_CHOICES and judge it; the
    co-simulation is `system` (default towing_pair(scenario)). The margins
    (:mod:`towfmu.nonlinear.margins`) and sensitivities (:mod:`towfmu.studies.sensitivity`) live
    in higher layers: :func:`towfmu.api.stability_report` and ``towfmu run`` attach them."""
    if method not in LINEARIZE_CHOICES:
        raise ValueError(f"--linearize must be one of {', '.join(LINEARIZE_CHOICES)}, not {method!r}")
    A = analytic_jacobian(scenario) if method in ("analytic", "both") else None
    extraction = None
    if method in ("cosim", "both"):
        from towfmu.linear.extract import Linearizer
        from towfmu.system import towing_pair

        with Linearizer(system or towing_pair(scenario), fmu_dir) as lin:
            extraction = lin.linearize()
        J = extraction.jacobian
        analysis = extraction.analysis
    else:
        J = A
        analysis = eigen_analysis(A)
    diff = float(np.max(np.abs(J - A))) if method == "both" else None
    tow = scenario.towline
    classical = classical_criteria(scenario.trailing, tow.tension, tow.length, tow.attachment_trailing)
    return StabilityReport(
        scenario.name,
        {"cosim": "cosim", "analytic": "analytic", "both": "cosim+analytic"}[method],
        J,
        analysis,
        A if method != "cosim" else None,
        diff,
        classical,
        extraction,
        scale=scenario.scale if scenario.is_si else None,
        warnings=tuple(scenario.warnings),
    )


def write_linear_json(report: StabilityReport, path: Path, extra: Optional[Mapping[str, Any]] = None) -> Path:
    """DIR/linear.json: the report's fields, and ``extra`` (more top-level fields) if given."""
    from towfmu.outdir import write_text

    path.parent.mkdir(parents=True, exist_ok=True)
    data = report.to_json_dict() | dict(extra or {})
    return write_text(path, json.dumps(data, indent=2) + "\n")  # never through a link

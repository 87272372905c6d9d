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
from towfmu.linear.eigen import EigenAnalysis, eigen_analysis
from towfmu.physics.units import NONDIMENSIONAL_UNITS, Scale, Units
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

    units: Units = NONDIMENSIONAL_UNITS  # the scenario's (SI or nondimensional), for the text and JSON
    warnings: tuple = ()  # the scenario's sanity warnings (towfmu.scenario.sanity.ScenarioWarning)
    state_order = STATE_ORDER

    @property
    def scale(self) -> Optional[Scale]:
        """An SI scenario's (L, U, rho); None for a nondimensional one."""
        return self.units.scale if self.units.si else None

    def to_json_dict(self) -> dict:
        """``linear.json`` (:func:`towfmu.presentation.analyses.stability_json`)."""
        from towfmu.presentation.analyses import stability_json

        return stability_json(self, self.units)

    def eigenvalue_difference(self) -> float:
        """The largest distance from an eigenvalue of the verdict's Jacobian to the nearest one of the
        closed form's [per nondimensional time] (0 without the closed form)."""
        if self.analytic_jacobian is None:
            return 0.0
        ref = np.linalg.eigvals(self.analytic_jacobian)
        return float(max(np.min(np.abs(ref - z)) for z in self.analysis.eigenvalues))

    def format(self) -> str:
        """The lines ``towfmu run`` prints (:func:`towfmu.presentation.analyses.stability_text`)."""
        from towfmu.presentation.analyses import stability_text

        return stability_text(self, self.units)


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
        units=scenario.user_units,
        warnings=tuple(scenario.warnings),
    )


def write_linear_json(report: StabilityReport, path: Path, extra: Optional[Mapping[str, Any]] = None) -> Path:
    """DIR/linear.json: the report's fields, and ``extra`` (more top-level fields) if given."""
    from towfmu.outdir import write_text

    path.parent.mkdir(parents=True, exist_ok=True)
    data = report.to_json_dict() | dict(extra or {})
    return write_text(path, json.dumps(data, indent=2) + "\n")  # never through a link

"""A scenario's stability verdict: the Jacobian from the co-simulation and/or the
closed form, the eigen-analysis, the classical criteria, and DIR/linear.json.

This is what ``python -m towfmu.run --linearize`` prints and writes.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

import numpy as np

from towfmu.linear.closed_form import STATE_ORDER, coupled_matrix
from towfmu.linear.criteria import ClassicalVerdict, classical_criteria
from towfmu.linear.eigen import EigenAnalysis, eigen_analysis
from towfmu.physics.units import NONDIMENSIONAL_UNITS, Scale, Units
from towfmu.presentation.result_view import ResultView
from towfmu.scenario import Scenario

if TYPE_CHECKING:
    import pandas
    from matplotlib.figure import Figure

    from towfmu.linear.extract import LinearModel
    from towfmu.nonlinear.margins import Margins
    from towfmu.scenario.sanity import ScenarioWarning
    from towfmu.studies.sensitivity import Sensitivities

LINEARIZE_CHOICES = ("cosim", "analytic", "both")


@dataclass(eq=False, repr=False)
class StabilityReport(ResultView):
    """The stability verdict that ``towfmu run`` prints.

    Attributes
    ----------
    jacobian : ndarray, shape (8, 8)
        The one the verdict uses (the co-simulation's when extracted) [per L/U], in
        :data:`towfmu.names.STATE_ORDER`.
    analysis : EigenAnalysis
        Its eigenvalues [per L/U], modes and verdict.
    analytic_jacobian : ndarray, shape (8, 8), or None
        The closed form's (None for "cosim" alone).
    classical : ClassicalVerdict
        The classical criteria (the trailing ship alone).
    margins, sensitivities : optional
        Attached by :func:`towfmu.stability_report` (``margins=True``).
    user_units : Units
        The scenario's units, in which :meth:`format` and :meth:`to_json_dict` present the numbers.

    Examples
    --------
    >>> rep = towfmu.stability_report("unstable", method="analytic", margins=False)
    >>> str(rep).splitlines()[0]
    'linearised at straight-line towing (analytic):'
    """

    scenario: str
    method: str
    jacobian: np.ndarray
    analysis: EigenAnalysis
    analytic_jacobian: Optional[np.ndarray]
    max_abs_difference: Optional[float]
    classical: ClassicalVerdict
    extraction: Optional[LinearModel] = None  # the co-simulation's extraction
    margins: Optional[Margins] = None  # attached by the caller
    sensitivities: Optional[Sensitivities] = None  # attached by the caller

    user_units: Units = NONDIMENSIONAL_UNITS  # the scenario's (SI or nondimensional), for the text and JSON
    warnings: tuple[ScenarioWarning, ...] = ()  # the scenario's sanity warnings
    state_order = STATE_ORDER

    @property
    def scale(self) -> Optional[Scale]:
        """An SI scenario's (L, U, rho); None for a nondimensional one."""
        return self.user_units.scale if self.user_units.si else None

    def to_json_dict(self) -> dict:
        """``linear.json`` (:func:`towfmu.presentation.analyses.stability_json`)."""
        from towfmu.presentation.analyses import stability_json

        return stability_json(self, self.user_units)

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

        return stability_text(self, self.user_units)

    def __str__(self) -> str:
        return self.format()

    def _unit_kinds(self) -> dict[str, str]:
        return {"degree_of_stability": "model:rate", "degree_of_stability_per_second": "literal:1/s",
                "max_abs_difference": "model:rate"}  # fmt: skip

    def _summary(self) -> dict[str, Any]:
        a = self.analysis
        out: dict[str, Any] = {"scenario": self.scenario, "method": self.method, "verdict": a.verdict,
                               "degree_of_stability": a.degree_of_stability}  # fmt: skip
        if self.user_units.si:
            out["degree_of_stability_per_second"] = a.degree_of_stability * self.user_units.factor("rate")
        out["classical"] = "stable" if self.classical.stable else "unstable"
        if self.max_abs_difference is not None:
            out["max_abs_difference"] = self.max_abs_difference
        out["margins"] = self.margins is not None
        return out

    def to_pandas(self) -> pandas.DataFrame:
        """One row per eigenvalue of the verdict's Jacobian (``real``, ``imag`` [per L/U], ...)."""
        from towfmu.presentation.result_view import modes_frame

        return modes_frame(self.analysis.modes)

    def plot(self) -> Figure:
        """The eigenvalues in the complex plane [per L/U] (a matplotlib Figure)."""
        from towfmu.presentation.figures import eigenvalue_figure

        return eigenvalue_figure(self.analysis.eigenvalues, f"{self.scenario} ({self.method})")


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


def linearise_by(method: str, analytic: Any, make_system: Any, scenario: Scenario, fmu_dir: Optional[Path]):
    """The Jacobians of ``method`` (one of LINEARIZE_CHOICES), for a pair's or a chain's report:
    (closed form ``analytic(scenario)`` or None, the co-simulation extraction of ``make_system()`` or
    None, the Jacobian the verdict uses, the largest difference of the two for "both" or None)."""
    if method not in LINEARIZE_CHOICES:
        raise ValueError(f"--linearize must be one of {', '.join(LINEARIZE_CHOICES)}, not {method!r}")
    A = analytic(scenario) if method in ("analytic", "both") else None
    extraction = None
    if method in ("cosim", "both"):
        from towfmu.linear.extract import Linearizer

        with Linearizer(make_system(), fmu_dir) as lin:
            extraction = lin.linearize()
        J = extraction.jacobian
    else:
        J = A
    diff = float(np.max(np.abs(J - A))) if method == "both" else None
    return A, extraction, J, diff


def stability_report(
    scenario: Scenario, method: str = "both", fmu_dir: Optional[Path] = None, system=None
) -> StabilityReport:
    """Linearise the scenario by `method` in LINEARIZE_CHOICES and judge it; the
    co-simulation is `system` (default towing_pair(scenario)). The margins
    (:mod:`towfmu.nonlinear.margins`) and sensitivities (:mod:`towfmu.studies.sensitivity`) live
    in higher layers: :func:`towfmu.api.stability_report` and ``towfmu run`` attach them."""
    from towfmu.system import towing_pair

    A, extraction, J, diff = linearise_by(method, analytic_jacobian, lambda: system or towing_pair(scenario),
                                          scenario, fmu_dir)  # fmt: skip
    analysis = extraction.analysis if extraction is not None else eigen_analysis(A)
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
        user_units=scenario.user_units,
        warnings=tuple(scenario.warnings),
    )


def write_linear_json(report: StabilityReport, path: Path, extra: Optional[Mapping[str, Any]] = None) -> Path:
    """DIR/linear.json: the report's fields, and ``extra`` (more top-level fields) if given."""
    from towfmu.outdir import write_text

    path.parent.mkdir(parents=True, exist_ok=True)
    data = report.to_json_dict() | dict(extra or {})
    return write_text(path, json.dumps(data, indent=2) + "\n")  # never through a link

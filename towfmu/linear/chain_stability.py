"""A chain's stability verdict (issue 20): the 4N x 4N Jacobian from the co-simulation and/or the
chain's closed form (:mod:`towfmu.linear.chain`), the eigen-analysis with the ship that moves most
in each mode (:mod:`towfmu.linear.chain_eigen`), the classical criteria of each towed ship
(:mod:`towfmu.linear.chain_criteria`), and DIR/linear.json.

The pair's :mod:`towfmu.linear.stability` stays what ``towfmu run`` uses for N = 2;
:func:`scenario_stability_report` picks one or the other. Margins and sensitivities are the pair's
only for now (the chain's studies generalise them): the text says so.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

import numpy as np

from towfmu.linear.chain import chain_matrix
from towfmu.linear.chain_criteria import TowedShipCriteria, chain_classical_criteria
from towfmu.linear.chain_eigen import ChainEigenAnalysis, chain_eigen_analysis
from towfmu.physics.units import NONDIMENSIONAL_UNITS, Units
from towfmu.presentation.chain import PAIR_ONLY  # noqa: F401 - what a chain's run does not analyse yet
from towfmu.presentation.result_view import ResultView
from towfmu.scenario import Scenario

if TYPE_CHECKING:
    import pandas
    from matplotlib.figure import Figure

__all__ = [
    "ChainStabilityReport",
    "chain_analytic_jacobian",
    "chain_line_arrays",
    "chain_stability_report",
    "scenario_stability_report",
]


def chain_line_arrays(scenario: Scenario) -> tuple[list[float], list[float], list[float], list[float]]:
    """Each towline's (tensions, lengths, attachments aft of the ship ahead xa, forward of the ship
    astern xf) [model units], ship 1's line first: the closed form's arguments."""
    lines = scenario.towlines
    return (
        [t.tension for t in lines],
        [t.length for t in lines],
        [t.attachment_leading for t in lines],
        [t.attachment_trailing for t in lines],
    )


def chain_analytic_jacobian(scenario: Scenario, gains=None) -> np.ndarray:
    """The closed-form 4N x 4N (chain state order) at the scenario's parameters and gains."""
    k = np.asarray(gains if gains is not None else scenario.controller.resolved_gains(scenario.leading), dtype=float)
    return chain_matrix(scenario.ships, *chain_line_arrays(scenario), k)


@dataclass(eq=False, repr=False)
class ChainStabilityReport(ResultView):
    """A chain's stability verdict (a :class:`~towfmu.presentation.result_view.ResultView`).

    jacobian: (4N, 4N) the one the verdict uses (the co-simulation's when extracted) [per L/U], in
    :func:`towfmu.names.chain_state_order`; analytic_jacobian: the closed form's (None for 'cosim'
    alone); classical: the criteria of ships 2 .. N; user_units: the scenario's units, in which
    :meth:`format` and :meth:`to_json_dict` present the numbers.
    """

    scenario: str
    method: str
    jacobian: np.ndarray
    analysis: ChainEigenAnalysis
    analytic_jacobian: Optional[np.ndarray]
    max_abs_difference: Optional[float]
    classical: list[TowedShipCriteria]
    extraction: Optional[object] = None  # towfmu.linear.extract.LinearModel
    user_units: Units = NONDIMENSIONAL_UNITS  # the scenario's (SI or nondimensional), for the text and JSON
    warnings: tuple = ()
    margins: Optional[object] = None  # towfmu.nonlinear.margins.Margins, attached by the caller
    sensitivities: Optional[object] = None  # towfmu.studies.sensitivity.Sensitivities, attached by the caller

    @property
    def n_ships(self) -> int:
        return self.analysis.n_ships

    @property
    def classical_stable(self) -> bool:
        return all(bool(c.stable) for c in self.classical)

    def to_json_dict(self) -> dict:
        """``linear.json`` (:func:`towfmu.presentation.chain.chain_stability_json`)."""
        from towfmu.presentation.chain import chain_stability_json

        return chain_stability_json(self, self.user_units)

    def format(self) -> str:
        """The lines ``towfmu run`` prints (:func:`towfmu.presentation.chain.chain_stability_text`)."""
        from towfmu.presentation.chain import chain_stability_text

        return chain_stability_text(self, self.user_units)

    def __str__(self) -> str:
        return self.format()

    @property
    def state_order(self) -> tuple[str, ...]:
        """The Jacobian's state names (psi1, v1, r1, y1, psi2, ...)."""
        from towfmu.names import chain_state_order

        return tuple(chain_state_order(self.n_ships))

    def _unit_kinds(self) -> dict[str, str]:
        return {"degree_of_stability": "model:rate", "degree_of_stability_per_second": "literal:1/s",
                "max_abs_difference": "model:rate", "real": "model:rate", "imag": "model:rate",
                "damped_frequency": "model:rate"}  # fmt: skip

    def _summary(self) -> dict[str, Any]:
        a = self.analysis.analysis
        out: dict[str, Any] = {"scenario": self.scenario, "n_ships": self.n_ships, "method": self.method,
                               "verdict": a.verdict, "degree_of_stability": a.degree_of_stability}  # fmt: skip
        if self.user_units.si:
            out["degree_of_stability_per_second"] = a.degree_of_stability * self.user_units.factor("rate")
        out["classical"] = "stable" if self.classical_stable else "unstable"
        if self.max_abs_difference is not None:
            out["max_abs_difference"] = self.max_abs_difference
        out["margins"] = self.margins is not None
        return out

    def to_pandas(self) -> pandas.DataFrame:
        """One row per eigenvalue (``real``, ``imag`` [per L/U], ``damping_ratio``, ``damped_frequency``,
        ``period``, ``dominant_ship`` (1 = leading) and each ship's share ``share1`` .. ``shareN``)."""
        from towfmu.presentation.result_view import _pandas

        rows = []
        for m in self.analysis.modes:
            row: dict[str, Any] = {"real": m.eigenvalue.real, "imag": m.eigenvalue.imag,
                                   "damping_ratio": m.damping_ratio, "damped_frequency": m.mode.damped_frequency,
                                   "period": m.period, "dominant_ship": m.dominant_ship}  # fmt: skip
            row.update({f"share{k + 1}": s for k, s in enumerate(m.ship_share)})
            rows.append(row)
        frame: pandas.DataFrame = _pandas().DataFrame(rows)
        return frame

    def plot(self) -> Figure:
        """The eigenvalues in the complex plane [per L/U] (a matplotlib Figure)."""
        from towfmu.presentation.figures import eigenvalue_figure

        return eigenvalue_figure(
            self.analysis.analysis.eigenvalues, f"{self.scenario}, {self.n_ships} ships ({self.method})"
        )


def chain_stability_report(
    scenario: Scenario, method: str = "both", fmu_dir: Optional[Path] = None, system=None
) -> ChainStabilityReport:
    """Linearise a chain by `method` ("cosim", "analytic" or "both") and judge it; the co-simulation
    is `system` (default :func:`towfmu.system.towing_chain`)."""
    from towfmu.linear.stability import linearise_by
    from towfmu.system import towing_chain

    A, extraction, J, diff = linearise_by(method, chain_analytic_jacobian, lambda: system or towing_chain(scenario),
                                          scenario, fmu_dir)  # fmt: skip
    classical = chain_classical_criteria(scenario.ships, *chain_line_arrays(scenario))
    return ChainStabilityReport(
        scenario.name,
        {"cosim": "cosim", "analytic": "analytic", "both": "cosim+analytic"}[method],
        J,
        chain_eigen_analysis(J),
        A if method != "cosim" else None,
        diff,
        classical,
        extraction,
        user_units=scenario.user_units,
        warnings=tuple(scenario.warnings),
    )


def scenario_stability_report(scenario: Scenario, method: str = "both", fmu_dir: Optional[Path] = None, system=None):
    """The pair's :func:`towfmu.linear.stability.stability_report` for N = 2, a chain's report beyond."""
    if scenario.n_ships == 2:
        from towfmu.linear.stability import stability_report

        return stability_report(scenario, method, fmu_dir, system)
    return chain_stability_report(scenario, method, fmu_dir, system)

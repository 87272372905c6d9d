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
from typing import Optional

import numpy as np

from towfmu.linear.chain import chain_matrix
from towfmu.linear.chain_criteria import TowedShipCriteria, chain_classical_criteria
from towfmu.linear.chain_eigen import ChainEigenAnalysis, chain_eigen_analysis, format_chain_table
from towfmu.names import chain_state_order
from towfmu.physics.units import Scale
from towfmu.scenario import Scenario

__all__ = ["ChainStabilityReport", "chain_analytic_jacobian", "chain_stability_report", "scenario_stability_report"]

#: What a chain's run does not analyse yet (said in the text and in linear.json).
PAIR_ONLY = "margins and sensitivities are computed for a pair only for now (not for a chain)"


def _line_arrays(scenario: Scenario) -> tuple[list[float], list[float], list[float], list[float]]:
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
    return chain_matrix(scenario.ships, *_line_arrays(scenario), k)


@dataclass
class ChainStabilityReport:
    """jacobian: the one the verdict uses (the co-simulation's when extracted); analytic_jacobian:
    the closed form's (None for 'cosim' alone); classical: the criteria of ships 2 .. N."""

    scenario: str
    method: str
    jacobian: np.ndarray
    analysis: ChainEigenAnalysis
    analytic_jacobian: Optional[np.ndarray]
    max_abs_difference: Optional[float]
    classical: list[TowedShipCriteria]
    extraction: Optional[object] = None  # towfmu.linear.extract.LinearModel
    scale: Optional[Scale] = None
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
        a = self.analysis
        out = {
            "n_ships": self.n_ships,
            "state_order": list(chain_state_order(self.n_ships)),
            "jacobian": self.jacobian.tolist(),
            "eigenvalues": [[float(m.eigenvalue.real), float(m.eigenvalue.imag)] for m in a.modes],
            "degree_of_stability": float(a.degree_of_stability),
            "stable": bool(a.analysis.stable),
            "verdict": a.verdict,
            "method": self.method,
            "analytic_jacobian": None if self.analytic_jacobian is None else self.analytic_jacobian.tolist(),
            "max_abs_difference": self.max_abs_difference,
            "modes": [m.to_json_dict() for m in a.modes],
            "critical_mode": a.critical_mode.to_json_dict(),
            "classical_criteria": [
                {
                    "ship": c.ship,
                    "line_astern": c.line_astern,
                    "attachment_ok": bool(c.attachment_ok),
                    "hurwitz": float(c.hurwitz),
                    "tension_ok": bool(c.tension_ok),
                    "critical_tension_ahead": float(c.critical_tension),
                    "stable": bool(c.stable),
                    "appendix_m_stable": bool(c.appendix_m.stable),
                }
                for c in self.classical
            ],
            "classical_stable": self.classical_stable,
        }
        if self.margins is None:
            out["not_analysed"] = PAIR_ONLY
        if self.scale is not None:
            per_second = self.scale.factor("1/s")
            out["reference_length_m"] = self.scale.length
            out["speed_m_s"] = self.scale.speed
            out["water_density_kg_m3"] = self.scale.density
            out["eigenvalues_per_second"] = [[z[0] * per_second, z[1] * per_second] for z in out["eigenvalues"]]
            out["degree_of_stability_per_second"] = float(a.degree_of_stability) * per_second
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
            out["margins"] = self.margins.to_json_dict()  # type: ignore[attr-defined]
        if self.sensitivities is not None:
            out["sensitivities"] = self.sensitivities.to_json_dict()  # type: ignore[attr-defined]
        return out

    def format(self) -> str:
        a = self.analysis
        lines = [
            f"linearised the chain of {self.n_ships} ships at straight-line towing ({self.method}; "
            f"{4 * self.n_ships} states; 'ship' = the ship that moves most in each mode, 1 = leading):",
            format_chain_table(a),
        ]
        if self.scale is not None:
            per_second = self.scale.factor("1/s")
            lines.append(
                f"rates above per L/U = {self.scale.time:.6g} s (L = {self.scale.length:g} m, U = "
                f"{self.scale.speed:g} m/s): degree of stability {a.degree_of_stability * per_second:.6e} 1/s"
            )
        if self.max_abs_difference is not None:
            lines.append(f"co-simulation vs closed-form Jacobian: largest difference {self.max_abs_difference:.3e}")
        if self.extraction is not None:
            lines += [f"warning: {w}" for w in self.extraction.warnings]
        lines += [c.describe() for c in self.classical]
        crit = a.critical_mode
        lines.append(
            f"least-damped mode: ship {crit.dominant_ship} moves most "
            f"({crit.ship_share[crit.dominant_ship - 1]:.0%} of the mode)"
        )
        classical = "stable" if self.classical_stable else "unstable"
        if self.classical_stable and a.verdict == "unstable":
            lines.append("=> the classical criteria call every towed ship stable; the coupled chain is UNSTABLE")
        else:
            lines.append(f"=> coupled verdict: {a.verdict}; classical verdict (every towed ship): {classical}")
        if self.sensitivities is not None:
            lines.append(self.sensitivities.format(top=8))  # type: ignore[attr-defined]
        if self.margins is not None:
            lines.append(self.margins.format())  # type: ignore[attr-defined]
        else:
            lines.append(f"note: {PAIR_ONLY}")
        return "\n".join(lines)


def chain_stability_report(
    scenario: Scenario, method: str = "both", fmu_dir: Optional[Path] = None, system=None
) -> ChainStabilityReport:
    """Linearise a chain by `method` ("cosim", "analytic" or "both") and judge it; the co-simulation
    is `system` (default :func:`towfmu.system.towing_chain`)."""
    from towfmu.linear.stability import LINEARIZE_CHOICES

    if method not in LINEARIZE_CHOICES:
        raise ValueError(f"--linearize must be one of {', '.join(LINEARIZE_CHOICES)}, not {method!r}")
    A = chain_analytic_jacobian(scenario) if method in ("analytic", "both") else None
    extraction = None
    if method in ("cosim", "both"):
        from towfmu.linear.extract import Linearizer
        from towfmu.system import towing_chain

        with Linearizer(system or towing_chain(scenario), fmu_dir) as lin:
            extraction = lin.linearize()
        J = extraction.jacobian
    else:
        J = A
    diff = float(np.max(np.abs(J - A))) if method == "both" else None
    classical = chain_classical_criteria(scenario.ships, *_line_arrays(scenario))
    return ChainStabilityReport(
        scenario.name,
        {"cosim": "cosim", "analytic": "analytic", "both": "cosim+analytic"}[method],
        J,
        chain_eigen_analysis(J),
        A if method != "cosim" else None,
        diff,
        classical,
        extraction,
        scale=scenario.scale if scenario.is_si else None,
        warnings=tuple(scenario.warnings),
    )


def scenario_stability_report(scenario: Scenario, method: str = "both", fmu_dir: Optional[Path] = None, system=None):
    """The pair's :func:`towfmu.linear.stability.stability_report` for N = 2, a chain's report beyond."""
    if scenario.n_ships == 2:
        from towfmu.linear.stability import stability_report

        return stability_report(scenario, method, fmu_dir, system)
    return chain_stability_report(scenario, method, fmu_dir, system)

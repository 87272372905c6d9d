"""Eigen-analysis of a chain matrix with the mode shapes per ship: which ship moves most.

:func:`towfmu.linear.eigen.eigen_analysis` does the eigenvalues, the verdict and the per-state
shapes; this module adds, for each mode, each ship's share of the eigenvector (the pair's
"leading" share generalised): the fraction of the eigenvector's squared magnitude in that ship's
states (psi_k, v_k, r_k, y_k), and the ship with the largest share. States of no single ship (the
relative offsets dy_k of the uncontrolled matrix) go to ``other_share``. All states are
nondimensional (angles in rad, lengths in ship lengths, time in L/U), so the shares compare like
with like as the pair's do.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike

from towfmu.errors import ParameterError
from towfmu.linear.eigen import EigenAnalysis, Mode, _json_float, eigen_analysis
from towfmu.names import CHAIN_SHIP_STATES, chain_state_order

__all__ = ["ChainMode", "ChainEigenAnalysis", "chain_eigen_analysis", "chain_ship_of_state", "format_chain_table"]

_SHIP_STATE = re.compile(rf"^({'|'.join(CHAIN_SHIP_STATES)})(\d+)$")


def chain_ship_of_state(state: str) -> Optional[int]:
    """The ship number (1 = leading) of a chain state name such as ``psi3`` or ``y12``; None for ``dy2``."""
    m = _SHIP_STATE.match(state)
    return int(m.group(2)) if m else None


@dataclass(frozen=True)
class ChainMode:
    """One eigenvalue of a chain matrix, with its shares per ship.

    mode: the pair's :class:`~towfmu.linear.eigen.Mode` (eigenvalue, damping ratio, frequencies,
    time constant, growth rate, per-state shape; its ``share`` is the pair's and is not meaningful
    for N > 2: use ship_share); period: 2 pi / |Im lambda| [nondimensional time], None for a real
    eigenvalue; ship_share: (N,) fraction of the squared eigenvector in ship k's states, ship 1
    first; other_share: the rest (states of no single ship); dominant_ship: the ship number
    (1 = leading) with the largest share.
    """

    mode: Mode
    period: Optional[float]
    ship_share: tuple[float, ...]
    other_share: float
    dominant_ship: int

    @property
    def eigenvalue(self) -> complex:
        return self.mode.eigenvalue

    @property
    def damping_ratio(self) -> float:
        return self.mode.damping_ratio

    def to_json_dict(self) -> dict:
        """A JSON-ready dict: the mode's fields (without the pair's share) and the per-ship ones."""
        out = self.mode.to_json_dict()
        out.pop("share")
        out["period"] = _json_float(self.period)
        out["ship_share"] = [float(s) for s in self.ship_share]
        out["other_share"] = float(self.other_share)
        out["dominant_ship"] = int(self.dominant_ship)
        return out


@dataclass(frozen=True)
class ChainEigenAnalysis:
    """Result of :func:`chain_eigen_analysis`: the plain analysis plus per-ship modes.

    analysis: the :class:`~towfmu.linear.eigen.EigenAnalysis` (eigenvalues sorted by real part
    descending, degree of stability, verdict); modes: one :class:`ChainMode` per eigenvalue, same
    order; n_ships: N.
    """

    analysis: EigenAnalysis
    modes: list[ChainMode]
    n_ships: int

    @property
    def degree_of_stability(self) -> float:
        return self.analysis.degree_of_stability

    @property
    def verdict(self) -> str:
        return self.analysis.verdict

    @property
    def critical_mode(self) -> ChainMode:
        return self.modes[0]

    def to_json_dict(self) -> dict:
        out = self.analysis.to_json_dict()
        out["n_ships"] = self.n_ships
        out["modes"] = [m.to_json_dict() for m in self.modes]
        out["critical_mode"] = self.modes[0].to_json_dict()
        return out


def _chain_mode(mode: Mode, ship_of: Sequence[Optional[int]], n: int) -> ChainMode:
    sq = np.array([mode.shape[s] ** 2 for s in mode.shape])
    total = sq.sum()
    frac = sq / total if total > 0 else np.zeros_like(sq)
    shares = np.zeros(n)
    other = 0.0
    for f, k in zip(frac, ship_of, strict=True):
        if k is None:
            other += float(f)
        else:
            shares[k - 1] += f
    im = abs(mode.eigenvalue.imag)
    return ChainMode(
        mode=mode,
        period=2.0 * math.pi / im if im > 0 else None,
        ship_share=tuple(float(s) for s in shares),
        other_share=other,
        dominant_ship=int(np.argmax(shares)) + 1,
    )


def chain_eigen_analysis(
    matrix: ArrayLike, state_order: Optional[Sequence[str]] = None, tol: float = 1e-9
) -> ChainEigenAnalysis:
    """Eigenvalues, verdict and per-ship modes of one chain matrix (n, n).

    state_order: the state names (default :func:`towfmu.names.chain_state_order` for n = 4N; pass
    :func:`towfmu.linear.chain.chain_uncontrolled_state_order` for the uncontrolled 4N - 1);
    tol: the marginal band [per nondimensional time], as :func:`~towfmu.linear.eigen.eigen_analysis`.
    """
    A = np.asarray(matrix, dtype=float)
    if state_order is None:
        if A.ndim != 2 or A.shape[0] % 4 or A.shape[0] != A.shape[1]:
            raise ParameterError("matrix", f"expected a square 4N x 4N chain matrix, got shape {A.shape}")
        state_order = chain_state_order(A.shape[0] // 4)
    states = tuple(state_order)
    analysis = eigen_analysis(A, states, tol)
    ship_of = [chain_ship_of_state(s) for s in states]
    n = max((k for k in ship_of if k is not None), default=0)
    if n == 0:
        raise ParameterError("state_order", "no chain state names (psi1, v1, ...)")
    modes = [_chain_mode(m, ship_of, n) for m in analysis.modes]
    return ChainEigenAnalysis(analysis=analysis, modes=modes, n_ships=n)


def format_chain_table(result: ChainEigenAnalysis) -> str:
    """A text table: real, imaginary, damping ratio, period, the dominant ship and its share per mode."""
    head = f"{'#':>2}  {'real':>13}  {'imag':>13}  {'damping':>9}  {'period':>10}  {'ship':>4}  {'share':>6}"
    lines = [head, "-" * len(head)]
    for i, m in enumerate(result.modes, 1):
        zeta = "nan" if math.isnan(m.damping_ratio) else f"{m.damping_ratio:9.4f}"
        period = "-" if m.period is None else f"{m.period:10.4g}"
        lam = m.eigenvalue
        lines.append(
            f"{i:>2}  {lam.real:13.6e}  {lam.imag:13.6e}  {zeta:>9}  {period:>10}  "
            f"{m.dominant_ship:>4}  {m.ship_share[m.dominant_ship - 1]:6.1%}"
        )
    lines.append("-" * len(head))
    a = result.analysis
    lines.append(f"degree of stability {a.degree_of_stability:.6e}: {a.verdict} (marginal band +-{a.tolerance:g})")
    return "\n".join(lines)

"""Eigen-analysis of one linear towing matrix: degree of stability, verdict and the modes.

The degree of stability is the largest real part of the eigenvalues [per nondimensional time]
(thesis Chapter III B): positive is unstable. A degree within ``tol`` of zero (``|degree| <= tol``)
is called *marginal*: the linear model cannot decide it (the uncontrolled matrix, for instance,
always has an exact zero eigenvalue that round-off places at ~1e-16).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from towfmu.linear.closed_form import STATE_ORDER, ParameterError

__all__ = ["Mode", "EigenAnalysis", "eigen_analysis", "format_table", "ship_of_state"]


def ship_of_state(state: str) -> Optional[str]:
    """ "leading" for a state name ending in 1, "trailing" for 2, None otherwise (e.g. y = y2 - y1)."""
    if state.endswith("1"):
        return "leading"
    if state.endswith("2"):
        return "trailing"
    return None


def _json_float(x: Optional[float]) -> Optional[float]:
    return None if x is None or not math.isfinite(x) else float(x)


@dataclass(frozen=True)
class Mode:
    """One eigenvalue and its eigenvector.

    eigenvalue: complex [per nondimensional time]; damping_ratio = -Re/|lambda| (nan for lambda =
    0); natural_frequency = |lambda| and damped_frequency = |Im lambda| [rad per nondimensional
    time]; time_constant = -1/Re [nondimensional time] for a decaying mode (Re < 0), else None;
    growth_rate = Re for a non-decaying mode (Re >= 0), else None; shape: state -> |component|,
    normalised to a largest component of 1; share: "leading"/"trailing" -> fraction of the
    eigenvector's squared magnitude in that ship's states ("other" for states of neither ship).
    """

    eigenvalue: complex
    damping_ratio: float
    natural_frequency: float
    damped_frequency: float
    time_constant: Optional[float]
    growth_rate: Optional[float]
    shape: dict[str, float]
    share: dict[str, float]

    def to_json_dict(self) -> dict:
        """A JSON-ready dict; ``eigenvalue`` is [re, im], nan/inf become None."""
        return {
            "eigenvalue": [float(self.eigenvalue.real), float(self.eigenvalue.imag)],
            "damping_ratio": _json_float(self.damping_ratio),
            "natural_frequency": _json_float(self.natural_frequency),
            "damped_frequency": _json_float(self.damped_frequency),
            "time_constant": _json_float(self.time_constant),
            "growth_rate": _json_float(self.growth_rate),
            "shape": {k: float(v) for k, v in self.shape.items()},
            "share": {k: float(v) for k, v in self.share.items()},
        }


@dataclass(frozen=True)
class EigenAnalysis:
    """Result of :func:`eigen_analysis`.

    eigenvalues: complex (n,), sorted by real part descending (then imaginary part descending);
    degree_of_stability: the largest real part; verdict: "stable" (degree < -tolerance),
    "unstable" (degree > tolerance) or "marginal"; stable: verdict == "stable"; modes: one
    :class:`Mode` per eigenvalue, same order; critical_mode: modes[0]; state_order: the states.
    """

    eigenvalues: NDArray[np.complex128]
    degree_of_stability: float
    stable: bool
    verdict: str
    tolerance: float
    modes: list[Mode]
    critical_mode: Mode
    state_order: tuple[str, ...] = field(default=STATE_ORDER)

    def to_json_dict(self) -> dict:
        """A JSON-ready dict; ``eigenvalues`` is [[re, im], ...]."""
        return {
            "eigenvalues": [[float(z.real), float(z.imag)] for z in self.eigenvalues],
            "degree_of_stability": float(self.degree_of_stability),
            "stable": bool(self.stable),
            "verdict": self.verdict,
            "tolerance": float(self.tolerance),
            "state_order": list(self.state_order),
            "modes": [m.to_json_dict() for m in self.modes],
            "critical_mode": self.critical_mode.to_json_dict(),
        }


def _mode(lam: complex, vec: NDArray, states: Sequence[str]) -> Mode:
    mag = np.abs(vec)
    big = mag.max()
    shape = {s: float(a / big) if big > 0 else 0.0 for s, a in zip(states, mag, strict=True)}
    sq = mag**2
    total = sq.sum()
    share: dict[str, float] = {"leading": 0.0, "trailing": 0.0}
    for s, q in zip(states, sq, strict=True):
        key = ship_of_state(s) or "other"
        share[key] = share.get(key, 0.0) + float(q / total if total > 0 else 0.0)
    wn = abs(lam)
    re = lam.real
    return Mode(
        eigenvalue=complex(lam),
        damping_ratio=-re / wn if wn > 0 else math.nan,
        natural_frequency=wn,
        damped_frequency=abs(lam.imag),
        time_constant=-1.0 / re if re < 0 else None,
        growth_rate=re if re >= 0 else None,
        shape=shape,
        share=share,
    )


def eigen_analysis(matrix: ArrayLike, state_order: Sequence[str] = STATE_ORDER, tol: float = 1e-9) -> EigenAnalysis:
    """Eigenvalues, degree of stability, verdict and modes of one square matrix (n, n).

    state_order: the n state names (default :data:`STATE_ORDER`, the 8x8 order); tol: the
    absolute band [per nondimensional time] around zero called "marginal".
    """
    A = np.asarray(matrix, dtype=float)
    states = tuple(state_order)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ParameterError("matrix", f"expected a square matrix, got shape {A.shape}")
    if len(states) != A.shape[0]:
        raise ParameterError("state_order", f"{len(states)} names for a {A.shape[0]}x{A.shape[0]} matrix")
    if not np.all(np.isfinite(A)):
        raise ParameterError("matrix", "not finite")
    if not tol >= 0.0:
        raise ParameterError("tol", "must be >= 0")
    w, V = np.linalg.eig(A)
    order = np.lexsort((-w.imag, -w.real))
    w, V = w[order], V[:, order]
    modes = [_mode(complex(w[i]), V[:, i], states) for i in range(w.size)]
    degree = float(w.real.max())
    verdict = "stable" if degree < -tol else "unstable" if degree > tol else "marginal"
    return EigenAnalysis(
        eigenvalues=w,
        degree_of_stability=degree,
        stable=verdict == "stable",
        verdict=verdict,
        tolerance=float(tol),
        modes=modes,
        critical_mode=modes[0],
        state_order=states,
    )


def format_table(analysis: EigenAnalysis) -> str:
    """A text table: real, imaginary, damping ratio, natural frequency, dominant ship per mode."""
    lines = [
        f"{'#':>2}  {'real':>13}  {'imag':>13}  {'damping':>9}  {'omega_n':>11}  {'leading':>7}",
        "-" * 64,
    ]
    for i, m in enumerate(analysis.modes, 1):
        zeta = "nan" if math.isnan(m.damping_ratio) else f"{m.damping_ratio:9.4f}"
        lines.append(
            f"{i:>2}  {m.eigenvalue.real:13.6e}  {m.eigenvalue.imag:13.6e}  {zeta:>9}  "
            f"{m.natural_frequency:11.5e}  {m.share['leading']:7.1%}"
        )
    lines.append("-" * 64)
    lines.append(
        f"degree of stability {analysis.degree_of_stability:.6e}: {analysis.verdict} "
        f"(marginal band +-{analysis.tolerance:g})"
    )
    return "\n".join(lines)

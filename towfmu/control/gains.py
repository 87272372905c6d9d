"""Rudder feedback gains by pole placement (thesis Appendix G, and the gain step of Appendix H).

Plant: the leading ship alone with the towline left out, state ``x = [psi1, v1, r1, y1]``, input
the rudder angle delta [rad]:

    psi1' = r1
    v1'   = A1vv v1 + A1vr r1 + C1v delta
    r1'   = A1rv v1 + A1rr r1 + C1r delta
    y1'   = u1 psi1 + v1

Control law delta = -K x, K = (k_psi, k_v, k_r, k_y); closed-loop poles
``[b, b - 0.05, b - 0.10, b - 0.15]`` with ``b = -1/TC`` [per nondimensional time], TC the
control time constant [nondimensional time]. With one input the gain vector is unique, so
Ackermann's formula gives MATLAB's ``place`` result; here it is evaluated in closed form,
vectorised over any batch of time constants and ship coefficients (no Python loop).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from towfmu.control.plant import ShipLike, hull_arrays, rudder_arrays
from towfmu.errors import ParameterError

__all__ = [
    "POLE_OFFSETS",
    "Gains",
    "plant_matrices",
    "poles_for_time_constant",
    "place_single_input",
    "controllability_ratio",
    "pole_placement_gains",
    "gains_for",
]

#: Offsets of the four closed-loop poles from b = -1/TC.
POLE_OFFSETS = (0.0, -0.05, -0.10, -0.15)
#: Smallest accepted |det(controllability matrix)| / (product of its column norms), in [0, 1].
CONTROLLABILITY_TOL = 1e-12


class Gains(NamedTuple):
    """Feedback gains of delta = -(k_psi psi1 + k_v v1 + k_r r1 + k_y y1) [rad per unit state]."""

    k_psi: float
    k_v: float
    k_r: float
    k_y: float


def plant_matrices(ship: ShipLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Appendix G's plant (A (..., 4, 4), B (..., 4)), state [psi1, v1, r1, y1], input delta.

    ship: the leading ship (needs Ydelta, Ndelta); ShipData or a mapping of arrays.
    """
    h = hull_arrays(ship, "leading", 0.0, 0.0)  # the towline is left out
    Cv, Cr = rudder_arrays(ship)
    shape = np.broadcast_shapes(Cv.shape, *(a.shape for a in h))
    A = np.zeros(shape + (4, 4))
    A[..., 0, 2] = 1.0
    A[..., 1, 1] = h.Avv
    A[..., 1, 2] = h.Avr
    A[..., 2, 1] = h.Arv
    A[..., 2, 2] = h.Arr
    A[..., 3, 0] = h.u
    A[..., 3, 1] = 1.0
    B = np.zeros(shape + (4,))
    B[..., 1] = Cv
    B[..., 2] = Cr
    return A, B


def poles_for_time_constant(time_constant: ArrayLike) -> NDArray[np.float64]:
    """The closed-loop poles (..., 4) = -1/TC + (0, -0.05, -0.10, -0.15); TC must be > 0."""
    tc = np.asarray(time_constant, dtype=float)
    if np.any(~np.isfinite(tc)) or np.any(tc <= 0.0):
        raise ParameterError("time_constant", "the control time constant must be finite and > 0")
    return (-1.0 / tc)[..., None] + np.asarray(POLE_OFFSETS)


def _characteristic_coefficients(poles: NDArray) -> NDArray:
    """(..., n) poles -> (..., n + 1) monic polynomial coefficients, highest power first."""
    n = poles.shape[-1]
    coeffs = np.zeros(poles.shape[:-1] + (n + 1,), dtype=poles.dtype)
    coeffs[..., 0] = 1.0
    for k in range(n):  # multiply by (s - p_k); n is the (fixed) state size, not the batch
        p = poles[..., k, None]
        coeffs[..., 1 : k + 2] = coeffs[..., 1 : k + 2] - p * coeffs[..., 0 : k + 1]
    return coeffs


def _controllability_matrix(A: NDArray, B: NDArray) -> NDArray:
    """C = [B, AB, ..., A^(n-1) B] (columns), (..., n, n)."""
    cols = [B]
    for _ in range(A.shape[-1] - 1):
        cols.append(np.einsum("...ij,...j->...i", A, cols[-1]))
    return np.stack(cols, axis=-1)


def _ratio(C: NDArray) -> NDArray:
    hadamard = np.prod(np.linalg.norm(C, axis=-2), axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.abs(np.linalg.det(C)) / hadamard


def controllability_ratio(A: ArrayLike, B: ArrayLike) -> NDArray[np.float64]:
    """|det C| / (product of C's column norms) in [0, 1] (...) of single-input plants A (..., n, n),
    B (..., n), C the controllability matrix; NaN for a non-finite plant. Pole placement
    (:func:`place_single_input`) needs it above :data:`CONTROLLABILITY_TOL` at every batch point."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n = A.shape[-1]
    shape = np.broadcast_shapes(A.shape[:-2], B.shape[:-1])
    return _ratio(_controllability_matrix(np.broadcast_to(A, shape + (n, n)), np.broadcast_to(B, shape + (n,))))


def place_single_input(A: ArrayLike, B: ArrayLike, poles: ArrayLike) -> NDArray[np.float64]:
    """Ackermann's formula K = e_n^T C^-1 p(A), batched: A (..., n, n), B (..., n), poles (..., n).

    Returns K (..., n) with eig(A - B K) = poles (poles real, or closed under conjugation).
    Raises :class:`ParameterError` (a ValueError) if (A, B) is uncontrollable at any batch point.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    poles = np.asarray(poles)
    n = A.shape[-1]
    shape = np.broadcast_shapes(A.shape[:-2], B.shape[:-1], poles.shape[:-1])
    A = np.broadcast_to(A, shape + (n, n))
    C = _controllability_matrix(A, np.broadcast_to(B, shape + (n,)))
    ratio = _ratio(C)
    if np.any(~(ratio > CONTROLLABILITY_TOL)):
        raise ParameterError(
            "ship",
            "the plant (A, B) is uncontrollable from the rudder (check Ydelta, Ndelta): "
            f"|det C| / prod |C_i| = {float(np.min(np.nan_to_num(ratio))):.3g}",
        )
    # w^T = e_n^T C^-1  <=>  C^T w = e_n
    e_n = np.zeros(shape + (n, 1))
    e_n[..., -1, 0] = 1.0
    w = np.linalg.solve(np.swapaxes(C, -1, -2), e_n)[..., 0]
    # K = w^T p(A), p(A) by Horner: p(A) = (...((A + c1 I) A + c2 I) A + ...) + cn I
    c = _characteristic_coefficients(poles)
    if np.iscomplexobj(c):
        c = c.real
    c = np.broadcast_to(c, shape + (n + 1,))
    # w^T p(A) via Horner on the row vector: v <- v A + c_k w
    K = c[..., 0, None] * w
    for k in range(1, n + 1):
        K = np.einsum("...i,...ij->...j", K, A) + c[..., k, None] * w
    return K


def pole_placement_gains(ship: ShipLike, time_constant: ArrayLike) -> NDArray[np.float64]:
    """Gains (..., 4) ordered (k_psi, k_v, k_r, k_y) placing Appendix G's poles for TC.

    ship: the leading ship (ShipData or mapping of arrays, needs Ydelta, Ndelta); time_constant TC
    > 0 [nondimensional time]. Shapes broadcast. Raises ValueError (:class:`ParameterError`) if
    TC <= 0 or the plant is uncontrollable.
    """
    poles = poles_for_time_constant(time_constant)
    A, B = plant_matrices(ship)
    return place_single_input(A, B, poles)


def gains_for(ship: ShipLike, time_constant: float) -> Gains:
    """The gains for one ship and one time constant, as a :class:`Gains`."""
    if np.ndim(time_constant) != 0:
        raise ParameterError("time_constant", "gains_for takes a single time constant")
    K = pole_placement_gains(ship, time_constant)
    if K.shape != (4,):
        raise ParameterError("ship", "gains_for takes a single ship (scalar coefficients)")
    return Gains(*(float(k) for k in K))

"""The zero eigenvalue of the uncontrolled pair (thesis Chapter II C, Appendices D and E).

Appendix D's 7x7 matrix (state ``(v2, r2, v1, r1, y, psi2, psi1)``, y = y2 - y1, no rudder) always
has a zero eigenvalue. Physically: turning the whole pair by a small angle e (psi1 = psi2 = e,
y = -(l + xp1 + xp2) e, v = r = 0) leaves both towline angles of attack at zero, hence no force,
and, the forward speeds being equal, no drift of y either: a steady state, i.e. a null vector.

Two checks, both independent of :mod:`towfmu.physics.equations`:

* numerically: :func:`zero_eigenvalue_numeric` (the eigenvalue of smallest magnitude, ~1e-16)
  and :func:`relative_determinant` (det / product of row norms, ~1e-16) for any data;
* symbolically, as Appendix E does with MATLAB: :func:`characteristic_constant_term_symbolic`
  builds the 7x7 matrix with a sympy symbol for every coefficient (both ships' hydrodynamic
  coefficients, T, l, xp1, xp2, u) and simplifies the characteristic polynomial's constant term,
  det(0*I - A) = -det(A), to 0 identically. Appendix E substituted L = 1, xp1 = xp2 = 0.5; here
  they stay symbols.

With different forward speeds u1 != u2 (not a steady towing state: the towline would stretch)
the constant term is proportional to (u1 - u2): see ``equal_speeds=False``.
"""

from __future__ import annotations

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike, NDArray

from towfmu.linear.closed_form import ShipLike, uncontrolled_matrix

__all__ = [
    "zero_eigenvalue_numeric",
    "relative_determinant",
    "symbolic_uncontrolled_matrix",
    "characteristic_constant_term_symbolic",
]


def zero_eigenvalue_numeric(
    leading: ShipLike,
    trailing: ShipLike,
    tension: ArrayLike,
    length: ArrayLike,
    xp1: ArrayLike,
    xp2: ArrayLike,
) -> NDArray[np.float64] | float:
    """The real part of the eigenvalue of smallest magnitude of Appendix D's 7x7 matrix.

    It is ~1e-16 (round-off) for any data with u1 = u2. Broadcasts; returns a float (numpy
    float64) for scalar inputs, an array (...) for a batch. That eigenvalue is real (a single
    eigenvalue near 0 cannot have a conjugate partner), so its imaginary part is dropped.
    """
    w = np.linalg.eigvals(uncontrolled_matrix(leading, trailing, tension, length, xp1, xp2))
    i = np.argmin(np.abs(w), axis=-1)
    return np.take_along_axis(w, i[..., None], axis=-1)[..., 0].real[()]


def relative_determinant(
    leading: ShipLike,
    trailing: ShipLike,
    tension: ArrayLike,
    length: ArrayLike,
    xp1: ArrayLike,
    xp2: ArrayLike,
) -> NDArray[np.float64] | float:
    """det(A) / prod(row norms of A) of the 7x7 matrix: in [-1, 1], ~1e-16 if A is singular."""
    A = uncontrolled_matrix(leading, trailing, tension, length, xp1, xp2)
    return (np.linalg.det(A) / np.prod(np.linalg.norm(A, axis=-1), axis=-1))[()]


def _hull_symbols(i: int) -> dict[str, sp.Symbol]:
    names = ("m", "Iz", "Yv", "Yr", "Nv", "Nr", "Yvdot", "Yrdot", "Nvdot", "Nrdot")
    return {n: sp.Symbol(f"{n}{i}") for n in names}


def symbolic_uncontrolled_matrix(equal_speeds: bool = True) -> tuple[sp.Matrix, sp.Expr]:
    """Appendix D's 7x7 matrix with symbols, scaled to polynomial entries.

    Returns (P, scale) with A = diag(1/den2, 1/den2, 1/den1, 1/den1, 1, 1, 1) P, i.e.
    det(A) = det(P) / scale, scale = den1**2 den2**2 (den = (m - Yvdot)(Iz - Nrdot) - Nvdot Yrdot,
    nonzero for a physical hull). Entries transcribe Appendix D (with the product Nvdot1*Yrdot1 in
    A1vv's denominator). equal_speeds: one symbol u for u1 = u2, else separate u1, u2.
    """
    T, L, xp1, xp2 = sp.symbols("T L xp1 xp2")
    if equal_speeds:
        u1 = u2 = sp.Symbol("u")
    else:
        u1, u2 = sp.symbols("u1 u2")
    rows: list[list[sp.Expr]] = []
    dens = {}
    for i, u, xp, sign in ((2, u2, xp2, -1), (1, u1, xp1, 1)):
        c = _hull_symbols(i)
        m, Iz, Yv, Yr, Nv, Nr = (c[k] for k in ("m", "Iz", "Yv", "Yr", "Nv", "Nr"))
        Yvd, Yrd, Nvd, Nrd = (c[k] for k in ("Yvdot", "Yrdot", "Nvdot", "Nrdot"))
        dens[i] = (m - Yvd) * (Iz - Nrd) - Nvd * Yrd
        # numerators (times den) of Avv, Avr, Bv and Arv, Arr, Br
        Avv = (Iz - Nrd) * Yv + Nv * Yrd
        Avr = (Yr - m * u) * (Iz - Nrd) + Nr * Yrd
        Arv = Yv * Nvd + Nv * (m - Yvd)
        Arr = (Yr - m * u) * Nvd + Nr * (m - Yvd)
        Bv = sign * (Iz - Nrd) * T - Yrd * T * xp
        Br = sign * T * Nvd - T * xp * (m - Yvd)
        for a, b, B in ((Avv, Avr, Bv), (Arv, Arr, Br)):
            if i == 2:  # trailing: columns v2, r2 | y, psi2, psi1
                rows.append([a, b, 0, 0, B / L, B + B * xp2 / L, B * xp1 / L])
            else:
                rows.append([0, 0, a, b, B / L, B * xp2 / L, B + B * xp1 / L])
    rows.append([1, 0, -1, 0, 0, u2, -u1])  # y' = v2 - v1 + u2 psi2 - u1 psi1
    rows.append([0, 1, 0, 0, 0, 0, 0])  # psi2' = r2
    rows.append([0, 0, 0, 1, 0, 0, 0])  # psi1' = r1
    return sp.Matrix(rows), dens[1] ** 2 * dens[2] ** 2


def characteristic_constant_term_symbolic(equal_speeds: bool = True) -> sp.Expr:
    """The constant term of det(lambda I - A) for Appendix D's symbolic 7x7 matrix, simplified.

    It is -det(A); with equal_speeds (u1 = u2) it simplifies to 0 identically, whatever the ship
    coefficients, tension, towline length and attachment points, as Appendix E proves.
    """
    P, scale = symbolic_uncontrolled_matrix(equal_speeds)
    L = sp.Symbol("L")
    det_p = sp.factor(sp.together(P.det(method="berkowitz") * L**2))  # clear the 1/L's
    return sp.factor(-det_p / (scale * L**2))

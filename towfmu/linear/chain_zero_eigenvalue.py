"""The zero eigenvalue of the uncontrolled chain (Appendices D and E generalised to N ships).

Without the rudder and in relative offsets dy_k = y_{k+1} - y_k (4N - 1 states,
:func:`towfmu.linear.chain.chain_uncontrolled_matrix`), the chain matrix always has a zero
eigenvalue when every ship sails at the same speed u. The null vector is the rotation of the whole
chain by a small angle e:

    psi_k = e (every ship),  v_k = r_k = 0,  dy_k = -(l_k + xa_k + xf_{k+1}) e

Every line then lies along the ships' common heading (g_k = (dy_k + (xf_{k+1} + xa_k) e)/l_k = -e,
so sin(psi + gamma_k) ~ e + g_k = 0): no towline force or moment on any ship, hence v' = r' = 0;
psi' = r = 0; and dy_k' = (v_{k+1} + u psi_{k+1}) - (v_k + u psi_k) = 0. With absolute offsets
(4N states) the lateral translation y_k = c is a second null vector, and the rotation drifts into
it (y' = u e): a 2x2 Jordan block at zero, as for the pair.

Checks, independent of :mod:`towfmu.physics.equations`:

* numerically, any N and data: :func:`chain_zero_eigenvalue_numeric` (the eigenvalue of smallest
  magnitude), :func:`chain_relative_determinant`, :func:`chain_null_vector_residual` (|A n| relative
  to |A| |n| for the rotation above);
* symbolically (sympy, the ``symbolic`` extra): :func:`symbolic_chain_uncontrolled_matrix` builds the
  (4N - 1)^2 matrix with a symbol for every hull coefficient (Avv .. Arr of each ship), every towline
  coefficient (Bv, Br of each line on each of its two ships), every length, attachment and speed;
  :func:`chain_constant_term_symbolic` expands det(-A), the characteristic polynomial's constant term,
  to 0 identically (Appendix E's argument; the hull and towline coefficients enter the matrix only
  through those symbols, so this holds for any ship data and tensions), and
  :func:`chain_null_vector_symbolic` verifies A n = 0 with every coefficient written out in the
  hydrodynamic derivatives (m, Iz, Yv, ..., T, l, xa, xf), as Appendix E substitutes them.
  With unequal speeds the constant term is a combination of the differences u_{k+1} - u_k.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from towfmu.control.plant import ShipLike
from towfmu.linear.chain import PSI, Y, chain_uncontrolled_matrix

if TYPE_CHECKING:
    import sympy as sp

__all__ = [
    "chain_rotation_null_vector",
    "chain_zero_eigenvalue_numeric",
    "chain_relative_determinant",
    "chain_null_vector_residual",
    "symbolic_chain_uncontrolled_matrix",
    "chain_constant_term_symbolic",
    "chain_null_vector_symbolic",
]


def chain_rotation_null_vector(
    lengths: Sequence[ArrayLike], xa: Sequence[ArrayLike], xf: Sequence[ArrayLike]
) -> NDArray[np.float64]:
    """The rotation of the whole chain (e = 1) in :func:`chain_uncontrolled_state_order`: (..., 4N - 1).

    lengths, xa, xf: N - 1 entries each (one per line), arrays broadcast.
    """
    L = [np.asarray(a, dtype=float) for a in lengths]
    XA = [np.asarray(a, dtype=float) for a in xa]
    XF = [np.asarray(a, dtype=float) for a in xf]
    n = len(L) + 1
    shape = np.broadcast_shapes(*(a.shape for a in (*L, *XA, *XF)))
    vec = np.zeros(shape + (4 * n - 1,))
    for k in range(n):
        vec[..., 4 * k + PSI] = 1.0
    for j in range(n - 1):
        vec[..., 4 * j + Y] = -(L[j] + XA[j] + XF[j])
    return vec


def chain_zero_eigenvalue_numeric(
    ships: Sequence[ShipLike],
    tensions: Sequence[ArrayLike],
    lengths: Sequence[ArrayLike],
    xa: Sequence[ArrayLike],
    xf: Sequence[ArrayLike],
) -> NDArray[np.float64] | float:
    """The real part of the eigenvalue of smallest magnitude of the uncontrolled chain, (...).

    ~1e-16 times the matrix scale for any data with equal speeds. A float for scalar inputs.
    """
    w = np.linalg.eigvals(chain_uncontrolled_matrix(ships, tensions, lengths, xa, xf))
    i = np.argmin(np.abs(w), axis=-1)
    return np.take_along_axis(w, i[..., None], axis=-1)[..., 0].real[()]


def chain_relative_determinant(
    ships: Sequence[ShipLike],
    tensions: Sequence[ArrayLike],
    lengths: Sequence[ArrayLike],
    xa: Sequence[ArrayLike],
    xf: Sequence[ArrayLike],
) -> NDArray[np.float64] | float:
    """det(A) / prod(row norms of A) of the uncontrolled chain: in [-1, 1], ~1e-16 if singular."""
    A = chain_uncontrolled_matrix(ships, tensions, lengths, xa, xf)
    return (np.linalg.det(A) / np.prod(np.linalg.norm(A, axis=-1), axis=-1))[()]


def chain_null_vector_residual(
    ships: Sequence[ShipLike],
    tensions: Sequence[ArrayLike],
    lengths: Sequence[ArrayLike],
    xa: Sequence[ArrayLike],
    xf: Sequence[ArrayLike],
) -> NDArray[np.float64] | float:
    """|A n| / (|A| |n|) for the rotation n of :func:`chain_rotation_null_vector` (2-norms), (...)."""
    A = chain_uncontrolled_matrix(ships, tensions, lengths, xa, xf)
    n = np.broadcast_to(chain_rotation_null_vector(lengths, xa, xf), A.shape[:-1])
    An = np.einsum("...ij,...j->...i", A, n)
    scale = np.linalg.norm(A, ord=2, axis=(-2, -1)) * np.linalg.norm(n, axis=-1)
    return (np.linalg.norm(An, axis=-1) / scale)[()]


def _sympy():
    from towfmu.linear.zero_eigenvalue import _sympy as load

    return load()


def _speeds(n: int, equal_speeds: bool) -> list:
    sp = _sympy()
    if equal_speeds:
        return [sp.Symbol("u")] * n
    return list(sp.symbols(f"u1:{n + 1}"))


def _line_symbols(n: int) -> tuple[list, list, list]:
    sp = _sympy()
    return (list(sp.symbols(f"l1:{n}")), list(sp.symbols(f"xa1:{n}")), list(sp.symbols(f"xf2:{n + 1}")))


def _assemble_symbolic(n: int, hull: list[dict], ahead: list[dict], astern: list[dict], u: list) -> sp.Matrix:
    """The uncontrolled chain in relative offsets from per-ship and per-line coefficient expressions.

    hull[k]: Avv, Avr, Arv, Arr of ship k; ahead[j] / astern[j]: Bv, Br of line j on the ship
    ahead / astern (tension and sign included). Same layout as the numeric assembly.
    """
    sp = _sympy()
    L, XA, XF = _line_symbols(n)
    size = 4 * n - 1
    A = sp.zeros(size, size)
    for k, h in enumerate(hull):
        b = 4 * k
        A[b + 1, b + 1], A[b + 1, b + 2] = h["Avv"], h["Avr"]
        A[b + 2, b + 1], A[b + 2, b + 2] = h["Arv"], h["Arr"]
        A[b + 0, b + 2] = 1
    for j in range(n - 1):
        a, s = 4 * j, 4 * (j + 1)
        for row0, own, h in ((a, a, ahead[j]), (s, s, astern[j])):
            for row, B in ((row0 + 1, h["Bv"]), (row0 + 2, h["Br"])):
                A[row, own] += B
                A[row, s] += B * XF[j] / L[j]
                A[row, a] += B * XA[j] / L[j]
                A[row, a + 3] += B / L[j]
        A[a + 3, s + 1], A[a + 3, s], A[a + 3, a + 1], A[a + 3, a] = 1, u[j + 1], -1, -u[j]
    return A


def symbolic_chain_uncontrolled_matrix(n_ships: int, equal_speeds: bool = True) -> sp.Matrix:
    """The uncontrolled chain (4N - 1)^2 with a generic symbol per hull and towline coefficient.

    Symbols: Avv{k}, Avr{k}, Arv{k}, Arr{k} of ship k; Bva{j}, Bra{j} (line j on the ship ahead),
    Bvs{j}, Brs{j} (on the ship astern); l{j}, xa{j}, xf{j+1}; u (or u1 .. uN). Order
    :func:`towfmu.linear.chain.chain_uncontrolled_state_order`.
    """
    sp = _sympy()
    n = int(n_ships)
    hull = [{c: sp.Symbol(f"{c}{k}") for c in ("Avv", "Avr", "Arv", "Arr")} for k in range(1, n + 1)]
    ahead = [{"Bv": sp.Symbol(f"Bva{j}"), "Br": sp.Symbol(f"Bra{j}")} for j in range(1, n)]
    astern = [{"Bv": sp.Symbol(f"Bvs{j}"), "Br": sp.Symbol(f"Brs{j}")} for j in range(1, n)]
    return _assemble_symbolic(n, hull, ahead, astern, _speeds(n, equal_speeds))


def chain_constant_term_symbolic(n_ships: int, equal_speeds: bool = True) -> sp.Expr:
    """det(0 I - A) = (-1)^(4N-1) det(A) of :func:`symbolic_chain_uncontrolled_matrix`, expanded.

    0 identically with equal speeds (any hull and towline coefficients, lengths, attachments).
    Each row psi_k' = r_k has a single 1, in column r_k: the Laplace expansion along those rows
    leaves the (3N - 1)^2 minor without them and those columns, whose determinant sympy's
    fraction-free elimination (``domain-ge``) expands in about a second for N = 3.
    """
    sp = _sympy()
    from sympy.combinatorics import Permutation

    A = symbolic_chain_uncontrolled_matrix(n_ships, equal_speeds)
    size = A.rows
    psi_rows = [i for i in range(size) if i % 4 == PSI]
    r_cols = [i + 2 for i in psi_rows]
    rows = [i for i in range(size) if i not in psi_rows]
    cols = [i for i in range(size) if i not in r_cols]
    # Rows and columns permuted so that psi_k (rows) and r_k (columns) come last, in matching order:
    # the trailing block is the identity and the block below the minor is zero.
    sign = Permutation(rows + psi_rows).signature() * Permutation(cols + r_cols).signature()
    minor = A.extract(rows, cols)
    return sp.expand((-1) ** size * sign * minor.det(method="domain-ge"))


def chain_null_vector_symbolic(n_ships: int) -> sp.Matrix:
    """A n, simplified, for the hydrodynamic chain (equal speeds) and the rotation n: a zero column.

    Every coefficient is written out as Appendix H / E do (:mod:`towfmu.control.plant`'s algebra
    with symbols m{k}, Iz{k}, Yv{k}, ..., Nrdot{k} per ship, T{j}, l{j}, xa{j}, xf{j+1} per line).
    """
    sp = _sympy()
    n = int(n_ships)
    L, XA, XF = _line_symbols(n)
    T = list(sp.symbols(f"T1:{n}"))
    u = _speeds(n, True)
    names = ("m", "Iz", "Yv", "Yr", "Nv", "Nr", "Yvdot", "Yrdot", "Nvdot", "Nrdot")
    c = [{nm: sp.Symbol(f"{nm}{k}") for nm in names} for k in range(1, n + 1)]

    def den(k: int):
        return (c[k]["m"] - c[k]["Yvdot"]) * (c[k]["Iz"] - c[k]["Nrdot"]) - c[k]["Nvdot"] * c[k]["Yrdot"]

    def hull(k: int) -> dict:
        m, Iz, Yv, Yr, Nv, Nr = (c[k][x] for x in ("m", "Iz", "Yv", "Yr", "Nv", "Nr"))
        Yvd, Yrd, Nvd, Nrd = (c[k][x] for x in ("Yvdot", "Yrdot", "Nvdot", "Nrdot"))
        d = den(k)
        return {
            "Avv": ((Iz - Nrd) * Yv + Nv * Yrd) / d,
            "Avr": ((Yr - m * u[k]) * (Iz - Nrd) + Nr * Yrd) / d,
            "Arv": (Yv * Nvd + Nv * (m - Yvd)) / d,
            "Arr": ((Yr - m * u[k]) * Nvd + Nr * (m - Yvd)) / d,
        }

    def tow(k: int, sign: int, Tj, xp) -> dict:  # sway sign*T, yaw -T xp, through the inverse mass
        m, Iz, Yvd, Yrd, Nvd, Nrd = (c[k][x] for x in ("m", "Iz", "Yvdot", "Yrdot", "Nvdot", "Nrdot"))
        d = den(k)
        return {"Bv": (sign * (Iz - Nrd) * Tj - Yrd * Tj * xp) / d, "Br": (sign * Tj * Nvd - Tj * xp * (m - Yvd)) / d}

    A = _assemble_symbolic(
        n,
        [hull(k) for k in range(n)],
        [tow(j, 1, T[j], XA[j]) for j in range(n - 1)],
        [tow(j + 1, -1, T[j], XF[j]) for j in range(n - 1)],
        u,
    )
    vec = sp.zeros(4 * n - 1, 1)
    for k in range(n):
        vec[4 * k] = 1
    for j in range(n - 1):
        vec[4 * j + 3] = -(L[j] + XA[j] + XF[j])
    return (A * vec).applyfunc(sp.simplify)

"""The linearised chain of N ships in closed form, batched over any leading shape.

A chain generalises the pair: ship 1 leads (rudder, full-state autopilot on ship 1 alone); ship
k > 1 is towed by line k - 1 at its attachment xf_k forward of amidships and, unless it is the
last, tows line k from xa_k aft of amidships. Line j joins ship j (ahead) and ship j + 1 (astern):

    sin(gamma_j) = (y_{j+1} + xf_{j+1} sin(psi_{j+1}) - y_j + xa_j sin(psi_j)) / l_j

and exerts on the ship ahead the sway force +T_j sin(psi_j + gamma_j) and yaw moment
-T_j xa_j sin(psi_j + gamma_j), on the ship astern -T_j sin(psi_{j+1} + gamma_j) and
-T_j xf_{j+1} sin(psi_{j+1} + gamma_j): the pair's leading- and trailing-ship terms, summed on a
ship in the middle. Each line has its own constant tension; all ships sail at the same speed.
Nondimensional on ship 1's length (lengths in ship lengths, time in L/U).

Linearised about straight-line towing, with g_j = (y_{j+1} + xf_{j+1} psi_{j+1} - y_j + xa_j psi_j)/l_j,
sin(psi + gamma_j) ~ psi + g_j and y' = u psi + v. The hull coefficients (Avv .. Arr, the towline
columns Bv, Br and the rudder's Cv, Cr) come from :func:`towfmu.control.plant.hull_arrays` and
:func:`~towfmu.control.plant.rudder_arrays`, the same algebra the pair's closed form uses; this
module does not import :mod:`towfmu.physics.equations`, so it checks the nonlinear equations the
FMUs and :mod:`towfmu.engines.chain_reference` integrate. A middle ship's towline column is the sum
of hull_arrays' "trailing" coefficients for the line ahead and its "leading" ones for the line
astern (the towline load enters the hull's equations linearly).

State order (:func:`towfmu.names.chain_state_order`): (psi1, v1, r1, y1, psi2, ..., yN), ship 1
first; ship k owns indices 4(k-1) .. 4(k-1)+3. Inputs are plain arrays (python-control style):

* ``ships``: a sequence of N ships (ShipData or mappings of arrays), leading first; the first
  needs Ydelta, Ndelta for the controlled and open-loop matrices;
* ``tensions``, ``lengths``: N - 1 entries, one per line (tension T_j, length l_j);
* ``xa``: N - 1 entries, xa_j aft of amidships on ship j (the ship ahead of line j);
* ``xf``: N - 1 entries, xf_{j+1} forward of amidships on ship j + 1 (the ship astern of line j);
* ``gains``: (..., 4) ordered (k_psi, k_v, k_r, k_y), delta = -(k_psi psi1 + k_v v1 + k_r r1 + k_y y1).

Every entry of every sequence may be an array; all broadcast against each other, and a batch of
shape S gives matrices of shape S + (4N, 4N). For N = 2 the closed-loop matrix is the pair's
:func:`towfmu.linear.closed_form.coupled_matrix` permuted by
:func:`towfmu.names.chain_to_pair_permutation` (equal to round-off, ``tests/test_chain_linear.py``).

Matrix structure: 4x4 diagonal blocks (the hulls, plus their own towline terms), 4x4 blocks
just above and below the diagonal (line j couples ships j and j + 1 only), the rudder feedback in
block (1, 1): a block-tridiagonal matrix.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from towfmu.control.plant import ShipLike, hull_arrays, rudder_arrays
from towfmu.errors import ParameterError
from towfmu.names import chain_state_order, chain_to_pair_permutation

__all__ = [
    "chain_state_order",
    "chain_to_pair_permutation",
    "chain_uncontrolled_state_order",
    "chain_open_loop",
    "chain_matrix",
    "chain_matrix_tc",
    "chain_uncontrolled_matrix",
    "chain_gain_row",
]

PSI, V, R, Y = 0, 1, 2, 3  # offsets of a ship's states in its block


def chain_uncontrolled_state_order(n_ships: int) -> tuple[str, ...]:
    """The 4N - 1 states of the uncontrolled chain with relative offsets (Appendix D generalised).

    (psi1, v1, r1, dy1, psi2, v2, r2, dy2, ..., psiN, vN, rN) with dy_k = y_{k+1} - y_k: the chain
    order with y_k replaced by dy_k and y_N dropped. For N = 2, dy1 is Appendix D's y = y2 - y1.
    """
    order = chain_state_order(n_ships)
    n = len(order) // 4
    out = [name if not name.startswith("y") else f"dy{name[1:]}" for name in order]
    return tuple(out[: 4 * n - 1])


def _lines(
    ships: Sequence[ShipLike], tensions, lengths, xa, xf
) -> tuple[list[NDArray], list[NDArray], list[NDArray], list[NDArray]]:
    """Checked per-line arrays; raises ParameterError for a count or a length out of range."""
    n = len(ships)
    if n < 2:
        raise ParameterError("ships", f"a chain needs at least 2 ships, got {n}")
    out = []
    for name, seq in (("tensions", tensions), ("lengths", lengths), ("xa", xa), ("xf", xf)):
        items = list(seq)
        if len(items) != n - 1:
            raise ParameterError(name, f"expected {n - 1} entries (one per towline), got {len(items)}")
        arrays = [np.asarray(a, dtype=float) for a in items]
        if any(not np.all(np.isfinite(a)) for a in arrays):
            raise ParameterError(name, "not finite")
        out.append(arrays)
    if any(np.any(L <= 0.0) for L in out[1]):
        raise ParameterError("lengths", "every towline length must be > 0")
    return out[0], out[1], out[2], out[3]


def _assemble(
    ships: Sequence[ShipLike], tensions, lengths, xa, xf, *, relative: bool
) -> tuple[NDArray[np.float64], list]:
    """The rudder-free chain matrix: absolute offsets (4N) or relative offsets (4N - 1).

    Returns (A, hulls): hulls[k] is ship k's HullArrays without towline (for Avv .. Arr, u).
    """
    T, L, XA, XF = _lines(ships, tensions, lengths, xa, xf)
    n = len(ships)
    hulls = [hull_arrays(s, "leading", 0.0, 0.0) for s in ships]  # Avv .. Arr, u (no towline)
    ahead = [hull_arrays(ships[j], "leading", T[j], XA[j]) for j in range(n - 1)]  # on ship j
    astern = [hull_arrays(ships[j + 1], "trailing", T[j], XF[j]) for j in range(n - 1)]  # on ship j+1
    arrays = [a for h in (*hulls, *ahead, *astern) for a in h] + [*L, *XA, *XF]
    shape = np.broadcast_shapes(*(a.shape for a in arrays))
    size = 4 * n - 1 if relative else 4 * n
    A = np.zeros(shape + (size, size))

    for k, h in enumerate(hulls):
        b = 4 * k
        A[..., b + V, b + V] = h.Avv
        A[..., b + V, b + R] = h.Avr
        A[..., b + R, b + V] = h.Arv
        A[..., b + R, b + R] = h.Arr
        A[..., b + PSI, b + R] = 1.0
    for j in range(n - 1):
        a, s = 4 * j, 4 * (j + 1)  # block starts of the ship ahead and the ship astern
        # d g_j / d(state): y_{j+1}: 1/l, psi_{j+1}: xf/l, y_j: -1/l, psi_j: xa/l; relative: dy_j: 1/l.
        for row0, own, h in ((a, a, ahead[j]), (s, s, astern[j])):
            for row, B in ((row0 + V, h.Bv), (row0 + R, h.Br)):
                A[..., row, own + PSI] += B  # d sin(psi + gamma)/d psi = 1 + d g/d psi
                A[..., row, s + PSI] += B * XF[j] / L[j]
                A[..., row, a + PSI] += B * XA[j] / L[j]
                if relative:
                    A[..., row, a + Y] += B / L[j]  # the dy_j column sits where y_j was
                else:
                    A[..., row, s + Y] += B / L[j]
                    A[..., row, a + Y] += -B / L[j]
    if relative:  # dy_j' = (v_{j+1} + u_{j+1} psi_{j+1}) - (v_j + u_j psi_j)
        for j in range(n - 1):
            a, s = 4 * j, 4 * (j + 1)
            A[..., a + Y, s + V] = 1.0
            A[..., a + Y, s + PSI] = hulls[j + 1].u
            A[..., a + Y, a + V] = -1.0
            A[..., a + Y, a + PSI] = -hulls[j].u
    else:  # y_k' = v_k + u_k psi_k
        for k, h in enumerate(hulls):
            b = 4 * k
            A[..., b + Y, b + V] = 1.0
            A[..., b + Y, b + PSI] = h.u
    return A, hulls


def chain_open_loop(
    ships: Sequence[ShipLike],
    tensions: Sequence[ArrayLike],
    lengths: Sequence[ArrayLike],
    xa: Sequence[ArrayLike],
    xf: Sequence[ArrayLike],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The open-loop chain x' = A x + B delta, rudder angle delta [rad] on ship 1.

    Returns A (..., 4N, 4N) and B (..., 4N, 1) in :func:`chain_state_order`. A alone (delta = 0,
    rudder fixed) has a double zero eigenvalue with one eigenvector (a lateral translation of the
    chain is an equilibrium; a rotation of the whole chain drifts into it).
    """
    Cv, Cr = rudder_arrays(ships[0])
    A, _ = _assemble(ships, tensions, lengths, xa, xf, relative=False)
    shape = np.broadcast_shapes(A.shape[:-2], Cv.shape, Cr.shape)
    A = np.broadcast_to(A, shape + A.shape[-2:]).copy()
    B = np.zeros(shape + (A.shape[-1], 1))
    B[..., V, 0] = Cv
    B[..., R, 0] = Cr
    return A, B


def chain_gain_row(gains: ArrayLike, n_ships: int) -> NDArray[np.float64]:
    """The feedback row K (..., 1, 4N) with delta = -K x: (k_psi, k_v, k_r, k_y) on ship 1's states."""
    K = np.asarray(gains, dtype=float)
    if K.ndim == 0 or K.shape[-1] != 4:
        raise ParameterError("gains", f"expected shape (..., 4), got {K.shape}")
    row = np.zeros(K.shape[:-1] + (1, 4 * n_ships))
    row[..., 0, PSI], row[..., 0, V], row[..., 0, R], row[..., 0, Y] = K[..., 0], K[..., 1], K[..., 2], K[..., 3]
    return row


def chain_matrix(
    ships: Sequence[ShipLike],
    tensions: Sequence[ArrayLike],
    lengths: Sequence[ArrayLike],
    xa: Sequence[ArrayLike],
    xf: Sequence[ArrayLike],
    gains: ArrayLike,
) -> NDArray[np.float64]:
    """The chain's closed-loop matrix A - B K, shape (..., 4N, 4N), order :func:`chain_state_order`.

    gains (..., 4): (k_psi, k_v, k_r, k_y) of ship 1's autopilot (unsaturated). See the module
    docstring for the other inputs. The degree of stability is
    :func:`towfmu.linear.closed_form.degree_of_stability` of the result.
    """
    K = chain_gain_row(gains, len(ships))
    A, B = chain_open_loop(ships, tensions, lengths, xa, xf)
    shape = np.broadcast_shapes(A.shape[:-2], K.shape[:-2])
    out = np.broadcast_to(A, shape + A.shape[-2:]).copy()
    # Only rows v1, r1 and columns psi1 .. y1 change: a 2x4 update, cheaper than B @ K.
    out[..., V : R + 1, 0:4] -= B[..., V : R + 1, :] * K[..., :, 0:4]
    return out


def chain_matrix_tc(
    ships: Sequence[ShipLike],
    tensions: Sequence[ArrayLike],
    lengths: Sequence[ArrayLike],
    xa: Sequence[ArrayLike],
    xf: Sequence[ArrayLike],
    time_constant: ArrayLike,
) -> NDArray[np.float64]:
    """:func:`chain_matrix` with ship 1's pole-placement gains for the time constant TC > 0.

    The gains are designed on ship 1 alone (towline left out, Appendix G), as for the pair:
    :func:`towfmu.control.gains.pole_placement_gains`. Returns (..., 4N, 4N).
    """
    from towfmu.control.gains import pole_placement_gains

    K = pole_placement_gains(ships[0], time_constant)
    return chain_matrix(ships, tensions, lengths, xa, xf, K)


def chain_uncontrolled_matrix(
    ships: Sequence[ShipLike],
    tensions: Sequence[ArrayLike],
    lengths: Sequence[ArrayLike],
    xa: Sequence[ArrayLike],
    xf: Sequence[ArrayLike],
) -> NDArray[np.float64]:
    """The chain without rudder, in relative offsets: (..., 4N - 1, 4N - 1).

    Order :func:`chain_uncontrolled_state_order`, dy_k = y_{k+1} - y_k (Appendix D's 7x7 for N = 2,
    permuted). The lateral translation of the whole chain is gone with the absolute offsets; the
    rotation of the whole chain (every psi_k = e, dy_k = -(l_k + xa_k + xf_{k+1}) e, v = r = 0)
    remains a null vector when every ship has the same speed u: see
    :mod:`towfmu.linear.chain_zero_eigenvalue`. Ship 1 need not have a rudder here.
    """
    return _assemble(ships, tensions, lengths, xa, xf, relative=True)[0]

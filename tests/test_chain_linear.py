"""The chain of N ships, linear part: closed form, reference ODE, modes, criteria, zero eigenvalue.

References: for N = 2 the pair's closed form (towfmu.linear.closed_form) and monolithic reference
(towfmu.engines.reference); for N >= 3 finite-difference Jacobians of the chain's nonlinear
right-hand side (towfmu.engines.chain_reference, which uses towfmu.physics.equations, and a numpy
one written here from the equations), and sympy.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from towfmu.control.gains import pole_placement_gains
from towfmu.control.plant import denominator, ship_arrays
from towfmu.engines.chain_reference import ChainOde, chain_initial_state, solve_chain_reference
from towfmu.engines.reference import solve_reference
from towfmu.errors import ParameterError
from towfmu.linear.chain import (
    chain_matrix,
    chain_matrix_tc,
    chain_open_loop,
    chain_uncontrolled_matrix,
    chain_uncontrolled_state_order,
)
from towfmu.linear.chain_criteria import (
    chain_classical_criteria,
    critical_tension_ahead,
    hurwitz_determinant,
    towed_ship_quartic,
)
from towfmu.linear.chain_eigen import chain_eigen_analysis, chain_ship_of_state, format_chain_table
from towfmu.linear.chain_zero_eigenvalue import (
    chain_constant_term_symbolic,
    chain_null_vector_residual,
    chain_null_vector_symbolic,
    chain_relative_determinant,
    chain_zero_eigenvalue_numeric,
)
from towfmu.linear.closed_form import coupled_matrix, degree_of_stability, open_loop_matrix, uncontrolled_matrix
from towfmu.linear.criteria import classical_criteria_arrays
from towfmu.linear.eigen import eigen_analysis
from towfmu.names import STATE_ORDER, UNCONTROLLED_STATE_ORDER, chain_state_order, chain_to_pair_permutation
from towfmu.physics.ships import SHIPS, ShipData
from towfmu.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SLICE, KAIMALINO = SHIPS["SLICE"], SHIPS["Kaimalino"]
HULL = ("m", "Iz", "Yv", "Yr", "Nv", "Nr", "Yvdot", "Yrdot", "Nvdot", "Nrdot")
P = list(chain_to_pair_permutation())


def perturbed(ship: ShipData, rng, spread=0.3) -> ShipData:
    changes = {k: getattr(ship, k) * (1 + rng.uniform(-spread, spread)) for k in HULL}
    if ship.has_rudder:
        changes |= {k: getattr(ship, k) * (1 + rng.uniform(-spread, spread)) for k in ("Ydelta", "Ndelta")}
    return ship.replace(**changes)


def random_chain(n: int, seed: int):
    """ships, T, l, xa, xf, gains of an n-chain of unequal ships (scalars)."""
    rng = np.random.default_rng(seed)
    ships = [perturbed(SLICE, rng)] + [perturbed(KAIMALINO, rng) for _ in range(n - 1)]
    T = list(rng.uniform(0.002, 0.02, n - 1))
    L = list(rng.uniform(0.3, 2.5, n - 1))
    xa = list(rng.uniform(0.1, 0.6, n - 1))
    xf = list(rng.uniform(0.1, 0.6, n - 1))
    K = pole_placement_gains(ships[0], rng.uniform(0.5, 2.0))
    return ships, T, L, xa, xf, K


def fd_jacobian(f, x0, h=1e-6):
    n = x0.size
    J = np.zeros((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        J[:, j] = (np.asarray(f(x0 + e)) - np.asarray(f(x0 - e))) / (2 * h)
    return J


# --- the closed form --------------------------------------------------------------------------------


def test_state_order_and_permutation():
    assert chain_state_order(3) == ("psi1", "v1", "r1", "y1", "psi2", "v2", "r2", "y2", "psi3", "v3", "r3", "y3")
    assert tuple(chain_state_order(2)[i] for i in P) == STATE_ORDER
    assert chain_uncontrolled_state_order(2) == ("psi1", "v1", "r1", "dy1", "psi2", "v2", "r2")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pair_is_the_chain_of_two(seed):
    rng = np.random.default_rng(seed)
    for lead, trail in ((SLICE, KAIMALINO), (perturbed(SLICE, rng), perturbed(KAIMALINO, rng)), (SLICE, SLICE)):
        T, L, xa, xf = rng.uniform(0.001, 0.02), rng.uniform(0.2, 3), rng.uniform(0, 0.6), rng.uniform(0, 0.6)
        K = pole_placement_gains(lead, rng.uniform(0.3, 3))
        A = chain_matrix([lead, trail], [T], [L], [xa], [xf], K)
        ref = coupled_matrix(lead, trail, T, L, xa, xf, K)
        np.testing.assert_allclose(A[np.ix_(P, P)], ref, rtol=1e-14, atol=1e-16)
        A0, B = chain_open_loop([lead, trail], [T], [L], [xa], [xf])
        np.testing.assert_allclose(A0[np.ix_(P, P)], open_loop_matrix(lead, trail, T, L, xa, xf), rtol=1e-14, atol=0)
        Kx = np.zeros(8)
        Kx[:4] = K
        np.testing.assert_allclose(A0 - B @ Kx[None, :], A, rtol=1e-14, atol=1e-16)
        U = chain_uncontrolled_matrix([lead, trail], [T], [L], [xa], [xf])
        names = chain_uncontrolled_state_order(2)
        q = [names.index("dy1" if s == "y" else s) for s in UNCONTROLLED_STATE_ORDER]
        np.testing.assert_allclose(U[np.ix_(q, q)], uncontrolled_matrix(lead, trail, T, L, xa, xf), rtol=1e-14)


def test_pair_batched_over_a_grid():
    T = np.linspace(0.002, 0.02, 5)[:, None]
    tc = np.linspace(0.4, 2.5, 4)[None, :]
    K = pole_placement_gains(SLICE, tc)
    A = chain_matrix([SLICE, KAIMALINO], [T], [1.2], [0.5], [0.5], K)
    assert A.shape == (5, 4, 8, 8)
    ref = coupled_matrix(SLICE, KAIMALINO, T, 1.2, 0.5, 0.5, K)
    np.testing.assert_allclose(A[..., P, :][..., P], ref, rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(degree_of_stability(A), degree_of_stability(ref), atol=1e-13)


def _numpy_chain_rhs(x, ships, T, L, xa, xf, K):
    """The chain's equations written afresh (numpy.linalg.solve per hull, unsaturated rudder)."""
    n = len(ships)
    psi, v, r, y = (x[i::4] for i in range(4))
    delta = -(K[0] * psi[0] + K[1] * v[0] + K[2] * r[0] + K[3] * y[0])
    Yext, Next = np.zeros(n), np.zeros(n)
    Yext[0], Next[0] = ships[0].Ydelta * delta, ships[0].Ndelta * delta
    for j in range(n - 1):
        g = np.arcsin((y[j + 1] + xf[j] * np.sin(psi[j + 1]) - y[j] + xa[j] * np.sin(psi[j])) / L[j])
        sa, ss = np.sin(psi[j] + g), np.sin(psi[j + 1] + g)
        Yext[j] += T[j] * sa
        Next[j] -= T[j] * xa[j] * sa
        Yext[j + 1] -= T[j] * ss
        Next[j + 1] -= T[j] * xf[j] * ss
    out = []
    for k, s in enumerate(ships):
        mass = np.array([[s.m - s.Yvdot, -s.Yrdot], [-s.Nvdot, s.Iz - s.Nrdot]])
        rhs = [s.Yv * v[k] + (s.Yr - s.m * s.u) * r[k] + Yext[k], s.Nv * v[k] + s.Nr * r[k] + Next[k]]
        dv, dr = np.linalg.solve(mass, rhs)
        out += [r[k], dv, dr, s.u * np.sin(psi[k]) + v[k] * np.cos(psi[k])]
    return np.array(out)


@pytest.mark.parametrize("n, seed", [(3, 10), (3, 11), (5, 12)])
def test_chain_against_finite_differences(n, seed):
    ships, T, L, xa, xf, K = random_chain(n, seed)
    A = chain_matrix(ships, T, L, xa, xf, K)
    assert A.shape == (4 * n, 4 * n)
    ode = ChainOde(ships, T, L, xa, xf, K, rudder_limit=math.inf)
    x0 = np.zeros(4 * n)
    J = fd_jacobian(lambda x: ode(0.0, x), x0)
    np.testing.assert_allclose(A, J, rtol=1e-7, atol=1e-9 * np.abs(A).max())
    J2 = fd_jacobian(lambda x: _numpy_chain_rhs(x, ships, T, L, xa, xf, K), x0)
    np.testing.assert_allclose(A, J2, rtol=1e-7, atol=1e-9 * np.abs(A).max())
    # The open-loop pieces: B is d(rhs)/d(delta).
    _, B = chain_open_loop(ships, T, L, xa, xf)
    c = ship_arrays(ships[0])
    den = denominator(c)
    assert B[1, 0] == pytest.approx(((c["Iz"] - c["Nrdot"]) * c["Ydelta"] + c["Ndelta"] * c["Yrdot"]) / den)
    assert np.count_nonzero(B) == 2


def test_chain_batched_equals_pointwise():
    ships, T, L, xa, xf, _ = random_chain(4, 20)
    lengths = [np.array([0.5, 1.0, 2.0])[:, None], L[1], np.array([0.7, 1.4])[None, :]]
    tc = np.array([0.8, 1.6])
    A = chain_matrix_tc(ships, T, lengths, xa, xf, tc)
    assert A.shape == (3, 2, 16, 16)
    for i in range(3):
        for j in range(2):
            Lij = [float(lengths[0][i, 0]), L[1], float(lengths[2][0, j])]
            np.testing.assert_array_equal(A[i, j], chain_matrix_tc(ships, T, Lij, xa, xf, tc[j]))


def test_block_tridiagonal_structure():
    ships, T, L, xa, xf, K = random_chain(5, 3)
    A = chain_matrix(ships, T, L, xa, xf, K)
    blocks = np.abs(A).reshape(5, 4, 5, 4).sum(axis=(1, 3))
    assert np.all(blocks[np.abs(np.subtract.outer(range(5), range(5))) > 1] == 0)
    assert np.all(blocks[np.abs(np.subtract.outer(range(5), range(5))) <= 1] > 0)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"tensions": [0.01]}, "tensions"),
        ({"lengths": [1.0, 0.0]}, "lengths"),
        ({"xf": [0.5, float("nan")]}, "xf"),
        ({"gains": [1.0, 2.0]}, "gains"),
    ],
)
def test_bad_input(kwargs, field):
    args = {
        "ships": [SLICE, KAIMALINO, KAIMALINO],
        "tensions": [0.01, 0.005],
        "lengths": [1.0, 1.0],
        "xa": [0.5, 0.5],
        "xf": [0.5, 0.5],
        "gains": [1.0, 2.0, 3.0, 4.0],
    }
    with pytest.raises(ParameterError) as e:
        chain_matrix(**(args | kwargs))
    assert e.value.field == field if hasattr(e.value, "field") else field in str(e.value)
    with pytest.raises(ParameterError):
        chain_matrix([SLICE], [], [], [], [], [1.0, 2.0, 3.0, 4.0])


# --- the reference ODE --------------------------------------------------------------------------------


@pytest.mark.parametrize("initial", [{}, {"y1": 0.3, "psi2": 0.1}])
def test_chain_reference_reproduces_the_pair_reference(initial):
    """The unstable case as given, and started far off the track (the rudder saturates at 0.4 rad)."""
    sc = load_scenario(ROOT / "scenarios" / "unstable.json")
    sc = dataclasses.replace(sc, initial=dict(sc.initial, **initial))
    t = np.linspace(0.0, 60.0, 601)
    ref = solve_reference(sc, t_eval=t)
    tow = sc.towline
    ode = ChainOde(
        [sc.leading, sc.trailing],
        [tow.tension],
        [tow.length],
        [tow.attachment_leading],
        [tow.attachment_trailing],
        sc.controller.resolved_gains(sc.leading),
        sc.controller.rudder_limit,
    )
    res = solve_chain_reference(ode, chain_initial_state(2, sc.initial), t)
    assert res.completed and set(res.signals) == set(ref.signals)
    assert (np.abs(ref["delta"]).max() == sc.controller.rudder_limit) == bool(initial)
    for name, values in ref.signals.items():
        np.testing.assert_allclose(res[name], values, rtol=0, atol=1e-10, err_msg=name)


def test_chain_reference_follows_the_linear_model_for_small_motions():
    """A 3-chain started a off the track: the nonlinear solution is expm(A t) x0 + O(a^3)."""
    from scipy.linalg import expm

    ships, T, L, xa, xf, K = random_chain(3, 31)
    A = chain_matrix(ships, T, L, xa, xf, K)
    ode = ChainOde(ships, T, L, xa, xf, K)
    t = np.linspace(0.0, 20.0, 5)
    errors = []
    for a in (1e-5, 2e-5):
        x0 = chain_initial_state(3, {"y1": a, "psi3": -a})
        res = solve_chain_reference(ode, x0, t, atol=1e-20)
        assert set(res.signals) >= {"gamma1", "gamma2", "delta", "y3"}
        got = np.array([res[name] for name in chain_state_order(3)])
        lin = np.stack([expm(A * ti) @ x0 for ti in t], axis=1)
        errors.append(np.abs(got - lin).max())
    assert errors[0] < 1e-13
    assert errors[1] / errors[0] == pytest.approx(8.0, rel=0.05)  # cubic: the linear part is exact


def test_chain_reference_bad_input():
    with pytest.raises(ValueError, match="tensions"):
        ChainOde([SLICE, KAIMALINO, KAIMALINO], [0.01], [1.0, 1.0], [0.5, 0.5], [0.5, 0.5], [0, 0, 0, 0])
    with pytest.raises(ValueError, match="unknown state"):
        chain_initial_state(2, {"y3": 0.1})


# --- modes per ship ---------------------------------------------------------------------------------


def test_pair_modes_match_the_pair_analysis():
    K = pole_placement_gains(SLICE, 1.2)
    A = chain_matrix([SLICE, KAIMALINO], [0.005], [1.2], [0.5], [0.5], K)
    chain = chain_eigen_analysis(A)
    pair = eigen_analysis(A[np.ix_(P, P)])
    np.testing.assert_allclose(chain.analysis.eigenvalues, pair.eigenvalues, rtol=1e-10, atol=1e-12)
    assert chain.verdict == pair.verdict == "unstable"
    for cm, pm in zip(chain.modes, pair.modes, strict=True):
        assert cm.ship_share[0] == pytest.approx(pm.share["leading"], abs=1e-9)
        assert cm.ship_share[1] == pytest.approx(pm.share["trailing"], abs=1e-9)


def test_chain_modes_shares_and_periods():
    ships, T, L, xa, xf, K = random_chain(4, 40)
    res = chain_eigen_analysis(chain_matrix(ships, T, L, xa, xf, K))
    assert res.n_ships == 4 and len(res.modes) == 16
    for m in res.modes:
        assert sum(m.ship_share) == pytest.approx(1.0) and m.other_share == 0.0
        assert m.ship_share[m.dominant_ship - 1] == max(m.ship_share)
        if m.eigenvalue.imag:
            assert m.period == pytest.approx(2 * math.pi / abs(m.eigenvalue.imag))
        else:
            assert m.period is None
    assert "degree of stability" in format_chain_table(res)
    assert res.to_json_dict()["critical_mode"]["dominant_ship"] == res.critical_mode.dominant_ship
    # Near-zero tensions decouple the ships: each hull mode (the drift modes near 0 mix) lives on one
    # ship, ship 1's four closed-loop poles included.
    weak = chain_eigen_analysis(chain_matrix(ships, [1e-9] * 3, L, xa, xf, K))
    hull = [m for m in weak.modes if abs(m.eigenvalue) > 0.5]
    assert len(hull) == 10 and all(max(m.ship_share) > 0.999 for m in hull)
    assert [m.dominant_ship for m in hull].count(1) == 4
    assert chain_ship_of_state("y12") == 12 and chain_ship_of_state("dy1") is None


def test_uncontrolled_modes_have_other_share():
    ships, T, L, xa, xf, _ = random_chain(3, 41)
    U = chain_uncontrolled_matrix(ships, T, L, xa, xf)
    res = chain_eigen_analysis(U, chain_uncontrolled_state_order(3))
    assert all(sum(m.ship_share) + m.other_share == pytest.approx(1.0) for m in res.modes)


# --- classical criteria per towed ship ---------------------------------------------------------------


@pytest.mark.parametrize("seed", [50, 51])
def test_towed_ship_quartic_is_the_diagonal_block(seed):
    ships, T, L, xa, xf, K = random_chain(4, seed)
    A = chain_matrix(ships, T, L, xa, xf, K)
    crit = chain_classical_criteria(ships, T, L, xa, xf)
    assert [c.ship for c in crit] == [2, 3, 4] and [c.line_astern for c in crit] == [True, True, False]
    for c in crit:
        k = c.ship - 1
        block = A[4 * k : 4 * k + 4, 4 * k : 4 * k + 4]
        poly = np.poly(block) * float(denominator(ship_arrays(ships[k])))
        np.testing.assert_allclose(np.array(c.coefficients, dtype=float), poly, rtol=1e-10, atol=1e-14)
        # Routh-Hurwitz on the quartic is the block's eigenvalues in the left half-plane.
        assert bool(c.stable) == bool(np.linalg.eigvals(block).real.max() < 0)


def test_last_ship_is_appendix_m():
    ships, T, L, xa, xf, _ = random_chain(3, 60)
    last = chain_classical_criteria(ships, T, L, xa, xf)[-1]
    m = classical_criteria_arrays(ships[2], T[1], L[1], xf[1], e1="model")
    assert float(last.hurwitz) == pytest.approx(float(T[1] * (m.alpha2 + m.alpha1 * T[1])), rel=1e-10)
    s = ship_arrays(ships[2])
    assert float(last.coefficients[4]) == pytest.approx(float(s["u"] * T[1] * (s["Nv"] - s["Yv"] * xf[1]) / L[1]))
    thesis = classical_criteria_arrays(ships[2], T[1], L[1], xf[1])
    assert float(last.appendix_m.critical_tension) == float(thesis.critical_tension)
    # No line astern: the astern arguments are inert.
    q = towed_ship_quartic(ships[2], T[1], L[1], xf[1])
    np.testing.assert_array_equal(np.array(q), np.array(last.coefficients))


def test_critical_tension_ahead():
    ships, T, L, xa, xf, _ = random_chain(3, 61)
    last = chain_classical_criteria(ships, T, L, xa, xf)[-1]
    m = classical_criteria_arrays(ships[2], T[1], L[1], xf[1], e1="model")
    assert float(last.critical_tension) == pytest.approx(max(0.0, float(m.critical_tension)), abs=1e-12)
    # A family of hulls (some with a destabilising Nr), with and without a line astern: H3 changes
    # sign at a finite positive critical tension; it stays positive above a critical tension <= 0.
    rng = np.random.default_rng(62)
    n = 400
    ship = {k: (v * rng.uniform(0.3, 1.7, n) if k in HULL else v) for k, v in KAIMALINO.coefficients().items()}
    ship["Nr"] = KAIMALINO.Nr * rng.uniform(-1.0, 1.5, n)
    for astern in ((), (0.004, 0.8, 0.45)):
        geometry = (1.0, 0.5, *astern)
        tc = critical_tension_ahead(ship, *geometry)

        def h3(t, geometry=geometry):
            return hurwitz_determinant(towed_ship_quartic(ship, t, *geometry))

        finite = np.isfinite(tc) & (tc > 0)
        assert 50 < finite.sum() < n
        t = np.where(finite, tc, 1.0)
        assert np.all(h3(t * 0.99)[finite] < 0) and np.all(h3(t * 1.01)[finite] > 0)
        below = (tc <= 0) | np.isneginf(tc)
        assert np.all(h3(np.where(below, 1e-4, 1.0))[below] > 0) and np.all(h3(0.5)[below] > 0)
        assert np.all(h3(10.0)[np.isposinf(tc)] < 0)


def test_attachment_criterion_moves_with_a_line_astern():
    """Aft of the neutral point the attachment criterion fails behind a lone line; a line astern shifts it."""
    x_neutral = KAIMALINO.Nv / KAIMALINO.Yv
    alone = towed_ship_quartic(KAIMALINO, 0.01, 1.0, x_neutral - 0.01)
    assert alone[4] < 0
    a0_astern = towed_ship_quartic(KAIMALINO, 0.01, 1.0, x_neutral + 0.05, 0.005, 1.0, 0.5)[4]
    a0_lone = towed_ship_quartic(KAIMALINO, 0.01, 1.0, x_neutral + 0.05)[4]
    assert a0_astern != pytest.approx(a0_lone)


def test_classical_criteria_miss_the_chain_instability():
    """The thesis' finding, for three ships: every towed ship passes, the chain is unstable."""
    ships = [SLICE, KAIMALINO, KAIMALINO]
    args = ([0.01, 0.005], [1.2, 1.2], [0.5, 0.5], [0.5, 0.5])
    crit = chain_classical_criteria(ships, *args)
    assert all(bool(c.stable) and bool(c.appendix_m.stable) for c in crit)
    assert "for any tension of the line ahead" in crit[0].describe() and "ship 3 (behind" in crit[1].describe()
    assert degree_of_stability(chain_matrix_tc(ships, *args, 1.2)) > 0


# --- the zero eigenvalue ------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [2, 3, 5, 10])
def test_uncontrolled_chain_has_a_zero_eigenvalue(n):
    rng = np.random.default_rng(70 + n)
    batch = 50
    ships = [
        {k: (v * rng.uniform(0.7, 1.3, batch) if k in HULL else v) for k, v in s.coefficients().items()}
        for s in [SLICE] + [KAIMALINO] * (n - 1)
    ]
    u = rng.uniform(0.5, 1.5, batch)
    for s in ships:
        s["u"] = u
    args = (
        ships,
        [rng.uniform(0.001, 0.05, batch) for _ in range(n - 1)],
        [rng.uniform(0.1, 3.0, batch) for _ in range(n - 1)],
        [rng.uniform(0.0, 0.6, batch) for _ in range(n - 1)],
        [rng.uniform(0.0, 0.6, batch) for _ in range(n - 1)],
    )
    U = chain_uncontrolled_matrix(*args)
    assert U.shape == (batch, 4 * n - 1, 4 * n - 1)
    scale = np.abs(np.linalg.eigvals(U)).max(axis=-1)
    assert np.all(np.abs(chain_zero_eigenvalue_numeric(*args)) < 1e-11 * scale)
    assert np.all(np.abs(chain_relative_determinant(*args)) < 1e-12)
    assert np.all(chain_null_vector_residual(*args) < 1e-14)
    # The second-smallest eigenvalue is well away from zero: the zero is simple.
    w = np.sort(np.abs(np.linalg.eigvals(U)), axis=-1)
    assert np.all(w[:, 1] > 1e-6 * scale)


def test_unequal_speeds_remove_the_chain_zero_eigenvalue():
    ships = [SLICE, KAIMALINO.replace(u=0.9), KAIMALINO]
    args = (ships, [0.01, 0.005], [1.0, 1.5], [0.5, 0.5], [0.5, 0.5])
    assert abs(chain_zero_eigenvalue_numeric(*args)) > 1e-6


def test_open_loop_chain_translation_is_an_equilibrium():
    ships, T, L, xa, xf, _ = random_chain(4, 80)
    A, _ = chain_open_loop(ships, T, L, xa, xf)
    translation = np.array([1.0 if name.startswith("y") else 0.0 for name in chain_state_order(4)])
    assert np.abs(A @ translation).max() < 1e-14 * np.abs(A).max()
    assert np.linalg.matrix_rank(A) == 15


def test_symbolic_zero_eigenvalue_three_ships():
    sp = pytest.importorskip("sympy")
    assert chain_constant_term_symbolic(3) == 0
    assert chain_null_vector_symbolic(3) == sp.zeros(11, 1)
    # With unequal speeds the constant term is not zero, and it vanishes when they are set equal.
    unequal = chain_constant_term_symbolic(2, equal_speeds=False)
    assert unequal != 0
    u1, u2 = sp.symbols("u1 u2")
    assert sp.expand(unequal.subs(u2, u1)) == 0

"""The zero eigenvalue of the uncontrolled pair, numerically and symbolically (Appendix E)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from towfmu.linear.closed_form import uncontrolled_matrix
from towfmu.linear.zero_eigenvalue import (
    characteristic_constant_term_symbolic,
    generic_matrix,
    relative_determinant,
    symbolic_uncontrolled_matrix,
    zero_eigenvalue_numeric,
)
from towfmu.physics.ships import KAIMALINO, SLICE


def test_numeric_zero_eigenvalue_thesis_data():
    lam = zero_eigenvalue_numeric(SLICE, KAIMALINO, 0.005, 1.2, 0.5, 0.5)
    assert isinstance(lam, float)
    assert abs(lam) < 1e-12
    assert abs(relative_determinant(SLICE, KAIMALINO, 1.0, 1.0, 0.5, 0.5)) < 1e-13  # Appendix D data


def test_numeric_zero_eigenvalue_random_data():
    rng = np.random.default_rng(5)
    n = 200
    names = ("m", "Iz", "Yv", "Yr", "Nv", "Nr", "Yvdot", "Yrdot", "Nvdot", "Nrdot")
    lead = {k: v * (1 + rng.uniform(-0.3, 0.3, n)) if k in names else v for k, v in SLICE.coefficients().items()}
    trail = {k: v * (1 + rng.uniform(-0.3, 0.3, n)) if k in names else v for k, v in KAIMALINO.coefficients().items()}
    u = rng.uniform(0.5, 1.5, n)
    lead["u"] = trail["u"] = u
    args = (
        lead,
        trail,
        rng.uniform(0.001, 1, n),
        rng.uniform(0.1, 3, n),
        rng.uniform(0.1, 1, n),
        rng.uniform(0.1, 1, n),
    )
    lam = zero_eigenvalue_numeric(*args)
    assert lam.shape == (n,)
    scale = np.abs(np.linalg.eigvals(uncontrolled_matrix(*args))).max(axis=-1)
    assert np.all(np.abs(lam) < 1e-12 * scale)
    assert np.all(np.abs(relative_determinant(*args)) < 1e-12)


def test_unequal_speeds_remove_the_zero_eigenvalue():
    lead, trail = SLICE.replace(u=1.1), KAIMALINO.replace(u=0.9)
    assert abs(zero_eigenvalue_numeric(lead, trail, 0.01, 1.0, 0.5, 0.5)) > 1e-6


def test_symbolic_constant_term_is_identically_zero():
    assert characteristic_constant_term_symbolic() == 0


def test_generic_structure_alone_is_not_singular():
    # Appendix E's first step: with generic coupling entries the determinant is not zero
    assert sp.expand(generic_matrix().det(method="berkowitz")) != 0


def test_symbolic_unequal_speeds_gives_a_multiple_of_u1_minus_u2():
    expr = characteristic_constant_term_symbolic(equal_speeds=False)
    assert expr != 0
    u1, u2 = sp.symbols("u1 u2")
    assert sp.simplify(expr.subs(u2, u1)) == 0
    assert sp.Poly(sp.numer(sp.together(expr)), u1).degree() == 1


def test_symbolic_matrix_agrees_with_the_numeric_one():
    P = symbolic_uncontrolled_matrix()
    values = {sp.Symbol(f"{k}1"): v for k, v in SLICE.coefficients().items() if k not in ("u", "Ydelta", "Ndelta")}
    values |= {sp.Symbol(f"{k}2"): v for k, v in KAIMALINO.coefficients().items() if k != "u"}
    values |= {
        sp.Symbol("T"): 0.005,
        sp.Symbol("L"): 1.2,
        sp.Symbol("xp1"): 0.4,
        sp.Symbol("xp2"): 0.3,
        sp.Symbol("u"): 1.0,
    }
    numeric = np.array(P.subs(values).evalf(), dtype=float)
    np.testing.assert_allclose(
        numeric, uncontrolled_matrix(SLICE, KAIMALINO, 0.005, 1.2, 0.4, 0.3), rtol=1e-12, atol=1e-16
    )
    assert pytest.approx(0.0, abs=1e-12) == np.linalg.det(numeric)

"""Eigen-analysis: ordering, verdicts, mode properties, shares, table and JSON."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from towfmu.linear.closed_form import UNCONTROLLED_STATE_ORDER, coupled_matrix_tc, uncontrolled_matrix
from towfmu.linear.eigen import eigen_analysis, format_table
from towfmu.physics.ships import KAIMALINO, SLICE


def test_second_order_mode_properties():
    wn, zeta = 2.0, 0.3
    A = np.array([[0.0, 1.0], [-(wn**2), -2 * zeta * wn]])
    a = eigen_analysis(A, state_order=("x1", "x2"))
    assert a.verdict == "stable" and a.stable
    m = a.critical_mode
    assert m.eigenvalue.imag > 0  # conjugate pair: positive imaginary part first
    assert m.damping_ratio == pytest.approx(zeta, rel=1e-12)
    assert m.natural_frequency == pytest.approx(wn, rel=1e-12)
    assert m.damped_frequency == pytest.approx(wn * math.sqrt(1 - zeta**2), rel=1e-12)
    assert m.time_constant == pytest.approx(1 / (zeta * wn), rel=1e-12)
    assert m.growth_rate is None
    assert max(m.shape.values()) == pytest.approx(1.0)
    # |x2| = |lambda| |x1| for x1' = x2
    assert m.shape["x1"] == pytest.approx(1 / wn, rel=1e-12)
    assert m.share == {"leading": pytest.approx(0.2), "trailing": pytest.approx(0.8)}  # names end in 1, 2


def test_verdicts_and_tolerance():
    assert eigen_analysis(np.diag([0.0, -1.0]), ("a", "b")).verdict == "marginal"
    assert eigen_analysis(np.diag([2e-9, -1.0]), ("a", "b")).verdict == "unstable"
    assert eigen_analysis(np.diag([2e-9, -1.0]), ("a", "b"), tol=1e-8).verdict == "marginal"
    a = eigen_analysis(np.diag([-2e-9, -1.0]), ("a", "b"))
    assert a.verdict == "stable" and a.stable and a.tolerance == 1e-9


@pytest.mark.parametrize("tc, verdict", [(1.0, "stable"), (1.2, "unstable")])
def test_thesis_simulation_cases(tc, verdict):
    A = coupled_matrix_tc(SLICE, KAIMALINO, 0.005, 1.2, 0.5, 0.5, tc)
    a = eigen_analysis(A)
    assert a.verdict == verdict
    w = np.linalg.eigvals(A)
    assert a.degree_of_stability == pytest.approx(w.real.max(), abs=1e-14)
    assert np.all(np.diff(a.eigenvalues.real) <= 1e-15)  # sorted, real part descending
    np.testing.assert_allclose(np.sort_complex(a.eigenvalues), np.sort_complex(w), atol=1e-12)
    assert a.critical_mode is a.modes[0]
    for m in a.modes:
        assert sum(m.share.values()) == pytest.approx(1.0)
        assert max(m.shape.values()) == pytest.approx(1.0)
        assert set(m.shape) == set(a.state_order)
    if verdict == "unstable":  # oscillatory divergence (Figs. 9-13): a growing complex pair
        assert a.critical_mode.eigenvalue.imag != 0 and a.critical_mode.growth_rate > 0


def test_zero_mode_share_of_the_uncontrolled_pair():
    L, xp1, xp2 = 1.2, 0.5, 0.5
    a = eigen_analysis(uncontrolled_matrix(SLICE, KAIMALINO, 0.005, L, xp1, xp2), UNCONTROLLED_STATE_ORDER)
    zero = min(a.modes, key=lambda m: abs(m.eigenvalue))
    # eigenvector (0, 0, 0, 0, -(L + xp1 + xp2), 1, 1): psi1 and psi2 equal, y the rest
    expect = 1 / (2 + (L + xp1 + xp2) ** 2)
    assert zero.share["leading"] == pytest.approx(expect, rel=1e-9)
    assert zero.share["trailing"] == pytest.approx(expect, rel=1e-9)
    assert zero.share["other"] == pytest.approx(1 - 2 * expect, rel=1e-9)


def test_table_and_json():
    a = eigen_analysis(coupled_matrix_tc(SLICE, KAIMALINO, 0.005, 1.2, 0.5, 0.5, 1.2))
    text = format_table(a)
    assert "unstable" in text and text.count("\n") >= 8 + 3
    d = json.loads(json.dumps(a.to_json_dict()))
    assert len(d["eigenvalues"]) == 8 and all(len(z) == 2 for z in d["eigenvalues"])
    assert d["eigenvalues"][0] == [a.eigenvalues[0].real, a.eigenvalues[0].imag]
    assert d["verdict"] == "unstable" and d["stable"] is False
    z = eigen_analysis(np.zeros((1, 1)), ("q",)).to_json_dict()
    assert z["modes"][0]["damping_ratio"] is None  # nan -> null
    json.dumps(z, allow_nan=False)


def test_bad_input():
    with pytest.raises(ValueError, match="square"):
        eigen_analysis(np.zeros((2, 3)), ("a", "b"))
    with pytest.raises(ValueError, match="state_order"):
        eigen_analysis(np.zeros((3, 3)), ("a", "b"))

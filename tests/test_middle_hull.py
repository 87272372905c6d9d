"""The middle hull of a chain (FMU MiddleHull): the pair's trailing-ship terms of the line ahead plus
its leading-ship terms of the line astern (towfmu.physics.integration.advance_middle_hull)."""

from __future__ import annotations

import pytest

from towfmu.fmu.catalog import FMUS
from towfmu.physics.equations import LEADING, TRAILING, hull_coefficients
from towfmu.physics.integration import advance_hull, advance_middle_hull, hull_rates, middle_hull_rates
from towfmu.physics.ships import KAIMALINO

C = hull_coefficients(*(getattr(KAIMALINO, k) for k in ("m", "Iz", "Yv", "Yr", "Nv", "Nr", "Yvdot", "Yrdot",
                                                          "Nvdot", "Nrdot", "u")))  # fmt: skip
X0 = (0.001, -0.002, 0.01, 0.02)


def test_no_line_astern_is_the_trailing_hull_bit_for_bit() -> None:
    a = advance_middle_hull(C, 0.45, 0.01, 0.03, 0.3, 0.0, -0.02, X0, 0.05, 5)
    b = advance_hull(C, TRAILING, 0.45, 0.01, 0.03, 0.0, 0.0, X0, 0.05, 5)
    assert a == b


def test_no_line_ahead_is_the_leading_hull_without_rudder_bit_for_bit() -> None:
    a = advance_middle_hull(C, 0.45, 0.0, 0.03, 0.3, 0.02, -0.02, X0, 0.05, 5)
    b = advance_hull(C, LEADING, 0.3, 0.02, -0.02, 0.0, 0.0, X0, 0.05, 5)
    assert a == b


def test_both_lines_add_up() -> None:
    """The rates are linear in the loads: both lines = line ahead + line astern - no line."""
    v, r, psi = X0[:3]
    both = middle_hull_rates(C, 0.45, 0.01, 0.03, 0.3, 0.02, -0.02, v, r, psi)
    ahead = hull_rates(C, TRAILING, 0.45, 0.01, 0.03, 0.0, 0.0, v, r, psi)
    astern = hull_rates(C, LEADING, 0.3, 0.02, -0.02, 0.0, 0.0, v, r, psi)
    none = hull_rates(C, TRAILING, 0.45, 0.0, 0.0, 0.0, 0.0, v, r, psi)
    assert both == pytest.approx([a + b - n for a, b, n in zip(ahead, astern, none, strict=True)], rel=1e-12, abs=1e-18)


def test_honest_dependencies() -> None:
    """Every rate output depends on both lines' inputs; the states on none."""
    specs = {v.name: v for v in FMUS["MiddleHull"].component().variables()}
    for rate in ("v_dot", "r_dot", "psi_dot", "y_dot"):
        assert set(specs[rate].depends_on) == {"tension", "gamma", "tension_astern", "gamma_astern"}
    assert specs["v"].depends_on == () and "delta" not in specs and specs["attachment_astern"].causality == "parameter"

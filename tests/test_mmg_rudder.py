"""The rudder from its particulars (MMG standard method), the turning test's refusal, the radius in metres."""

from __future__ import annotations

import copy
import math

import pytest
from test_quantities import TUG_BARGE

from towfmu.cli.rudder import main
from towfmu.control.mmg_rudder import (
    DEFAULTS,
    RudderParticulars,
    fujii_normal_force_slope,
    rudder_coefficients_from_particulars,
)
from towfmu.control.rudder import rudder_coefficients_from_turning, steady_turn_gain
from towfmu.errors import ParameterError, ScenarioError
from towfmu.physics.clarke import Particulars, clarke_coefficients
from towfmu.physics.ships import SLICE
from towfmu.physics.units import rescale_coefficients
from towfmu.scenario import parse_scenario

# KVLCC2 model of Yasukawa and Yoshimura (2015): L = 7.00 m, d = 0.46 m, A_R/(L d) = 1/46.8,
# Lambda = 1.827, f_alpha = 2.747, a_H = 0.312, x_H' = -0.464, x_R' = -0.5 (t_R = 0.387 acts on surge only).
KVLCC2 = {"L": 7.0, "d": 0.46, "AR_Ld": 1 / 46.8, "Lambda": 1.827, "f_alpha": 2.747, "a_H": 0.312,
          "x_H": -0.464, "x_R": -0.5}  # fmt: skip


def mmg_rudder_forces(delta: float, rho: float, U: float, L: float, d: float) -> tuple[float, float]:
    """(Y_R [N], N_R [N m]) of the KVLCC2 rudder in a straight run, the paper's equations and signs
    (delta > 0 to starboard, U_R = U, alpha_R = delta), written out independently of towfmu."""
    A_R = KVLCC2["AR_Ld"] * L * d
    F_N = 0.5 * rho * A_R * U**2 * KVLCC2["f_alpha"] * math.sin(delta)
    Y_R = -(1 + KVLCC2["a_H"]) * F_N * math.cos(delta)
    N_R = -(KVLCC2["x_R"] * L + KVLCC2["a_H"] * KVLCC2["x_H"] * L) * F_N * math.cos(delta)
    return Y_R, N_R


def test_fujii_slope_is_the_papers_kvlcc2_value() -> None:
    assert fujii_normal_force_slope(KVLCC2["Lambda"]) == pytest.approx(KVLCC2["f_alpha"], abs=5e-4)
    assert fujii_normal_force_slope(2.0) == pytest.approx(6.13 * 2 / 4.25)
    with pytest.raises(ParameterError):
        fujii_normal_force_slope(0.0)


def test_kvlcc2_linearised_against_the_mmg_forces() -> None:
    L, d, rho, U = KVLCC2["L"], KVLCC2["d"], 1025.0, 1.179
    rudder = RudderParticulars.with_defaults(L, area=KVLCC2["AR_Ld"] * L * d, aspect_ratio=KVLCC2["Lambda"])
    assert (rudder.a_H, rudder.x_R / L, rudder.x_H / L) == (0.312, -0.5, -0.464)  # the defaults are KVLCC2's
    yd, nd = rudder_coefficients_from_particulars(rudder, L)
    h = 1e-5
    (y1, n1), (y0, n0) = mmg_rudder_forces(h, rho, U, L, d), mmg_rudder_forces(-h, rho, U, L, d)
    dY, dN = (y1 - y0) / (2 * h), (n1 - n0) / (2 * h)
    q = 0.5 * rho * U**2
    # the thesis' delta is the MMG delta reversed (delta > 0 turns to port): Ydelta = -dY/ddelta
    assert yd == pytest.approx(-dY / (q * L**2), rel=1e-6)
    assert nd == pytest.approx(-dN / (q * L**3), rel=1e-6)
    # on the MMG scale (rho/2 L d U^2): Y'_delta = (1 + a_H) A_R/(L d) f_alpha, written out
    f_alpha = fujii_normal_force_slope(KVLCC2["Lambda"])
    assert yd * L / d == pytest.approx(1.312 / 46.8 * f_alpha, rel=1e-12)
    assert yd > 0 > nd
    # x_R + a_H x_H over 1 + a_H: Appendix F's assumed Ndelta/Ydelta = -0.5 comes out at -0.491
    assert nd / yd == pytest.approx(-(0.5 + 0.312 * 0.464) / 1.312, rel=1e-12)
    assert nd / yd == pytest.approx(-0.5, abs=0.01)


def test_the_rudder_turns_a_stable_hull_to_port() -> None:
    rudder = RudderParticulars.with_defaults(60.0, area=6.0, span=3.0)
    yd, nd = rudder_coefficients_from_particulars(rudder, 60.0)
    assert steady_turn_gain(SLICE, yd, nd) < 0  # delta > 0: r < 0 (to port, as the FMUs document)


def test_inflow_speed_scales_as_its_square() -> None:
    a = rudder_coefficients_from_particulars(RudderParticulars(5.0, 1.5, -16.0, 0.2, -14.0, 1.0), 32.0)
    b = rudder_coefficients_from_particulars(RudderParticulars(5.0, 1.5, -16.0, 0.2, -14.0, 1.3), 32.0)
    assert b == pytest.approx((a[0] * 1.69, a[1] * 1.69), rel=1e-12)


def tug(rudder: dict, **ship) -> dict:
    d = copy.deepcopy(TUG_BARGE)
    d["ships"]["leading"]["rudder"] = rudder
    d["ships"]["leading"].update(ship)
    return d


def test_scenario_rudder_from_particulars() -> None:
    sc = parse_scenario(tug({"area": "4.8 m^2", "span": "2.4 m"}))
    expect = rudder_coefficients_from_particulars(RudderParticulars.with_defaults(32.0, area=4.8, span=2.4), 32.0)
    assert (sc.leading.Ydelta, sc.leading.Ndelta) == expect
    assert sc.source["ships"]["leading"]["rudder"]["x_R"] == -16.0
    assert parse_scenario(tug({"area": 4.8, "aspect_ratio": 1.2})).leading == sc.leading
    # given on another coefficient length, the same physical rudder
    coeffs = clarke_coefficients(Particulars(32, 10, 4.5, 0.55, 8))
    own = parse_scenario(_coefficient_ship(coeffs, 32.0))
    on100 = parse_scenario(_coefficient_ship(rescale_coefficients(coeffs, 32.0, 100.0), 100.0))
    assert on100.leading.Ydelta == pytest.approx(own.leading.Ydelta, rel=1e-12)
    assert on100.leading.Ndelta == pytest.approx(own.leading.Ndelta, rel=1e-12)


def _coefficient_ship(coeffs: dict, coefficient_length: float) -> dict:
    d = copy.deepcopy(TUG_BARGE)
    d["ships"]["leading"] = {"name": "tug", "length": 32.0, "coefficient_length": coefficient_length,
                             "coefficients": dict(coeffs), "rudder": {"area": 4.8, "span": 2.4}}  # fmt: skip
    return d


@pytest.mark.parametrize(
    ("rudder", "field", "reason"),
    [
        ({"area": 4.8}, "ships.leading.rudder.aspect_ratio", "missing"),
        ({"span": 2.4}, "ships.leading.rudder.area", "missing"),
        ({"area": 4.8, "span": 2, "aspect_ratio": 1}, "ships.leading.rudder.aspect_ratio", "not both"),
        ({"area": 4.8, "span": 2, "Ydelta": 0.01, "Ndelta": -0.005}, "ships.leading.rudder.area", "not both"),
        ({"area": "4.8 m", "span": 2}, "ships.leading.rudder.area", "is a length, expected an area [m2]"),
        ({"area": 4.8, "span": 2, "x_R": -40}, "ships.leading.rudder.x_R", "within the ship's length"),
        ({"turning_radius": 100, "rudder_angle_deg": 15}, "ships.leading.rudder.turning_radius", "directionally unstable"),
    ],
)  # fmt: skip
def test_scenario_rudder_refusals(rudder: dict, field: str, reason: str) -> None:
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(tug(rudder))
    assert exc.value.field == field and reason in exc.value.reason


def test_turning_test_refuses_a_directionally_unstable_hull() -> None:
    c = clarke_coefficients(Particulars(32, 10, 4.5, 0.55, 8))  # the tug: Yv Nr - Nv (Yr - m) < 0
    assert c["Yv"] * c["Nr"] - c["Nv"] * (c["Yr"] - c["m"]) < 0
    with pytest.raises(ParameterError) as exc:
        rudder_coefficients_from_turning(c, 100 / 32, math.radians(15))
    assert exc.value.field == "turning_radius" and "reversed rudder" in exc.value.reason
    yd, nd = rudder_coefficients_from_turning(SLICE, 3.0, math.radians(15))  # a stable hull still works
    assert yd > 0 > nd


def test_cli_radius_in_metres_and_ship_lengths(capsys) -> None:
    def lines(argv: list[str]) -> list[str]:
        assert main(argv) == 0
        return capsys.readouterr().out.splitlines()[1:]

    base = ["--ship", "SLICE", "--rudder-angle-deg", "15"]
    lengths = lines([*base, "--radius", "3"])
    assert lines([*base, "--radius-m", "180", "--length", "60"]) == lengths
    assert lines([*base, "--radius", "180 m", "--length", "60"]) == lengths
    assert lines([*base, "--radius", "0.18 km", "--length", "60 m"]) == lengths


@pytest.mark.parametrize(
    ("argv", "field", "reason"),
    [
        (["--ship", "SLICE", "--rudder-angle-deg", "15", "--radius-m", "180"], "length", "needs the ship's length"),
        (["--ship", "SLICE", "--rudder-angle-deg", "15", "--radius", "180 s", "--length", "60"], "radius", "a time"),
        (["--ship", "SLICE", "--rudder-angle-deg", "15", "--radius", "3", "--radius-m", "180"], "radius_m", "not both"),
        (["--coefficients", '{"m": 0.0136, "Yv": -0.0143, "Yr": 0.00118, "Nv": -0.00468, "Nr": -0.00227}',
          "--length", "32", "--radius-m", "100", "--rudder-angle-deg", "15"], "radius_m", "directionally unstable"),
        (["--area", "4.8", "--span", "2.4"], "length", "missing"),
        (["--length", "32", "--span", "2.4"], "area", "missing"),
        (["--length", "32", "--area", "4.8", "--span", "2.4", "--radius", "3"], "radius", "not with"),
    ],
)  # fmt: skip
def test_cli_refusals(argv: list[str], field: str, reason: str, capsys) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {field}: ") and reason in err


def test_cli_rudder_particulars(capsys) -> None:
    assert main(["--length", "32", "--area", "4.8 m^2", "--span", "2.4", "--x-r", "-15", "--a-h", "0.25"]) == 0
    out = capsys.readouterr().out
    values = {k: float(v) for k, v in (line.split(" = ") for line in out.splitlines() if line.startswith(("Yd", "Nd")))}
    expect = rudder_coefficients_from_particulars(
        RudderParticulars.with_defaults(32, 4.8, span=2.4, x_R=-15, a_H=0.25), 32
    )
    assert (values["Ydelta"], values["Ndelta"]) == pytest.approx(expect, rel=1e-5)
    assert DEFAULTS["x_H_over_L"] * 32 == pytest.approx(-14.848)


def test_the_normalised_source_reads_back_to_the_same_scenario() -> None:
    sc = parse_scenario(tug({"area": "4.8 m^2", "span": "2.4 m", "x_R": "-15 m"}))
    assert sc.source["ships"]["leading"]["rudder"]["area"] == 4.8
    assert parse_scenario(sc.source) == sc

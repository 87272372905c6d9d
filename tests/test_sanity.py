"""Sanity warnings of SI scenarios: Froude number, tension against the towed ship's resistance, Clarke's range."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from test_quantities import TUG_BARGE, tug_barge

from towfmu.physics.resistance import (
    denny_mumford,
    froude_number,
    ittc1957,
    resistance_from_particulars,
    resistance_from_prime_mass,
    watanabe_form_factor,
)
from towfmu.physics.units import KNOT
from towfmu.scenario import load_scenario, parse_scenario
from towfmu.scenario.sanity import ScenarioWarning

ROOT = Path(__file__).resolve().parents[1]


def codes(scenario) -> list[str]:
    return [w.code for w in scenario.warnings]


def test_resistance_formulas_written_out() -> None:
    # ITTC-1957 at Re = 1e7 and 1e9: 0.075/25 and 0.075/49
    assert ittc1957(1e7) == pytest.approx(0.003, rel=1e-12)
    assert ittc1957(1e9) == pytest.approx(0.075 / 49, rel=1e-12)
    # Denny-Mumford for the barge: 90 (1.7 * 4 + 0.85 * 24) = 2448 m^2
    assert denny_mumford(90, 24, 4, 0.85) == pytest.approx(2448.0)
    # Watanabe: -0.095 + 25.6 * 0.85 / (3.75^2 sqrt 6)
    assert watanabe_form_factor(90, 24, 4, 0.85) == pytest.approx(-0.095 + 21.76 / (14.0625 * math.sqrt(6)))
    U = 6 * KNOT
    r = resistance_from_particulars(U, 1025, 90, 24, 4, 0.85)
    re = U * 90 / 1.1883e-6
    cf = 0.075 / (math.log10(re) - 2) ** 2
    assert r.resistance == pytest.approx(0.5 * 1025 * 2448 * U**2 * (1 + r.form_factor) * cf, rel=1e-12)
    assert r.resistance == pytest.approx(33964, rel=1e-4)  # the figure of docs/real-units.md
    # the coefficients-only estimate: S = 2.6 sqrt(V L), V = m' L^3 / 2, 1 + k = 1.2
    m = 2 * 0.85 * 24 * 4 / 90**2
    rc = resistance_from_prime_mass(U, 1025, 90, m)
    assert rc.wetted_surface == pytest.approx(2.6 * math.sqrt(0.85 * 90 * 24 * 4 * 90))
    assert rc.resistance / r.resistance == pytest.approx(rc.wetted_surface * 1.2 / (2448 * (1 + r.form_factor)))


def test_tug_barge_at_6_knots_is_plausible_and_the_knots_slip_is_flagged() -> None:
    ok = parse_scenario(TUG_BARGE)
    assert "tension_high" not in codes(ok) and not any(c.startswith("froude") for c in codes(ok))
    # Clarke's range: the tug's L/B and the barge's L/B and B/T
    assert codes(ok).count("clarke_range") == 3
    slip = parse_scenario(tug_barge(speed_knots=3.087))  # 6 kn in m/s, written as knots
    (w,) = [w for w in slip.warnings if w.code == "tension_high"]
    assert isinstance(w, ScenarioWarning) and w.field == "towline.tension"
    assert w.values["ratio"] == pytest.approx(120000 / 9864.5, rel=1e-4)
    assert w.values["resistance_N"] == pytest.approx(9864.5, rel=1e-4)
    assert "12.2 times" in w.message and "9.86 kN" in w.message
    assert str(w) in slip.notes  # the sentences, for the terminal


@pytest.mark.parametrize(
    ("speed", "code", "roles"),
    [(12.0, "froude_high", ["leading"]), (0.3, "froude_low", ["leading", "trailing"]), (3.0, None, [])],
)
def test_froude_number_on_each_ships_length(speed: float, code: str | None, roles: list[str]) -> None:
    d = tug_barge(speed=speed)
    del d["speed_knots"]
    sc = parse_scenario(d)
    got = [w for w in sc.warnings if w.code.startswith("froude")]
    assert [w.values["ship"] for w in got] == roles
    for w in got:
        assert w.code == code and w.field == "speed"
        assert w.values["froude_number"] == pytest.approx(speed / math.sqrt(9.80665 * w.values["length_m"]))
    assert froude_number(12.0, 32.0) > 0.45 > froude_number(12.0, 90.0)


def test_a_low_tension_and_a_ship_given_by_coefficients() -> None:
    d = tug_barge(towline={"tension": 2000})
    d["ships"]["trailing"] = {"name": "barge", "length": 90, "coefficients": {"base": "Kaimalino"}}
    sc = parse_scenario(d)
    (w,) = [w for w in sc.warnings if w.code.startswith("tension")]
    assert w.code == "tension_low" and w.values["basis"] == "coefficients" and w.values["ratio"] < 0.2


def test_nondimensional_and_bundled_scenarios_have_no_sanity_warnings() -> None:
    assert load_scenario("stable").warnings == ()
    assert load_scenario(ROOT / "scenarios" / "mariner_tow.json").warnings == ()


def test_warnings_reach_the_terminal_linear_json_and_the_report(tmp_path: Path) -> None:
    path = tmp_path / "slip.json"
    path.write_text(json.dumps(tug_barge(speed_knots=3.087)))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "towfmu", "run", str(path), "--out", str(out), "--stop-time", "0",
           "--linearize", "analytic", "--report"]  # fmt: skip
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "warning: towline.tension: 120 kN is 12.2 times" in p.stderr
    linear = json.loads((out / "linear.json").read_text())
    assert [w["code"] for w in linear["warnings"]] == ["clarke_range"] * 3 + ["tension_high"]
    assert linear["warnings"][-1]["values"]["tension_N"] == 120000
    html = (out / "report.html").read_text()
    assert html.count("warning: ") == 4 and "12.2 times the calm-water resistance" in html


def test_the_froude_numbers_in_the_docs() -> None:
    text = " ".join((ROOT / "docs" / "real-units.md").read_text(encoding="utf-8").split())
    slow = [froude_number(3.087 * KNOT, L) for L in (32, 90)]
    fast = [froude_number(6 * KNOT, L) for L in (32, 90)]
    sentence = (
        f"({slow[0]:.2f} and {slow[1]:.2f} at 3.087 kn, {fast[0]:.2f} and {fast[1]:.2f} at 6 kn, all inside 0.02-0.45)"
    )
    assert sentence in text
    assert all(0.02 < f < 0.45 for f in slow + fast)

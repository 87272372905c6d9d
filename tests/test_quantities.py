"""Quantities with units in SI scenarios ("6 kn", "120 kN", "35 deg"): parsing, refusals, equivalence."""

from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from towfmu.errors import ScenarioError
from towfmu.physics.units import KINDS, KNOT
from towfmu.scenario import parse_scenario
from towfmu.scenario.quantities import PINT_UNITS, quantity

ROOT = Path(__file__).resolve().parents[1]

#: The tug and barge of the real-units guide, every dimensional value a plain SI number.
TUG_BARGE = {
    "name": "tug_barge", "units": "SI", "speed_knots": 6,
    "ships": {"leading": {"name": "tug", "particulars": {"length": 32, "beam": 10, "draught": 4.5,
                                                         "block_coefficient": 0.55, "gyration_radius": 8},
                          "rudder": {"Ydelta": 0.02, "Ndelta": -0.01}},
              "trailing": {"name": "barge", "particulars": {"length": 90, "beam": 24, "draught": 4,
                                                            "block_coefficient": 0.85, "gyration_radius": 22}}},
    "towline": {"tension": 120000, "length": 150, "attachment_leading": 4, "attachment_trailing": 45},
    "controller": {"time_constant": 10, "rudder_limit_deg": 35},
    "initial": {"y1": 1.0, "psi1_deg": 2, "r2_deg_s": 0.1},
    "simulation": {"stop_time": 20, "step_size": 0.1},
}  # fmt: skip


def tug_barge(**sections) -> dict:
    d = copy.deepcopy(TUG_BARGE)
    for key, value in sections.items():
        if isinstance(value, dict) and isinstance(d.get(key), dict):
            d[key].update(value)
        else:
            d[key] = value
    return d


def test_every_kind_has_a_pint_unit_of_the_same_scale() -> None:
    from towfmu.scenario.quantities import registry

    ureg = registry()
    for kind in KINDS.values():
        assert kind.si_unit in PINT_UNITS, kind
        ureg.parse_units(PINT_UNITS[kind.si_unit])  # pint reads it
    # pint's factors of the units a user writes, against the definitions
    assert quantity("1 kn", "speed", "x") == KNOT
    assert quantity("1 nmi", "length", "x") == 1852.0
    assert quantity("1 deg", "angle", "x") == math.pi / 180
    assert quantity("2 kN", "force", "x") == 2000.0
    assert quantity("1 t/m^3", "density", "x") == 1000.0


@pytest.mark.parametrize(
    ("text", "kind", "si"),
    [
        ("6 kn", "speed", 6 * KNOT),
        ("3.1 m/s", "speed", 3.1),
        ("120 kN", "force", 120000.0),
        ("150 m", "length", 150.0),
        ("14 s", "time", 14.0),
        ("2 min", "time", 120.0),
        ("35 deg", "angle", math.radians(35)),
        ("0.1 deg/s", "yaw_rate", math.radians(0.1)),
        ("1025 kg/m^3", "density", 1025.0),
        ("4.2 m^2", "area", 4.2),
        ("0.5 deg/m", "gain_y", math.radians(0.5)),
        ("3 s", "gain_r", 3.0),
    ],
)
def test_parsing(text: str, kind: str, si: float) -> None:
    assert quantity(text, kind, "f") == si


@pytest.mark.parametrize(
    ("text", "kind", "reason"),
    [
        ("95 m", "force", '"95 m" is a length, expected a force [N]'),
        ("6 kn", "length", '"6 kn" is a speed, expected a length [m]'),
        ("35 deg", "time", '"35 deg" is an angle or a pure number, expected a time [s]'),
        ("120 kN", "speed", '"120 kN" is a force, expected a speed [m/s]'),
        ("150", "length", '"150" has no unit'),
        ("3 furlongz", "length", "cannot read"),
        ("1e400 m", "length", "must be finite"),
        ("inf m", "length", "has no number"),
    ],
)
def test_refusals_name_the_field_and_both_dimensions(text: str, kind: str, reason: str) -> None:
    with pytest.raises(ScenarioError) as exc:
        quantity(text, kind, "towline.tension")
    assert exc.value.field == "towline.tension"
    assert reason in exc.value.reason


def test_strings_with_units_give_the_same_scenario_as_plain_si_numbers() -> None:
    plain = parse_scenario(TUG_BARGE)
    written = tug_barge(
        speed="6 kn",
        ships={
            "leading": {**TUG_BARGE["ships"]["leading"],
                        "particulars": {"length": "32 m", "beam": "10 m", "draught": "450 cm",
                                        "block_coefficient": 0.55, "gyration_radius": "8 m"}},
            "trailing": {**TUG_BARGE["ships"]["trailing"],
                         "particulars": {"length": "90 m", "beam": "24 m", "draught": "4 m",
                                         "block_coefficient": 0.85, "gyration_radius": "22 m"}},
        },
        towline={"tension": "120 kN", "length": "150 m", "attachment_leading": "4 m", "attachment_trailing": "45 m"},
        controller={"time_constant": "10 s", "rudder_limit": "35 deg"},
        initial={"y1": "1 m", "psi1": "2 deg", "r2": "0.1 deg/s"},
        simulation={"stop_time": "20 s", "step_size": "0.1 s"},
    )  # fmt: skip
    del written["speed_knots"]
    for key in ("rudder_limit_deg",):
        del written["controller"][key]
    for key in ("psi1_deg", "r2_deg_s"):
        del written["initial"][key]
    scenario = parse_scenario(written)
    assert scenario.scale.speed == 6 * KNOT  # exactly the knots path (1852/3600 m/s per knot)
    assert scenario == plain  # every field, the source (in SI floats) included
    assert json.dumps(scenario.source) == json.dumps(plain.source)


def test_the_speed_in_metres_per_second_and_a_plain_number_agree() -> None:
    a = parse_scenario(_without(tug_barge(speed="3.1 m/s")))
    b = parse_scenario(_without(tug_barge(speed=3.1)))
    assert a == b and a.scale.speed == 3.1


def _without(d: dict) -> dict:
    d.pop("speed_knots", None)
    return d


@pytest.mark.parametrize(
    ("change", "field", "reason"),
    [
        ({"towline": {"tension": "95 m"}}, "towline.tension", "is a length, expected a force [N]"),
        ({"controller": {"time_constant": "10 m"}}, "controller.time_constant", "is a length, expected a time [s]"),
        ({"initial": {"v1": "1 deg"}}, "initial.v1", "expected a speed [m/s]"),
        ({"water_density": "1025 kg"}, "water_density", "is a mass, expected a density [kg/m3]"),
        ({"speed_knots": "6 kn"}, "speed_knots", "this field takes a plain number"),
        ({"controller": {"rudder_limit_deg": "35 deg"}}, "controller.rudder_limit_deg", "takes a plain number"),
    ],
)
def test_wrong_dimension_in_a_scenario(change: dict, field: str, reason: str) -> None:
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(tug_barge(**change))
    assert exc.value.field == field
    assert reason in exc.value.reason


def test_prime_coefficients_take_plain_numbers() -> None:
    d = tug_barge()
    d["ships"]["trailing"] = {"length": 90, "coefficients": {"base": "Kaimalino", "Yv": "0.1 m"}}
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(d)
    assert exc.value.field == "ships.trailing.coefficients.Yv"
    assert "plain number" in exc.value.reason


def test_a_nondimensional_scenario_refuses_units() -> None:
    d = json.loads((ROOT / "scenarios" / "stable.json").read_text())
    d["towline"]["length"] = "1.2 m"
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(d)
    assert exc.value.field == "towline.length"
    assert "a nondimensional scenario takes plain numbers" in exc.value.reason


def test_wrong_dimension_through_the_command_line(tmp_path: Path) -> None:
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(tug_barge(towline={"tension": "95 m"})))
    p = subprocess.run(
        [sys.executable, "-m", "towfmu", "run", str(path), "--out", str(tmp_path / "out")],
        capture_output=True, text=True, cwd=ROOT, timeout=120,
    )  # fmt: skip
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == ['error: towline.tension: "95 m" is a length, expected a force [N]']


def test_study_and_design_specs_with_units_on_an_si_base() -> None:
    import numpy as np

    from towfmu.studies.design_spec import parse_design_spec
    from towfmu.studies.spec import parse_spec

    studies = ROOT / "scenarios" / "studies"
    plain = json.loads((studies / "mariner_tc.json").read_text())
    written = dict(plain, vary={"parameter": "tc", "start": "10 s", "stop": "2 min", "step": "1 s"},
                   series={"tension": ["40 kN", "58 kN", 80000]})  # fmt: skip
    a = parse_spec(plain, origin="mariner_tc.json", base_dir=studies)
    b = parse_spec(written, origin="mariner_tc.json", base_dir=studies)
    assert np.array_equal(a.vary.values, b.vary.values) and np.array_equal(a.series[0].values, b.series[0].values)
    with pytest.raises(ScenarioError) as exc:
        parse_spec(dict(plain, series={"tension": ["40 m"]}), origin="x.json", base_dir=studies)
    assert str(exc.value) == 'series.tension[0]: "40 m" is a length, expected a force [N]'
    with pytest.raises(ScenarioError) as exc:
        parse_spec(dict(plain, series={"trailing.Yv": ["0.1 m"]}), origin="x.json", base_dir=studies)
    assert exc.value.field == "series.trailing.Yv[0]" and "plain number" in exc.value.reason
    nondimensional = json.loads((studies / "appendix_i.json").read_text())
    nondimensional["vary"]["start"] = "1 s"
    with pytest.raises(ScenarioError) as exc:
        parse_spec(nondimensional, origin="x.json", base_dir=studies)
    assert exc.value.field == "vary.start" and "a nondimensional scenario takes plain numbers" in exc.value.reason

    design = ROOT / "scenarios" / "design"
    base = {"base": "../mariner_tow.json"}
    s1 = parse_design_spec(base | {"envelope": {"tension": ["40 kN", "80 kN"], "length": ["0.1 km", 200]},
                                   "effort": {"pole_placement_time_constant": "1 min"}}, base_dir=design)  # fmt: skip
    s2 = parse_design_spec(base | {"envelope": {"tension": [40000, 80000], "length": [100, 200]},
                                   "effort": {"pole_placement_time_constant": 60}}, base_dir=design)  # fmt: skip
    assert all(np.array_equal(s1.axes[k], s2.axes[k]) for k in s2.axes) and s1.effort == s2.effort
    with pytest.raises(ScenarioError) as exc:
        parse_design_spec(base | {"effort": {"angle": "35 m"}}, base_dir=design)
    assert str(exc.value) == 'effort.angle: "35 m" is a length, expected an angle [rad]'


def test_ship_clarke_takes_lengths_with_units(capsys) -> None:
    from towfmu.cli.ship import main

    argv = ["clarke", "--beam", "10", "--block-coefficient", "0.55", "--gyration-radius", "8", "--json"]
    assert main([*argv, "--length", "32", "--draught", "4.5"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert main([*argv, "--length", "32 m", "--draught", "450 cm"]) == 0
    assert json.loads(capsys.readouterr().out) == plain
    assert main([*argv, "--length", "32 kN", "--draught", "4.5"]) == 2
    assert capsys.readouterr().err.strip() == 'error: --length: "32 kN" is a force, expected a length [m]'


def test_a_scenario_with_units_reads_back_from_its_source_in_plain_numbers() -> None:
    sc = parse_scenario(_without(tug_barge(speed="6 kn", towline={"tension": "120 kN", "length": "0.15 km"})))
    assert sc.source["towline"]["tension"] == 120000.0 and sc.source["towline"]["length"] == 150.0
    assert parse_scenario(sc.source) == sc


def test_a_huge_integer_is_still_too_large() -> None:
    from towfmu.scenario import loads_scenario_json

    text = json.dumps(TUG_BARGE).replace('"tension": 120000', '"tension": 1' + "0" * 400)
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(loads_scenario_json(text))
    assert exc.value.field == "towline.tension" and "too large" in exc.value.reason


def test_no_arithmetic_is_evaluated() -> None:
    """A power tower would take pint hours to evaluate: refused before pint sees it (in a subprocess,
    so that a regression fails on the timeout instead of hanging the suite)."""
    code = (
        "from towfmu.scenario.quantities import quantity\n"
        "from towfmu.errors import ScenarioError\n"
        "for text in ('9**9**9 m', '9 m**9**9', '2 m^99^99', '1 m ** 1000'):\n"
        "    try:\n"
        "        quantity(text, 'length', 'f')\n"
        "    except ScenarioError as exc:\n"
        "        print(exc.reason)\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert p.returncode == 0, p.stderr
    assert len(p.stdout.splitlines()) == 4 and all("cannot read the unit" in x for x in p.stdout.splitlines())

"""Scenario format: every bad input is caught before anything runs, with its field path and reason."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path
from typing import Any

import pytest

from towfmu.cli.run import main
from towfmu.errors import ScenarioError, TowfmuError
from towfmu.physics.ships import KAIMALINO, SLICE
from towfmu.scenario import (
    MASTERS,
    STATE_NAMES,
    Controller,
    Simulation,
    Towline,
    check_gains,
    load_scenario,
    parse_scenario,
)

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"


def base() -> dict[str, Any]:
    """A valid scenario dict (the stable case, written out in full)."""
    return {
        "name": "t",
        "description": "test",
        "ships": {"leading": "SLICE", "trailing": "Kaimalino"},
        "towline": {"tension": 0.005, "length": 1.2, "attachment_leading": 0.5, "attachment_trailing": 0.5},
        "controller": {"time_constant": 1.0, "rudder_limit": 0.4},
        "initial": {"y1": 0.01},
        "simulation": {"stop_time": 200, "step_size": 0.01, "output_interval": 0.1, "master": "second-order"},
    }


def minimal() -> dict[str, Any]:
    return {
        "name": "m",
        "ships": {"leading": "SLICE", "trailing": "Kaimalino"},
        "towline": {"tension": 0.005, "length": 1.2},
        "controller": {"time_constant": 1.0},
        "simulation": {"stop_time": 10, "step_size": 0.01},
    }


def set_path(data: dict[str, Any], dotted: str, value: Any) -> dict[str, Any]:
    """A copy of data with data[a][b]... = value (value DELETE removes the key)."""
    out = copy.deepcopy(data)
    *parents, last = dotted.split(".")
    d = out
    for p in parents:
        d = d[p]
    if value is DELETE:
        del d[last]
    else:
        d[last] = value
    return out


DELETE = object()


def error_of(data: Any) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data)
    return info.value


def custom_leading(**changes: Any) -> dict[str, Any]:
    ship = SLICE.coefficients()
    ship.update(changes)
    return {k: v for k, v in ship.items() if v is not DELETE}


# --------------------------------------------------------------------------- bundled scenarios


@pytest.mark.parametrize(
    ("name", "tension", "length", "tc"),
    [("stable", 0.005, 1.2, 1.0), ("unstable", 0.005, 1.2, 1.2), ("appendix_h", 0.0075, 0.201, 0.6)],
)
def test_bundled_scenarios(name: str, tension: float, length: float, tc: float) -> None:
    s = load_scenario(SCENARIOS / f"{name}.json")
    assert s.name == name
    assert s.leading == SLICE and s.trailing == KAIMALINO
    assert s.towline == Towline(tension, length, 0.5, 0.5)
    assert s.controller == Controller(time_constant=tc, gains=None, rudder_limit=0.4)
    assert s.initial == {k: (0.01 if k == "y1" else 0.0) for k in STATE_NAMES}
    assert s.simulation == Simulation(200.0, 0.01, 0.1, "second-order")
    assert s.simulation.n_steps == 20000
    assert s.simulation.output_every == 10
    assert s.simulation.n_outputs == 2001
    assert "Fig" in s.description or "Appendix H" in s.description
    # The normalised source round-trips and is JSON.
    assert parse_scenario(json.loads(json.dumps(s.source))) == s


def test_descriptions_cite_the_thesis() -> None:
    assert "Figs. 4-8" in load_scenario(SCENARIOS / "stable.json").description
    assert "Figs. 9-13" in load_scenario(SCENARIOS / "unstable.json").description
    assert "Appendix H" in load_scenario(SCENARIOS / "appendix_h.json").description


def test_defaults_fill() -> None:
    s = parse_scenario(minimal())
    assert s.description == ""
    assert s.towline.attachment_leading == 0.5 and s.towline.attachment_trailing == 0.5
    assert s.controller.rudder_limit == 0.4
    assert s.simulation.output_interval == 0.01
    assert s.simulation.master == "second-order"
    assert s.initial == dict.fromkeys(STATE_NAMES, 0.0)
    src = s.source
    assert src["towline"]["attachment_leading"] == 0.5
    assert src["simulation"]["output_interval"] == 0.01 and src["simulation"]["master"] == "second-order"
    assert set(src["initial"]) == set(STATE_NAMES)
    assert src["controller"] == {"time_constant": 1.0, "rudder_limit": 0.4}


def test_ints_are_numbers() -> None:
    s = parse_scenario(set_path(minimal(), "towline.length", 2))
    assert s.towline.length == 2.0 and isinstance(s.towline.length, float)


def test_name_defaults_to_file_stem(tmp_path: Path) -> None:
    data = minimal()
    del data["name"]
    p = tmp_path / "my-case.json"
    p.write_text(json.dumps(data))
    assert load_scenario(p).name == "my-case"


def test_custom_ships_and_overrides() -> None:
    data = minimal()
    data["ships"]["leading"] = {"base": "SLICE", "Yv": -0.08}
    data["ships"]["trailing"] = {**KAIMALINO.coefficients(), "name": "K2", "Ydelta": 0.01, "Ndelta": -0.005}
    s = parse_scenario(data)
    assert s.leading == SLICE.replace(Yv=-0.08, name=s.leading.name)
    assert "Yv" in s.leading.name
    assert s.trailing.name == "K2" and s.trailing.Ydelta == 0.01  # allowed, unused
    assert parse_scenario(s.source) == s


def test_custom_ship_u_defaults_to_one() -> None:
    coeffs = custom_leading(u=DELETE)
    s = parse_scenario(set_path(minimal(), "ships.leading", coeffs))
    assert s.leading.u == 1.0
    assert s.leading.name == "custom"


def test_base_without_overrides_is_the_named_ship() -> None:
    s = parse_scenario(set_path(minimal(), "ships.trailing", {"base": "Kaimalino"}))
    assert s.trailing == KAIMALINO
    assert s.source["ships"]["trailing"] == "Kaimalino"


def test_gains_controller() -> None:
    gains = {"k_psi": 1.0, "k_v": -2.0, "k_r": 3, "k_y": 0.5}
    s = parse_scenario(set_path(minimal(), "controller", {"gains": gains, "rudder_limit": 0.3}))
    assert s.controller == Controller(None, (1.0, -2.0, 3.0, 0.5), 0.3)
    assert s.controller.resolved_gains(SLICE) == (1.0, -2.0, 3.0, 0.5)
    assert s.source["controller"] == {"gains": gains, "rudder_limit": 0.3}
    assert parse_scenario(s.source) == s


def test_time_constant_gains_by_pole_placement() -> None:
    s = load_scenario(SCENARIOS / "stable.json")
    k = check_gains(s)
    assert len(k) == 4 and all(isinstance(x, float) and math.isfinite(x) for x in k)
    assert k == s.controller.resolved_gains(s.leading)


def test_uncontrollable_rudder_is_a_scenario_error() -> None:
    s = parse_scenario(set_path(minimal(), "ships.leading", {"base": "SLICE", "Ydelta": 0.0, "Ndelta": 0.0}))
    with pytest.raises(ScenarioError) as info:
        check_gains(s)
    assert info.value.field == "ships.leading"
    assert "uncontrollable" in info.value.reason


def test_with_changes() -> None:
    s = load_scenario(SCENARIOS / "unstable.json")
    short = s.with_changes(stop_time=20)
    assert short.simulation.stop_time == 20.0 and short.simulation.n_steps == 2000
    assert short.source["simulation"]["stop_time"] == 20.0
    assert s.simulation.stop_time == 200.0  # frozen original untouched
    longer = s.with_changes(towline=Towline(0.01, 2.0))
    assert longer.towline.length == 2.0 and longer.source["towline"]["tension"] == 0.01
    assert s.with_changes(initial={"y2": 0.02}).initial["y1"] == 0.01
    with pytest.raises(ScenarioError, match="simulation.step_size"):
        s.with_changes(step_size=-1.0)


def test_stop_time_zero_is_allowed() -> None:
    s = parse_scenario(set_path(minimal(), "simulation.stop_time", 0))
    assert s.simulation.n_steps == 0 and s.simulation.n_outputs == 1


def test_step_tolerance() -> None:
    # 0.3 / 0.1 = 2.9999999999999996 in floating point: still a whole number of steps.
    s = parse_scenario(set_path(set_path(minimal(), "simulation.step_size", 0.1), "simulation.stop_time", 0.3))
    assert s.simulation.n_steps == 3


def test_error_str_and_hierarchy() -> None:
    e = ScenarioError("towline.length", "must be > 0")
    assert str(e) == "towline.length: must be > 0"
    assert e.field == "towline.length" and e.reason == "must be > 0"
    assert isinstance(e, TowfmuError) and isinstance(e, ValueError)


def test_attachment_range_edges_allowed() -> None:
    s = parse_scenario(
        set_path(set_path(minimal(), "towline.attachment_leading", 0), "towline.attachment_trailing", 1.0)
    )
    assert (s.towline.attachment_leading, s.towline.attachment_trailing) == (0.0, 1.0)


# --------------------------------------------------------------------------- bad input

BAD = [
    # unknown keys, at every level, with a suggestion
    ("towlin", {"tension": 1}, "towlin", "unknown key; did you mean 'towline'?"),
    ("towline.lenght", 1.2, "towline.lenght", "did you mean 'length'?"),
    ("towline.tensoin", 1.2, "towline.tensoin", "did you mean 'tension'?"),
    ("simulation.stepsize", 0.1, "simulation.stepsize", "did you mean 'step_size'?"),
    ("simulation.algorithm", "jacobi", "simulation.algorithm", "unknown key"),
    ("controller.timeconstant", 1.0, "controller.timeconstant", "did you mean 'time_constant'?"),
    ("initial.y3", 0.0, "initial.y3", "unknown key"),
    ("initial.Y1", 0.0, "initial.Y1", "did you mean 'y1'?"),
    ("ships.towed", "SLICE", "ships.towed", "unknown key"),
    ("ships.leading", {"base": "SLICE", "Yvv": -0.08}, "ships.leading.Yvv", "did you mean 'Yv'?"),
    ("controller", {"gains": {"k_psi": 1, "k_v": 1, "k_r": 1, "k_y": 1, "kk": 1}}, "controller.gains.kk", "unknown"),
    ("zzz", 1, "zzz", "unknown key; expected one of name, description"),
    # wrong types
    ("towline.length", "1.2", "towline.length", "expected a number, got a string"),
    ("towline.tension", True, "towline.tension", "expected a number, got a boolean"),
    ("towline.tension", None, "towline.tension", "expected a number, got null"),
    ("initial.y1", [0.01], "initial.y1", "expected a number, got a list"),
    ("simulation.stop_time", {"t": 1}, "simulation.stop_time", "expected a number, got an object"),
    ("controller.rudder_limit", False, "controller.rudder_limit", "expected a number, got a boolean"),
    ("towline", [1, 2], "towline", "expected an object, got a list"),
    ("initial", None, "initial", "expected an object, got null"),
    ("ships.leading", 3, "ships.leading", "expected a ship name or an object of coefficients, got a number"),
    ("simulation.master", 2, "simulation.master", "expected a string, got a number"),
    ("name", 5, "name", "expected a string, got a number"),
    ("description", ["x"], "description", "expected a string, got a list"),
    ("controller", {"gains": [1, 2, 3, 4]}, "controller.gains", "expected an object, got a list"),
    # non-finite
    ("towline.tension", float("nan"), "towline.tension", "must be finite, got nan"),
    ("initial.psi1", float("inf"), "initial.psi1", "must be finite, got inf"),
    ("simulation.stop_time", float("-inf"), "simulation.stop_time", "must be finite"),
    # missing values
    ("towline.length", DELETE, "towline.length", "missing"),
    ("towline.tension", DELETE, "towline.tension", "missing"),
    ("ships.trailing", DELETE, "ships.trailing", "missing"),
    ("controller", DELETE, "controller", "missing"),
    ("ships", DELETE, "ships", "missing"),
    ("name", DELETE, "name", "missing"),
    ("ships.leading", custom_leading(Nr=DELETE), "ships.leading.Nr", "missing"),
    ("ships.trailing", {k: v for k, v in KAIMALINO.coefficients().items() if k != "m"}, "ships.trailing.m", "missing"),
    ("ships.leading", custom_leading(Ydelta=DELETE, Ndelta=DELETE), "ships.leading.Ydelta", "the leading ship carries"),
    ("ships.leading", custom_leading(Ndelta=DELETE), "ships.leading.Ndelta", "missing (Ydelta and Ndelta go together)"),
    ("controller", {"rudder_limit": 0.4}, "controller", "missing time_constant or gains"),
    ("controller", {"gains": {"k_psi": 1, "k_v": 1, "k_r": 1}}, "controller.gains.k_y", "missing"),
    # out of range
    ("towline.length", 0, "towline.length", "must be > 0, got 0"),
    ("towline.length", -1.2, "towline.length", "must be > 0, got -1.2"),
    ("towline.tension", 0.0, "towline.tension", "must be > 0, got 0"),
    ("towline.tension", -0.005, "towline.tension", "must be > 0"),
    ("controller.time_constant", 0, "controller.time_constant", "must be > 0, got 0"),
    ("controller.time_constant", -1.0, "controller.time_constant", "must be > 0"),
    ("controller.rudder_limit", 0, "controller.rudder_limit", "must be > 0 rad, got 0"),
    ("controller.rudder_limit", -0.4, "controller.rudder_limit", "must be > 0 rad"),
    ("simulation.step_size", 0, "simulation.step_size", "must be > 0, got 0"),
    ("simulation.step_size", -0.01, "simulation.step_size", "must be > 0"),
    ("simulation.stop_time", -1, "simulation.stop_time", "must be >= 0, got -1"),
    ("simulation.output_interval", 0, "simulation.output_interval", "must be > 0"),
    ("simulation.output_interval", 0.015, "simulation.output_interval", "0.015 is not a whole number of steps of 0.01"),
    ("simulation.output_interval", 0.005, "simulation.output_interval", "not a whole number of steps"),
    ("simulation.stop_time", 200.005, "simulation.stop_time", "200.005 is not a whole number of steps of 0.01"),
    ("simulation.stop_time", 200.05, "simulation.stop_time", "not a whole number of output intervals of 0.1"),
    ("simulation.step_size", 1e-7, "simulation.step_size", "steps to t = 200; at most"),
    ("towline.attachment_leading", -0.1, "towline.attachment_leading", "must be in [0, 1] ship lengths"),
    ("towline.attachment_trailing", 1.5, "towline.attachment_trailing", "must be in [0, 1]"),
    # ships
    (
        "ships.leading",
        "Slice",
        "ships.leading",
        "unknown ship 'Slice' (did you mean 'SLICE'?); known ships: SLICE, Kaimalino",
    ),
    ("ships.trailing", "Titanic", "ships.trailing", "unknown ship 'Titanic'; known ships: SLICE, Kaimalino"),
    ("ships.leading", {"base": "kaimalino"}, "ships.leading.base", "unknown ship 'kaimalino'"),
    ("ships.leading", "Kaimalino", "ships.leading", "Kaimalino has no rudder coefficients"),
    ("ships.leading", {"base": "Kaimalino", "Yv": -0.1}, "ships.leading", "has no rudder coefficients"),
    ("ships.leading", {"base": "SLICE", "m": 0}, "ships.leading.m", "must be > 0"),
    ("ships.trailing", {"base": "Kaimalino", "Iz": -1e-3}, "ships.trailing.Iz", "must be > 0"),
    ("ships.leading", {"base": "SLICE", "u": 0}, "ships.leading.u", "must be > 0"),
    ("ships.leading", {"base": "SLICE", "Yv": "x"}, "ships.leading.Yv", "expected a number, got a string"),
    ("ships.leading", {"base": "SLICE", "name": ""}, "ships.leading.name", "expected a non-empty string"),
    ("ships.leading", {"base": 1}, "ships.leading.base", "expected a ship name"),
    # singular added-mass matrix: (m - Yvdot) = 0 and Nvdot = 0
    ("ships.leading", {"base": "SLICE", "Yvdot": 0.018078, "Nvdot": 0.0}, "ships.leading", "singular"),
    # controller
    (
        "controller",
        {"time_constant": 1.0, "gains": {"k_psi": 1, "k_v": 1, "k_r": 1, "k_y": 1}},
        "controller",
        "give either time_constant or gains, not both",
    ),  # fmt: skip
    ("controller", {"gains": {"k_psi": 1, "k_v": True, "k_r": 1, "k_y": 1}}, "controller.gains.k_v", "boolean"),
    # master
    (
        "simulation.master",
        "gauss_seidel",
        "simulation.master",
        "unknown master 'gauss_seidel'; did you mean 'gauss-seidel'?",
    ),
    ("simulation.master", "rk4", "simulation.master", "known: second-order, gauss-seidel, jacobi, predictor-corrector"),
    # initial towline past 90 degrees
    ("initial", {"y2": 1.3}, "initial", "the towline starts at or past 90 degrees: sin(gamma) = 1.08333"),
    ("initial", {"y1": 1.2}, "initial", "sin(gamma) = -1"),
    ("initial", {"y1": 0.6, "psi1": -math.pi / 2, "psi2": -math.pi / 2}, "initial", "past 90 degrees"),
    # name
    ("name", "my run/1", "name", "must be letters, digits"),
    ("name", "", "name", "must be letters, digits"),
]


@pytest.mark.parametrize(("path", "value", "field", "reason"), BAD, ids=[f"{b[0]}={b[1]!r}"[:60] for b in BAD])
def test_bad_input(path: str, value: Any, field: str, reason: str) -> None:
    e = error_of(set_path(base(), path, value))
    assert e.field == field
    assert reason in e.reason, e.reason
    assert str(e) == f"{e.field}: {e.reason}"


def test_initial_just_inside_limit_is_fine() -> None:
    s = parse_scenario(set_path(base(), "initial", {"y2": 1.19}))
    assert s.initial["y2"] == 1.19


def test_top_level_not_an_object() -> None:
    e = error_of([1, 2])
    assert (e.field, e.reason) == ("scenario", "expected an object, got a list")


# --------------------------------------------------------------------------- files


def write(tmp_path: Path, text: str, name: str = "s.json") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_missing_file(tmp_path: Path) -> None:
    p = tmp_path / "nope.json"
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    assert (info.value.field, info.value.reason) == (str(p), "no such file")


def test_directory(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="is a directory"):
        load_scenario(tmp_path)


def test_not_json_has_line_and_column(tmp_path: Path) -> None:
    p = write(tmp_path, '{\n  "name": "x",\n  "towline": {"tension": 1 "length": 2}\n}\n')
    with pytest.raises(ScenarioError) as info:
        load_scenario(p)
    assert info.value.field == str(p)
    assert info.value.reason == "not valid JSON: Expecting ',' delimiter at line 3, column 28"


def test_empty_file(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="not valid JSON: Expecting value at line 1, column 1"):
        load_scenario(write(tmp_path, ""))


def test_json_nan_literal_rejected(tmp_path: Path) -> None:
    text = json.dumps(base()).replace('"tension": 0.005', '"tension": NaN')
    with pytest.raises(ScenarioError, match=r"^towline.tension: must be finite, got nan$"):
        load_scenario(write(tmp_path, text))


def test_json_overflow_rejected(tmp_path: Path) -> None:
    text = json.dumps(base()).replace('"length": 1.2', '"length": 1e400')
    with pytest.raises(ScenarioError, match=r"^towline.length: must be finite, got inf$"):
        load_scenario(write(tmp_path, text))


def test_duplicate_key(tmp_path: Path) -> None:
    text = json.dumps(base()).replace('"length": 1.2', '"length": 1.2, "length": 2.0')
    with pytest.raises(ScenarioError, match=r"^towline.length: given more than once$"):
        load_scenario(write(tmp_path, text))


# --------------------------------------------------------------------------- through the command line


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert lines[0].startswith("error: ")
    return lines[0]


@pytest.mark.parametrize(
    ("path", "value", "expected"),
    [
        ("towline.length", 0, "error: towline.length: must be > 0, got 0"),
        ("towlin", 1, "error: towlin: unknown key; did you mean 'towline'?"),
        ("ships.leading", "Slice", "error: ships.leading: unknown ship 'Slice'"),
        ("initial", {"y2": 2.0}, "error: initial: the towline starts at or past 90 degrees"),
        ("simulation.output_interval", 0.015, "error: simulation.output_interval: 0.015 is not a whole number"),
    ],
)
def test_cli_bad_scenario_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], path: str, value: Any, expected: str
) -> None:
    p = write(tmp_path, json.dumps(set_path(base(), path, value)))
    code, out, err = run_cli(capsys, str(p), "--out", str(tmp_path / "out"))
    assert code == 2
    assert one_error_line(err).startswith(expected)
    assert out == ""
    assert not (tmp_path / "out").exists()  # nothing ran, nothing written


def test_cli_missing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_cli(capsys, str(tmp_path / "nope.json"))
    assert code == 2
    assert one_error_line(err) == f"error: {tmp_path / 'nope.json'}: no such file"


def test_cli_not_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_cli(capsys, str(write(tmp_path, "{oops")))
    assert code == 2
    assert "not valid JSON" in one_error_line(err) and "line 1, column 2" in err


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["--step-size", "0"], "error: simulation.step_size (--step-size): must be > 0, got 0"),
        (["--step-size", "0.03"], "error: simulation.output_interval: 0.1 is not a whole number of steps of 0.03"),
        (["--stop-time", "-5"], "error: simulation.stop_time (--stop-time): must be >= 0, got -5"),
        (["--stop-time", "nan"], "error: simulation.stop_time (--stop-time): must be finite, got nan"),
        (["--master", "gauss_seidel"], "error: simulation.master (--master): unknown master 'gauss_seidel'"),
        (["--stop-time", "abc"], "error: argument --stop-time: invalid float value: 'abc'"),
        (["--bogus"], "error: unrecognized arguments: --bogus"),
        (["--fmu-dir", "/nonexistent/fmus"], "error: --fmu-dir: no such directory: /nonexistent/fmus"),
    ],
)
def test_cli_bad_options_exit_2(capsys: pytest.CaptureFixture[str], argv: list[str], expected: str) -> None:
    code, out, err = run_cli(capsys, str(SCENARIOS / "stable.json"), *argv)
    assert code == 2
    assert one_error_line(err).startswith(expected), err
    assert out == ""


def test_cli_no_arguments(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run_cli(capsys)
    assert code == 2
    assert "SCENARIO" in one_error_line(err)


def test_all_masters_known() -> None:
    assert MASTERS == ("second-order", "gauss-seidel", "jacobi", "predictor-corrector")


def test_simulation_defaults() -> None:
    """A scenario without step size or stop time (or without a simulation block) gets the defaults:
    step 0.01, stop 200 rounded to whole output intervals."""
    d = minimal()
    del d["simulation"]
    s = parse_scenario(d)
    assert (s.simulation.step_size, s.simulation.stop_time, s.simulation.output_interval) == (0.01, 200.0, 0.01)
    s = parse_scenario(set_path(minimal(), "simulation", {"step_size": 0.3}))
    assert s.simulation.step_size == 0.3 and s.simulation.n_steps == 667
    s = parse_scenario(set_path(minimal(), "simulation", {"stop_time": 5}))
    assert s.simulation.step_size == 0.01 and s.simulation.n_steps == 500

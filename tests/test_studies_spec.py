"""Study specs: every bad spec is one ``error: <field>: <reason>`` line and exit 2, before anything runs."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from towfmu.cli import region, sweep
from towfmu.errors import ScenarioError
from towfmu.studies.parameters import parameter
from towfmu.studies.spec import RegionSpec, SweepSpec, load_spec, parse_spec

REPO = Path(__file__).resolve().parents[1]
STUDIES = REPO / "scenarios" / "studies"


def sweep_spec() -> dict[str, Any]:
    return {
        "study": "sweep",
        "name": "t",
        "fixed": {"tension": 0.01, "tc": 2.0},
        "vary": {"parameter": "length", "start": 0.1, "stop": 2.0, "step": 0.1},
    }


def region_spec() -> dict[str, Any]:
    return {
        "study": "region",
        "name": "r",
        "x": {"parameter": "length", "values": [0.5, 1.0]},
        "y": {"parameter": "tc", "start": 0.1, "stop": 2.0, "step": 0.1},
        "family": {"tension": [0.005, 0.01]},
    }


def _set(d: dict, path: str, value: Any) -> dict:
    d = copy.deepcopy(d)
    keys = path.split(".")
    if keys[0] in ("fixed", "series", "family") and len(keys) > 2:  # a dotted parameter name
        keys = [keys[0], ".".join(keys[1:])]
    cur = d
    for k in keys[:-1]:
        cur = cur.setdefault(k, {})
    if value is _DELETE:
        del cur[keys[-1]]
    else:
        cur[keys[-1]] = value
    return d


_DELETE = object()

SWEEP_CASES = [
    ("seris", {"tension": [0.01]}, "seris", "did you mean 'series'"),
    ("vary.parameter", "lenght", "vary.parameter", "did you mean 'length'"),
    ("vary.parameter", "Yv", "vary.parameter", "say which ship"),
    ("vary.parameter", "trailing.Ydelta", "vary.parameter", "no rudder"),
    ("vary.parameter", "leading.Yz", "vary.parameter", "unknown coefficient"),
    ("vary.parameter", "ship.Yv", "vary.parameter", "unknown ship"),
    ("vary.parameter", 3, "vary.parameter", "expected a parameter name"),
    ("vary.stepp", 0.1, "vary.stepp", "did you mean 'step'"),
    ("vary.step", 0.0, "vary.step", "must be > 0"),
    ("vary.step", "0.1", "vary.step", "expected a number, got a string"),
    ("vary.stop", 0.05, "vary.stop", "must be >= start"),
    ("vary.step", 1e-9, "vary.step", "at most"),
    ("vary", {"parameter": "length", "values": []}, "vary.values", "empty"),
    ("vary", {"parameter": "length", "values": [0.1, 0.3, 0.2]}, "vary.values[2]", "strictly increasing"),
    ("vary", {"parameter": "length", "values": [0.1], "step": 0.1}, "vary.step", "not both"),
    ("vary", {"parameter": "length"}, "vary", "missing values"),
    ("vary", {"parameter": "xp2", "values": [0.5, 1.5]}, "vary.values", "xp2 must be <= 1"),
    ("vary", {"parameter": "length", "start": -1.0, "stop": 1.0, "step": 0.5}, "vary", "length must be > 0"),
    ("vary", _DELETE, "vary", "missing"),
    ("fixed.tension", "0.01", "fixed.tension", "expected a number, got a string"),
    ("fixed.tension", True, "fixed.tension", "got a boolean"),
    ("fixed.tension", -0.01, "fixed.tension", "tension must be > 0"),
    ("fixed.length", 1.0, "vary", "length is already given in fixed.length"),
    ("fixed.T", 0.02, "fixed.T", "given twice"),
    ("fixed", [1], "fixed", "expected an object"),
    ("fixed.tension", _DELETE, "fixed.tension", "missing"),
    ("series.tension", [], "series.tension", "empty"),
    ("series.tension", [0.01, 0.01], "series.tension", "distinct"),
    ("series.tc", [1.0], "series.tc", "tc is already given in fixed.tc"),
    ("method", "fmu", "method", "unknown method"),
    ("extraction", "logm", "extraction", "unknown extraction"),
    ("name", "a b", "name", "letters, digits"),
    ("study", "map", "study", "'sweep' or 'region'"),
    ("base", "no_such.json", "base", "no such file"),
    ("base", {"towline": {"length": -1.0}}, "base.towline.length", "must be > 0"),
    ("base", {"towline": {"tension": 0.002}}, "vary", None),  # fixed.tension wins: a valid variant
    ("base", {"towline": {"attachment_trailing": 2.0}}, "base.towline.attachment_trailing", "must be in"),
    ("base", {"ships": {"leading": "Kaimalino"}}, "base.ships.leading", "no rudder"),
    ("base", {"controler": {}}, "base.controler", "did you mean 'controller'"),
    ("base", 3, "base", "expected an object"),
    (
        "fixed",
        {"tension": 0.01, "tc": 2.0, "leading.Ydelta": 0.0, "leading.Ndelta": 0.0},
        "base.ships.leading",
        "pole placement failed",
    ),
    ("fixed.trailing.m", 0.0, "fixed.trailing.m", "must be > 0"),
]


@pytest.mark.parametrize(("path", "value", "field", "reason"), SWEEP_CASES)
def test_bad_sweep_specs_exit_2_with_one_line(tmp_path, capsys, path, value, field, reason):
    data = _set(sweep_spec(), path, value)
    spec_file = tmp_path / "spec.json"
    spec_file.write_text(json.dumps(data))
    out = tmp_path / "out"
    code = sweep.main([str(spec_file), "--out", str(out), "--workers", "1", "--quiet"])
    err = capsys.readouterr().err
    if reason is None:  # a valid variant
        assert code == 0, err
        return
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"error: {field}: "), lines[0]
    assert reason in lines[0], lines[0]
    assert not out.exists()  # nothing ran


REGION_CASES = [
    ("y", {"parameter": "tc", "values": [1.0]}, "y", "at least 2 values"),
    ("x", _DELETE, "x", "missing"),
    ("root", "bisect", "root", "unknown root"),
    ("solver", "newton", "solver", "unknown solver"),
    ("classical", "yes", "classical", "expected true or false"),
    ("family", {}, "family", "empty"),
    ("family.length", [1.0], "family.length", "length is already given in x"),
    ("y", {"parameter": "length", "values": [1.0, 2.0]}, "y", "length is already given in x"),
    ("vary", {"parameter": "tc", "values": [1.0]}, "vary", "unknown key"),
    ("study", "sweep", "study", "towfmu sweep"),
    ("fixed", {"leading.Yvdot": 0.018078, "leading.Yrdot": 0.0}, "base.ships.leading", "singular"),
]


@pytest.mark.parametrize(("path", "value", "field", "reason"), REGION_CASES)
def test_bad_region_specs_exit_2_with_one_line(tmp_path, capsys, path, value, field, reason):
    data = _set(region_spec(), path, value)
    spec_file = tmp_path / "spec.json"
    spec_file.write_text(json.dumps(data))
    code = region.main([str(spec_file), "--out", str(tmp_path / "out"), "--workers", "1", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {field}: ") and reason in lines[0], err


@pytest.mark.parametrize(
    ("argv", "field", "reason"),
    [
        (["--tension", "0.01"], "--length", "missing"),
        (["--length", "0.1:2.0:0.1"], "--tension", "missing"),
        (["--tension", "-0.01", "--length", "1"], "--tension", "tension must be > 0"),
        (["--tension", "0.01", "--length", "1:0.5:0.1"], "--length", "stop must be >= start"),
        (["--tension", "0.01", "--length", "1", "--tc-range", "2.0"], "--tc-range", "expected A:B"),
        (["--tension", "0.01", "--length", "1", "--tc-range", "1:2:0"], "--tc-range", "step must be > 0"),
        (["--tension", "x", "--length", "1"], "--tension", "not a number"),
        (["--tension", "0.01", "--length", "1", "--xp2", "1.5"], "--xp2", "must be <= 1"),
        (["--tension", "0.01", "--length", "1", "--base", "nope.json"], "--base", "no such file"),
        ([str(STUDIES / "appendix_l.json"), "--tension", "0.01"], "--tension", "not both"),
        ([str(STUDIES / "appendix_i.json")], "study", "towfmu sweep"),
        (["--tension", "0.01", "--length", "1", "--workers", "0"], "argument --workers", "must be >= 1"),
        (["--tension", "0.01", "--length", "1", "--method", "fmi"], "argument --method", "invalid choice"),
    ],
)
def test_bad_region_command_lines_exit_2(tmp_path, capsys, argv, field, reason):
    code = region.main([*argv, "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {field}: ") and reason in lines[0], err


def test_not_json_is_reported_with_its_position(tmp_path, capsys):
    f = tmp_path / "bad.json"
    f.write_text('{"study": "sweep",\n "vary": }')
    assert sweep.main([str(f), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {f}: not valid JSON") and "line 2" in err


def test_duplicate_keys_are_rejected(tmp_path, capsys):
    f = tmp_path / "dup.json"
    f.write_text('{"study": "sweep", "name": "a", "name": "b", "vary": {"parameter": "l", "values": [1]}}')
    assert sweep.main([str(f), "--quiet"]) == 2
    assert capsys.readouterr().err.startswith("error: name: given more than once")


@pytest.mark.parametrize("name", sorted(p.name for p in STUDIES.glob("*.json")))
def test_shipped_specs_are_valid(name):
    spec = load_spec(STUDIES / name)
    assert spec.name == Path(name).stem
    assert isinstance(spec, (SweepSpec, RegionSpec))


def test_the_shipped_specs_are_the_thesis_studies():
    i, j, k = (load_spec(STUDIES / f"appendix_{s}.json", kind="sweep") for s in "ijk")
    assert (i.vary.name, len(i.vary), i.base.towline.tension, i.base.controller.time_constant) == (
        "length",
        191,
        0.01,
        2.0,
    )
    assert (j.vary.name, j.vary.values[0], j.vary.values[-1], j.base.towline.length) == ("tension", 0.001, 0.01, 2.0)
    assert (k.vary.name, len(k.vary), k.base.towline.tension, k.base.towline.length) == ("tc", 191, 0.01, 2.0)
    fig14 = load_spec(STUDIES / "appendix_l.json", kind="region")
    assert fig14.family[0].name == "tension" and list(fig14.family[0].values) == [0.005, 0.0075, 0.01]
    assert len(fig14.x) == 191 and len(fig14.y) == 191 and fig14.y.values[1] == 0.11
    att = load_spec(STUDIES / "attachment_map.json", kind="region")
    assert (att.x.name, att.y.name) == ("xp1", "xp2")
    assert (att.base.towline.tension, att.base.towline.length, att.base.controller.time_constant) == (0.005, 1.2, 1.0)


def test_parameter_names_and_aliases():
    assert parameter("T").name == "tension" and parameter("L").name == "length" and parameter("TC").name == "tc"
    assert parameter("attachment_trailing").name == "xp2"
    assert parameter("leading.Ydel").name == "leading.Ydelta"
    assert parameter("trailing.Nrd").name == "trailing.Nrdot"
    with pytest.raises(ScenarioError, match="did you mean 'tension'"):
        parameter("tensoin")


def test_ranges_are_inclusive_and_clean():
    spec = parse_spec(sweep_spec())
    assert spec.vary.values[0] == 0.1 and spec.vary.values[-1] == 2.0 and len(spec.vary) == 20
    assert spec.vary.values[2] == 0.3  # not 0.30000000000000004
    spec = parse_spec(_set(sweep_spec(), "vary", {"parameter": "l", "start": 0.1, "stop": 1.0, "num": 4}))
    np.testing.assert_allclose(spec.vary.values, [0.1, 0.4, 0.7, 1.0])


def test_base_scenario_file_and_embedded_base(tmp_path):
    data = _set(sweep_spec(), "base", "../stable.json")
    data["fixed"] = {"tc": 2.0}
    f = STUDIES / "_tmp_never_written.json"
    spec = parse_spec(data, origin=str(f), base_dir=STUDIES)
    assert spec.base.towline.tension == 0.005 and spec.base.controller.time_constant == 2.0
    emb = parse_spec({**sweep_spec(), "base": {"ships": {"trailing": {"base": "Kaimalino", "Nr": -0.02}}}})
    assert emb.base.trailing.Nr == -0.02 and emb.base.leading.name == "SLICE"


def test_python_m_wrappers(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(_set(sweep_spec(), "vary.parameter", "lenght")))
    p = subprocess.run(
        [sys.executable, "-m", "towfmu", "sweep", str(bad)], capture_output=True, text=True, cwd=tmp_path
    )
    assert p.returncode == 2 and p.stderr.startswith("error: vary.parameter: unknown parameter 'lenght'")
    p = subprocess.run([sys.executable, "-m", "towfmu", "region", "--help"], capture_output=True, text=True)
    assert p.returncode == 0 and "--tc-range" in p.stdout


def test_base_may_be_a_bundled_scenario_name(tmp_path):
    """``"base": "tug_barge"`` is the bundled SI scenario (its units then admit "80 kN" in the spec);
    a file of that name beside the spec would win; an unknown name is one error naming base."""
    data = _set(sweep_spec(), "base", "tug_barge")
    data["fixed"] = {"tc": "10 s"}
    data["vary"] = {"parameter": "tension", "values": ["80 kN", "120 kN"]}
    spec = parse_spec(data, origin=str(tmp_path / "s.json"), base_dir=tmp_path)
    assert spec.base.is_si and spec.base.towline.length * spec.base.scale.length == pytest.approx(150.0)
    with pytest.raises(ScenarioError, match=r"^base: .*bundled"):
        parse_spec(_set(sweep_spec(), "base", "no_such_tow"), origin=str(tmp_path / "s.json"), base_dir=tmp_path)

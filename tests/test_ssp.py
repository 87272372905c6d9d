"""towfmu.ssp: scenario -> SystemDescription -> .ssp -> SystemDescription, and runs from the .ssp."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from towfmu.master import simulate
from towfmu.scenario import load_scenario
from towfmu.ssp import (
    PARAMETER_SET,
    SSD_NAME,
    SspError,
    read_ssp,
    read_ssp_experiment,
    scenario_ssp_bytes,
    write_scenario_packages,
    write_ssp,
)
from towfmu.system import towing_chain, towing_pair

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = sorted((ROOT / "scenarios").glob("*.json"))


@pytest.mark.parametrize("scenario_file", BUNDLED, ids=lambda p: p.stem)
def test_round_trip_gives_an_equal_system(scenario_file, fmu_dir, tmp_path):
    scenario = load_scenario(scenario_file)
    system = towing_chain(scenario)
    path = write_ssp(
        system,
        tmp_path / "pair.ssp",
        fmu_dir,
        stop_time=scenario.simulation.stop_time,
        step_size=scenario.simulation.step_size,
    )
    back, back_fmus = read_ssp(path, tmp_path / "unpacked")
    assert back == system
    assert back_fmus == (tmp_path / "unpacked" / "resources").resolve()
    for comp in system.components.values():  # the very FMUs that were built
        assert (back_fmus / f"{comp.fmu}.fmu").read_bytes() == (fmu_dir / f"{comp.fmu}.fmu").read_bytes()
    assert read_ssp_experiment(path) == {
        "startTime": 0.0,
        "stopTime": scenario.simulation.stop_time,
        "stepSize": scenario.simulation.step_size,
    }


def test_run_from_the_ssp_equals_the_run_from_the_scenario_bit_for_bit(fmu_dir, tmp_path):
    scenario = load_scenario(ROOT / "scenarios" / "unstable.json")
    system = towing_pair(scenario)
    (tmp_path / "unstable.ssp").write_bytes(scenario_ssp_bytes(scenario, fmu_dir))
    from_ssp, ssp_fmus = read_ssp(tmp_path / "unstable.ssp")
    for algorithm in (scenario.simulation.master, "gauss-seidel"):
        a = simulate(system, 20.0, scenario.simulation.step_size, algorithm, fmu_dir=fmu_dir)
        b = simulate(from_ssp, 20.0, scenario.simulation.step_size, algorithm, fmu_dir=ssp_fmus)
        assert a.completed and b.completed
        assert np.array_equal(a.time, b.time)
        assert a.signals.keys() == b.signals.keys()
        for name in a.signals:
            assert np.array_equal(a.signals[name], b.signals[name]), (algorithm, name)


def test_parameters_read_back_exactly(fmu_dir, tmp_path):
    system = towing_pair(load_scenario(ROOT / "scenarios" / "stable.json"))
    odd = system.with_parameters(
        {"towline": {"length": 0.1 + 0.2, "tension_parameter": 1e-300}, "leading": {"y_start": -1.0 / 3.0}}
    )
    back, _ = read_ssp(write_ssp(odd, tmp_path / "odd.ssp", fmu_dir))
    assert back == odd
    assert back.components["towline"].parameters["length"] == 0.1 + 0.2


def test_package_layout_and_determinism(fmu_dir, tmp_path):
    scenario = load_scenario(ROOT / "scenarios" / "unstable.json")
    data = scenario_ssp_bytes(scenario, fmu_dir)
    assert data == scenario_ssp_bytes(scenario, fmu_dir)  # same bytes every time
    (tmp_path / "u.ssp").write_bytes(data)
    with zipfile.ZipFile(tmp_path / "u.ssp") as z:
        names = z.namelist()
        ssd = z.read(SSD_NAME).decode()
        ssv = z.read("resources/towline.ssv").decode()
    assert names[0] == SSD_NAME
    assert {f"resources/{n}.fmu" for n in ("LeadingHull", "TrailingHull", "Towline", "Controller")} <= set(names)
    assert {f"resources/{n}.ssv" for n in ("leading", "trailing", "towline", "controller")} <= set(names)
    assert f'name="{PARAMETER_SET}"' in ssv and 'unit="m"' in ssv
    assert '<ssc:Unit name="m">' in ssv and '<ssc:BaseUnit m="1" />' in ssv
    # literal prefixes: libcosim and ecos look the elements up by them
    for tag in (
        "<ssd:SystemStructureDescription",
        "<ssd:Component",
        "<ssd:Connector",
        "<ssc:Real",
        "<ssd:Connection ",
        "<ssd:DefaultExperiment",
        "<osp:FixedStepAlgorithm",
    ):
        assert tag in ssd
    assert ssd.count("<ssd:Connection ") == len(towing_pair(scenario).connections)


def test_ssd_and_ssv_are_valid_ssp_1_0(fmu_dir, tmp_path):
    etree = pytest.importorskip("lxml.etree")
    from fmpy.ssp.ssd import validate_tree  # fmpy ships the SSP 1.0 schemas

    scenario = load_scenario(ROOT / "scenarios" / "unstable.json")
    (tmp_path / "u.ssp").write_bytes(scenario_ssp_bytes(scenario, fmu_dir))
    with zipfile.ZipFile(tmp_path / "u.ssp") as z:
        z.extractall(tmp_path / "x")
    validate_tree(etree.parse(str(tmp_path / "x" / SSD_NAME)).getroot(), "SystemStructureDescription.xsd")
    for ssv in (tmp_path / "x" / "resources").glob("*.ssv"):
        validate_tree(etree.parse(str(ssv)).getroot(), "SystemStructureParameterValues.xsd")


def test_an_ssd_from_another_tool_records_every_output(fmu_dir, tmp_path):
    system = towing_pair(load_scenario(ROOT / "scenarios" / "stable.json"))
    path = write_ssp(replace(system, signals={}, guards=()), tmp_path / "bare.ssp", fmu_dir)
    bare, _ = read_ssp(path)
    assert bare.guards == ()
    assert bare.signals == {}  # written by towfmu: the annotation says "no signals"
    # strip the towfmu annotation, as a package from another tool would be
    with zipfile.ZipFile(write_ssp(system, tmp_path / "full.ssp", fmu_dir)) as z:
        members = {n: z.read(n) for n in z.namelist()}
    ssd = members[SSD_NAME].decode()
    start, end = ssd.index("<ssd:Annotations>"), ssd.index("</ssd:Annotations>") + len("</ssd:Annotations>")
    members[SSD_NAME] = (ssd[:start] + ssd[end:]).encode()
    with zipfile.ZipFile(tmp_path / "foreign.ssp", "w") as z:
        for n, data in members.items():
            z.writestr(n, data)
    foreign, _ = read_ssp(tmp_path / "foreign.ssp")
    assert foreign.components == system.components and foreign.connections == system.connections
    assert foreign.guards == ()
    assert foreign.signals["towline.gamma"] == ("towline", "gamma")
    assert set(system.signals.values()) <= set(foreign.signals.values())


def test_errors_name_the_problem(fmu_dir, tmp_path):
    system = towing_pair(load_scenario(ROOT / "scenarios" / "stable.json"))
    with pytest.raises(SspError, match="FMU not found"):
        write_ssp(system, tmp_path / "x.ssp", tmp_path / "no_fmus")
    bad = system.with_parameters({"towline": {"no_such_parameter": 1.0}})
    with pytest.raises(SspError, match="no variable 'no_such_parameter'"):
        write_ssp(bad, tmp_path / "x.ssp", fmu_dir)
    (tmp_path / "junk.ssp").write_text("not a zip")
    with pytest.raises(SspError, match="not an SSP archive"):
        read_ssp(tmp_path / "junk.ssp")
    with zipfile.ZipFile(tmp_path / "empty.ssp", "w") as z:
        z.writestr("readme.txt", "nothing")
    with pytest.raises(SspError, match=f"no {SSD_NAME}"):
        read_ssp(tmp_path / "empty.ssp")


def test_scenario_packages_are_skipped_when_up_to_date(fmu_dir, tmp_path):
    first = write_scenario_packages(BUNDLED, tmp_path, fmu_dir)
    assert [p.written for p in first] == [True] * len(BUNDLED)
    assert sorted(p.path.name for p in first) == sorted(f"{load_scenario(f).name}.ssp" for f in BUNDLED)
    second = write_scenario_packages(BUNDLED, tmp_path, fmu_dir)
    assert [p.written for p in second] == [False] * len(BUNDLED)


def test_build_fmus_writes_the_bundled_packages(tmp_path):
    cmd = [sys.executable, str(ROOT / "build_fmus.py"), "--out", str(tmp_path)]
    first = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    assert first.count(".ssp ") >= len(BUNDLED) and (tmp_path / "unstable.ssp").exists()
    second = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    assert second.count("(unchanged)") == len(BUNDLED)
    assert read_ssp(tmp_path / "unstable.ssp")[0] == towing_pair(load_scenario(ROOT / "scenarios" / "unstable.json"))


def test_export_ssp_command_line(fmu_dir, tmp_path):
    out = tmp_path / "sub" / "u.ssp"
    scenario = ROOT / "scenarios" / "unstable.json"
    cmd = [sys.executable, "-m", "towfmu", "export-ssp", str(scenario), "--out", str(out), "--fmu-dir", str(fmu_dir)]
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert f"wrote {out}" in done.stdout and "stop time 200" in done.stdout
    assert out.read_bytes() == scenario_ssp_bytes(load_scenario(scenario), fmu_dir)
    missing = subprocess.run(
        [sys.executable, "-m", "towfmu", "export-ssp", str(tmp_path / "nope.json")], capture_output=True, text=True
    )
    assert missing.returncode == 2 and missing.stderr.startswith("error: ")  # bad input, as for run

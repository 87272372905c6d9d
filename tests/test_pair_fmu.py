"""The whole tow as one FMU (towfmu.ssp.pair_fmu): an FMU Manipulation Toolbox container of the four FMUs.

Checked against towfmu's own master: fmpy.simulate_fmu on the pair FMU gives
towfmu's Jacobi(initial_propagation=True) samples bit for bit (the container
steps all FMUs on the outputs read after the previous step), from rest and from
a turned start, and with its parameters set at the container level (initial
offsets, length, tension, attachments, gains) as the same changes to the system
give; Jacobi without the initial propagation and the default second-order master
do not agree, so the comparison can fail. The FMU carries units, licences,
author, documentation; it logs no error at instantiation and refuses a step that
is not a whole number of its internal steps.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from raw_host import ERROR, OK, RawFmu, Unzipped

from towfmu.master import Jacobi, simulate
from towfmu.scenario import load_scenario
from towfmu.ssp.pair_fmu import PAIR_PARAMETERS, container_description, pair_outputs, pair_parameters, write_pair_fmu
from towfmu.system import PAIR_CONNECTIONS, towing_pair

ROOT = Path(__file__).resolve().parents[1]
STOP, STEP = 20.0, 0.01
REQUIRED = ("y1", "y2", "psi1", "psi2", "v1", "r1", "delta", "gamma")

toolbox = pytest.importorskip(
    "fmu_manipulation_toolbox", reason="fmu-manipulation-toolbox is not installed (pip install -e .[interop])"
)


def _system(psi1: float = 0.0):
    scenario = load_scenario(ROOT / "scenarios" / "unstable.json")
    if psi1:
        scenario = scenario.with_changes(initial={"psi1": psi1})
    return towing_pair(scenario)


@pytest.fixture(scope="module")
def pairs(fmu_dir, tmp_path_factory):
    out = tmp_path_factory.mktemp("pair")
    return {
        psi1: write_pair_fmu(_system(psi1), STEP, out / f"case{i}_pair.fmu", fmu_dir)
        for i, psi1 in enumerate((0.0, 0.01))
    }


def test_the_description_sets_every_parameter_and_wires_the_13_connections():
    system = _system()
    desc = container_description(system, STEP, "x_pair.fmu")
    assert len(desc["link"]) == len(PAIR_CONNECTIONS) == 13
    starts = {(f, p): v for f, p, v in desc["start"]}
    for comp in system.components.values():
        for name, value in comp.parameters.items():
            assert float(starts[(f"{comp.fmu}.fmu", name)]) == value  # repr: read back bit for bit
    # the feedthrough FMUs' inputs start where an initial exchange would put them
    assert float(starts[("Towline.fmu", "y1")]) == system.components["leading"].parameters["y_start"]
    assert float(starts[("Controller.fmu", "psi1")]) == system.components["leading"].parameters["psi_start"]
    # the parameters at the container level: one name per quantity, fanned out where two FMUs hold it
    fanned = {}
    for name, fmu, port in desc["input"]:
        fanned.setdefault(name, []).append((fmu, port))
    assert set(fanned) == set(PAIR_PARAMETERS)
    assert fanned["attachment1"] == [("LeadingHull.fmu", "attachment"), ("Towline.fmu", "xp1")]
    assert fanned["tension"] == [("Towline.fmu", "tension_parameter")]
    exposed = [name for _, _, name in desc["output"]]
    assert set(REQUIRED) <= set(exposed) and list(pair_outputs(system)) == exposed
    assert not any(desc[k] for k in ("auto_link", "auto_input", "auto_output", "auto_parameter", "mt"))


def test_the_pair_fmu_holds_the_description_and_the_four_fmus(pairs):
    with zipfile.ZipFile(pairs[0.0]) as z:
        names = z.namelist()
        md = z.read("modelDescription.xml").decode()
    assert "binaries/linux64/case0_pair.so" in names
    assert sum(n.endswith("/modelDescription.xml") for n in names) == 4  # the embedded FMUs
    for signal in REQUIRED:
        assert f'name="{signal}"' in md
    assert 'causality="input"' not in md
    root = ET.fromstring(md)
    assert root.get("author") == "towfmu developers" and "MIT" in root.get("license")
    assert root.get("generationTool").startswith("towfmu ")
    assert root.find("CoSimulation").get("canHandleVariableCommunicationStepSize") == "false"
    assert root.find("DefaultExperiment").get("stepSize") == str(STEP)
    variables = {v.get("name"): v for v in root.find("ModelVariables")}
    units = {u.get("name") for u in root.find("UnitDefinitions")}
    for name in [*REQUIRED, *PAIR_PARAMETERS]:
        assert variables[name].find("Real").get("unit") in units, name
    assert variables["y1"].find("Real").get("unit") == "m" and variables["psi1"].find("Real").get("unit") == "rad"
    params = pair_parameters(_system())
    for name, ports in params.items():
        v = variables[name]
        assert v.get("causality") == "parameter", name
        inst, var = ports[0]
        assert float(v.find("Real").get("start")) == _system().components[inst].parameters[var], name
    assert {
        "documentation/index.html",
        "documentation/licenses/towfmu-LICENSE.txt",
        "documentation/licenses/pythonfmu-LICENSE.txt",
        "documentation/licenses/fmu-manipulation-toolbox-LICENSE.txt",
        "binaries/linux64/case0_pair_container.so",
    } <= set(names)


@pytest.mark.parametrize("psi1", [0.0, 0.01], ids=["unstable", "turned"])
def test_fmpy_on_the_pair_fmu_is_towfmus_jacobi_bit_for_bit(pairs, fmu_dir, psi1):
    import fmpy

    system = _system(psi1)
    names = list(pair_outputs(system))
    result = fmpy.simulate_fmu(
        str(pairs[psi1]), start_time=0.0, stop_time=STOP, step_size=STEP, output_interval=STEP, output=names
    )
    assert len(result) == int(round(STOP / STEP)) + 1
    ours = simulate(system, STOP, STEP, Jacobi(initial_propagation=True), 1, fmu_dir=fmu_dir)
    np.testing.assert_allclose(result["time"], ours.time, rtol=0, atol=1e-9)
    for name in system.signals:
        np.testing.assert_array_equal(result[name], ours.signals[name], err_msg=name)
    # the guard variable is there too, and the run moved
    assert np.max(np.abs(result["towline.sin_gamma"])) > 1e-3
    # the comparison can fail: the other masters give other numbers
    for other in (Jacobi(initial_propagation=False), "second-order"):
        them = simulate(system, STOP, STEP, other, 1, fmu_dir=fmu_dir)
        assert max(np.max(np.abs(result[n] - them.signals[n])) for n in system.signals) > 1e-9


def test_export_pair_command_line(fmu_dir, tmp_path):
    out = tmp_path / "stable_pair.fmu"
    scenario = ROOT / "scenarios" / "stable.json"
    cmd = [sys.executable, "-m", "towfmu", "export-pair", str(scenario), "--out", str(out), "--fmu-dir", str(fmu_dir)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f"wrote {out}") and "outputs y1, y2, psi1, psi2" in done.stdout
    with zipfile.ZipFile(out) as z:
        description = [n for n in z.namelist() if n.endswith(".json")]
        assert description, z.namelist()
        assert json.loads(z.read(description[0]))["step_size"] == 0.01
    for bad, message in (
        ([str(tmp_path / "nope.json")], "no such file"),
        ([str(scenario), "--out", str(tmp_path / "x.zip")], "--out:"),
        ([str(scenario), "--step-size", "0"], "--step-size: must be > 0"),
    ):
        done = subprocess.run([sys.executable, "-m", "towfmu", "export-pair", *bad], capture_output=True, text=True)
        assert done.returncode == 2 and done.stderr.count("\n") == 1 and message in done.stderr, done.stderr


def _changed(system, values):
    """system with the container parameters `values` applied to the FMUs' parameters they set."""
    components = dict(system.components)
    for name, value in values.items():
        for inst, var in pair_parameters(system)[name]:
            c = components[inst]
            components[inst] = dataclasses.replace(c, parameters={**c.parameters, var: value})
    return dataclasses.replace(system, components=components)


@pytest.mark.parametrize(
    "values",
    [
        {"y1_start": 0.05, "psi1_start": 0.01, "r2_start": -0.002},
        {"length": 1.5, "tension": 0.007, "attachment1": 0.45, "k_psi": 0.5, "k_r": 2.0},
    ],
    ids=["initial offsets", "towline and gains"],
)
def test_parameters_set_at_the_container_level_are_the_systems(pairs, fmu_dir, values):
    import fmpy

    system = _changed(_system(), values)
    names = list(pair_outputs(system))
    result = fmpy.simulate_fmu(
        str(pairs[0.0]), stop_time=5.0, step_size=STEP, output_interval=STEP, output=names, start_values=values
    )
    ours = simulate(system, 5.0, STEP, Jacobi(initial_propagation=True), 1, fmu_dir=fmu_dir)
    for name in system.signals:
        np.testing.assert_array_equal(result[name], ours.signals[name], err_msg=name)
    unchanged = simulate(_system(), 5.0, STEP, Jacobi(initial_propagation=True), 1, fmu_dir=fmu_dir)
    assert max(np.max(np.abs(result[n] - unchanged.signals[n])) for n in system.signals) > 1e-6  # they mattered


def _instance(path):
    return RawFmu(Unzipped(path), "pair", logging_on=True)


def test_no_error_is_logged_at_instantiation_and_odd_steps_are_refused(pairs):
    fmu = _instance(pairs[0.0])
    assert fmu.initialize() == OK
    assert fmu.messages and all(status == OK for status, _, _ in fmu.messages), fmu.messages
    assert any("Solver configure" in text for _, _, text in fmu.messages)  # the runtime's note, as information
    assert fmu.step(0.0, 2 * STEP) == OK  # two internal steps
    status, (y_two,) = fmu.get_real(["y1"])
    assert fmu.step(2 * STEP, 1.5 * STEP) == ERROR
    assert fmu.last[0] == ERROR and "is not a whole number of this FMU's internal steps of 0.01 s" in fmu.last[2]
    fmu.free()
    # two internal steps in one doStep are two doSteps of one
    one = _instance(pairs[0.0])
    assert one.initialize() == OK and one.step(0.0, STEP) == OK and one.step(STEP, STEP) == OK
    assert one.get_real(["y1"]) == (OK, [y_two])
    one.free()

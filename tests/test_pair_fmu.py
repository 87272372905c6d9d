"""The whole tow as one FMU (towfmu.ssp.pair_fmu): the FMUs in towfmu's own container runtime.

Checked against towfmu's own master: fmpy.simulate_fmu on the pair FMU gives
towfmu's Jacobi(initial_propagation=True) samples bit for bit (the container
steps all FMUs on the outputs read after the previous step), from rest and from
a turned start, with its parameters set at the container level (initial
offsets, length, tension, attachments, gains) as the same changes to the system
give, and for a system of five instances (two of one FMU); Jacobi without the
initial propagation and the default second-order master do not agree, so the
comparison can fail. A communication step that is not a whole number of
internal steps is whole steps and the remainder (the same as stepping them one
by one, and close to the master on a fine grid); a step at another time is
refused. The FMU carries units, licences, author, documentation; it logs no
error at instantiation, instantiates to NULL with one line when an FMU inside
fails, and resets, terminates and frees cleanly (no growth over cycles).
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest
from raw_host import DISCARD, ERROR, OK, RawFmu, Unzipped

from towfmu.master import Jacobi, simulate
from towfmu.scenario import load_scenario
from towfmu.ssp.pair_fmu import (
    DATA_MEMBER,
    PAIR_PARAMETERS,
    container_plan,
    pair_outputs,
    pair_parameters,
    write_pair_fmu,
)
from towfmu.system import PAIR_CONNECTIONS, Component, towing_pair

ROOT = Path(__file__).resolve().parents[1]
STOP, STEP = 20.0, 0.01
REQUIRED = ("y1", "y2", "psi1", "psi2", "v1", "r1", "delta", "gamma")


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


def _lines(plan, key):
    return [line.split()[1:] for line in plan.text.splitlines() if line.split()[0] == key]


def test_the_plan_sets_every_parameter_and_wires_the_13_connections(fmu_dir):
    from fmpy import read_model_description

    system = _system()
    plan = container_plan(system, STEP, fmu_dir)
    assert plan.text.startswith("towfmu-container 1\n") and plan.text.endswith("\nend\n")
    instances = list(system.components)
    vr = {
        inst: {v.name: v.valueReference for v in read_model_description(str(plan.folders[c.fmu])).modelVariables}
        for inst, c in system.components.items()
    }
    assert [line[1] for line in _lines(plan, "instance")] == instances
    starts = {(instances[int(i)], int(v)): float(x) for i, v, x in _lines(plan, "start")}
    for inst, comp in system.components.items():
        for name, value in comp.parameters.items():
            assert starts[(inst, vr[inst][name])] == value  # repr: read back bit for bit
    reads = {}
    for i, v in _lines(plan, "read"):
        reads.setdefault(instances[int(i)], []).append(int(v))
    links = {(instances[int(i)], int(v)): (instances[int(j)], reads[instances[int(j)]][int(k)])
             for i, v, j, k in _lines(plan, "link")}  # fmt: skip
    assert len(links) == len(PAIR_CONNECTIONS) == 13
    for c in PAIR_CONNECTIONS:
        (si, sv), (ti, tv) = c.source, c.target
        assert links[(ti, vr[ti][tv])] == (si, vr[si][sv])
    # the master's exchange plan: hulls dynamic, towline and controller feedthrough
    assert {instances[int(i)] for (i,) in _lines(plan, "dynamic")} == {"leading", "trailing"}
    assert {instances[int(i)] for (i,) in _lines(plan, "feedthrough")} == {"towline", "controller"}
    # the parameters at the container level: one name per quantity, fanned out where two FMUs hold it
    fanned = {}
    for cvr, value, n, *ports in _lines(plan, "parameter"):
        fanned[int(cvr)] = (
            float(value),
            [(instances[int(i)], int(v)) for i, v in zip(ports[::2], ports[1::2], strict=True)],
        )
        assert len(fanned[int(cvr)][1]) == int(n)
    names = [p[0] for p in plan.parameters]
    assert names == list(PAIR_PARAMETERS)
    assert fanned[names.index("attachment1")][1] == [
        ("leading", vr["leading"]["attachment"]),
        ("towline", vr["towline"]["xp1"]),
    ]
    tension = system.components["towline"].parameters["tension_parameter"]
    assert fanned[names.index("tension")] == (tension, [("towline", vr["towline"]["tension_parameter"])])
    exposed = [o[0] for o in plan.outputs]
    assert set(REQUIRED) <= set(exposed) and list(pair_outputs(system)) == exposed
    assert [int(line[0]) for line in _lines(plan, "output")] == list(range(len(names), len(names) + len(exposed)))


def test_the_pair_fmu_holds_the_runtime_the_plan_and_the_four_fmus(pairs):
    with zipfile.ZipFile(pairs[0.0]) as z:
        names = z.namelist()
        md = z.read("modelDescription.xml").decode()
        data = z.read(DATA_MEMBER).decode()
    assert "binaries/linux64/case0_pair.so" in names
    assert sum(n.endswith("/modelDescription.xml") for n in names) == 4  # the embedded FMUs, under resources/
    assert {"LeadingHull", "TrailingHull", "Towline", "Controller"} == {
        n.split("/")[1] for n in names if n.startswith("resources/") and n.count("/") > 1
    }
    for signal in REQUIRED:
        assert f'name="{signal}"' in md
    assert 'causality="input"' not in md
    root = ET.fromstring(md)
    assert root.get("guid") in data  # the runtime checks the GUID it is instantiated with
    assert root.get("author") == "towfmu developers" and "MIT" in root.get("license")
    assert root.get("generationTool").startswith("towfmu ")
    assert root.find("CoSimulation").get("canHandleVariableCommunicationStepSize") == "true"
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
    } <= set(names)
    assert not any("toolbox" in n or n.endswith("_container.so") for n in names)
    with zipfile.ZipFile(pairs[0.0]) as z:
        page = z.read("documentation/index.html").decode()
    assert "glibc 2.17 or later" in page and "toolbox" not in page and "bit for bit" in page
    for name in [*PAIR_PARAMETERS, *REQUIRED]:
        assert f"<td>{name}</td>" in page, name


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
        assert "\nstep 0.01\n" in z.read(DATA_MEMBER).decode()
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


def _instance(path, name="pair"):
    return RawFmu(Unzipped(path), name, logging_on=True)


def _outputs(fmu, names):
    status, values = fmu.get_real(names)
    assert status == OK
    return values


def test_no_error_is_logged_at_instantiation_and_any_step_is_whole_steps_and_the_remainder(pairs, fmu_dir):
    names = list(pair_outputs(_system()))
    fmu = _instance(pairs[0.0])
    assert fmu.initialize() == OK
    assert fmu.messages and all(status == OK for status, _, _ in fmu.messages), fmu.messages
    assert any("towfmu container: 4 instances of 4 FMUs" in text for _, _, text in fmu.messages)
    assert fmu.step(0.0, 2 * STEP) == OK  # two internal steps
    two = _outputs(fmu, names)
    assert fmu.step(2 * STEP, 1.5 * STEP) == OK  # one internal step and one of half
    odd = _outputs(fmu, names)
    assert odd != two  # not the outputs of the last internal point
    assert fmu.step(0.5, STEP) == ERROR  # not the FMU's time (3.5 STEP)
    assert fmu.last[0] == ERROR and "currentCommunicationPoint = 0.5 is not the FMU's time 0.035" in fmu.last[2]
    fmu.free()
    # the same as stepping internal step by internal step, the remainder last
    one = _instance(pairs[0.0])
    assert one.initialize() == OK and one.step(0.0, STEP) == OK and one.step(STEP, STEP) == OK
    assert _outputs(one, names) == two
    assert one.step(2 * STEP, STEP) == OK and one.step(3 * STEP, 1.5 * STEP - STEP) == OK  # the remainder, rounded
    assert _outputs(one, names) == odd
    one.free()


def test_off_grid_communication_points_are_right(pairs, fmu_dir):
    """Host steps of 0.025 s (two internal steps of 0.01 and a half): every sample is as close to the
    Jacobi master on a grid four times finer as the master with the internal step is (Jacobi's
    first-order error), and closer than the value at the last internal point before it (what a
    container that steps on its own grid only would return)."""
    system = _system(0.01)
    names = list(system.signals)
    fmu = _instance(pairs[0.01])
    h, n = 0.025, 40
    assert fmu.initialize() == OK
    got = [_outputs(fmu, names)]
    for k in range(n):
        assert fmu.step(k * h, h) == OK
        got.append(_outputs(fmu, names))
    fmu.free()
    fine = simulate(system, n * h, STEP / 4, Jacobi(initial_propagation=True), 1, fmu_dir=fmu_dir)
    coarse = simulate(system, n * h, STEP, Jacobi(initial_propagation=True), 1, fmu_dir=fmu_dir)
    got = np.array(got)
    stale = [int(np.floor(m * h / STEP + 1e-9)) for m in range(n + 1)]  # the last 0.01 point before t
    for j, name in enumerate(names):
        ref = fine.signals[name][::10]  # t = 0, 0.025, ...
        err = np.max(np.abs(got[:, j] - ref))
        err_stale = np.max(np.abs(coarse.signals[name][stale] - ref))
        err_master = np.max(np.abs(coarse.signals[name][::5] - fine.signals[name][::20]))  # at t = 0.05 k
        assert err < err_stale and err < 2 * err_master, (name, err, err_stale, err_master)


def test_five_instances_two_of_one_fmu_are_the_masters(fmu_dir, tmp_path):
    """Generic over the system: a fifth instance (a second LeadingHull, free, turned) beside the pair;
    one copy of the FMU inside serves both instances."""
    pair = _system()
    free = Component("LeadingHull", {**pair.components["leading"].parameters, "y_start": 0.2, "r_start": 0.01})
    system = dataclasses.replace(
        pair, components={**pair.components, "free": free}, signals={**pair.signals, "y_free": ("free", "y")}
    )
    path = write_pair_fmu(system, STEP, tmp_path / "five_pair.fmu", fmu_dir)
    with zipfile.ZipFile(path) as z:
        assert sum(n.endswith("/modelDescription.xml") for n in z.namelist()) == 4
    import fmpy

    names = list(pair_outputs(system))
    result = fmpy.simulate_fmu(str(path), stop_time=3.0, step_size=STEP, output_interval=STEP, output=names)
    ours = simulate(system, 3.0, STEP, Jacobi(initial_propagation=True), 1, fmu_dir=fmu_dir)
    for name in system.signals:
        np.testing.assert_array_equal(result[name], ours.signals[name], err_msg=name)
    assert abs(result["y_free"][-1] - 0.2) > 1e-3 and result["y_free"][-1] != result["y1"][-1]


def _instantiate_messages(directory: str, md) -> tuple:
    """(component or None, messages) of fmi2Instantiate on the unzipped FMU in directory."""
    from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

    messages = []
    log = fmi2CallbackLoggerTYPE(lambda env, inst, status, cat, msg: messages.append((status, msg.decode())))
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = log
    callbacks.allocateMemory = defaultCallbacks.allocateMemory
    callbacks.freeMemory = defaultCallbacks.freeMemory
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=directory, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="broken")  # fmt: skip
    try:
        fmu.instantiate(callbacks=callbacks, loggingOn=False)
    except Exception:  # noqa: BLE001 - fmpy raises on a NULL instance
        return None, messages
    fmu.freeInstance()
    return fmu.component, messages


@pytest.mark.parametrize("damage", ["no binary", "no slave module", "wrong GUID", "bad plan"])
def test_a_failing_fmu_inside_is_a_null_instance_and_one_line(pairs, tmp_path, damage):
    from fmpy import extract, read_model_description

    md = read_model_description(str(pairs[0.0]))
    directory = Path(extract(str(pairs[0.0]), unzipdir=str(tmp_path / "x")))
    resources = directory / "resources"
    if damage == "no binary":
        (resources / "Towline" / "binaries" / "linux64" / "Towline.so").unlink()
    elif damage == "no slave module":
        (resources / "Controller" / "resources" / "slavemodule.txt").unlink()
    elif damage == "wrong GUID":
        data = resources / "towfmu_container.txt"
        guid = read_model_description(str(resources / "TrailingHull")).guid
        data.write_text(data.read_text().replace(guid, "{00000000-0000-0000-0000-000000000000}"))
    else:
        data = resources / "towfmu_container.txt"
        data.write_text(data.read_text().replace("\nend\n", "\nlink 0 1 99 0\nend\n"))
    component, messages = _instantiate_messages(str(directory), md)
    assert component is None
    ours = [text for status, text in messages if text.startswith("fmi2Instantiate: towfmu container")]
    assert len(ours) == 1 and messages[-1][0] == ERROR, messages
    expected = {
        "no binary": "cannot load the component FMU Towline",
        "no slave module": "the component controller (Controller) failed to instantiate",
        "wrong GUID": "the component FMU TrailingHull inside is not the one this FMU was made with",
        "bad plan": "towfmu_container.txt: not understood at line",
    }[damage]
    assert expected in ours[0], ours
    assert ours[0].endswith("; no instance")


def test_reset_runs_again_bit_for_bit_and_cycles_do_not_grow(pairs):
    names = list(pair_outputs(_system()))
    fmu = _instance(pairs[0.0])

    def run():
        assert fmu.initialize() == OK
        for k in range(5):
            assert fmu.step(k * STEP, STEP) == OK
        return _outputs(fmu, names)

    first = run()
    assert fmu.set_real(["y1_start"], [0.3]) == ERROR  # fixed: after initialisation
    assert fmu.terminate() == OK and fmu.reset() == OK
    assert run() == first
    assert fmu.reset() == OK and fmu.set_real(["y1_start"], [0.3]) == OK
    assert run() != first
    fmu.terminate()
    fmu.free()
    if not os.path.exists("/proc/self/statm"):
        return

    def rss():
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")

    def cycle():
        fmu.fmu.instantiate(callbacks=fmu._callbacks)
        fmu.c = fmu.fmu.component
        assert fmu.initialize() == OK and fmu.step(0.0, STEP) == OK and fmu.terminate() == OK
        fmu.dll.fmi2FreeInstance(fmu.c)

    for _ in range(10):
        cycle()
    fmu.messages.clear()
    before = rss()
    for _ in range(100):
        cycle()
        fmu.messages.clear()
    assert rss() - before < 2_000_000  # 100 cycles of 4 instances inside


@pytest.fixture(scope="module")
def c_host(tmp_path_factory) -> Path:
    """tests/test_fmu_loader.py's C host: dlopen, instantiate, initialise, one step of 0.01, one output."""
    from test_fmu_loader import HOST_C

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler (cc, gcc or clang) on PATH")
    out = tmp_path_factory.mktemp("host")
    (out / "host.c").write_text(HOST_C)
    subprocess.run([cc, "-o", str(out / "host"), str(out / "host.c"), "-ldl"], check=True)
    return out / "host"


@pytest.mark.parametrize("env", ["empty", "wrong PYTHONHOME"])
def test_a_c_host_runs_the_whole_tow_fmu(pairs, c_host, tmp_path, env):
    """A host that is not Python, with an empty environment: the container and the Python FMUs
    inside load (each loader finds libpython); y1 after one step is fmpy's, to the bit. With
    PYTHONHOME wrong the FMUs inside refuse, and so does the container: NULL, one line of its own."""
    from fmpy import read_model_description

    path = pairs[0.01]
    with zipfile.ZipFile(path) as z:
        z.extractall(tmp_path / "fmu")
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    binary = tmp_path / "fmu" / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    uri = (tmp_path / "fmu" / "resources").as_uri()
    environment = {} if env == "empty" else {"PATH": "/usr/bin:/bin", "PYTHONHOME": str(tmp_path)}
    done = subprocess.run([str(c_host), str(binary), md.guid, uri, str(vr["y1"])], capture_output=True, text=True,
                          env=environment, timeout=60)  # fmt: skip
    if env == "empty":
        assert done.returncode == 0, done.stdout + done.stderr
        fmu = _instance(path)
        assert fmu.initialize() == OK and fmu.step(0.0, STEP) == OK
        (y1,) = _outputs(fmu, ["y1"])
        fmu.free()
        assert y1 != 0.0 and f"status 0 value {y1:.17g}" in done.stdout, done.stdout
    else:
        assert done.returncode == 4, done.stdout + done.stderr  # NULL: not a signal, not a Python fatal error
        assert "Fatal Python error" not in done.stdout + done.stderr
        ours = [line for line in done.stdout.splitlines() if "towfmu container" in line]
        assert len(ours) == 1 and ours[0].startswith("log 3 logStatusError: fmi2Instantiate:"), done.stdout
        assert "failed to instantiate" in ours[0] and "PYTHONHOME" in done.stdout


def test_a_step_an_fmu_inside_cannot_complete_is_the_containers_discard(pairs):
    """The towline past 90 degrees (the trailing ship two lengths sideways): the towline's
    fmi2Discard is the container's, the instance named; the outputs can still be read."""
    fmu = _instance(pairs[0.0])
    assert fmu.setup() == OK and fmu.enter() == OK and fmu.set_real(["y2_start"], [2.0]) == OK
    assert fmu.exit() == OK
    fmu.messages.clear()
    assert fmu.step(0.0, STEP) == DISCARD
    texts = [text for _, _, text in fmu.messages]
    assert any(t.startswith("towline: ") and "towline angle past 90 degrees" in t for t in texts), texts
    assert "towline: the step from t = 0 by 0.01 returned fmi2Discard" in texts[-1]
    status, (sin_gamma,) = fmu.get_real(["towline.sin_gamma"])
    assert status == OK and sin_gamma > 1.0
    assert fmu.step(0.0, STEP) == ERROR and "an earlier step of an instance inside did not complete" in fmu.last[2]
    assert fmu.terminate() == OK
    fmu.free()


def test_the_state_round_trip_continues_exactly(pairs):
    """Get/SetFMUstate, and a serialized state restored into a fresh instance with other
    parameters: both continue as the saved instance does, to the bit; another FMU's state is refused."""
    names = list(pair_outputs(_system()))
    a = _instance(pairs[0.01], "saved")
    assert a.initialize() == OK
    for k in range(10):
        assert a.step(k * STEP, STEP) == OK
    status, state = a.get_state()
    assert status == OK
    status, data = a.serialize(state)
    assert status == OK and data.startswith(b"towfmu-container-state 1")
    for k in range(10, 30):
        assert a.step(k * STEP, STEP) == OK
    expected = _outputs(a, names)
    assert a.set_state(state) == OK  # back to t = 0.1
    for k in range(10, 30):
        assert a.step(k * STEP, STEP) == OK
    assert _outputs(a, names) == expected
    assert a.free_state(state) == OK
    b = _instance(pairs[0.01], "fresh")
    assert b.setup() == OK and b.enter() == OK and b.set_real(["length", "k_psi"], [2.0, 0.0]) == OK
    assert b.exit() == OK
    status, restored = b.deserialize(data)
    assert status == OK and b.set_state(restored) == OK
    for k in range(10, 30):
        assert b.step(k * STEP, STEP) == OK
    assert _outputs(b, names) == expected
    assert b.get_real(["length", "k_psi"])[1] == _outputs(a, ["length", "k_psi"])  # the saved parameters
    b.free_state(restored)
    status, _ = b.deserialize(data.replace(b"towfmu-container-state 1", b"towfmu-container-state 9"))
    assert status == ERROR and "not a state of this FMU" in b.last[2]
    status, _ = b.deserialize(data[:-10])
    assert status == ERROR and "truncated" in b.last[2]
    a.free()
    b.free()


def test_libcosim_runs_the_whole_tow_fmu(pairs):
    """A third host (libcosim, C++, its time in integer nanoseconds): y1 after 1 s is fmpy's."""
    pytest.importorskip("libcosimpy", reason="libcosimpy is not installed (pip install -e .[engines])")
    import fmpy
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_step_size(step_size=int(STEP * 1e9))
    index = execution.add_local_slave(local_slave=CosimLocalSlave(fmu_path=str(pairs[0.01]), instance_name="pair"))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    assert execution.simulate_until(target_time=int(1e9))
    vr = Unzipped(pairs[0.01]).vr["y1"]
    (y1,) = observer.last_real_values(slave_index=index, variable_references=[vr])
    ours = fmpy.simulate_fmu(str(pairs[0.01]), stop_time=1.0, step_size=STEP, output=["y1"])
    assert y1 == ours["y1"][-1] and y1 != 0.0


def test_export_tow_packs_a_chain_that_fmpy_runs_as_towfmus_jacobi_bit_for_bit(fmu_dir, tmp_path):
    """``towfmu export-tow chain3``: the six FMUs of a three-ship chain (LeadingHull, MiddleHull,
    TrailingHull, two Towlines, the Controller) in one; fmpy on it gives the master's
    Jacobi(initial_propagation=True) samples bit for bit, every chain signal exposed."""
    import fmpy

    from towfmu.system import towing_chain

    out = tmp_path / "chain3_tow.fmu"
    cmd = [sys.executable, "-m", "towfmu", "export-tow", "chain3", "--out", str(out), "--fmu-dir", str(fmu_dir)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr
    assert "6 FMUs in one" in done.stdout and "gamma1, gamma2" in done.stdout
    scenario = load_scenario("chain3")
    system = towing_chain(scenario)
    names = list(pair_outputs(system))
    assert {"y3", "psi3", "gamma2", "towline2.sin_gamma"} <= set(names)
    stop = 5.0
    result = fmpy.simulate_fmu(str(out), stop_time=stop, step_size=STEP, output_interval=STEP, output=names)
    ours = simulate(system, stop, STEP, Jacobi(initial_propagation=True), 1, fmu_dir=fmu_dir)
    for name in system.signals:
        np.testing.assert_array_equal(result[name], ours.signals[name], err_msg=name)
    assert np.max(np.abs(result["y3"])) > 1e-4  # the chain moved

"""The whole tow as one FMU (towfmu.ssp.pair_fmu): an FMU Manipulation Toolbox container of the four FMUs.

Checked against towfmu's own master: fmpy.simulate_fmu on the pair FMU gives
towfmu's Jacobi(initial_propagation=True) samples bit for bit (the container
steps all FMUs on the outputs read after the previous step), from rest and from
a turned start; Jacobi without the initial propagation and the default
second-order master do not agree, so the comparison can fail.
"""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from towfmu.master import Jacobi, simulate
from towfmu.scenario import load_scenario
from towfmu.ssp.pair_fmu import container_description, pair_outputs, write_pair_fmu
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

"""examples/single_fmu_simulate.py: the TrailingHull driven alone by fmpy.simulate_fmu, against solve_ivp."""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "single_fmu_simulate.py"


@pytest.fixture(scope="module")
def example():
    spec = importlib.util.spec_from_file_location("single_fmu_simulate", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_fmu_alone_agrees_with_solve_ivp(example, fmu_dir):
    fmu = fmu_dir / "TrailingHull.fmu"
    res = example.run_fmu(fmu, 30.0, 0.05, 2.0)
    assert res["time"][0] == 0.0 and res["time"][-1] == pytest.approx(30.0) and len(res) == 3001
    c = example.fmu_coefficients(fmu)
    assert c["m"] > 0 and c["attachment"] == 0.5
    ref = example.reference(res["time"], c, 0.05, 2.0)
    for i, name in enumerate(example.OUTPUTS):
        np.testing.assert_allclose(res[name], ref[:, i], rtol=0, atol=1e-9, err_msg=name)
    before = res["time"] <= 2.0
    assert not np.any(res["psi"][before])  # nothing happens before the towline swings
    # the towed ship turns to follow the towline: psi -> -gamma, and drifts at -u sin(gamma)
    assert -0.05 < res["psi"][-1] < -0.045
    assert (res["y"][-1] - res["y"][-2]) / example.STEP == pytest.approx(-c["u"] * math.sin(-res["psi"][-1]), rel=0.02)


def test_the_swing_at_t0_is_applied_from_the_first_step(example, fmu_dir):
    fmu = fmu_dir / "TrailingHull.fmu"
    res = example.run_fmu(fmu, 1.0, 0.05, 0.0)
    ref = example.reference(res["time"], example.fmu_coefficients(fmu), 0.05, 0.0)
    np.testing.assert_allclose(res["psi"], ref[:, 2], rtol=0, atol=1e-10)
    assert res["psi"][1] != 0.0


def test_command_line(fmu_dir, tmp_path):
    plot = tmp_path / "hull.png"
    done = subprocess.run(
        [
            sys.executable,
            str(EXAMPLE),
            "--fmu",
            str(fmu_dir / "TrailingHull.fmu"),
            "--stop-time",
            "30",
            "--plot",
            str(plot),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    out = done.stdout
    assert "fmpy.simulate_fmu" in out and "psi = -gamma = -0.05" in out
    line = next(ln for ln in out.splitlines() if ln.startswith("largest difference"))
    diffs = [float(tok.rstrip(",")) for tok in line.split(":")[1].split()[1::2]]
    assert len(diffs) == 4 and max(diffs) < 1e-9
    assert plot.exists() and plot.stat().st_size > 1000
    missing = subprocess.run(
        [sys.executable, str(EXAMPLE), "--fmu", str(tmp_path / "none.fmu")], capture_output=True, text=True
    )
    assert missing.returncode == 1 and "build_fmus.py" in missing.stderr

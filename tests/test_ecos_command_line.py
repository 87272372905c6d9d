"""A real host that is not Python: ecos' command line (ecospy/binaries/ecos) with an empty environment.

Each bundled scenario's .ssp, and the pair FMU, run under ``env -i PATH=/usr/bin:/bin``
(no LD_PRELOAD, PYTHONHOME or PYTHONPATH) exit 0 and write the CSV that the same
run gives with the old recipe: PythonFMU's own binaries (build_fmus.py --no-loader)
and libpython preloaded. The pair FMU's CSV is towfmu's Jacobi to the CSV's 6 decimals.
"""

from __future__ import annotations

import csv
import shutil
import stat
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest

from towfmu.fmu.build import build_all
from towfmu.fmu.loader import find_compiler, python_library
from towfmu.master import Jacobi, simulate
from towfmu.scenario import load_scenario
from towfmu.ssp import PARAMETER_SET, scenario_ssp_bytes
from towfmu.system import towing_chain, towing_pair

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.json"))
STEP, STOP = 0.01, 2.0
CLEAN = {"PATH": "/usr/bin:/bin"}


@pytest.fixture(scope="module")
def ecos(tmp_path_factory) -> Path:
    try:
        import ecospy
    except (ImportError, OSError) as exc:
        pytest.skip(f"ecospy cannot be imported: {exc}")
    binary = Path(ecospy.__file__).parent / "binaries" / "ecos"
    if not binary.exists():
        pytest.skip(f"no ecos command line at {binary}")
    if find_compiler() is None:
        pytest.skip("the FMUs cannot have towfmu's loader here: no C compiler")
    local = tmp_path_factory.mktemp("ecos") / "ecos"
    shutil.copy2(binary, local)  # pip drops the executable bit; do not touch site-packages
    local.chmod(local.stat().st_mode | stat.S_IXUSR)
    return local


@pytest.fixture(scope="module")
def preload_env() -> dict:
    """The old recipe: libpython preloaded, its home given."""
    libpython = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("INSTSONAME")
    return {**CLEAN, "LD_PRELOAD": str(libpython), "PYTHONHOME": sys.base_prefix}


@pytest.fixture(scope="module")
def plain_fmu_dir(tmp_path_factory) -> Path:
    """The FMUs with PythonFMU's own binaries, as before the loader."""
    out = tmp_path_factory.mktemp("plain_fmus")
    outcomes = build_all(out, loader=False)
    assert all(o.loader for o in outcomes)
    return out


def _simulate(ecos: Path, model: Path, env: dict, ssp: bool) -> subprocess.CompletedProcess:
    cmd = [str(ecos), "simulate", "--path", model.name, "--stepSize", str(STEP), "--stopTime", str(STOP + STEP / 2)]
    cmd += ["--parameterSet", PARAMETER_SET] if ssp else []
    cmd += ["--noParallel", "-l", "warn"]
    return subprocess.run(cmd, cwd=model.parent, env=env, capture_output=True, text=True, timeout=120)


def _csv(path: Path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f, skipinitialspace=True))
    return rows[0], np.array([[float(x) for x in row] for row in rows[1:]])


def _run_both(ecos, fmu_dir, plain_fmu_dir, preload_env, tmp_path, name, make, ssp):
    """(clean run's CSV text, preloaded run's CSV text) of the model make(fmu_dir) writes."""
    texts = []
    for label, fmus, env in (("clean", fmu_dir, CLEAN), ("preload", plain_fmu_dir, preload_env)):
        folder = tmp_path / label
        folder.mkdir()
        model = make(fmus, folder / name)
        done = _simulate(ecos, model, env, ssp)
        assert done.returncode == 0, f"{label}: exit {done.returncode}\n{done.stdout}\n{done.stderr}"
        texts.append(model.with_suffix(".csv").read_text())
    return texts


@pytest.mark.parametrize("scenario", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_each_bundled_ssp_runs_with_an_empty_environment(ecos, fmu_dir, plain_fmu_dir, preload_env, tmp_path, scenario):
    def make(fmus: Path, path: Path) -> Path:
        path.write_bytes(scenario_ssp_bytes(load_scenario(scenario), fmus))
        return path

    clean, preloaded = _run_both(
        ecos, fmu_dir, plain_fmu_dir, preload_env, tmp_path, f"{scenario.stem}.ssp", make, True
    )
    assert clean == preloaded
    header, data = _csv(tmp_path / "clean" / f"{scenario.stem}.csv")
    assert len(data) == int(round(STOP / STEP)) + 1  # t = 0, 0.01, ..., 2
    # ecos' hull states are towfmu's Jacobi(initial_propagation=True) ones (tests/test_engines.py), here to 6 decimals
    system = towing_chain(load_scenario(scenario))
    ours = simulate(system, STOP, STEP, Jacobi(initial_propagation=True), 1, fmu_dir=fmu_dir)
    col = {name.split("[")[0]: i for i, name in enumerate(header)}
    for name in ("y1", "y2", "psi1", "psi2", "v1", "v2", "r1", "r2"):
        inst, var = system.signals[name]
        np.testing.assert_allclose(data[:, col[f"{inst}::{var}"]], ours.signals[name], rtol=0, atol=6e-7, err_msg=name)


def test_the_pair_fmu_runs_with_an_empty_environment(ecos, fmu_dir, plain_fmu_dir, preload_env, tmp_path):
    from towfmu.ssp.pair_fmu import write_pair_fmu

    system = towing_pair(load_scenario(ROOT / "scenarios" / "unstable.json"))
    clean, preloaded = _run_both(
        ecos,
        fmu_dir,
        plain_fmu_dir,
        preload_env,
        tmp_path,
        "unstable_pair.fmu",
        lambda fmus, path: write_pair_fmu(system, STEP, path, fmus),
        False,
    )
    assert clean == preloaded
    header, data = _csv(tmp_path / "clean" / "unstable_pair.csv")
    col = {name.split("[")[0]: i for i, name in enumerate(header)}
    ours = simulate(system, STOP, STEP, Jacobi(initial_propagation=True), 1, fmu_dir=fmu_dir)
    assert len(data) == len(ours.time)
    for name in system.signals:  # the CSV has 6 decimals
        np.testing.assert_allclose(data[:, col[f"instance::{name}"]], ours.signals[name], rtol=0, atol=6e-7)


@pytest.mark.parametrize("home", ["empty", "other"])
def test_a_wrong_pythonhome_does_not_kill_ecos(ecos, fmu_dir, tmp_path, home):
    """PYTHONHOME an empty folder, or another Python's prefix (issue 22): each FMU's fmi2Instantiate
    returns NULL with one line saying what is wrong and how to fix it; no "Fatal Python error", no
    signal. (ecos itself goes on with the NULL instances and exits 0.)"""
    python = python_library()
    if isinstance(python, str):
        pytest.skip(python)
    wrong = tmp_path / "empty"
    wrong.mkdir()
    if home == "other":
        others = [p for p in Path(python.home).parent.glob("3.*") if p.name.split(".")[:2] != python.version.split(".")]
        if not others:
            pytest.skip("no Python of another version beside the building one")
        wrong = others[0]
    model = tmp_path / "stable.ssp"
    model.write_bytes(scenario_ssp_bytes(load_scenario(ROOT / "scenarios" / "stable.json"), fmu_dir))
    done = _simulate(ecos, model, {**CLEAN, "PYTHONHOME": str(wrong)}, True)
    text = done.stdout + done.stderr
    assert done.returncode >= 0 and "Fatal Python error" not in text, text[-3000:]
    line = (
        f"towfmu: PYTHONHOME={wrong} holds no standard library of Python {python.version} (no {wrong}/lib/"
        f"python{python.version}/os.py or encodings/): unset PYTHONHOME, or set it to that Python's prefix {python.home}"
    )
    assert text.count(line) == 4, text[-3000:]  # one line per FMU

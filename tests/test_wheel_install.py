"""It works installed: the wheel, in a fresh virtual environment with the core dependencies only,
builds the FMUs into the user's cache and runs a bundled scenario from an unrelated folder, with
the checkout's results bit for bit.

It builds and installs a wheel (about a minute, most of it pip installing numpy, scipy,
matplotlib, fmpy), so it runs only with ``TOWFMU_TEST_WHEEL=1``; ``.ci/run`` sets it.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from towfmu._version import __version__
from towfmu.fmu.catalog import FMUS

ROOT = Path(__file__).resolve().parents[1]
STOP = "20"

pytestmark = pytest.mark.skipif(
    os.environ.get("TOWFMU_TEST_WHEEL") != "1",
    reason="installs the wheel into a fresh virtual environment (about a minute): set TOWFMU_TEST_WHEEL=1",
)

#: Not in the checkout's copy that the wheel is built from (build products, caches, the environment).
_NOT_SOURCES = shutil.ignore_patterns(
    ".git", ".venv", "build", "dist", "fmus", "results", "*.egg-info", "__pycache__", ".*_cache", ".benchmarks", "*.so"
)


def _run(cmd: list[str], **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=900, **kwargs)


def _ok(proc: subprocess.CompletedProcess) -> subprocess.CompletedProcess:
    assert proc.returncode == 0, f"{' '.join(map(str, proc.args))}\n{proc.stdout}\n{proc.stderr}"
    return proc


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> dict:
    """A fresh virtual environment with the wheel installed (core dependencies only), and an
    environment for running it from an unrelated folder: no PYTHONPATH, no $TOWFMU_FMU_DIR, the
    user's cache folder in the temporary folder."""
    tmp = tmp_path_factory.mktemp("wheel")
    # The wheel is built from a clean copy: setuptools' build/ in the tree can hold stale files.
    src = tmp / "src"
    shutil.copytree(ROOT, src, symlinks=True, ignore=_NOT_SOURCES)
    _ok(_run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp / "dist"), str(src)]))
    (wheel,) = (tmp / "dist").glob("towfmu-*.whl")
    assert wheel.name.startswith(f"towfmu-{__version__}-")
    venv = tmp / "venv"
    bindir = venv / ("Scripts" if os.name == "nt" else "bin")
    # No PYTHONPATH: with the checkout on it, pip would take towfmu as installed already.
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "TOWFMU_FMU_DIR", "VIRTUAL_ENV")}
    env.update(PATH=f"{bindir}{os.pathsep}{env.get('PATH', '')}", XDG_CACHE_HOME=str(tmp / "cache"), MPLBACKEND="Agg")
    _ok(_run([sys.executable, "-m", "venv", str(venv)], env=env))
    _ok(_run([str(bindir / "python"), "-m", "pip", "install", "-q", str(wheel)], env=env))
    assert (bindir / "towfmu").exists(), "the towfmu console script was not installed"
    work = tmp / "elsewhere"
    work.mkdir()
    return {"python": str(bindir / "python"), "towfmu": str(bindir / "towfmu"), "env": env, "work": work, "tmp": tmp}


def _towfmu(installed: dict, *args: str, **env: str) -> subprocess.CompletedProcess:
    return _run([installed["towfmu"], *args], cwd=installed["work"], env={**installed["env"], **env})


@pytest.fixture(scope="module")
def checkout(fmu_dir, tmp_path_factory) -> Path:
    """The checkout's results: ``python -m towfmu.run scenarios/unstable.json`` at the repository root."""
    out = tmp_path_factory.mktemp("checkout")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    cmd = [sys.executable, "-m", "towfmu.run", "scenarios/unstable.json", "--stop-time", STOP, "--out", str(out)]
    _ok(_run([*cmd, "--no-plots", "--quiet", "--fmu-dir", str(fmu_dir)], cwd=ROOT, env=env))
    return out


def _linear_json(path: Path) -> dict:
    data = json.loads(path.read_text(encoding="utf-8"))
    data["extraction"].pop("wall_time_s")  # the one entry a rerun changes
    return data


def test_the_core_install_has_no_extra(installed):
    code = "import importlib.util as u; print([m for m in {m!r} if u.find_spec(m)])".format(
        m=["sympy", "dask", "distributed", "libcosimpy", "ecospy", "pytest", "ruff"]
    )
    assert _ok(_run([installed["python"], "-c", code], env=installed["env"])).stdout.strip() == "[]"


def test_every_module_imports_with_the_core_dependencies(installed):
    code = (
        "import importlib, pkgutil, towfmu\n"
        "names = [m.name for m in pkgutil.walk_packages(towfmu.__path__, 'towfmu.')\n"
        "         if not m.name.startswith('towfmu.fmu.sources.') and m.name != 'towfmu.__main__']\n"
        "for n in names: importlib.import_module(n)\n"
        "print(len(names), towfmu.__file__)\n"
    )
    out = _ok(_run([installed["python"], "-c", code], cwd=installed["work"], env=installed["env"])).stdout
    count, location = out.split()
    assert int(count) > 50 and "site-packages" in location  # the installed copy, not the checkout


def test_build_and_run_by_name_give_the_checkout_results(installed, checkout):
    work, cache = installed["work"], installed["tmp"] / "cache"
    assert _ok(_towfmu(installed, "--version")).stdout.strip() == f"towfmu {__version__}"
    built = _ok(_towfmu(installed, "build")).stdout
    fmus = cache / "towfmu" / "fmus" / __version__  # the XDG rule, with $XDG_CACHE_HOME set
    for name in FMUS:  # every FMU of the catalogue (the hulls, the middle hull of a chain, towline, controller)
        assert (fmus / f"{name}.fmu").is_file() and f"built   {name:<13} {fmus / name}.fmu" in built
    assert (fmus / "unstable.ssp").is_file()
    assert f"0 built, {len(FMUS)} up to date" in _ok(_towfmu(installed, "build")).stdout

    run = _ok(_towfmu(installed, "run", "unstable", "--stop-time", STOP, "--out", "by_name"))
    assert "unstable" in run.stdout and (work / "by_name" / "offsets.png").is_file()
    for name in ("timeseries.csv", "scenario.json"):
        assert (work / "by_name" / name).read_bytes() == (checkout / name).read_bytes(), name
    assert _linear_json(work / "by_name" / "linear.json") == _linear_json(checkout / "linear.json")


def test_run_by_path_and_as_a_module(installed, checkout):
    work = installed["work"]
    data = json.loads((ROOT / "scenarios" / "unstable.json").read_text(encoding="utf-8"))
    data.pop("name", None)
    (work / "my_case.json").write_text(json.dumps(data), encoding="utf-8")
    _ok(_towfmu(installed, "build"))
    args = ["--stop-time", STOP, "--no-plots", "--quiet", "--no-linearize"]
    _ok(_towfmu(installed, "run", "my_case.json", *args, "--out", "by_path"))
    cmd = [installed["python"], "-m", "towfmu.run", "unstable", *args, "--out", "as_module"]
    _ok(_run(cmd, cwd=work, env=installed["env"]))
    for out in ("by_path", "as_module"):
        assert (work / out / "timeseries.csv").read_bytes() == (checkout / "timeseries.csv").read_bytes(), out
    assert json.loads((work / "by_path" / "scenario.json").read_text())["name"] == "my_case"


def test_fmu_folder_given_and_missing(installed):
    given = installed["work"] / "given"
    _ok(_towfmu(installed, "build", "--out", str(given), "Towline"))
    assert (given / "Towline.fmu").is_file() and not (given / "Controller.fmu").exists()
    # $TOWFMU_FMU_DIR names the folder for run too; FMUs missing there: one line, exit 1, the command to build.
    missing = _towfmu(installed, "run", "unstable", "--stop-time", "1", TOWFMU_FMU_DIR=str(given))
    lines = missing.stderr.strip().splitlines()
    assert missing.returncode == 1 and len(lines) == 1 and "towfmu build" in lines[0], missing.stderr
    bad = _towfmu(installed, "run", "unstabel")
    assert bad.returncode == 2 and bad.stderr.startswith("error: unstabel: no such file, nor a bundled scenario")


def test_the_compiled_loop_is_in_the_wheel(installed):
    """The master's C loop is an extension module of the installed package (built with the wheel),
    imported from site-packages: nothing is compiled or cached at run time (issue 19)."""
    code = (
        "from towfmu.master import hotloop\nlib = hotloop.library()\n"
        "print(lib is not None, lib.module.__file__ if lib else hotloop.unavailable_reason())\n"
    )
    found, where = _ok(
        _run([installed["python"], "-c", code], cwd=installed["work"], env=installed["env"])
    ).stdout.split(maxsplit=1)
    assert found == "True" and "site-packages" in where and "/towfmu/master/_hotloop" in where, where
    assert not (installed["tmp"] / "cache" / "towfmu" / "hotloop").exists()


def test_a_wheel_built_without_a_compiler_runs_the_python_loop(installed, checkout, tmp_path):
    """No C compiler at install time (CC is a program that fails): the install still succeeds, at
    most one warning line from the build, and the runs give the checkout's numbers bit for bit."""
    src = tmp_path / "src"
    shutil.copytree(ROOT, src, symlinks=True, ignore=_NOT_SOURCES)
    env = {**installed["env"], "CC": "false", "LDSHARED": "false"}
    built = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path / "dist"), str(src)],
                 env=env)  # fmt: skip
    _ok(built)
    (wheel,) = (tmp_path / "dist").glob("towfmu-*.whl")
    target = tmp_path / "site"
    _ok(_run([installed["python"], "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(wheel)],
             env=installed["env"]))  # fmt: skip
    assert not [p for p in target.glob("towfmu/master/_hotloop*") if p.suffix in (".so", ".pyd")]
    run_env = {**installed["env"], "PYTHONPATH": str(target)}
    code = "from towfmu.master import hotloop\nprint(hotloop.library() is None, hotloop.unavailable_reason())"
    out = _ok(_run([installed["python"], "-c", code], cwd=installed["work"], env=run_env)).stdout
    assert out.startswith("True towfmu.master._hotloop was not built"), out
    cmd = [installed["python"], "-m", "towfmu.run", "unstable", "--stop-time", STOP, "--no-plots", "--quiet",
           "--no-linearize", "--out", "no_compiler"]  # fmt: skip
    run = _ok(_run(cmd, cwd=installed["work"], env=run_env))
    assert run.stderr == ""
    assert (installed["work"] / "no_compiler" / "timeseries.csv").read_bytes() == (
        checkout / "timeseries.csv"
    ).read_bytes()

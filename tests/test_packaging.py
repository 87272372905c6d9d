"""Packaging: bundled scenarios by name, where the FMUs go, what the wheel ships, core-only imports,
``towfmu build``. (tests/test_wheel_install.py installs the wheel in a fresh environment.)"""

from __future__ import annotations

import fnmatch
import importlib.metadata
import json
import os
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

import towfmu.fmu.catalog as catalog
from towfmu._version import __version__
from towfmu.cli import build as build_cli
from towfmu.cli.main import COMMANDS
from towfmu.cli.main import main as towfmu_main
from towfmu.errors import ScenarioError
from towfmu.scenario import (
    BUNDLED_SCENARIOS_DIR,
    bundled_scenarios,
    bundled_specs,
    load_scenario,
    resolve_scenario_path,
    resolve_spec_path,
)
from towfmu.studies.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


# --------------------------------------------------------------------------- bundled scenarios


def test_top_level_scenarios_is_the_bundled_folder():
    """One copy: scenarios/ in a checkout is the package data, not a second set of files."""
    assert (ROOT / "scenarios").resolve() == BUNDLED_SCENARIOS_DIR
    assert set(bundled_scenarios()) >= {"stable", "unstable", "appendix_h"}
    assert set(bundled_specs()) >= {"appendix_i", "appendix_l", "attachment_map"}
    for name, path in bundled_scenarios().items():
        assert (ROOT / "scenarios" / f"{name}.json").samefile(path)


def test_a_bare_name_is_the_bundled_scenario(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert resolve_scenario_path("unstable") == BUNDLED_SCENARIOS_DIR / "unstable.json"
    assert load_scenario("unstable") == load_scenario(ROOT / "scenarios" / "unstable.json")
    assert load_scenario("unstable").name == "unstable"
    assert resolve_spec_path("appendix_i") == BUNDLED_SCENARIOS_DIR / "studies" / "appendix_i.json"
    assert load_spec("appendix_l", kind="region").name == "appendix_l"
    from towfmu.api import load_scenario as api_load

    assert api_load("unstable", stop_time=5).simulation.stop_time == 5.0
    assert api_load("unstable") == load_scenario("unstable")


def test_a_file_or_a_path_is_never_taken_for_a_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "unstable").write_text("{}")  # a local file of that name wins
    assert resolve_scenario_path("unstable") == Path("unstable")
    for ref in ("unstable.json", "./stable", "sub/unstable", Path("stable")):
        assert resolve_scenario_path(ref) == Path(ref)
    with pytest.raises(ScenarioError, match=r"^unstable\.json: no such file$"):
        load_scenario("unstable.json")


def test_an_unknown_name_lists_the_bundled_ones(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ScenarioError) as info:
        load_scenario("unstabel")
    assert info.value.field == "unstabel"
    assert "no such file, nor a bundled scenario" in info.value.reason
    assert all(name in info.value.reason for name in bundled_scenarios())


def test_run_takes_a_bundled_name(tmp_path, monkeypatch, capsys):
    from towfmu.cli.run import main as run_main

    monkeypatch.chdir(tmp_path)
    code = run_main(["unstable", "--stop-time", "0", "--no-linearize", "--out", "out"])
    assert code == 0, capsys.readouterr().err
    written = json.loads((tmp_path / "out" / "scenario.json").read_text())
    assert written["name"] == "unstable"
    assert run_main(["nosuch", "--stop-time", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: nosuch: no such file, nor a bundled scenario")


# --------------------------------------------------------------------------- where the FMUs go


def test_default_fmu_dir(tmp_path, monkeypatch):
    monkeypatch.delenv("TOWFMU_FMU_DIR", raising=False)
    assert catalog.default_fmu_dir() == ROOT / "fmus"  # a checkout: the repository's fmus/
    assert catalog.build_command() == "python build_fmus.py"
    monkeypatch.setenv("TOWFMU_FMU_DIR", str(tmp_path / "mine"))
    assert catalog.default_fmu_dir() == tmp_path / "mine"
    monkeypatch.delenv("TOWFMU_FMU_DIR")
    # Installed (no build_fmus.py / pyproject.toml beside the package): the user's cache folder.
    site = tmp_path / "site-packages"
    (site / "towfmu").mkdir(parents=True)
    monkeypatch.setattr(catalog, "PACKAGE_DIR", site / "towfmu")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    if sys.platform.startswith("linux"):
        assert catalog.default_fmu_dir() == tmp_path / "cache" / "towfmu" / "fmus" / __version__
    assert catalog.default_fmu_dir() == catalog.user_fmu_dir()
    assert catalog.build_command() == "towfmu build"


# --------------------------------------------------------------------------- the wheel's contents


def _package_data_globs() -> list[str]:
    return PYPROJECT["tool"]["setuptools"]["package-data"]["towfmu"]


def test_every_data_file_of_the_package_is_package_data():
    """A file under towfmu/ that is not Python is shipped only if a package-data glob names it:
    a new scenario folder or FMU resource must not be left out of the wheel silently."""
    package = ROOT / "towfmu"
    data = [
        p.relative_to(package).as_posix()
        for p in package.rglob("*")
        if p.is_file() and "__pycache__" not in p.parts and p.suffix not in (".py", ".pyc")
    ]
    # the compiled master loop is an extension module (setup.py): its source and its built library
    # are not data
    data = [f for f in data if f != "master/_hotloop.c" and not f.startswith("master/_hotloop.")]
    assert data, "no data files found"
    missing = [f for f in data if not any(fnmatch.fnmatchcase(f, g) for g in _package_data_globs())]
    assert not missing, f"not in [tool.setuptools.package-data]: {missing}"


def test_version_and_entry_point():
    project = PYPROJECT["project"]
    assert "version" in project["dynamic"]
    assert PYPROJECT["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "towfmu._version.__version__"}
    assert project["scripts"] == {"towfmu": "towfmu.cli.main:main"}


# --------------------------------------------------------------------------- core dependencies only


def _extras_import_names() -> set[str]:
    """The top-level modules of every optional dependency (not of a core one)."""
    core = {_dist_name(r) for r in PYPROJECT["project"]["dependencies"]}
    extras = {
        _dist_name(r)
        for reqs in PYPROJECT["project"]["optional-dependencies"].values()
        for r in reqs
        if not r.startswith("towfmu[")
    } - core
    names = set()
    for module, dists in importlib.metadata.packages_distributions().items():
        if {_dist_name(d) for d in dists} & extras and not module.startswith("_"):
            names.add(module)
    return names


def _dist_name(requirement: str) -> str:
    for stop in "<>=!~[; ":
        requirement = requirement.split(stop)[0]
    return requirement.strip().lower().replace("_", "-")


def _towfmu_modules() -> list[str]:
    """Every module of towfmu but the FMU scripts (they run inside the FMUs only)."""
    import towfmu

    return sorted(
        m.name
        for m in pkgutil.walk_packages(towfmu.__path__, "towfmu.")
        if not m.name.startswith("towfmu.fmu.sources.") and m.name != "towfmu.__main__"
    )


def test_no_module_imports_an_extra_at_import_time():
    """With every optional dependency made unimportable, every module of towfmu still imports."""
    blocked = _extras_import_names()
    assert {"sympy", "dask", "distributed", "pytest"} <= blocked  # the extras are installed here
    code = f"""
import importlib, sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {sorted(blocked)!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}} (an extra, blocked)", name=name)
sys.meta_path.insert(0, Block())
failed = []
for module in {_towfmu_modules()!r}:
    try:
        importlib.import_module(module)
    except ImportError as exc:
        failed.append(f"{{module}}: {{exc}}")
print("\\n".join(failed))
sys.exit(1 if failed else 0)
"""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, env=env)
    assert proc.returncode == 0, proc.stdout + proc.stderr


# --------------------------------------------------------------------------- towfmu build, --help


def test_build_is_a_command_and_build_fmus_is_its_shim():
    assert COMMANDS["build"][0] == "build"
    shim = (ROOT / "build_fmus.py").read_text(encoding="utf-8")
    assert "from towfmu.cli.build import main" in shim and "def _write_packages" not in shim


def test_build_help_shows_examples_and_exit_codes(capsys):
    assert towfmu_main(["build", "--help"]) == 0
    out = capsys.readouterr().out
    assert "usage: towfmu build" in out and "examples:" in out and "towfmu build --out" in out
    assert "exit codes:" in out and "130" in out
    assert towfmu_main(["--help"]) == 0
    out = capsys.readouterr().out
    for text in ("towfmu build", "towfmu run unstable", "exit codes:"):
        assert text in out


def test_build_bad_name_is_one_line(capsys):
    assert build_cli.main(["--out", "unused", "Tugboat"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "error: names: unknown FMU 'Tugboat'; known: TrailingHull, LeadingHull, Towline, Controller, MiddleHull"
    ]


def test_build_into_a_given_folder_and_the_environment_folder(tmp_path, monkeypatch, capsys):
    out = tmp_path / "given"
    assert build_cli.main(["--out", str(out), "Towline"]) == 0
    assert (out / "Towline.fmu").is_file()
    text = capsys.readouterr().out
    assert f"built   Towline       {out / 'Towline.fmu'}" in text and "no .ssp packages written" in text
    monkeypatch.setenv("TOWFMU_FMU_DIR", str(out))
    assert build_cli.main(["Towline"]) == 0  # $TOWFMU_FMU_DIR is the default --out
    assert "(up to date)" in capsys.readouterr().out

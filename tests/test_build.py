"""build_fmus.py: builds the four FMUs, skips unchanged ones, completes the model descriptions."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest

import towfmu.fmu.build as build
from towfmu.fmu.catalog import FMUS

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fmus")
    outcomes = build.build_all(out)
    assert [o.identifier for o in outcomes] == list(FMUS)
    assert all(o.built for o in outcomes)
    return out


def test_second_build_skips_and_force_rebuilds(built):
    assert not any(o.built for o in build.build_all(built))
    assert all(o.built for o in build.build_all(built, ["Towline"], force=True))


def test_changed_sources_rebuild(built, monkeypatch):
    before = build.source_hash(FMUS["Controller"])
    monkeypatch.setattr(build, "__version__", "0.0.0-changed")
    assert build.source_hash(FMUS["Controller"]) != before
    (outcome,) = build.build_all(built, ["Controller"])
    assert outcome.built


@pytest.mark.parametrize("name", list(FMUS))
def test_model_description_is_completed(built, name):
    with zipfile.ZipFile(built / f"{name}.fmu") as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
        names = z.namelist()
    # Each FMU bundles its own copy of the physics under its own package name.
    assert any(n.startswith(f"resources/{FMUS[name].physics_package}/") for n in names)
    variables = root.find("ModelVariables").findall("ScalarVariable")
    by_index = {i: v for i, v in enumerate(variables, start=1)}
    spec = {v.name: v for v in FMUS[name].component().variables()}
    for v in variables:
        assert v.get("description"), v.get("name")
        real = v.find("Real")
        if real is not None:
            assert real.get("unit") == spec[v.get("name")].unit
    units = {u.get("name") for u in root.find("UnitDefinitions")}
    assert {real.get("unit") for v in variables if (real := v.find("Real")) is not None} <= units
    # The true structure, not pythonfmu's "every output depends on every input": each output lists
    # the inputs it feeds through from and the states it depends on (a state itself, a derivative
    # every state); the states are the variables a derivative attribute points at.
    structure = root.find("ModelStructure")
    state_names = {
        by_index[int(r.get("derivative"))].get("name")
        for v in variables
        if (r := v.find("Real")) is not None and r.get("derivative")
    }
    assert state_names == ({"v", "r", "psi", "y"} if "Hull" in name else set())
    for unknown in structure.find("Outputs"):
        var = by_index[int(unknown.get("index"))].get("name")
        deps = [by_index[int(i)].get("name") for i in (unknown.get("dependencies") or "").split()]
        inputs = tuple(d for d in deps if by_index[int(unknown.get("index"))] is not None and d not in state_names)
        assert inputs == spec[var].depends_on
        expected_states = {var} if var in state_names else (state_names if spec[var].derivative_of else set())
        assert set(deps) - set(inputs) == expected_states, var
    if state_names:
        outputs = {u.get("index"): u.get("dependencies") for u in structure.find("Outputs")}
        derivatives = structure.find("Derivatives")
        assert len(derivatives) == 4
        assert all(u.get("dependencies") == outputs[u.get("index")] for u in derivatives)
    assert root.get("generationTool").startswith("towfmu ") and "pythonfmu" in root.get("generationTool")
    assert {"documentation/licenses/towfmu-LICENSE.txt", "documentation/licenses/pythonfmu-LICENSE.txt"} <= set(names)
    assert root.find("DefaultExperiment") is not None
    assert root.find("CoSimulation").get("canGetAndSetFMUstate") == "true"


def test_cli_lists_what_it_built(tmp_path):
    cmd = [sys.executable, str(ROOT / "build_fmus.py"), "--out", str(tmp_path)]
    first = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    assert first.count("built  ") == len(FMUS) and str(tmp_path) in first
    second = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    assert second.count("(up to date)") == len(FMUS)
    bad = subprocess.run([*cmd, "Hull"], capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown FMU 'Hull'" in bad.stderr


def test_missing_pythonfmu_is_a_clear_error(monkeypatch, tmp_path):
    import builtins

    real_import = builtins.__import__

    def no_pythonfmu(name, *args, **kwargs):
        if name.startswith("pythonfmu"):
            raise ImportError("No module named 'pythonfmu'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pythonfmu)
    with pytest.raises(build.BuildError, match="pythonfmu is not installed"):
        build.build_all(tmp_path)

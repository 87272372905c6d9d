"""The four FMUs' metadata, as another FMI tool reads it: fmpy's validation, who/what/which version,
units, default experiment, and that a Python interpreter is needed to run them."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from xml.etree import ElementTree as ET

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

import towfmu
from towfmu.fmu.build import DEFAULT_EXPERIMENT
from towfmu.fmu.catalog import FMUS, fmu_path

NAMES = tuple(FMUS)


def _root(fmu_dir, name):
    with zipfile.ZipFile(fmu_path(name, fmu_dir)) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


@pytest.mark.parametrize("name", NAMES)
def test_fmpy_validation_finds_no_problem(fmu_dir, name):
    assert validate_fmu(str(fmu_path(name, fmu_dir))) == []


def test_fmpy_validate_command_line(fmu_dir):
    for name in NAMES:
        done = subprocess.run(
            [sys.executable, "-m", "fmpy", "validate", str(fmu_path(name, fmu_dir))], capture_output=True, text=True
        )
        assert done.returncode == 0 and "No problems found" in done.stdout, (name, done.stdout, done.stderr)


@pytest.mark.parametrize("name", NAMES)
def test_who_what_which_version(fmu_dir, name):
    md = read_model_description(str(fmu_path(name, fmu_dir)))
    assert md.fmiVersion == "2.0" and md.modelName == name
    assert md.author and md.license == "MIT"
    assert md.version == towfmu.__version__
    assert md.description and len(md.description) > 20
    assert md.generationTool.startswith("towfmu ") and "pythonfmu" in md.generationTool
    assert md.coSimulation is not None and md.coSimulation.modelIdentifier == name
    assert md.modelExchange is None


@pytest.mark.parametrize("name", NAMES)
def test_a_python_interpreter_is_required(fmu_dir, name):
    cs = _root(fmu_dir, name).find("CoSimulation")
    assert cs.get("needsExecutionTool") == "true"
    assert cs.get("canGetAndSetFMUstate") == "true"
    assert cs.get("canHandleVariableCommunicationStepSize") == "true"


@pytest.mark.parametrize("name", NAMES)
def test_units_are_declared_and_used(fmu_dir, name):
    root = _root(fmu_dir, name)
    declared = [u.get("name") for u in root.find("UnitDefinitions")]
    assert declared and len(declared) == len(set(declared))
    reals = [(sv.get("name"), sv.find("Real")) for sv in root.find("ModelVariables")]
    reals = [(n, r) for n, r in reals if r is not None]
    assert reals
    for var, real in reals:
        assert real.get("unit") in declared, f"{name}.{var} has unit {real.get('unit')!r}"
    assert all(sv.get("description") for sv in root.find("ModelVariables"))


@pytest.mark.parametrize("name", NAMES)
def test_default_experiment(fmu_dir, name):
    exp = read_model_description(str(fmu_path(name, fmu_dir))).defaultExperiment
    assert exp is not None
    assert (exp.startTime, exp.stopTime, exp.stepSize) == tuple(
        DEFAULT_EXPERIMENT[k] for k in ("startTime", "stopTime", "stepSize")
    )


@pytest.mark.parametrize("name", NAMES)
def test_outputs_start_as_calculated(fmu_dir, name):
    """The outputs' initial values come from parameters (y_start, tension_parameter, ...) and inputs:
    none may claim a fixed start value, and all are initial unknowns."""
    md = read_model_description(str(fmu_path(name, fmu_dir)))
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert outputs
    for v in outputs:
        assert v.initial == "calculated" and v.start is None, v.name
    assert {u.variable.name for u in md.initialUnknowns} == {v.name for v in outputs}


@pytest.mark.parametrize("name", NAMES)
def test_state_derivatives_are_declared(fmu_dir, name):
    """The hulls declare each rate output as the derivative of its state (the FMI ``derivative``
    attribute, 1-based index, and ModelStructure/Derivatives in the same order), as the second-order
    master needs them; the towline and controller have no states and declare none."""
    md = read_model_description(str(fmu_path(name, fmu_dir)))
    declared = {v.name: v.derivative.name for v in md.modelVariables if v.derivative is not None}
    listed = [u.variable.name for u in md.derivatives]
    if name.endswith("Hull"):
        assert declared == {"v_dot": "v", "r_dot": "r", "psi_dot": "psi", "y_dot": "y"}
        assert listed == ["v_dot", "r_dot", "psi_dot", "y_dot"]
        # the index in the XML is the state's own position among the ScalarVariables
        scalars = _root(fmu_dir, name).find("ModelVariables").findall("ScalarVariable")
        names = [sv.get("name") for sv in scalars]
        for sv in scalars:
            index = sv.find("Real").get("derivative") if sv.find("Real") is not None else None
            if index is not None:
                assert names[int(index) - 1] == declared[sv.get("name")]
    else:
        assert declared == {} and listed == []

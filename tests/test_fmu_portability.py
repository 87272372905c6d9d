"""The FMUs' portability matrix (issue 22): which Pythons, which Linux, which hosts.

- Every CPython 3.10-3.13 found on the machine (pyenv's versions, Debian's /usr/bin/python3.X)
  runs the four FMUs from a virtual environment that has fmpy and not towfmu
  (tests/portable_host.py): the same outputs, bit for bit, as this interpreter gives, and a
  serialized state restored into a fresh instance continues exactly. A Python that is absent is
  skipped, saying so. The environments are made once and kept in $TOWFMU_TEST_VENVS (default
  ~/.cache/towfmu/test-venvs): fmpy without its optional dependencies (cmake, nbformat, ...),
  numpy, lxml, attrs, lark, from PyPI.
- The FMUs' native binaries meet manylinux2014 (towfmu.fmu.toolchain.BASELINE) when built by zig,
  are stripped, carry no build path and export the fmi2 functions only; so does every binary of
  the whole-tow FMU (towfmu's container runtime and the FMUs inside).
- The serialized FMU state holds the parameters: restored into an instance with other
  parameters it continues as the saved one; into another FMU, or a state of another build:
  fmi2Error.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import List

import pytest
from raw_host import DISCARD, ERROR, OK, RawFmu, Unzipped

from towfmu.fmu.catalog import FMUS
from towfmu.fmu.toolchain import BASELINE, above_baseline, symbol_versions, toolchain

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "scripts"))
from fmu_portability import VenvError, fmpy_venv, interpreters, run_host  # noqa: E402


@pytest.fixture(scope="module")
def reference(fmu_dir, tmp_path_factory) -> dict:
    """This interpreter's results (the one that built the FMUs)."""
    return run_host(Path(sys.executable), fmu_dir, tmp_path_factory.mktemp("reference"))


CASES = interpreters()


@pytest.mark.parametrize("tag,python,absent", CASES, ids=[c[0] for c in CASES])
def test_the_fmus_run_in_every_cpython_from_310(fmu_dir, reference, tmp_path, tag, python, absent):
    if python is None:
        pytest.skip(absent)
    try:
        venv = fmpy_venv(python, tag)
    except VenvError as exc:
        pytest.skip(str(exc))
    result = run_host(venv, fmu_dir, tmp_path)
    assert result["towfmu_importable"] is False  # the FMUs carry all they need
    assert result["python"].startswith(tag.split("-")[-1] + ".")
    for name in FMUS:
        got, ref = result["fmus"][name], reference["fmus"][name]
        assert got["outputs"] == ref["outputs"], name  # bit for bit (repr)
        assert got["restored"] == got["outputs"], name  # the state round trip continues exactly
        assert any(float(v) != 0.0 for v in got["outputs"].values()), name


# ------------------------------------------------------------------------------- the binaries


def _binaries(fmu: Path, into: Path) -> List[Path]:
    with zipfile.ZipFile(fmu) as z:
        members = [m for m in z.namelist() if m.startswith("binaries/linux64/") and m.endswith(".so")]
        z.extractall(into, members)
    return [into / m for m in members]


def _meets_the_baseline(binary: Path, chain) -> None:
    """binary: manylinux2014's symbol versions at most (with a baseline toolchain), stripped, no
    build path, the fmi2 functions exported and nothing else."""
    versions = symbol_versions(binary)
    assert versions and all(v.split("_")[0] in BASELINE for v in versions)
    if chain is not None and chain.baseline:
        assert above_baseline(binary) == [], (binary.name, versions)
    text = binary.read_bytes()
    file_info = subprocess.run(["readelf", "-S", "--wide", str(binary)], capture_output=True, text=True).stdout
    assert ".symtab" not in file_info and ".debug" not in file_info, binary.name  # stripped
    for build_path in (str(HERE.parent), str(Path(sys.base_prefix)), "/tmp/", str(Path.home())):
        assert build_path.encode() not in text, (binary.name, build_path)
    exported = subprocess.run(["nm", "-D", "--defined-only", str(binary)], capture_output=True, text=True).stdout
    names = [line.split()[-1] for line in exported.splitlines() if line.strip()]
    assert names and all(n.startswith("fmi2") for n in names), binary.name


@pytest.mark.parametrize("name", list(FMUS))
def test_the_native_binaries_meet_manylinux2014(fmu_dir, tmp_path, name):
    if shutil.which("readelf") is None:
        pytest.skip("no readelf (binutils)")
    binaries = _binaries(fmu_dir / f"{name}.fmu", tmp_path)
    assert len(binaries) == 2  # the loader and the Python wrapper behind it
    for binary in binaries:
        _meets_the_baseline(binary, toolchain())


def test_the_toolchain_meets_the_baseline_where_ziglang_is_installed():
    """.ci/run installs towfmu[all], whose extra 'build' brings ziglang: CI builds for glibc 2.17."""
    from importlib.util import find_spec

    if find_spec("ziglang") is None:
        pytest.skip("ziglang is not installed (pip install towfmu[build])")
    chain = toolchain()
    assert chain is not None and chain.baseline and "x86_64-linux-gnu.2.17" in chain.name


# ------------------------------------------------------------------------------- FMU state


def test_a_serialized_state_holds_the_parameters(fmu_dir):
    """Saved with L = 120 m, U = 6 m/s (SI scale) after 10 s: restored into an instance with the
    default parameters (L = U = 1) it continues as the saved instance does, to the bit."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    path = fmu_dir / "LeadingHull.fmu"
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    directory = extract(str(path))

    def instance(name, params):
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=directory, modelIdentifier="LeadingHull", instanceName=name)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        if params:
            fmu.setReal([vr[k] for k in params], list(params.values()))
        fmu.exitInitializationMode()
        return fmu

    scaled = {"L": 120.0, "U": 6.0, "rho": 1025.0, "attachment": 60.0, "max_substep": 0.5, "y_start": 3.0}
    inputs = [vr["tension"], vr["gamma"], vr["delta"]], [50_000.0, 0.02, 0.1]
    a = instance("saved", scaled)
    a.setReal(*inputs)
    h = 0.5
    for k in range(20):
        a.doStep(k * h, h)
    data = a.serializeFMUstate(a.getFMUstate())
    for k in range(20, 200):
        a.doStep(k * h, h)
    expected = a.getReal([vr["y"], vr["psi"], vr["v"], vr["r"]])
    b = instance("fresh", {})
    b.setFMUstate(b.deSerializeFMUstate(data))
    for k in range(20, 200):
        b.doStep(k * h, h)
    got = b.getReal([vr["y"], vr["psi"], vr["v"], vr["r"]])
    assert got == expected
    assert abs(expected[0] - 3.0) > 1.0  # it moved (metres): the scale mattered
    for fmu in (a, b):
        fmu.terminate()
        fmu.freeInstance()


def _saved(fmu_dir: Path, name: str) -> bytes:
    fmu = RawFmu(Unzipped(fmu_dir / f"{name}.fmu"), "saver")
    assert fmu.initialize() == OK and fmu.step(0.0, 0.1) == OK
    status, state = fmu.get_state()
    status, data = fmu.serialize(state)
    assert status == OK
    fmu.free_state(state)
    fmu.terminate()
    fmu.free()
    return data


@pytest.mark.parametrize("change", ["another FMU", "another build", "another version", "an old state"])
def test_a_state_of_another_fmu_or_build_is_refused(fmu_dir, change):
    data = _saved(fmu_dir, "LeadingHull")
    mode, time, values, params, identity = json.loads(data)
    target = "LeadingHull"
    if change == "another FMU":
        target = "TrailingHull"
    elif change == "another build":
        data = json.dumps([mode, time, values, params, [identity[0], identity[1], "0" * 64]]).encode()
    elif change == "another version":
        data = json.dumps([mode, time, values, params, [identity[0], "0.0.1", identity[2]]]).encode()
    else:  # what towfmu's FMUs serialized before the parameters were in the state
        data = json.dumps([mode, time, values]).encode()
    fmu = RawFmu(Unzipped(fmu_dir / f"{target}.fmu"), "restorer")
    status, state = fmu.deserialize(data)
    if change == "an old state":
        assert status == ERROR and "not a state of this FMU" in fmu.last[2]
    else:
        assert status == OK
        assert fmu.set_state(state) == ERROR
        assert fmu.last[0] == ERROR and "refused: a state of another FMU or build" in fmu.last[2], fmu.last
        fmu.free_state(state)
    fmu.free()


def test_a_step_at_a_time_other_than_the_fmus_is_refused(fmu_dir):
    fmu = RawFmu(Unzipped(fmu_dir / "LeadingHull.fmu"))
    assert fmu.initialize() == OK
    assert fmu.step(0.0, 0.1) == OK
    assert fmu.step(0.1 + 1e-12, 0.1) == OK  # rounding (t0 + k h against t += h) is not a gap
    assert fmu.step(0.5, 0.1) == ERROR
    expected = f"currentCommunicationPoint = 0.5 is not the FMU's time {0.1 + 1e-12 + 0.1:.17g}"
    assert expected in fmu.last[2], fmu.last
    fmu.free()


def test_the_towline_past_90_degrees_is_a_discard(fmu_dir):
    """The step cannot be completed for a physical reason: fmi2Discard, the reason logged; the
    instance is fine (its outputs can be read, and it terminates)."""
    fmu = RawFmu(Unzipped(fmu_dir / "Towline.fmu"))
    assert fmu.initialize() == OK
    assert fmu.set_real(["y2"], [2.0]) == OK  # 2 lengths sideways: past 90 degrees
    assert fmu.step(0.0, 0.1) == DISCARD
    assert fmu.last[:2] == (DISCARD, "logStatusDiscard") and "towline angle past 90 degrees" in fmu.last[2]
    status, (sin_gamma,) = fmu.get_real(["sin_gamma"])
    assert status == OK and sin_gamma > 1.0
    assert fmu.terminate() == OK
    fmu.free()


def test_every_binary_of_the_whole_tow_fmu_meets_manylinux2014(fmu_dir, tmp_path):
    """The whole-tow FMU: towfmu's container runtime (towfmu_container.c, binaries/linux64) and the
    binaries of the four FMUs inside (resources/<FMU>/binaries/linux64) need GLIBC_2.17 at most
    (fmu-manipulation-toolbox's runtime, which it replaces, needed GLIBC_2.34), are stripped, carry
    no build path and export the fmi2 functions only."""
    from towfmu.scenario import load_scenario
    from towfmu.ssp.pair_fmu import write_pair_fmu
    from towfmu.system import towing_pair

    if shutil.which("readelf") is None:
        pytest.skip("no readelf (binutils)")
    system = towing_pair(load_scenario(HERE.parent / "scenarios" / "unstable.json"))
    pair = write_pair_fmu(system, 0.01, tmp_path / "unstable_pair.fmu", fmu_dir)
    with zipfile.ZipFile(pair) as z:
        members = [m for m in z.namelist() if "binaries/linux64/" in m and m.endswith(".so")]
        z.extractall(tmp_path / "x", members)
    assert "binaries/linux64/unstable_pair.so" in members
    assert len(members) == 1 + 2 * 4  # the runtime; each FMU's loader and wrapper
    for member in members:
        _meets_the_baseline(tmp_path / "x" / member, toolchain())
    runtime = tmp_path / "x" / "binaries/linux64/unstable_pair.so"
    needed = subprocess.run(["readelf", "-d", str(runtime)], capture_output=True, text=True).stdout
    libraries = sorted(line.split("[")[1].rstrip("]") for line in needed.splitlines() if "(NEEDED)" in line)
    assert set(libraries) <= {"libc.so.6", "libdl.so.2", "libm.so.6", "libpthread.so.0"}, libraries

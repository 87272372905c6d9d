"""towfmu's loader (towfmu.fmu.loader): the FMUs load in hosts that are not Python.

A 40-line C host compiled here (no Python in it) loads an FMU's Linux binary,
instantiates it and steps it: with towfmu's loader this works with an empty
environment, with the building Python gone (the system's libpython is found), and
with PYTHONHOME right; with PYTHONHOME wrong (an empty folder, another Python's
prefix) or no usable Python at all, fmi2Instantiate returns NULL with one log line
saying what is wrong, and the host lives on. Without a C compiler the build still
succeeds and says what the FMUs need.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import towfmu.fmu.build as build
import towfmu.fmu.loader as fmu_loader
from towfmu.fmu.catalog import FMUS

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
from fmu_portability import pyenv_root  # noqa: E402

from towfmu.fmu.loader import PYTHON_MEMBER, PYTHONFMU_SUFFIX, compile_loader, find_compiler, python_library

HOST_C = r"""
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocate)(size_t, size_t); void (*release)(void *); void *step_finished; void *env;
} callbacks;
static void logger(void *env, const char *name, int status, const char *category, const char *message, ...)
{ printf("log %d %s: %s\n", status, category, message); }
int main(int argc, char **argv)
{   /* argv: binary, GUID, resources URI, value reference of an output */
    void *so = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!so) { printf("dlopen failed: %s\n", dlerror()); return 3; }
    void *(*instantiate)(const char *, int, const char *, const char *, const callbacks *, int, int) =
        dlsym(so, "fmi2Instantiate");
    int (*setup)(void *, int, double, double, int, double) = dlsym(so, "fmi2SetupExperiment");
    int (*enter)(void *) = dlsym(so, "fmi2EnterInitializationMode");
    int (*leave)(void *) = dlsym(so, "fmi2ExitInitializationMode");
    int (*step)(void *, double, double, int) = dlsym(so, "fmi2DoStep");
    int (*get)(void *, const unsigned *, size_t, double *) = dlsym(so, "fmi2GetReal");
    int (*terminate)(void *) = dlsym(so, "fmi2Terminate");
    void (*release)(void *) = dlsym(so, "fmi2FreeInstance");
    callbacks cb = { logger, calloc, free, NULL, NULL };
    void *c = instantiate("probe", 1, argv[2], argv[3], &cb, 0, 0);
    if (!c) { printf("instantiate returned NULL\n"); return 4; }
    unsigned vr = (unsigned)atoi(argv[4]);
    double value = -1;
    int s = setup(c, 0, 0.0, 0.0, 0, 0.0) | enter(c) | leave(c) | step(c, 0.0, 0.01, 1) | get(c, &vr, 1, &value);
    printf("status %d value %.17g\n", s, value);
    terminate(c); release(c);
    return s;
}
"""


@pytest.fixture(scope="module")
def host(tmp_path_factory) -> Path:
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler (cc, gcc or clang) on PATH")
    out = tmp_path_factory.mktemp("host")
    (out / "host.c").write_text(HOST_C)
    subprocess.run([cc, "-o", str(out / "host"), str(out / "host.c"), "-ldl"], check=True)
    return out / "host"


def _unpack(fmu: Path, into: Path) -> tuple:
    """Unzip fmu into `into`; (binary, guid, resources URI, value reference of 'tension')."""
    from fmpy import read_model_description

    with zipfile.ZipFile(fmu) as z:
        z.extractall(into)
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    binary = into / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    return binary, md.guid, (into / "resources").as_uri(), vr["tension"]


def _run(host: Path, binary: Path, guid: str, uri: str, vr: int, env=None) -> subprocess.CompletedProcess:
    env = {"PATH": "/usr/bin:/bin"} if env is None else env
    return subprocess.run(
        [str(host), str(binary), guid, uri, str(vr)], capture_output=True, text=True, env=env, timeout=60
    )


def test_the_build_puts_the_loader_in_place_of_pythonfmus_binary(fmu_dir):
    if find_compiler() is None:
        pytest.skip("no loader can be built here: no C compiler")
    python = python_library()
    for name in FMUS:
        with zipfile.ZipFile(fmu_dir / f"{name}.fmu") as z:
            members = set(z.namelist())
            loader = z.read(f"binaries/linux64/{name}.so")
            named = z.read(PYTHON_MEMBER).decode() if PYTHON_MEMBER in members else ""
        assert f"binaries/linux64/{name}{PYTHONFMU_SUFFIX}" in members
        assert b"found no usable libpython3.X.so.1.0" in loader
        assert b"/.pyenv/" not in loader and b"/usr/" in loader  # no build path: the Python is in resources/
        if not isinstance(python, str):
            assert named.splitlines()[:2] == [f"libpython={python.path}", f"home={python.home}"]


def test_a_c_host_runs_the_towline_with_an_empty_environment(fmu_dir, host, tmp_path):
    binary, guid, uri, vr = _unpack(fmu_dir / "Towline.fmu", tmp_path)
    done = _run(host, binary, guid, uri, vr, env={})
    assert done.returncode == 0, done.stdout + done.stderr
    # tension is the tension_parameter's default, 0.005
    assert "status 0 value 0.0050000000000000001" in done.stdout, done.stdout


def test_pythonfmus_own_binary_crashes_the_same_host(fmu_dir, host, tmp_path):
    """What the loader fixes: the Python wrapper alone in a host without Python."""
    binary, guid, uri, vr = _unpack(fmu_dir / "Towline.fmu", tmp_path)
    original = binary.with_name(binary.stem + PYTHONFMU_SUFFIX)
    if not original.exists():
        pytest.skip("the FMUs were built without the loader")
    done = _run(host, original, guid, uri, vr)
    assert done.returncode != 0 and "status 0" not in done.stdout


def _system_libpython() -> Path:
    for folder in ("/usr/local/lib", "/usr/lib/x86_64-linux-gnu", "/usr/lib64", "/usr/lib"):
        for minor in range(19, 9, -1):
            lib = Path(folder) / f"libpython3.{minor}.so.1.0"
            if (
                lib.exists()
                and (Path(folder).parent / f"lib/python3.{minor}/os.py").exists()
                or (lib.exists() and Path(f"/usr/lib/python3.{minor}/os.py").exists())
            ):
                return lib
    pytest.skip("no system libpython3.X.so.1.0 (3.10 or later) with its standard library")


def test_without_the_building_python_the_systems_libpython_is_used(fmu_dir, host, tmp_path):
    """The building interpreter gone (as on a colleague's machine): the loader finds the system's."""
    system = _system_libpython()
    binary, guid, uri, vr = _unpack(fmu_dir / "Towline.fmu", tmp_path)
    (tmp_path / PYTHON_MEMBER).write_text("libpython=/nonexistent/lib/libpython3.11.so.1.0\nhome=/nonexistent\n")
    done = _run(host, binary, guid, uri, vr, env={})
    assert done.returncode == 0, done.stdout + done.stderr
    assert "status 0 value 0.0050000000000000001" in done.stdout, (system, done.stdout)


def test_no_usable_python_is_a_null_instance_naming_what_was_tried(fmu_dir, host, tmp_path):
    """A loader that knows only the building Python (TOWFMU_BUILDING_PYTHON_ONLY), which is gone."""
    loader = compile_loader(tmp_path / "loader", defines=["TOWFMU_BUILDING_PYTHON_ONLY"])
    if loader.path is None:
        pytest.skip(loader.reason)
    binary, guid, uri, vr = _unpack(fmu_dir / "Towline.fmu", tmp_path / "fmu")
    shutil.copy2(loader.path, binary)
    (tmp_path / "fmu" / PYTHON_MEMBER).write_text("libpython=/nonexistent/lib/libpython3.0.so.1.0\nhome=/nonexistent\n")
    done = _run(host, binary, guid, uri, vr)
    assert done.returncode == 4, done.stdout + done.stderr  # not a signal: fmi2Instantiate returned NULL
    lines = [line for line in done.stdout.splitlines() if line.startswith("log ")]
    assert len(lines) == 1, done.stdout
    assert lines[0].startswith("log 3 logStatusError: towfmu: this FMU runs its model in CPython >= 3.10 and found no ")
    assert "tried /nonexistent/lib/libpython3.0.so.1.0 (not found)" in lines[0]
    assert "Install a shared CPython 3.10 or later" in lines[0]


@pytest.mark.parametrize("home", ["empty", "other"])
def test_a_wrong_pythonhome_is_a_null_instance_with_one_line(fmu_dir, host, tmp_path, home):
    """PYTHONHOME an empty folder, or the prefix of a Python of another version: the loader refuses
    before Python starts (Python itself would end the host: init_fs_encoding)."""
    python = python_library()
    if isinstance(python, str):
        pytest.skip(python)
    if home == "empty":
        wrong = tmp_path / "empty"
        wrong.mkdir()
    else:
        others = [p for p in Path(python.home).parent.glob("3.*") if p.name.split(".")[:2] != python.version.split(".")]
        if not others:
            pytest.skip("no Python of another version beside the building one")
        wrong = others[0]
    binary, guid, uri, vr = _unpack(fmu_dir / "Towline.fmu", tmp_path / "fmu")
    done = _run(host, binary, guid, uri, vr, env={"PATH": "/usr/bin:/bin", "PYTHONHOME": str(wrong)})
    assert done.returncode == 4, done.stdout + done.stderr  # not a signal, not a Python fatal error
    assert "Fatal Python error" not in done.stdout + done.stderr
    lines = [line for line in done.stdout.splitlines() if line.startswith("log ")]
    assert lines == [
        f"log 3 logStatusError: towfmu: PYTHONHOME={wrong} holds no standard library of Python {python.version} "
        f"(no {wrong}/lib/python{python.version}/os.py or encodings/): unset PYTHONHOME, or set it to that "
        f"Python's prefix {python.home}"
    ], done.stdout


def test_a_right_pythonhome_is_used(fmu_dir, host, tmp_path):
    python = python_library()
    if isinstance(python, str):
        pytest.skip(python)
    binary, guid, uri, vr = _unpack(fmu_dir / "Towline.fmu", tmp_path)
    done = _run(host, binary, guid, uri, vr, env={"PATH": "/usr/bin:/bin", "PYTHONHOME": python.home})
    assert done.returncode == 0 and "status 0 value 0.0050000000000000001" in done.stdout, done.stdout


def test_without_a_c_compiler_the_build_succeeds_and_says_what_the_fmus_need(monkeypatch, tmp_path, capsys):
    import build_fmus

    monkeypatch.setattr(fmu_loader, "toolchain", lambda: None)
    assert build_fmus.main(["--out", str(tmp_path), "Controller"]) == 0
    out = capsys.readouterr().out
    assert "note: the FMUs keep PythonFMU's Linux binary: no C compiler" in out and "LD_PRELOAD" in out
    with zipfile.ZipFile(tmp_path / "Controller.fmu") as z:
        assert "binaries/linux64/Controller" + PYTHONFMU_SUFFIX not in z.namelist()
        assert b"LD_PRELOAD" in z.read("documentation/index.html")
    # A compiler appearing changes the FMUs: they are rebuilt with the loader.
    monkeypatch.undo()
    if find_compiler() is not None:
        (outcome,) = build.build_all(tmp_path, ["Controller"])
        assert outcome.built and outcome.loader == ""


OLD_HOST = r"""
import ctypes, sys
so = ctypes.CDLL(sys.argv[1])
so.fmi2Instantiate.restype = ctypes.c_void_p
c = so.fmi2Instantiate(b"old", 1, sys.argv[2].encode(), sys.argv[3].encode(), None, 0, 0)
print("instance", c)
"""


def test_a_python_host_older_than_310_gets_a_null_instance_and_one_line(fmu_dir, tmp_path):
    """A CPython 3.9 process (pyenv's, if there is one) loading the FMU through ctypes: NULL, and
    the line says which Python is needed; the process exits normally."""
    root = pyenv_root()
    old = sorted(root.glob("versions/3.9.*/bin/python3")) if root is not None else []
    if not old:
        pytest.skip("no CPython 3.9 (pyenv) here")
    binary, guid, uri, _ = _unpack(fmu_dir / "Towline.fmu", tmp_path / "fmu")
    (tmp_path / "old_host.py").write_text(OLD_HOST)
    done = subprocess.run(
        [str(old[-1]), str(tmp_path / "old_host.py"), str(binary), guid, uri],
        capture_output=True, text=True, env={"PATH": "/usr/bin:/bin"}, timeout=60,
    )  # fmt: skip
    assert done.returncode == 0 and "instance None" in done.stdout, done.stdout + done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert line.startswith("towfmu: this FMU needs CPython 3.10 or later; the Python in this process is 3.9.")
    assert line.endswith(": run it in a newer Python")

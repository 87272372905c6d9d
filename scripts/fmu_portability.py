"""The FMUs' portability, measured: python scripts/fmu_portability.py [FMU_DIR] [--matrix]

Prints, for every native binary in FMU_DIR (default: the built fmus/), the GLIBC_, GLIBCXX_ and
CXXABI_ versions it needs (readelf -V), against manylinux2014's limits; with --matrix, the host
matrix of tests/test_fmu_portability.py: each CPython 3.10-3.13 found on the machine (pyenv's
versions, /usr/bin/python3.X) running tests/portable_host.py from a venv with fmpy and not towfmu
(made once under $TOWFMU_TEST_VENVS, default ~/.cache/towfmu/test-venvs), against this Python.
The test imports its helpers from here.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from importlib.metadata import version
from pathlib import Path
from typing import List, Optional, Tuple

ROOT = Path(__file__).resolve().parents[1]
HOST = ROOT / "tests" / "portable_host.py"
MINORS = (10, 11, 12, 13)
VENV_PACKAGES = ["numpy", "lxml", "attrs", "lark"]  # what fmpy's FMI 2 layer imports


class VenvError(Exception):
    """A venv with fmpy could not be made for an interpreter (no network, no venv module, ...)."""


def pyenv_root() -> Optional[Path]:
    if os.environ.get("PYENV_ROOT"):
        return Path(os.environ["PYENV_ROOT"])
    if shutil.which("pyenv"):
        done = subprocess.run(["pyenv", "root"], capture_output=True, text=True)
        if done.returncode == 0 and done.stdout.strip():
            return Path(done.stdout.strip())
    return Path.home() / ".pyenv"


def _version_key(path: Path) -> Tuple[int, ...]:
    return tuple(int(x) for x in re.findall(r"\d+", path.parent.parent.name)[:3])


def interpreters() -> List[Tuple[str, Optional[Path], str]]:
    """(test id, interpreter, reason if absent) for each CPython 3.10-3.13: pyenv's newest patch
    release of each minor version, and Debian's /usr/bin/python3.X."""
    root = pyenv_root()
    found = []
    for minor in MINORS:
        mine = []
        if root is not None:
            versions = [
                p
                for p in root.glob(f"versions/3.{minor}.*/bin/python3")
                if re.fullmatch(r"3\.\d+\.\d+", p.parent.parent.name)
            ]
            if versions:
                mine.append((f"pyenv-3.{minor}", max(versions, key=_version_key), ""))
        system = Path(f"/usr/bin/python3.{minor}")
        if system.exists():
            mine.append((f"system-3.{minor}", system, ""))
        found += mine or [(f"3.{minor}", None, f"no CPython 3.{minor} here (pyenv versions, /usr/bin/python3.{minor})")]
    return found


def _venv_root() -> Path:
    return Path(os.environ.get("TOWFMU_TEST_VENVS") or Path.home() / ".cache" / "towfmu" / "test-venvs")


def fmpy_venv(python: Path, tag: str) -> Path:
    """The python of a venv of `python` with fmpy (this one's version) and not towfmu, made once."""
    fmpy = version("fmpy")
    venv = _venv_root() / f"{tag}-fmpy{fmpy}"
    ready = venv / ".towfmu-ready"
    if not ready.exists():
        shutil.rmtree(venv, ignore_errors=True)
        venv.parent.mkdir(parents=True, exist_ok=True)
        steps = [
            [str(python), "-m", "venv", str(venv)],
            [
                str(venv / "bin" / "python"),
                "-m",
                "pip",
                "install",
                "-q",
                "--disable-pip-version-check",
                "--no-deps",
                f"fmpy=={fmpy}",
            ],
            [str(venv / "bin" / "python"), "-m", "pip", "install", "-q", "--disable-pip-version-check", *VENV_PACKAGES],
        ]
        for cmd in steps:
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
            if done.returncode != 0:
                raise VenvError(
                    f"cannot make a venv with fmpy for {python}: {' '.join(cmd[2:5])}: {done.stderr.strip()[-400:]}"
                )
        ready.write_text(f"{python}\n")
    return venv / "bin" / "python"


def run_host(python: Path, fmu_dir: Path, cwd: Path) -> dict:
    env = {"PATH": "/usr/bin:/bin", "HOME": str(Path.home())}  # no PYTHONPATH: towfmu must not be found
    done = subprocess.run(
        [str(python), str(HOST), str(fmu_dir)], capture_output=True, text=True, cwd=cwd, env=env, timeout=300
    )
    assert done.returncode == 0, f"{python}: exit {done.returncode}\n{done.stdout[-2000:]}\n{done.stderr[-3000:]}"
    return json.loads(done.stdout.strip().splitlines()[-1])


def binary_rows(fmu_dir: Path) -> List[Tuple[str, str, str, str]]:
    """(FMU, binary, the versions it needs, what exceeds manylinux2014) for every linux64 binary."""
    sys.path.insert(0, str(ROOT))
    from towfmu.fmu.toolchain import above_baseline, symbol_versions

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for fmu in sorted(Path(fmu_dir).glob("*.fmu")):
            with zipfile.ZipFile(fmu) as z:
                for member in z.namelist():
                    if "binaries/linux64/" in member and member.endswith(".so") and "resources/" not in member:
                        z.extract(member, tmp)
                        path = Path(tmp) / member
                        above = above_baseline(path)
                        rows.append(
                            (fmu.name, Path(member).name, " ".join(symbol_versions(path)), " ".join(above) or "-")
                        )
    return rows


def main(argv: Optional[List[str]] = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    matrix = "--matrix" in args
    args = [a for a in args if a != "--matrix"]
    fmu_dir = Path(args[0]) if args else ROOT / "fmus"
    print("| FMU | binary | symbol versions needed | above manylinux2014 |")
    print("|---|---|---|---|")
    for row in binary_rows(fmu_dir):
        print("| " + " | ".join(row) + " |")
    if matrix:
        with tempfile.TemporaryDirectory() as tmp:
            reference = run_host(Path(sys.executable), fmu_dir, Path(tmp))
            print()
            print("| host Python | interpreter | result |")
            print("|---|---|---|")
            for tag, python, absent in interpreters():
                if python is None:
                    print(f"| {tag} | - | skipped: {absent} |")
                    continue
                try:
                    got = run_host(fmpy_venv(python, tag), fmu_dir, Path(tmp))
                except (VenvError, AssertionError) as exc:
                    print(f"| {tag} | {python} | FAILED: {' '.join(str(exc).split())[:200]} |")
                    continue
                same = all(got["fmus"][n]["outputs"] == reference["fmus"][n]["outputs"] for n in reference["fmus"])
                restored = all(got["fmus"][n]["restored"] == got["fmus"][n]["outputs"] for n in got["fmus"])
                verdict = (
                    f"4 FMUs run; outputs = {reference['python']}'s bit for bit: {same}; state round trip exact: "
                    f"{restored}; towfmu importable: {got['towfmu_importable']}"
                )
                print(f"| {tag} ({got['python']}) | {python} | {verdict} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Make the FMUs' Linux binary loadable by hosts that are not Python processes.

The FMU's Python wrapper (towfmu's C wrapper, towfmu/fmu/native, or PythonFMU's own
binary) does not link libpython: in a C or C++ host (the ecos command line, fmuCheck,
a container runtime) its first Python call would crash the host.
:func:`compile_loader` builds a small C library (towfmu/fmu/sources/towfmu_loader.c)
that takes the binary's place: the build renames the wrapper ``<id>_pythonfmu.so``,
and in fmi2Instantiate the loader makes sure a CPython >= 3.10 is in the process (the
host's own; else the building interpreter's libpython, named in
``resources/towfmu_python.txt``; else the system's ``libpython3.X.so.1.0`` by soname
and in the usual library folders), checks that the home Python will use holds that
Python's standard library (PYTHONHOME included), then loads the wrapper and hands it
every FMI call. Where no usable Python is found, fmi2Instantiate logs one line (what
was tried, what to do) and returns NULL.

The loader is built by towfmu.fmu.toolchain (zig for glibc 2.17, or this machine's cc
with the moved libc symbols pinned): the same binary for every build, carrying no path.
Without a C compiler :func:`compile_loader` says why, and the FMUs keep the wrapper in
place of the loader (non-Python hosts then need ``LD_PRELOAD``).

The win64 binary is left alone (PythonFMU's, linked against ``python3.dll``, the
stable ABI's DLL, which Windows must find on PATH).
"""

from __future__ import annotations

import sys
import sysconfig
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence, Union

from towfmu.fmu.catalog import SOURCES_DIR
from towfmu.fmu.toolchain import toolchain

LOADER_SOURCE = SOURCES_DIR / "towfmu_loader.c"
#: PythonFMU's binary <id>.so is renamed <id> + this.
PYTHONFMU_SUFFIX = "_pythonfmu.so"


#: The building interpreter, for the loader: resources/towfmu_python.txt in each FMU.
PYTHON_MEMBER = "resources/towfmu_python.txt"
#: The CPython versions the FMUs run in: 3.10 and later (the stable ABI of the C wrapper).
MIN_PYTHON = (3, 10)


@dataclass(frozen=True)
class PythonLibrary:
    """The building interpreter's shared libpython: path (the file loaded), soname,
    home (sys.base_prefix), version ('3.11'), stdlib landmark (os.py)."""

    path: Path
    soname: str
    home: str
    version: str
    landmark: Path


@dataclass(frozen=True)
class Loader:
    """A compiled loader (path), or why there is none (reason); python: the building
    interpreter's libpython (tried first; None if it is not a shared build); toolchain: what built it."""

    path: Optional[Path]
    reason: str
    python: Optional[PythonLibrary]
    toolchain: str = ""

    @property
    def key(self) -> str:
        """What the loader makes an FMU depend on (part of the FMUs' build hash)."""
        if self.path is None:
            return "no loader"
        return f"{self.python_file()}|{self.toolchain}|{LOADER_SOURCE.read_text()}"

    def python_file(self) -> str:
        """The text of resources/towfmu_python.txt ("" when the building Python is not shared)."""
        p = self.python
        return "" if p is None else f"libpython={p.path}\nhome={p.home}\nversion={p.version}\n"


def python_library() -> Union[PythonLibrary, str]:
    """The building interpreter's shared libpython, or a reason why there is none."""
    if not sys.platform.startswith("linux"):
        return f"the loader is for Linux only (this is {sys.platform})"
    libdir = sysconfig.get_config_var("LIBDIR")
    soname = sysconfig.get_config_var("INSTSONAME") or ""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED") or not libdir or ".so" not in soname:
        return f"Python {sys.version.split()[0]} ({sys.executable}) is not a shared build (no libpython .so)"
    path = Path(libdir) / soname
    if not path.is_file():
        return f"no {soname} in {libdir}"
    landmark = Path(sysconfig.get_paths()["stdlib"]) / "os.py"
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    return PythonLibrary(path, soname, sys.base_prefix, version, landmark)


def find_compiler() -> Optional[str]:
    """The C compiler of the loader (towfmu.fmu.toolchain's: zig, or $CC, cc, gcc, clang), or None."""
    chain = toolchain()
    return " ".join(chain.cc) if chain is not None and chain.cc else None


def compile_loader(
    out_dir: Path, python: Union[PythonLibrary, str, None] = None, defines: Sequence[str] = ()
) -> Loader:
    """Compile the loader into out_dir/towfmu_loader.so; python: the building interpreter it tries
    first (default: this one's libpython; a string: none); defines: C macros (the tests' variants,
    TOWFMU_BUILDING_PYTHON_ONLY: no search of the system). A Loader with path None and the reason
    if no C compiler is found or it fails."""
    python = python_library() if python is None else python
    building = python if isinstance(python, PythonLibrary) else None
    chain = toolchain()
    if chain is None or not chain.cc:
        return Loader(None, "no C compiler (the ziglang package, cc, gcc or clang)", building)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / "towfmu_loader.so"
    code, messages = chain.compile("c", [LOADER_SOURCE], target, [f"-D{d}" for d in defines])
    if code != 0:
        return Loader(None, f"{chain.name} failed: {messages}", building)
    return Loader(target, "", building, chain.name)


def host_requirements(loader: Loader) -> str:
    """One paragraph: what a host needs to run FMUs built with (or without) the loader."""
    if loader.path is not None:
        first = ""
        if loader.python is not None:
            first = f"the building interpreter's ({loader.python.path}, named in {PYTHON_MEMBER}), then "
        return (
            "On Linux a host that is not a Python process needs no environment variables, only a shared CPython "
            "3.10 or later on the machine: the FMU loads it itself, trying " + first + "libpython3.X.so.1.0 "
            "(X from 19 down to 10) by soname and in /usr/local/lib, /usr/lib/x86_64-linux-gnu, /usr/lib64 and "
            "/usr/lib, and takes the first whose prefix holds its standard library. PYTHONHOME, if set, must "
            "be that Python's prefix. Where no usable Python is found, fmi2Instantiate returns NULL and logs one "
            "line naming what it tried. Python hosts use their own interpreter (CPython 3.10 or later)."
        )
    return (
        f"Built without towfmu's loader ({loader.reason}): on Linux a host that is not a Python process must "
        "preload libpython, LD_PRELOAD=<libpython3.X.so> PYTHONHOME=<its prefix>, or it crashes; Python hosts "
        "need nothing."
    )

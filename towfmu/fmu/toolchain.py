"""The compilers of the FMUs' native binaries (the Linux loader, the C wrapper), for manylinux2014.

A shared object built with this machine's compiler asks for the newest symbol versions of its
glibc and libstdc++ (GLIBC_2.34, GLIBCXX_3.4.30 on glibc 2.36 / GCC 12), and then does not load on
an older Linux (RHEL 8, SLES 15, Ubuntu 20.04). The FMUs' baseline is manylinux2014's:

    GLIBC_2.17, GLIBCXX_3.4.19, CXXABI_1.3.7 at most (:data:`BASELINE`).

:func:`toolchain` picks, in order:

1. zig's clang (the ``ziglang`` package from PyPI, extra ``build``), cross compiling for
   glibc 2.17 (``-target x86_64-linux-gnu.2.17``) and linking LLVM's libc++ statically: the
   binaries need GLIBC_2.17 at most and no libstdc++ at all;
2. this machine's ``cc`` / ``g++`` ($CC, $CXX), libstdc++ and libgcc linked statically and the
   loader's few libc symbols pinned to old versions (``.symver``): the loader meets the baseline,
   the C++ wrapper may not (its static libstdc++ calls the newest glibc's functions).

TOWFMU_TOOLCHAIN=system skips zig. Every binary is stripped (``-s``) and carries no build path
(``-ffile-prefix-map``); :func:`symbol_versions` reads what one needs (readelf or a small ELF
reader of its own), :func:`above_baseline` what exceeds the baseline.

Caches: zig keeps what it compiled (glibc 2.17's stubs, libc++) in $ZIG_GLOBAL_CACHE_DIR, else
$XDG_CACHE_HOME/zig, else ~/.cache/zig. Where that folder cannot be written (a read-only home),
:func:`cache_folder` gives a private temporary folder instead (created 0700, removed when the
process ends) and says so once per process on stderr; towfmu's wrapper cache
(towfmu.fmu.native) does the same.
"""

from __future__ import annotations

import atexit
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Dict, List, Optional, Tuple

#: manylinux2014's limits (PEP 599): the newest symbol version a binary may need, per library.
BASELINE: Dict[str, Tuple[int, ...]] = {"GLIBC": (2, 17), "GLIBCXX": (3, 4, 19), "CXXABI": (1, 3, 7)}
ZIG_TARGET = "x86_64-linux-gnu.2.17"
#: The linker's version script: the binaries export the fmi2* functions and nothing else.
EXPORTS = Path(__file__).resolve().parent / "native" / "exports.map"
_VERSION = re.compile(r"\b(GLIBC|GLIBCXX|CXXABI)_([0-9]+(?:\.[0-9]+)*)\b")


@dataclass(frozen=True)
class Toolchain:
    """name: what it is, for resources/towfmu_wrapper.txt; cc/cxx: the command prefixes;
    flags: for both (stripped, position independent, no build path); cxx_flags: C++ only;
    baseline: whether its binaries meet :data:`BASELINE` (the C++ wrapper included)."""

    name: str
    cc: Tuple[str, ...]
    cxx: Tuple[str, ...]
    flags: Tuple[str, ...]
    cxx_flags: Tuple[str, ...]
    c_flags: Tuple[str, ...]
    baseline: bool
    zig: bool = False

    def compile(self, language: str, sources: List[Path], out: Path, extra: List[str]) -> Tuple[int, str]:
        """Compile and link a shared library (language 'c' or 'c++'); (return code, messages)."""
        head = list(self.cc if language == "c" else self.cxx)
        flags = list(self.flags) + list(self.cxx_flags if language == "c++" else self.c_flags)
        prefix_maps = sorted({str(Path(s).resolve().parent) for s in sources})
        flags += [f"-ffile-prefix-map={p}=." for p in prefix_maps]
        flags.append(f"-Wl,--version-script={EXPORTS}")  # only the fmi2 functions are exported
        cmd = [*head, *map(str, sources), "-o", str(out), *flags, *extra]
        done = subprocess.run(cmd, capture_output=True, text=True, env=_zig_environment() if self.zig else None)
        return done.returncode, (done.stderr.strip() or done.stdout.strip())[-3000:]


_COMMON = ("-O2", "-shared", "-fPIC", "-fvisibility=hidden", "-s")


def _zig() -> Optional[Toolchain]:
    if importlib.util.find_spec("ziglang") is None:
        return None
    try:
        from importlib.metadata import version

        v = version("ziglang")
    except Exception:  # noqa: BLE001 - metadata missing: still usable
        v = "?"
    zig = (sys.executable, "-m", "ziglang")
    return Toolchain(
        f"zig {v} cc/c++ -target {ZIG_TARGET} (libc++ static)",
        (*zig, "cc", "-target", ZIG_TARGET),
        (*zig, "c++", "-target", ZIG_TARGET),
        _COMMON,
        # -z nodelete: zig's shared objects do not run __cxa_finalize at dlclose, so the C++ wrapper's
        # static destructors would stay registered with exit() after an unload and crash the host at
        # exit; never unloaded (as Python's extension modules), they run at exit with the code mapped.
        ("-std=c++17", "-Wl,-z,nodelete"),
        ("-ldl", "-lpthread"),
        True,
        True,
    )


def _system() -> Optional[Toolchain]:
    cc = next(
        (
            shutil.which(n)
            for n in (os.environ.get("CC", "").split(" ")[0], "cc", "gcc", "clang")
            if n and shutil.which(n)
        ),
        None,
    )
    cxx = next(
        (shutil.which(n) for n in (os.environ.get("CXX", ""), "g++", "c++", "clang++") if n and shutil.which(n)), None
    )
    if cc is None and cxx is None:
        return None
    return Toolchain(
        f"{Path(cxx or cc).name} (this machine's glibc; libstdc++ and libgcc static)",
        (cc,) if cc else (),
        (cxx,) if cxx else (),
        _COMMON,
        ("-std=c++17", "-static-libstdc++", "-static-libgcc"),
        ("-DTOWFMU_PIN_GLIBC", "-ldl", "-lpthread"),
        False,
    )


_PRIVATE: List[Path] = []  # this process's private temporary folder, once made
_WARNED: List[str] = []


def private_folder(name: str) -> Path:
    """<this process's private temporary folder>/name, created: the folder is made once (mode 0700,
    tempfile.mkdtemp) and removed, with everything in it, when the process ends."""
    if not _PRIVATE:
        folder = Path(tempfile.mkdtemp(prefix="towfmu_build_cache_"))
        atexit.register(shutil.rmtree, folder, True)
        _PRIVATE.append(folder)
    path = _PRIVATE[0] / name
    path.mkdir(mode=0o700, exist_ok=True)
    return path


def _writable(folder: Path) -> Optional[str]:
    """None if folder exists or can be made, and a file can be written in it; else why not."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".towfmu-probe-")
        os.close(fd)
        os.unlink(probe)
        return None
    except OSError as exc:
        return exc.strerror or str(exc)


def cache_folder(preferred: Path, name: str) -> Path:
    """preferred if it can be written, else :func:`private_folder` (name): saying so, once per
    process, as one line on stderr."""
    why = _writable(preferred)
    if why is None:
        return preferred
    if not _WARNED:
        _WARNED.append(str(preferred))
        print(
            f"warning: cannot write the compile cache {preferred} ({why}): building in a private temporary "
            "folder, removed afterwards (set TOWFMU_NATIVE_CACHE and ZIG_GLOBAL_CACHE_DIR to a writable folder "
            "to keep the compiled code)",
            file=sys.stderr,
        )
    return private_folder(name)


def zig_cache() -> Path:
    """zig's global cache folder: $ZIG_GLOBAL_CACHE_DIR, else $XDG_CACHE_HOME/zig, else ~/.cache/zig."""
    if os.environ.get("ZIG_GLOBAL_CACHE_DIR"):
        return Path(os.environ["ZIG_GLOBAL_CACHE_DIR"])
    if os.environ.get("XDG_CACHE_HOME"):
        return Path(os.environ["XDG_CACHE_HOME"]) / "zig"
    return Path.home() / ".cache" / "zig"


def _zig_environment() -> Optional[Dict[str, str]]:
    """zig's environment: this one (None) if its cache can be written, else one with its caches in
    a private temporary folder."""
    preferred = zig_cache()
    folder = cache_folder(preferred, "zig")
    if folder == preferred:
        return None
    return {**os.environ, "ZIG_GLOBAL_CACHE_DIR": str(folder), "ZIG_LOCAL_CACHE_DIR": str(folder)}


@cache
def toolchain() -> Optional[Toolchain]:
    """The toolchain the FMUs' native binaries are built with (see the module docstring), or None."""
    if os.environ.get("TOWFMU_TOOLCHAIN", "") != "system":
        zig = _zig()
        if zig is not None:
            return zig
    return _system()


def symbol_versions(path: Path) -> List[str]:
    """The GLIBC_, GLIBCXX_ and CXXABI_ versions a binary needs ('GLIBC_2.17', ...), sorted by version."""
    readelf = shutil.which("readelf")
    if readelf is not None:
        text = subprocess.run([readelf, "-V", "--wide", str(path)], capture_output=True, text=True).stdout
    else:  # no binutils: the version names are strings in .gnu.version_r (dynstr)
        text = Path(path).read_bytes().decode("latin-1")
    found = {(m.group(1), tuple(int(x) for x in m.group(2).split("."))) for m in _VERSION.finditer(text)}
    return [f"{lib}_{'.'.join(map(str, v))}" for lib, v in sorted(found)]


def above_baseline(path: Path) -> List[str]:
    """The symbol versions of the binary newer than :data:`BASELINE` ([] when it meets it)."""
    out = []
    for name in symbol_versions(path):
        lib, _, v = name.partition("_")
        if tuple(int(x) for x in v.split(".")) > BASELINE[lib]:
            out.append(name)
    return out

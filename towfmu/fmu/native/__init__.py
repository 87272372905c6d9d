"""towfmu's C wrapper for the pythonfmu slaves: compile it (once) for the FMUs' binaries.

towfmu_export.cpp is pythonfmu 0.7.0's FMI 2.0 wrapper (MIT, LICENSE-pythonfmu)
changed as its header says: integer statuses from the slave (fmi2Error, fmi2Discard
become possible), no fmi2Fatal crash afterwards, no leak per instantiation, a
Python thread state kept per host thread, cached methods. It is compiled for
CPython's stable ABI (Py_LIMITED_API = 3.10): one binary runs in every CPython
3.10 and later, whichever Python built it. Like PythonFMU's binary it is not linked
to libpython: towfmu's loader (towfmu.fmu.loader), in its place in the FMU, puts
Python in the process first and hands it every call.

The compiler is towfmu.fmu.toolchain's (zig for glibc 2.17 when the ``ziglang``
package is installed, else this machine's g++ with libstdc++ linked statically).
The library is cached in $TOWFMU_NATIVE_CACHE (default ~/.cache/towfmu/native) under
the hash of its sources, the headers and the toolchain; where that folder cannot be
written (a read-only home) it is built in a private temporary folder instead, removed when
the process ends, with one warning (towfmu.fmu.toolchain.cache_folder). TOWFMU_NATIVE=0
turns it off (pythonfmu's binary is kept).
"""

from __future__ import annotations

import hashlib
import os
import sys
import sysconfig
import warnings
from functools import cache
from pathlib import Path
from typing import List, Optional

from towfmu.fmu.toolchain import cache_folder, toolchain

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "towfmu_export.cpp"
HEADERS = sorted((HERE / "fmi").glob("*.h"))
EXPORTS = HERE / "exports.map"  # the linker's version script (towfmu.fmu.toolchain)


def platform() -> str:
    """The FMI binaries folder of this platform (linux64, win64, darwin64)."""
    from pythonfmu.osutil import get_platform

    return get_platform()


def extension() -> str:
    from pythonfmu.osutil import get_lib_extension

    return f".{get_lib_extension()}"


def _flags() -> List[str]:
    include = sysconfig.get_paths()["include"]
    return [f"-I{include}", f"-I{HERE}"]


def source_hash() -> str:
    """Hash of the wrapper's sources, the Python headers it is compiled with and the toolchain."""
    chain = toolchain()
    h = hashlib.sha256(f"{sys.version}|{' '.join(_flags())}|{chain.name if chain else ''}|{chain}".encode())
    for path in (SOURCE, EXPORTS, *HEADERS):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _cache_dir() -> Path:
    env = os.environ.get("TOWFMU_NATIVE_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "towfmu" / "native"


@cache
def library() -> Optional[Path]:
    """The compiled wrapper for this platform, or None (with a warning) if it cannot be built."""
    if os.environ.get("TOWFMU_NATIVE", "1") == "0":
        return None
    if platform() != "linux64":
        warnings.warn(f"towfmu's C wrapper is built on linux64 only; {platform()} keeps pythonfmu's", stacklevel=2)
        return None
    name = f"towfmu_export-{source_hash()}{extension()}"
    target = _cache_dir() / name
    if target.exists():  # built before (a read-only cache may hold it)
        return target
    chain = toolchain()
    if chain is None or not chain.cxx:
        warnings.warn(
            "no C++ compiler (the ziglang package, $CXX, g++, c++): the FMUs keep pythonfmu's wrapper, which "
            "can only answer fmi2OK, fmi2Discard or fmi2Fatal (pip install ziglang, or install g++, for towfmu's)",
            stacklevel=2,
        )
        return None
    target = cache_folder(_cache_dir(), "native") / name
    if target.exists():
        return target
    tmp = target.with_suffix(f".{os.getpid()}.tmp")
    code, messages = chain.compile("c++", [SOURCE], tmp, _flags())
    if code != 0:
        tmp.unlink(missing_ok=True)
        warnings.warn(
            f"compiling towfmu's C wrapper failed ({chain.name}); the FMUs keep pythonfmu's wrapper:\n{messages}",
            stacklevel=2,
        )
        return None
    tmp.replace(target)
    return target

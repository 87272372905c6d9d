"""A read-only home: ``towfmu build`` compiles in a private temporary folder and says so once.

Before, ``towfmu build`` with a read-only HOME stopped with ``error: [Errno 30] Read-only file
system: '.../.cache'`` (the C wrapper's compile cache, towfmu.fmu.native); zig's own cache is in
~/.cache/zig too. Now a cache that cannot be written is replaced by a private temporary folder
(mode 0700, removed when the process ends: towfmu.fmu.toolchain.cache_folder), with one warning
line per process. The read-only home is a read-only tmpfs (as root) or a folder without write
permission (as another user).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from importlib.util import find_spec
from pathlib import Path

import pytest

from towfmu.fmu.build import WRAPPER_MEMBER

ROOT = Path(__file__).resolve().parents[1]
WARNING = "warning: cannot write the compile cache "


@pytest.fixture
def readonly_home(tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    if os.geteuid() == 0:  # root writes anywhere a permission allows: a read-only mount
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "none", str(home)], capture_output=True)
        if done.returncode != 0:
            pytest.skip(f"root, and a read-only tmpfs cannot be mounted here: {done.stderr.decode().strip()}")
        try:
            yield home, "Read-only file system"
        finally:
            subprocess.run(["umount", str(home)], check=False)
    else:
        home.chmod(0o555)
        try:
            yield home, "Permission denied"
        finally:
            home.chmod(0o755)


def _run(home: Path, code: str, toolchain: str = "") -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("TOWFMU_NATIVE_CACHE", "ZIG_GLOBAL_CACHE_DIR",
                                                            "ZIG_LOCAL_CACHE_DIR", "XDG_CACHE_HOME")}  # fmt: skip
    env.update(HOME=str(home), PYTHONPATH=str(ROOT), TOWFMU_TOOLCHAIN=toolchain)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)


PROBE = """
import os, stat
from towfmu.fmu import toolchain
private = toolchain._PRIVATE[0]
print(private)
print(oct(stat.S_IMODE(os.stat(private).st_mode)))
"""


def _private(done: subprocess.CompletedProcess) -> Path:
    *_, folder, mode = done.stdout.split()
    assert mode == "0o700"
    return Path(folder)


def test_the_c_wrapper_is_built_in_a_private_folder(readonly_home):
    home, reason = readonly_home
    code = "from towfmu.fmu import native\nprint(native.library())\n" + PROBE
    done = _run(home, code, toolchain="system")  # this machine's g++: seconds (zig's libc++: minutes)
    assert done.returncode == 0, done.stderr
    library = Path(done.stdout.split()[0])
    private = _private(done)
    assert library.parent == private / "native" and library.name.startswith("towfmu_export-")
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert lines == [
        f"{WARNING}{home}/.cache/towfmu/native ({reason}): building in a private temporary folder, removed "
        "afterwards (set TOWFMU_NATIVE_CACHE and ZIG_GLOBAL_CACHE_DIR to a writable folder to keep the compiled code)"
    ], done.stderr
    assert not private.exists()  # removed when the process ended


def test_zig_compiles_in_a_private_cache_and_the_warning_is_given_once(readonly_home, tmp_path):
    home, _ = readonly_home
    if find_spec("ziglang") is None:
        pytest.skip("ziglang is not installed (pip install towfmu[build])")
    out = tmp_path / "runtime.so"
    code = (
        "from pathlib import Path\n"
        "from towfmu.fmu import native, toolchain\n"
        "from towfmu.ssp.pair_fmu import compile_runtime\n"
        f"compile_runtime(Path({str(out)!r}))\n"
        f"compile_runtime(Path({str(out)!r}))\n"
        "toolchain.cache_folder(native._cache_dir(), 'native')\n"  # a second unwritable cache: no second warning
        "assert (toolchain._PRIVATE[0] / 'zig').is_dir()\n" + PROBE
    )
    done = _run(home, code)
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith(f"{WARNING}{home}/.cache/zig "), done.stderr
    assert out.stat().st_size > 0
    assert not _private(done).exists()


def test_towfmu_build_succeeds_with_a_read_only_home(readonly_home, tmp_path):
    home, reason = readonly_home
    if shutil.which("g++") is None and shutil.which("c++") is None:
        pytest.skip("no C++ compiler")
    out = tmp_path / "fmus"
    code = (
        f"import sys\nfrom towfmu.cli import main\nsys.exit(main.main(['build', '--out', {str(out)!r}, 'Towline']))\n"
    )
    done = _run(home, code, toolchain="system")
    assert done.returncode == 0, done.stdout + done.stderr
    assert reason in done.stderr and "Errno" not in done.stderr + done.stdout
    assert sum(line.startswith(WARNING) for line in done.stderr.splitlines()) == 1
    assert (out / "Towline.fmu").exists()
    with zipfile.ZipFile(out / "Towline.fmu") as z:
        assert z.read(WRAPPER_MEMBER).startswith(b"towfmu native")  # towfmu's wrapper, not pythonfmu's

"""Hostile environments (issue 19): a shared machine, a read-only cache, archives and FMUs that are
not what they say, two writers into one folder, planted links, a hung FMU step.

Real files and real processes: a library planted in a sticky shared folder owned by another uid
(root only: os.chown), a read-only tmpfs cache (root only: mount; else skipped), zip bombs built
here, two `towfmu run` processes into one folder, a swapped FMU, a planted symbolic link, and an
FMU built from the real script with a sleep in its step (tests/fault_fmus.py).
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import json
import os
import platform
import re
import shutil
import signal
import stat
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from towfmu.archives import ArchiveError, check_archive, extract_archive
from towfmu.errors import FmuMismatchError

ROOT = Path(__file__).resolve().parents[1]
IS_ROOT = hasattr(os, "geteuid") and os.geteuid() == 0
FMU_NAMES = ("TrailingHull", "LeadingHull", "Towline", "Controller")


def _env(tmp: Path, **extra: str) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("TOWFMU_ARCHIVE_")}
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env["TMPDIR"] = str(tmp)
    env["MPLBACKEND"] = "Agg"
    env.update(extra)
    return env


def _towfmu(*args: str, env: dict, timeout: float = 300, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "towfmu", *args], capture_output=True, text=True, env=env, timeout=timeout, cwd=cwd
    )


def _err_lines(proc: subprocess.CompletedProcess) -> list[str]:
    return [line for line in proc.stderr.splitlines() if line.strip()]


def _fmu_copy(src: Path, dst: Path) -> Path:
    dst.mkdir(parents=True, exist_ok=True)
    for name in FMU_NAMES:
        shutil.copy2(src / f"{name}.fmu", dst / f"{name}.fmu")
    return dst


def _rewrite_zip(src: Path, dst: Path, drop: tuple = (), change=None, add: dict | None = None) -> Path:
    """A copy of a zip without the members ``drop``, ``change(name, data) -> data`` applied, ``add`` added."""
    tmp = dst.with_name(dst.name + ".part")
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            if info.filename in drop:
                continue
            data = zin.read(info)
            if change is not None:
                data = change(info.filename, data)
            zout.writestr(info, data)
        for name, data in (add or {}).items():
            zout.writestr(name, data)
    tmp.replace(dst)
    return dst


@contextlib.contextmanager
def _tmpfs(path: Path, options: str):
    """A tmpfs mounted at path (root only), unmounted at the end; skips the test where mount fails."""
    path.mkdir(parents=True, exist_ok=True)
    if not IS_ROOT or shutil.which("mount") is None:
        pytest.skip("mounting a tmpfs needs root")
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)], capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], capture_output=True)


# -- 1. nothing loaded from where others can write ---------------------------------------------------------------
def _old_cache_name() -> str:
    """The name the run-time compile of towfmu < issue 19 used for its shared object."""
    source = ROOT / "towfmu" / "master" / "_hotloop.c"
    digest = hashlib.sha256(source.read_bytes()).hexdigest()[:16]
    return f"hotloop-{digest}-{platform.machine()}-{sys.implementation.cache_tag}.so"


@pytest.mark.skipif(not IS_ROOT, reason="planting a folder owned by another uid needs root (os.chown)")
def test_a_library_planted_in_a_shared_temp_folder_is_never_loaded(fmu_dir, tmp_path):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler to build the planted library")
    shared = tmp_path / "shared"  # a sticky, world-writable temp folder, as /tmp
    shared.mkdir()
    shared.chmod(0o1777)
    marker = tmp_path / "planted-ran"
    planted_c = tmp_path / "planted.c"
    planted_c.write_text(
        "#include <stdio.h>\n"
        f'__attribute__((constructor)) static void planted(void) {{ FILE *f = fopen("{marker}", "w"); '
        'if (f) { fputs("ran", f); fclose(f); } }\n'
        "long long towfmu_run(void) { return 0; }\nlong long towfmu_run_once(void) { return -1; }\n"
    )
    other_uid = 54321
    planted_dirs = [shared / f"towfmu-{os.getuid()}", tmp_path / "cache" / "towfmu"]
    for folder in planted_dirs:  # the old fallback and the old cache, with the old name, owned by another user
        folder.mkdir(parents=True)
        lib = folder / _old_cache_name()
        subprocess.run([cc, "-shared", "-fPIC", "-o", str(lib), str(planted_c)], check=True)
        for p in (lib, folder):
            os.chown(p, other_uid, other_uid)
        folder.chmod(0o777)
    no_compiler = tmp_path / "bin"  # PATH without cc, gcc or clang
    no_compiler.mkdir()
    env = _env(shared, PATH=str(no_compiler), XDG_CACHE_HOME=str(tmp_path / "cache"))
    env.pop("CC", None)
    out = tmp_path / "out"
    code = (
        "import sys, towfmu\n"
        "from towfmu.master import hotloop\n"
        "r = towfmu.simulate('stable', fmu_dir=sys.argv[1], stop_time=2)\n"
        "lib = hotloop.library()\n"
        "print(r.completed, r.extras['loop'], lib.module.__file__ if lib else hotloop.unavailable_reason())\n"
    )
    api = subprocess.run([sys.executable, "-c", code, str(fmu_dir)], capture_output=True, text=True, env=env, cwd=ROOT)
    assert api.returncode == 0, api.stderr
    run = _towfmu("run", "stable", "--stop-time", "2", "--out", str(out), "--no-plots", "--quiet",
                  "--fmu-dir", str(fmu_dir), env=env)  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert not marker.exists(), "the planted library's constructor ran"
    completed, loop, where = api.stdout.split(maxsplit=2)
    assert completed == "True"
    from towfmu.master import hotloop

    if hotloop.library() is not None:  # built at install time: used without any compiler on PATH
        assert loop == "compiled" and Path(where.strip()).parent == ROOT / "towfmu" / "master"
    else:
        assert loop == "python"
    assert sorted(p.name for p in shared.iterdir()) == [f"towfmu-{os.getuid()}"]  # nothing written to the shared folder


def test_the_compiled_loop_is_imported_from_the_package_and_never_compiled():
    from towfmu.master import hotloop

    text = (ROOT / "towfmu" / "master" / "hotloop.py").read_text()
    for word in ("subprocess", "tempfile", "gettempdir", "PyDLL", "CDLL"):
        assert word not in text, word
    if hotloop.library() is None:
        pytest.skip(f"no compiled loop: {hotloop.unavailable_reason()}")
    module = Path(hotloop.library().module.__file__)
    assert module.parent == Path(hotloop.__file__).parent
    assert module.stat().st_uid == os.getuid() and not module.stat().st_mode & (stat.S_IWGRP | stat.S_IWOTH)


def test_without_the_extension_the_python_loop_runs_with_the_same_numbers(fmu_dir, tmp_path):
    env = _env(tmp_path, TOWFMU_HOTLOOP="0")
    code = (
        "import sys, towfmu\nfrom towfmu.master import hotloop\n"
        "r = towfmu.simulate('unstable', fmu_dir=sys.argv[1], stop_time=5)\n"
        "print(r.extras['loop'], hotloop.unavailable_reason(), r['y2'][-1].hex())\n"
    )
    proc = subprocess.run([sys.executable, "-c", code, str(fmu_dir)], capture_output=True, text=True, env=env, cwd=ROOT)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    loop, *reason, last = proc.stdout.split()
    assert loop == "python" and "TOWFMU_HOTLOOP=0" in " ".join(reason)
    import towfmu

    assert towfmu.simulate("unstable", fmu_dir=fmu_dir, stop_time=5)["y2"][-1].hex() == last


# -- 2. a read-only cache never stops a run ----------------------------------------------------------------------
def test_a_read_only_cache_and_home_never_stop_a_run(fmu_dir, tmp_path):
    with _tmpfs(tmp_path / "ro", "ro,size=1m") as ro:
        with pytest.raises(OSError):  # really read-only, even for root
            (ro / "probe").write_text("x")
        env = _env(tmp_path, XDG_CACHE_HOME=str(ro), HOME=str(ro), TOWFMU_CACHE=str(ro / "towfmu"),
                   TOWFMU_NATIVE_CACHE=str(ro / "native"))  # fmt: skip
        out = tmp_path / "out"
        run = _towfmu("run", "stable", "--stop-time", "5", "--out", str(out), "--no-plots", "--quiet",
                      "--fmu-dir", str(fmu_dir), env=env)  # fmt: skip
        assert run.returncode == 0, run.stderr
        assert len(_err_lines(run)) <= 1
        assert (out / "timeseries.csv").is_file()
        code = "import sys, towfmu\nr = towfmu.simulate('stable', fmu_dir=sys.argv[1], stop_time=2)\nprint(r.completed)"
        api = subprocess.run([sys.executable, "-c", code, str(fmu_dir)], capture_output=True, text=True, env=env)
        assert api.returncode == 0 and api.stdout.strip() == "True", api.stderr
        assert len(_err_lines(api)) <= 1


# -- 3. archive limits -------------------------------------------------------------------------------------------
def test_the_real_archives_fit_the_limits(fmu_dir):
    archives = sorted(fmu_dir.glob("*.fmu")) + sorted(fmu_dir.glob("*.ssp"))
    assert len(archives) >= 5
    for path in archives:
        check_archive(path, nested=path.suffix == ".ssp")
        with zipfile.ZipFile(path) as z:  # as docs/faults.md says: far under every limit
            infos = z.infolist()
            assert len(infos) < 200 and sum(i.file_size for i in infos) < 10e6
            assert max(i.file_size / max(i.compress_size, 1) for i in infos) < 20


def _bomb(path: Path, member: str = "resources/zeros.bin", mib: int = 64) -> Path:
    with zipfile.ZipFile(path, "a", zipfile.ZIP_DEFLATED) as z, z.open(member, "w") as f:
        chunk = bytes(2**20)
        for _ in range(mib):
            f.write(chunk)
    return path


def test_a_zip_bomb_ssp_is_refused_before_extraction(fmu_dir, tmp_path):
    bomb = _bomb(shutil.copy(fmu_dir / "stable.ssp", tmp_path / "bomb.ssp"))
    assert bomb.stat().st_size < 3 * 2**20  # 64 MiB of zeros in well under a megabyte more
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    run = _towfmu("run", str(bomb), "--out", str(tmp_path / "out"), "--no-plots", "--quiet", env=_env(tmp))
    lines = _err_lines(run)
    assert run.returncode == 2 and len(lines) == 1, run.stderr
    assert str(bomb) in lines[0] and "'resources/zeros.bin'" in lines[0] and "TOWFMU_ARCHIVE_MAX_RATIO" in lines[0]
    assert list(tmp.iterdir()) == []  # nothing extracted, no temporary folder left
    # the size limit, with the ratio raised: the same one line
    env = _env(tmp, TOWFMU_ARCHIVE_MAX_RATIO="1e9", TOWFMU_ARCHIVE_MAX_BYTES=str(32 * 2**20))
    run = _towfmu("run", str(bomb), "--out", str(tmp_path / "out"), "--no-plots", "--quiet", env=env)
    assert run.returncode == 2 and "'resources/zeros.bin'" in run.stderr and "TOWFMU_ARCHIVE_MAX_BYTES" in run.stderr
    assert list(tmp.iterdir()) == []


def test_a_zip_bomb_fmu_is_refused_by_the_master(fmu_dir, tmp_path):
    fmus = _fmu_copy(fmu_dir, tmp_path / "fmus")
    _bomb(fmus / "Towline.fmu", "resources/padding.bin", mib=32)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    run = _towfmu("run", "stable", "--fmu-dir", str(fmus), "--out", str(tmp_path / "out"), "--no-plots", "--quiet",
                  env=_env(tmp))  # fmt: skip
    lines = _err_lines(run)
    assert run.returncode == 1 and len(lines) == 1, run.stderr
    assert "Towline.fmu" in lines[0] and "'resources/padding.bin'" in lines[0]
    assert list(tmp.iterdir()) == []
    # raised by the environment variable, it loads (and the run goes on)
    env = _env(tmp, TOWFMU_ARCHIVE_MAX_RATIO="1e6")
    run = _towfmu("run", "stable", "--fmu-dir", str(fmus), "--out", str(tmp_path / "out"), "--no-plots", "--quiet",
                  "--stop-time", "1", "--no-linearize", env=env)  # fmt: skip
    assert run.returncode == 0, run.stderr


def test_the_member_limit_and_a_bad_variable(fmu_dir, tmp_path, monkeypatch):
    monkeypatch.setenv("TOWFMU_ARCHIVE_MAX_MEMBERS", "10")
    members = len(zipfile.ZipFile(fmu_dir / "TrailingHull.fmu").namelist())
    assert members > 10
    with pytest.raises(ArchiveError, match=rf"TrailingHull.fmu: member .*more than 10 members \({members}\)"):
        check_archive(fmu_dir / "TrailingHull.fmu")
    monkeypatch.setenv("TOWFMU_ARCHIVE_MAX_MEMBERS", "many")
    with pytest.raises(ArchiveError, match="TOWFMU_ARCHIVE_MAX_MEMBERS: expected a positive number"):
        check_archive(fmu_dir / "TrailingHull.fmu")


def test_a_failed_extraction_leaves_no_folder(fmu_dir, tmp_path, monkeypatch):
    # a bad CRC: one byte of a stored member's data changed
    bad = tmp_path / "bad.fmu"
    with zipfile.ZipFile(fmu_dir / "TrailingHull.fmu") as z:
        info = z.getinfo("modelDescription.xml")
    data = bytearray((fmu_dir / "TrailingHull.fmu").read_bytes())
    with zipfile.ZipFile(fmu_dir / "TrailingHull.fmu") as z:
        z.fp.seek(info.header_offset + 26)
        n, m = int.from_bytes(z.fp.read(2), "little"), int.from_bytes(z.fp.read(2), "little")
    start = info.header_offset + 30 + n + m + info.compress_size // 2
    data[start] ^= 0xFF
    bad.write_bytes(bytes(data))
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)  # TMPDIR read again
    with pytest.raises(ArchiveError, match="member 'modelDescription.xml'"):
        extract_archive(bad)
    assert list(tmp.iterdir()) == []
    from towfmu.errors import FmuMissingError
    from towfmu.master.fmu_instance import load_fmu

    with pytest.raises(FmuMissingError, match="bad.fmu"):
        load_fmu(bad)
    assert list(tmp.iterdir()) == []
    # a full temporary folder
    with _tmpfs(tmp_path / "small", "size=64k") as small:
        monkeypatch.setenv("TMPDIR", str(small))
        monkeypatch.setattr(tempfile, "tempdir", None)
        with pytest.raises(ArchiveError, match="No space left on device"):
            extract_archive(fmu_dir / "TrailingHull.fmu")
        assert list(small.iterdir()) == []
    monkeypatch.setattr(tempfile, "tempdir", None)


# -- 4. one writer per output folder ---------------------------------------------------------------------------
def test_two_runs_into_one_folder(fmu_dir, tmp_path):
    out = tmp_path / "out"
    env = _env(tmp_path)
    first = subprocess.Popen(
        [sys.executable, "-m", "towfmu", "run", "stable", "--out", str(out), "--stop-time", "20000", "--no-plots",
         "--quiet", "--no-linearize", "--fmu-dir", str(fmu_dir)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT,
    )  # fmt: skip
    try:
        lock = out / ".towfmu.lock"
        end = time.monotonic() + 60
        while time.monotonic() < end and not (lock.exists() and lock.read_text().strip()):
            time.sleep(0.02)
        t0 = time.monotonic()
        second = _towfmu("run", "unstable", "--out", str(out), "--no-plots", "--quiet", "--fmu-dir", str(fmu_dir),
                         env=env)  # fmt: skip
        assert time.monotonic() - t0 < 20  # at once, not after the first one
        assert first.poll() is None, "the first run ended before the second started"
        lines = _err_lines(second)
        assert second.returncode == 2 and len(lines) == 1, second.stderr
        assert lines[0].startswith("error: --out: ") and str(out) in lines[0] and f"pid {first.pid}" in lines[0]
        csv = out / "timeseries.csv"
        end = time.monotonic() + 60
        while time.monotonic() < end and not (csv.exists() and csv.stat().st_size > 20_000):
            time.sleep(0.05)
    finally:
        first.send_signal(signal.SIGTERM)
        _, err = first.communicate(timeout=60)
    assert first.returncode == 143, err
    assert json.loads((out / "scenario.json").read_text())["name"] == "stable"
    t = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1, usecols=0, ndmin=1)
    assert t.size > 10 and np.all(np.diff(t) > 0)  # one run's rows, in order, no torn line
    # the folder is free again: a third run writes it
    third = _towfmu("run", "unstable", "--out", str(out), "--no-plots", "--quiet", "--stop-time", "1",
                    "--no-linearize", "--fmu-dir", str(fmu_dir), env=env)  # fmt: skip
    assert third.returncode == 0, third.stderr
    assert json.loads((out / "scenario.json").read_text())["name"] == "unstable"


def _hold_lock(folder: Path) -> subprocess.Popen:
    code = (
        "import sys, time\nfrom towfmu.outdir import FolderLock\n"
        "FolderLock(sys.argv[1]).acquire()\nprint('held', flush=True)\ntime.sleep(120)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code, str(folder)], stdout=subprocess.PIPE, text=True,
                            env=_env(folder.parent))  # fmt: skip
    assert proc.stdout.readline().strip() == "held"
    return proc


@pytest.mark.parametrize("command", ["sweep", "region", "limit-cycle", "uncertainty", "design"])
def test_every_study_takes_the_folder_lock(tmp_path, capsys, command):
    from towfmu.cli import main as cli

    out = tmp_path / "busy"
    args = {
        "sweep": ["sweep", "appendix_i"],
        "region": ["region", "appendix_l"],
        "limit-cycle": ["limit-cycle", "unstable", "--tc", "1.0,1.2"],
        "uncertainty": ["uncertainty", "stable", "--samples", "64", "--sobol", "0", "--tc-samples", "0"],
        "design": ["design", str(ROOT / "scenarios" / "design" / "unstable_tc12.json")],
    }[command]
    holder = _hold_lock(out)
    try:
        t0 = time.monotonic()
        code = cli.main([*args, "--out", str(out), "--quiet"])
        err = capsys.readouterr().err
        assert code == 2, err
        assert err.count("\n") == 1 and f"pid {holder.pid}" in err and str(out) in err
        assert time.monotonic() - t0 < 10
    finally:
        holder.kill()
        holder.wait()


def test_a_planted_link_in_the_folder_is_replaced_not_followed(fmu_dir, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    victims = {}
    for name in ("timeseries.csv", "scenario.json", "linear.json", "offsets.png"):
        victim = tmp_path / f"victim-{name}"
        victim.write_text("precious\n")
        (out / name).symlink_to(victim)
        victims[name] = victim
    run = _towfmu("run", "stable", "--out", str(out), "--stop-time", "2", "--quiet", "--fmu-dir", str(fmu_dir),
                  env=_env(tmp_path))  # fmt: skip
    assert run.returncode == 0, run.stderr
    for name, victim in victims.items():
        assert victim.read_text() == "precious\n", name
        assert not (out / name).is_symlink() and (out / name).stat().st_size > 0
    assert (out / "timeseries.csv").read_text().startswith("time,")
    assert [p.name for p in out.iterdir() if p.name.endswith(".tmp")] == []
    # a link at the lock file's name: refused, nothing followed
    other = tmp_path / "other"
    other.mkdir()
    (other / ".towfmu.lock").symlink_to(victims["scenario.json"])
    run = _towfmu("run", "stable", "--out", str(other), "--stop-time", "2", "--quiet", "--fmu-dir", str(fmu_dir),
                  env=_env(tmp_path))  # fmt: skip
    assert run.returncode == 1 and "symbolic link" in run.stderr and len(_err_lines(run)) == 1
    assert victims["scenario.json"].read_text() == "precious\n"


def test_a_study_replaces_planted_links_too(tmp_path, capsys):
    from towfmu.cli import main as cli

    out = tmp_path / "out"
    out.mkdir()
    victim = tmp_path / "victim"
    victim.write_text("precious\n")
    for name in ("sweep.csv", "sweep.json", "sweep.png"):
        (out / name).symlink_to(victim)
    assert cli.main(["sweep", "appendix_i", "--out", str(out), "--quiet"]) == 0, capsys.readouterr().err
    assert victim.read_text() == "precious\n"
    assert not any((out / n).is_symlink() for n in ("sweep.csv", "sweep.json", "sweep.png"))
    assert (out / "sweep.csv").read_text().startswith("length,")


# -- 5. FMUs are what their slot needs --------------------------------------------------------------------------
def test_a_swapped_fmu_is_refused(fmu_dir, tmp_path):
    fmus = _fmu_copy(fmu_dir, tmp_path / "fmus")
    shutil.copy2(fmus / "LeadingHull.fmu", fmus / "TrailingHull.fmu")
    run = _towfmu("run", "stable", "--fmu-dir", str(fmus), "--out", str(tmp_path / "out"), "--quiet",
                  env=_env(tmp_path))  # fmt: skip
    lines = _err_lines(run)
    assert run.returncode == 1 and len(lines) == 1, run.stderr
    assert "slot 'trailing'" in lines[0] and str(fmus / "TrailingHull.fmu") in lines[0] and "'LeadingHull'" in lines[0]
    assert not (tmp_path / "out" / "timeseries.csv").exists()


def test_a_swapped_fmu_inside_an_ssp_is_refused(fmu_dir, tmp_path):
    with zipfile.ZipFile(fmu_dir / "stable.ssp") as z:
        leading = z.read("resources/LeadingHull.fmu")
    ssp = _rewrite_zip(fmu_dir / "stable.ssp", tmp_path / "swapped.ssp",
                       change=lambda name, data: leading if name == "resources/TrailingHull.fmu" else data)  # fmt: skip
    run = _towfmu("run", str(ssp), "--out", str(tmp_path / "out"), "--quiet", env=_env(tmp_path))
    lines = _err_lines(run)
    assert run.returncode == 1 and len(lines) == 1, run.stderr
    assert "slot 'trailing'" in lines[0] and "TrailingHull.fmu" in lines[0] and "'LeadingHull'" in lines[0]


def test_an_fmu_of_another_towfmu_version_is_refused(fmu_dir, tmp_path):
    fmus = _fmu_copy(fmu_dir, tmp_path / "fmus")

    def old(name, data):
        if name != "modelDescription.xml":
            return data
        return re.sub(rb'(<fmiModelDescription[^>]*\sversion=")[^"]*"', rb'\g<1>0.0.1"', data, count=1)

    _rewrite_zip(fmu_dir / "Towline.fmu", fmus / "Towline.fmu", change=old)
    run = _towfmu("run", "stable", "--fmu-dir", str(fmus), "--out", str(tmp_path / "out"), "--quiet",
                  env=_env(tmp_path))  # fmt: skip
    assert run.returncode == 1 and len(_err_lines(run)) == 1, run.stderr
    assert "slot 'towline'" in run.stderr and "built by towfmu 0.0.1" in run.stderr


def test_a_foreign_fmu_with_the_right_interface_runs_with_a_note(fmu_dir, tmp_path):
    import towfmu

    fmus = _fmu_copy(fmu_dir, tmp_path / "fmus")
    _rewrite_zip(fmu_dir / "Controller.fmu", fmus / "Controller.fmu", drop=("resources/towfmu_build.txt",))
    code = "import sys, towfmu\nr = towfmu.simulate('unstable', fmu_dir=sys.argv[1], stop_time=5)\nprint(r['y2'][-1].hex())"
    proc = subprocess.run([sys.executable, "-c", code, str(fmus)], capture_output=True, text=True, env=_env(tmp_path))
    assert proc.returncode == 0, proc.stderr
    notes = _err_lines(proc)
    assert len(notes) == 1 and notes[0].startswith("note: slot 'controller'") and "not built by towfmu" in notes[0]
    assert proc.stdout.strip() == towfmu.simulate("unstable", fmu_dir=fmu_dir, stop_time=5)["y2"][-1].hex()


def test_variables_causalities_and_copies_are_checked(fmu_dir):
    from dataclasses import replace

    from towfmu.master.fmu_instance import check_slot, load_fmu
    from towfmu.scenario import load_scenario
    from towfmu.system import Connection, towing_pair

    system = towing_pair(load_scenario(ROOT / "scenarios" / "stable.json"))
    path = fmu_dir / "Towline.fmu"
    directory, md = load_fmu(path)
    assert check_slot(system.slot("towline"), path, directory, md) is None
    bad = replace(system, connections=(*system.connections, Connection(("towline", "y1"), ("controller", "nope"))))
    with pytest.raises(
        FmuMismatchError,
        match=r"slot 'towline' \(Towline\): .*Towline.fmu: variable 'y1' is an input, the slot needs conflicting uses: input and output",
    ):
        check_slot(bad.slot("towline"), path, directory, md)
    with pytest.raises(FmuMismatchError, match="slot 'controller'.*has no variable 'nope'"):
        cdir, cmd = load_fmu(fmu_dir / "Controller.fmu")
        check_slot(bad.slot("controller"), fmu_dir / "Controller.fmu", cdir, cmd)
    guids = {md.guid: "/elsewhere/Towline.fmu"}  # the same GUID from another file: a copy
    with pytest.raises(FmuMismatchError, match="has the GUID of /elsewhere/Towline.fmu"):
        check_slot(system.slot("towline"), path, directory, md, guids)
    pinned = replace(system.components["towline"], guid="{00000000-0000-0000-0000-000000000000}")
    with pytest.raises(FmuMismatchError, match="the system needs"):
        check_slot(replace(system, components={**system.components, "towline": pinned}).slot("towline"),
                   path, directory, md)  # fmt: skip


# -- 6. the step watchdog --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sleepy_fmus(fmu_dir, tmp_path_factory):
    """The four FMUs, TrailingHull built from its real script with an hour's sleep in its step from t = 2."""
    from fault_fmus import build_fault_dir

    return build_fault_dir(tmp_path_factory.mktemp("sleepy"), fmu_dir, "TrailingHull", "sleep", at=2.0)


@pytest.mark.parametrize("compiled", [False, True], ids=["python-loop", "compiled-loop"])
def test_the_watchdog_stops_a_sleeping_fmu(sleepy_fmus, compiled):
    from towfmu.master import Execution, hotloop
    from towfmu.scenario import load_scenario
    from towfmu.system import towing_pair

    if compiled and hotloop.library() is None:
        pytest.skip(f"no compiled loop: {hotloop.unavailable_reason()}")
    with Execution(towing_pair(load_scenario(ROOT / "scenarios" / "stable.json")), sleepy_fmus) as ex:
        ex.initialize()
        t0 = time.monotonic()
        r = ex.run(10.0, 0.01, "second-order", 1, compiled=compiled, step_timeout=0.5)
        took = time.monotonic() - t0
    assert r.extras["loop"] == ("compiled" if compiled else "python")
    assert not r.completed and took < 5
    assert "FMU 'trailing' (TrailingHull.fmu)" in r.message and "longer than 0.5 s" in r.message
    assert "t = 2 to 2.01" in r.message
    assert r.n_steps == 200 and r.time[-1] == pytest.approx(2.0) and r.time.size == 201


def test_run_step_timeout_on_the_command_line(sleepy_fmus, tmp_path):
    out = tmp_path / "out"
    t0 = time.monotonic()
    run = _towfmu("run", "stable", "--fmu-dir", str(sleepy_fmus), "--step-timeout", "1", "--out", str(out),
                  "--no-plots", "--quiet", env=_env(tmp_path))  # fmt: skip
    assert time.monotonic() - t0 < 60
    lines = _err_lines(run)
    assert run.returncode == 1 and len(lines) == 1, run.stderr
    assert "FMU 'trailing' (TrailingHull.fmu)" in lines[0] and "--step-timeout" in lines[0] and "t = 2" in lines[0]
    t = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1, usecols=0)
    assert t[-1] == pytest.approx(2.0) and t.size == 21  # the rows so far kept (every 0.1)
    bad = _towfmu("run", "stable", "--step-timeout", "-1", env=_env(tmp_path))
    assert bad.returncode == 2 and bad.stderr.startswith("error: argument --step-timeout")


def test_a_step_that_cannot_be_stopped_ends_the_command(fmu_dir, tmp_path):
    """The FMU swallows the watchdog's exception and sleeps on (as native code would): one limit
    later the command leaves at once, exit 1, one line, the CSV up to the step kept."""
    from fault_fmus import build_fault_dir

    fmus = build_fault_dir(tmp_path / "fmus", fmu_dir, "Towline", "stubborn", at=1.0)
    out = tmp_path / "out"
    t0 = time.monotonic()
    run = _towfmu("run", "stable", "--fmu-dir", str(fmus), "--step-timeout", "1", "--out", str(out),
                  "--no-plots", "--quiet", "--no-linearize", env=_env(tmp_path), timeout=120)  # fmt: skip
    assert time.monotonic() - t0 < 30
    lines = _err_lines(run)
    assert run.returncode == 1 and len(lines) == 1, run.stderr
    assert "did not end within 1 s (--step-timeout)" in lines[0] and "forced exit" in lines[0]
    t = np.loadtxt(out / "timeseries.csv", delimiter=",", skiprows=1, usecols=0)
    assert t[-1] == pytest.approx(1.0)


def test_an_engine_gets_a_package_only_within_the_limits(fmu_dir, tmp_path):
    from towfmu.engines.common import run_engine

    bomb = _bomb(shutil.copy(fmu_dir / "stable.ssp", tmp_path / "bomb.ssp"))
    for engine in ("libcosim", "ecos"):
        with pytest.raises(ArchiveError, match="member 'resources/zeros.bin'"):
            run_engine(engine, bomb, 1.0, 0.01)
    inner = tmp_path / "inner.ssp"  # a bomb in an FMU inside the package
    with zipfile.ZipFile(fmu_dir / "stable.ssp") as z:
        towline = tmp_path / "Towline.fmu"
        towline.write_bytes(z.read("resources/Towline.fmu"))
    _bomb(towline, "resources/padding.bin", mib=16)
    _rewrite_zip(fmu_dir / "stable.ssp", inner,
                 change=lambda n, d: towline.read_bytes() if n == "resources/Towline.fmu" else d)  # fmt: skip
    with pytest.raises(ArchiveError, match=r"inner.ssp:resources/Towline.fmu: member 'resources/padding.bin'"):
        run_engine("libcosim", inner, 1.0, 0.01)


def test_the_api_step_timeout_and_keep(sleepy_fmus, fmu_dir):
    import towfmu
    from towfmu.names import KEEP_ROWS

    r = towfmu.simulate("stable", fmu_dir=sleepy_fmus, step_timeout=0.5, stop_time=10)
    assert not r.completed and "TrailingHull.fmu" in r.message and r.time[-1] == pytest.approx(2.0)
    every = towfmu.simulate("stable", fmu_dir=fmu_dir, keep=None)  # 2001 rows, all kept
    r = towfmu.simulate("stable", fmu_dir=fmu_dir, keep=100)
    assert 50 <= r.time.size <= 100 and r.extras["rows"] == every.time.size == 2001
    kept = np.searchsorted(every.time, r.time)  # the kept rows are rows of the full run, first and last among them
    np.testing.assert_array_equal(every.time[kept], r.time)
    np.testing.assert_array_equal(every["y2"][kept], r["y2"])
    assert r.time[0] == 0.0 and r.time[-1] == every.time[-1]
    import inspect

    from towfmu.cli.run import MAX_ROWS_IN_MEMORY

    # the default is the command line's
    assert inspect.signature(towfmu.simulate).parameters["keep"].default == KEEP_ROWS == MAX_ROWS_IN_MEMORY == 20_000
    with pytest.raises(towfmu.ScenarioError, match="keep"):
        towfmu.simulate("stable", fmu_dir=fmu_dir, keep=2)


# -- 7. the smaller ones ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["evil\n", "a" * 300, "../up", ""])
def test_scenario_names_are_matched_in_full(tmp_path, name):
    data = json.loads((ROOT / "scenarios" / "stable.json").read_text())
    path = tmp_path / "s.json"
    path.write_text(json.dumps({**data, "name": name}))
    run = _towfmu("run", str(path), "--out", str(tmp_path / "out"), env=_env(tmp_path))
    assert run.returncode == 2 and len(_err_lines(run)) == 1 and run.stderr.startswith("error: name: "), run.stderr
    assert not (tmp_path / "out").exists()


def test_a_full_disk_names_the_folder(fmu_dir, tmp_path):
    with _tmpfs(tmp_path / "full", "size=160k") as full:
        out = full / "out"
        run = _towfmu("run", "stable", "--out", str(out), "--no-plots", "--quiet", "--fmu-dir", str(fmu_dir),
                      env=_env(tmp_path))  # fmt: skip
        lines = _err_lines(run)
        assert run.returncode == 1 and len(lines) == 1, run.stderr
        assert lines[0] == f"error: cannot write the results to {out}: No space left on device"


@pytest.mark.parametrize(
    "argv,line",
    [
        (
            ["uncertainty", "stable", "--samples", "64"],
            "error: towfmu uncertainty needs SALib: pip install 'towfmu[uncertainty]'",
        ),
        (["run", "stable", "--report"], "error: --report: needs jinja2: pip install 'towfmu[report]'"),
        (
            ["sweep", "appendix_i", "--dask", "tcp://127.0.0.1:9"],
            "error: --dask: needs distributed: pip install 'towfmu[dask]'",
        ),
    ],
    ids=["SALib", "jinja2", "distributed"],
)
def test_a_missing_extra_is_one_line_before_any_work(tmp_path, argv, line):
    module = {
        "SALib": "SALib",
        "--report": "jinja2",
        "--dask": "distributed",
    }
    hidden = next(m for k, m in module.items() if k in line)
    code = (
        f"import sys\nsys.modules[{hidden!r}] = None\nfrom towfmu.cli import main\nsys.exit(main.main(sys.argv[1:]))\n"
    )
    out = tmp_path / "out"
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-c", code, *argv, "--out", str(out)], capture_output=True, text=True,
                          env=_env(tmp_path), cwd=ROOT)  # fmt: skip
    assert time.monotonic() - t0 < 30
    assert proc.returncode == 2 and _err_lines(proc) == [line], proc.stderr
    assert not out.exists()


def test_an_unreachable_scheduler_has_no_build_hint(tmp_path):
    pytest.importorskip("distributed")
    env = _env(tmp_path, DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT="1s")
    run = _towfmu("uncertainty", "stable", "--samples", "64", "--sobol", "0", "--tc-samples", "0", "--dask",
                  "tcp://127.0.0.1:9", "--out", str(tmp_path / "out"), env=env)  # fmt: skip
    lines = _err_lines(run)
    assert run.returncode == 1 and len(lines) == 1, run.stderr
    assert lines[0].startswith("error: --dask: cannot connect to tcp://127.0.0.1:9") and "build" not in lines[0]


def test_installed_copies_are_told_towfmu_build(tmp_path, monkeypatch):
    from towfmu.errors import FmuMissingError
    from towfmu.fmu import catalog
    from towfmu.master.fmu_instance import load_fmu

    monkeypatch.setattr(catalog, "checkout_root", lambda: None)
    with pytest.raises(FmuMissingError, match=r"build the FMUs with: towfmu build\)"):
        load_fmu(tmp_path / "TrailingHull.fmu")


def test_a_dying_scheduler_is_one_line_with_the_partial_table(tmp_path):
    pytest.importorskip("distributed")
    if shutil.which("dask") is None and not (Path(sys.executable).parent / "dask").exists():
        pytest.skip("no dask command to start a scheduler")
    dask_cmd = shutil.which("dask") or str(Path(sys.executable).parent / "dask")
    env = _env(tmp_path)
    port = 30000 + os.getpid() % 20000
    address = f"tcp://127.0.0.1:{port}"
    scheduler = subprocess.Popen([dask_cmd, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                  "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)  # fmt: skip
    worker = subprocess.Popen([dask_cmd, "worker", address, "--nthreads", "1", "--nworkers", "1", "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)  # fmt: skip
    out = tmp_path / "out"
    spec = tmp_path / "slow.json"
    spec.write_text(json.dumps({
        "study": "sweep", "name": "slow", "fixed": {"tension": 0.01, "tc": 2.0, "xp1": 0.5, "xp2": 0.5},
        "vary": {"parameter": "length", "start": 0.5, "stop": 2.0, "step": 0.002}, "method": "cosim",
    }))  # fmt: skip
    try:
        sweep = subprocess.Popen([sys.executable, "-m", "towfmu", "sweep", str(spec), "--dask", address, "--out",
                                  str(out), "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                 env={**env, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "20s"}, cwd=ROOT)  # fmt: skip
        time.sleep(6.0)  # connected and some 50 of 188 tasks done (the whole sweep takes about 20 s)
        scheduler.kill()
        _, err = sweep.communicate(timeout=120)
    finally:
        for p in (scheduler, worker):
            p.kill()
            p.wait()
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err, err
    if sweep.returncode == 0:
        pytest.skip("the sweep finished before the scheduler died")
    assert "Traceback" not in err and len(lines) == 1, err
    assert sweep.returncode == 1 and lines[0].startswith(f"error: the Dask scheduler {address} was lost"), err
    kept = int(lines[0].split("; ")[1].split()[0])  # "N of 751 points kept in DIR/sweep.csv"
    rows = list(csv.DictReader((out / "sweep.csv").read_text().splitlines()))
    assert 0 <= kept < 751 and len(rows) == kept and all(np.isfinite(float(r["degree_of_stability"])) for r in rows)

"""SIGINT and SIGTERM sent to real ``python -m towfmu.run`` processes at several moments.

Each run has its own TMPDIR (where fmpy extracts the FMUs); after the signal the process must
exit with 130 (SIGINT) or 143 (SIGTERM), print exactly one line on stderr,
``interrupted at t = ...``, keep scenario.json and the rows of timeseries.csv computed so far
(times increasing, on the output grid), and leave TMPDIR empty.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from towfmu.output.results import CSV_COLUMNS, read_timeseries_csv

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "stable.json"
LINE = re.compile(r"^interrupted at t = ([0-9.e+-]+)( \(.*\))?$")


def _env(tmp: Path) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env["TMPDIR"] = str(tmp)
    return env


def _wait_for(cond, timeout: float = 60.0, poll: float = 0.005) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(poll)
    return False


def _cpu_seconds(pid: int) -> float:
    """CPU time [s] of a process and its children (Linux /proc)."""
    total, todo = 0.0, [pid]
    tick = os.sysconf("SC_CLK_TCK")
    while todo:
        p = todo.pop()
        try:
            fields = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / tick
            todo += [int(c) for c in Path(f"/proc/{p}/task/{p}/children").read_text().split()]
        except (OSError, IndexError, ValueError):
            pass
    return total


def _rows(path: Path) -> int:
    try:
        return max(0, path.read_text().count("\n") - 1)
    except OSError:
        return 0


def _start(tmp_path: Path, fmu_dir: Path, *extra: str) -> tuple[subprocess.Popen, Path, Path]:
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    tmp.mkdir()
    cmd = [sys.executable, "-m", "towfmu.run", str(SCENARIO), "--out", str(out), "--fmu-dir", str(fmu_dir), *extra]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(tmp))
    return proc, out, tmp


def _finish(proc: subprocess.Popen, sig: int, tmp: Path) -> tuple[int, list[str]]:
    proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    assert list(tmp.iterdir()) == [], f"temporary folders left: {list(tmp.iterdir())}"
    return proc.returncode, err.strip().splitlines()


def _check_line(lines: list[str], code: int, sig: int) -> float | None:
    assert code == 128 + sig, (code, lines)
    assert len(lines) == 1, lines
    m = LINE.match(lines[0])
    assert m, lines
    return float(m.group(1))


def _check_csv(out: Path, t_line: float | None = None) -> np.ndarray:
    data = read_timeseries_csv(out / "timeseries.csv")
    assert tuple(data) == CSV_COLUMNS
    t = data["time"]
    assert t.size >= 1 and t[0] == 0.0
    assert np.all(np.diff(t) > 0)
    assert all(np.all(np.isfinite(v)) for v in data.values())
    if t_line is not None:
        assert t[-1] <= t_line + 1e-9
    return t


SIGNALS = [signal.SIGINT, signal.SIGTERM]


@pytest.mark.parametrize("sig", SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_signal_during_run(fmu_dir, tmp_path, sig):
    """Mid-run: stops at the next macro step, the CSV holds every row up to there, plots too."""
    proc, out, tmp = _start(tmp_path, fmu_dir, "--stop-time", "5000", "--no-linearize")
    assert _wait_for(lambda: _rows(out / "timeseries.csv") > 600), proc.stderr.read() if proc.poll() else ""
    code, lines = _finish(proc, sig, tmp)
    t_line = _check_line(lines, code, sig)
    t = _check_csv(out, t_line)
    assert t_line > 50.0 and t[-1] == pytest.approx(t_line, abs=1e-9)  # the row AT the time reached
    assert (out / "scenario.json").exists() and (out / "offsets.png").exists()
    # The output grid, and a last row at the time reached (on the grid or not).
    np.testing.assert_allclose(t[:-1], np.arange(t.size - 1) * 0.1, atol=1e-9)
    assert t[-1] - t[-2] <= 0.1 + 1e-9


@pytest.mark.parametrize("sig", SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_signal_during_imports(fmu_dir, tmp_path, sig):
    """Before anything ran: 130 / 143, one line, nothing simulated."""
    proc, out, tmp = _start(tmp_path, fmu_dir, "--stop-time", "5000")
    # Past the interpreter's own start (before any Python code runs a signal has its default
    # effect; nothing can be done there), into the imports of numpy, scipy, fmpy.
    assert _wait_for(lambda: _cpu_seconds(proc.pid) >= 0.12, poll=0.002)
    code, lines = _finish(proc, sig, tmp)
    t_line = _check_line(lines, code, sig)
    assert t_line == 0.0
    if (out / "timeseries.csv").exists():
        _check_csv(out)


@pytest.mark.parametrize("sig", SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_signal_during_linearisation(fmu_dir, tmp_path, sig):
    """While the extractor perturbs the FMUs: scenario.json kept, no linear.json, no run."""
    proc, out, tmp = _start(tmp_path, fmu_dir, "--stop-time", "5000", "--linearize", "cosim")
    assert _wait_for(lambda: (out / "scenario.json").exists())
    time.sleep(0.3)  # into the extraction (about 1 s here)
    code, lines = _finish(proc, sig, tmp)
    _check_line(lines, code, sig)
    assert (out / "scenario.json").exists()
    if not (out / "linear.json").exists():  # interrupted inside the extraction
        assert "linearisation" in lines[0] and not (out / "timeseries.csv").exists()


@pytest.mark.parametrize("sig", SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_signal_during_plotting(fmu_dir, tmp_path, sig):
    """Between plots of a completed run: the CSV is complete, the plots written so far stay."""
    proc, out, tmp = _start(tmp_path, fmu_dir, "--stop-time", "20", "--no-linearize")
    assert _wait_for(lambda: (out / "offsets.png").exists() or proc.poll() is not None)
    if proc.poll() is not None:
        pytest.skip("the plots were done before the signal could be sent")
    code, lines = _finish(proc, sig, tmp)
    t_line = _check_line(lines, code, sig)
    assert t_line == pytest.approx(20.0)
    t = _check_csv(out)
    assert t[-1] == pytest.approx(20.0) and t.size == 201


def test_hung_fmu_forced_exit(fmu_dir, tmp_path):
    """An FMU whose step never ends: the signal cannot wait for a macro step; after the grace
    time the process leaves anyway (one line, 130, CSV up to the hang, no temp folders)."""
    from fault_fmus import build_fault_dir

    faulty = build_fault_dir(tmp_path / "fmus", fmu_dir, "Towline", "hang", at=5.0)
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    tmp.mkdir()
    env = _env(tmp)
    env["TOWFMU_INTERRUPT_GRACE"] = "1.5"
    cmd = [sys.executable, "-m", "towfmu.run", str(SCENARIO), "--out", str(out), "--fmu-dir", str(faulty),
           "--no-linearize", "--stop-time", "50"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    assert _wait_for(lambda: (out / "timeseries.csv").exists())
    time.sleep(3.0)  # t = 5 takes well under a second; then the step hangs
    assert proc.poll() is None  # hung
    t0 = time.monotonic()
    code, lines = _finish(proc, signal.SIGINT, tmp)
    assert time.monotonic() - t0 < 10
    t_line = _check_line(lines, code, signal.SIGINT)
    assert "forced exit" in lines[0]
    t = _check_csv(out)
    assert t[-1] == pytest.approx(5.0) and t_line is not None


@pytest.mark.parametrize(
    "sig,workers", [(signal.SIGINT, "1"), (signal.SIGTERM, "2")], ids=["SIGINT-inline", "SIGTERM-pool"]
)
def test_signal_during_a_sweep_keeps_the_partial_table(fmu_dir, tmp_path, sig, workers):
    """A co-simulation sweep (Appendix I, 191 points) interrupted: 130 / 143, one line saying how
    many points were kept, sweep.csv with exactly those points, no temporary folders."""
    out, tmp = tmp_path / "out", tmp_path / "tmp"
    tmp.mkdir()
    spec = ROOT / "scenarios" / "studies" / "appendix_i.json"
    cmd = [sys.executable, "-m", "towfmu", "sweep", str(spec), "--method", "cosim", "--workers", workers,
           "--fmu-dir", str(fmu_dir), "--out", str(out), "--quiet"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(tmp))
    # The whole sweep takes about 4.5 CPU seconds: signal it after 2.5 (wall time depends on the load).
    assert _wait_for(lambda: proc.poll() is not None or _cpu_seconds(proc.pid) >= 2.5, timeout=300, poll=0.05)
    if proc.poll() is not None:
        pytest.skip("the sweep finished before the signal")
    code, lines = _finish(proc, sig, tmp)
    assert code == 128 + sig and len(lines) == 1, (code, lines)
    if "had finished" in lines[0]:
        pytest.skip("the sweep was done when the signal came")
    m = re.match(r"^interrupted: (\d+) of 191 points kept in (.+sweep\.csv)$", lines[0])
    assert m, lines
    kept = int(m.group(1))
    rows = (out / "sweep.csv").read_text().splitlines()
    assert len(rows) - 1 == kept and 0 < kept < 191
    lengths = [float(r.split(",")[0]) for r in rows[1:]]
    assert lengths == sorted(lengths) and all(0.1 - 1e-9 <= x <= 2.0 + 1e-9 for x in lengths)

"""The explorer's co-simulation: ``towfmu.api.simulate`` of a scenario in a child process.

The FMUs (pythonfmu) run Python inside the host interpreter and do not survive a host thread
reliably (see :mod:`towfmu.interrupts`), and the page server must stay responsive: so a run is a
child process ``python -m towfmu.explore.simulation SCENARIO.json OUT.npz`` that runs the master
under :class:`towfmu.interrupts.deferred_signals`, prints ``progress <t> <stop>`` lines as the master
reports them, and writes the time series (as :func:`towfmu.api.simulate` returns them, in the
scenario's units) to OUT.npz. Cancel sends it SIGINT: the master stops at its next macro step
(the interrupt flag) and the rows so far are written, the message saying when it stopped.

:class:`SimulationRun` starts and watches one such child from the server (a reader thread).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Optional

__all__ = ["SimulationRun", "main"]

#: Seconds between two progress lines of the child.
PROGRESS_EVERY = 0.1
#: The runs of this process not yet ended.
_RUNNING: set[SimulationRun] = set()


class SimulationRun:
    """One co-simulation of ``scenario_json`` (the scenario's JSON text) in a child process.

    ``on_progress(fraction)`` is called from a reader thread as the run goes; ``on_done(result)``
    once at the end, with a dict: ``time`` (n,), ``signals`` name -> (n,) (numpy arrays, the
    scenario's units), ``completed``, ``message``; or ``{"error": text}`` when the child failed.
    """

    def __init__(self, scenario_json: str, on_progress: Callable[[float], None],
                 on_done: Callable[[dict[str, Any]], None], fmu_dir: Optional[str] = None) -> None:  # fmt: skip
        self._tmp = tempfile.TemporaryDirectory(prefix="towfmu-explore-")
        folder = Path(self._tmp.name)
        self.scenario_path = folder / "scenario.json"
        self.scenario_path.write_text(scenario_json, encoding="utf-8")
        self.out_path = folder / "result.npz"
        self.on_progress, self.on_done = on_progress, on_done
        cmd = [sys.executable, "-m", "towfmu.explore.simulation", str(self.scenario_path), str(self.out_path)]
        if fmu_dir is not None:
            cmd.append(str(fmu_dir))
        self.process = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.cancelled = False
        _RUNNING.add(self)
        self._thread = threading.Thread(target=self._watch, daemon=True)
        self._thread.start()

    @staticmethod
    def cancel_all() -> None:
        """Cancel every run of this process still going (the server is stopping)."""
        for run in list(_RUNNING):
            run.cancel()

    def cancel(self) -> None:
        """Ask the run to stop (SIGINT: the master's interrupt flag); the rows so far are kept."""
        if self.process.poll() is None:
            self.cancelled = True
            self.process.send_signal(signal.SIGINT)

    def wait(self, timeout: Optional[float] = None) -> None:
        """Wait until the run has ended and ``on_done`` was called."""
        self._thread.join(timeout)

    def _watch(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            parts = line.split()
            if len(parts) == 3 and parts[0] == "progress":
                stop = float(parts[2])
                self.on_progress(min(1.0, float(parts[1]) / stop) if stop > 0 else 1.0)
        err = self.process.stderr.read() if self.process.stderr is not None else ""
        code = self.process.wait()
        try:
            self.on_done(self._result(code, err))
        finally:
            _RUNNING.discard(self)
            self._tmp.cleanup()

    def _result(self, code: int, err: str) -> dict[str, Any]:
        import numpy as np

        if not self.out_path.exists():
            lines = [s for s in err.strip().splitlines() if s.strip()]
            return {"error": lines[-1] if lines else f"the simulation process ended with exit code {code}"}
        with np.load(self.out_path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            signals = {k[4:]: np.array(data[k]) for k in data.files if k.startswith("sig_")}
            return {"time": np.array(data["time"]), "signals": signals, **meta}


def main(argv: Optional[list[str]] = None) -> int:
    """The child: simulate argv[0] (a scenario JSON), write argv[1] (.npz); argv[2]: the FMU folder."""
    args = list(sys.argv[1:] if argv is None else argv)
    from towfmu.interrupts import deferred_signals, leave

    with deferred_signals():
        import numpy as np

        from towfmu.api import simulate

        last = [0.0]

        def progress(t: float, stop: float) -> None:
            now = time.monotonic()
            if now - last[0] >= PROGRESS_EVERY:
                last[0] = now
                print(f"progress {t!r} {stop!r}", flush=True)

        from towfmu.errors import TowfmuError

        fmu_dir = args[2] if len(args) > 2 else None
        try:
            result = simulate(args[0], fmu_dir=fmu_dir, progress=progress)
        except TowfmuError as exc:  # FMUs missing, a bad scenario: one line for the page
            print(" ".join(str(exc).split()), file=sys.stderr, flush=True)
            leave(1)
        meta = {"completed": bool(result.completed), "message": str(result.message)}
        tmp = args[1] + ".part.npz"
        np.savez(tmp, time=np.asarray(result.time), meta=np.array(json.dumps(meta)),
                 **{f"sig_{k}": np.asarray(v) for k, v in result.signals.items()})  # fmt: skip
        os.replace(tmp, args[1])
        print(f"progress {result.stop_time_reached!r} {result.stop_time_reached!r}", flush=True)
    leave(0)
    return 0


if __name__ == "__main__":
    main()

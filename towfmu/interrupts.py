"""SIGINT and SIGTERM as a flag that the master checks at every macro step.

Python's default SIGINT handler raises KeyboardInterrupt wherever the main thread is, and a
pythonfmu FMU runs its Python code in this very interpreter: a KeyboardInterrupt raised inside an
FMU's ``do_step`` becomes fmi2Fatal, after which the instance cannot even be freed. So while a
command runs, :class:`deferred_signals` replaces the handlers of SIGINT and SIGTERM by one that
only records the signal; the master (:meth:`towfmu.master.execution.Execution.run`), the
extractor and the commands look at :func:`pending` at safe points (every macro step, between
plots, between study tasks) and stop there, keeping what was computed. The previous handlers are
restored when the block ends.

If the process does not reach a safe point within :data:`GRACE` seconds of the signal (an FMU
hangs inside a step; measured with SIGALRM, whose handler runs even inside the FMU's Python
code: no thread is ever started, which a pythonfmu host does not survive reliably), or a
second signal arrives, it leaves at once: the callbacks registered
with :func:`on_forced_exit` run (flush the CSV, remove the extracted FMUs), one line
``interrupted at t = ...`` is written to stderr and the process exits with 128 + the signal
number.

The step watchdog (:class:`step_watchdog`, ``--step-timeout``) uses the same timer: while a master
runs, SIGALRM ticks every quarter of the limit and its handler compares :data:`PROGRESS` (the
number of the last macro step completed, written by the Python loop and by the compiled loop
after every step) with the previous tick's; when no step has completed for the limit, it raises
:class:`~towfmu.errors.StepTimeout` in the main thread. A hung FMU step that runs Python (every
towfmu FMU is pythonfmu: a ``time.sleep`` or a loop in ``do_step``) receives it there: the FMU
returns a failed status and the master stops the run as an FMU failure naming the FMU and the
time. A step stuck in native code that never runs Python cannot be reached that way; if a command
(inside :class:`deferred_signals`) still has no progress one more limit later, it leaves at once
(exit 1, one line, the forced-exit callbacks flush the CSV).

Standard library only (imported first by every command, before numpy and fmpy).
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from types import FrameType, TracebackType

from towfmu.errors import Interrupted, StepTimeout

__all__ = [
    "DEFAULT_STEP_TIMEOUT",
    "GRACE",
    "PROGRESS",
    "acknowledge",
    "check",
    "deferred_signals",
    "exit_code",
    "note_time",
    "on_forced_exit",
    "pending",
    "run_module_main",
    "step_timed_out",
    "step_watchdog",
]

#: Seconds between a signal and a forced exit when no safe point is reached ($TOWFMU_INTERRUPT_GRACE).
GRACE = float(os.environ.get("TOWFMU_INTERRUPT_GRACE", "10"))
SIGNALS = tuple(s for s in (signal.SIGINT, getattr(signal, "SIGTERM", None)) if s is not None)
_ALARM = getattr(signal, "SIGALRM", None)

_pending: int | None = None
#: The pending signal as a C int (0: none), which a compiled loop reads at every macro step
#: (towfmu.master.hotloop); always equal to _pending or 0.
FLAG = ctypes.c_int(0)
_depth = 0
_previous: dict[int, object] = {}
#: When GRACE ends after a signal (time.monotonic()), None: no signal waits for a safe point.
_grace_deadline: float | None = None
#: The macro steps the running master has completed (its loops write it after every step).
PROGRESS = ctypes.c_longlong(0)
#: The limit of one macro step [s] (``--step-timeout``, the API's ``step_timeout=``).
DEFAULT_STEP_TIMEOUT = 60.0
#: The active watchdog (None: none).
_watch: _Watch | None = None
_forced_exit_callbacks: list[Callable[[], None]] = []
#: The latest simulation time a run reached (for the message of a forced exit).
_last_time: float | None = None


def pending() -> int | None:
    """The number of the signal received since the block began, or None."""
    return _pending


def exit_code(signum: int) -> int:
    """128 + the signal number, as shells report it (130 for SIGINT, 143 for SIGTERM)."""
    return 128 + int(signum)


def last_time() -> float | None:
    """The latest simulation time a run reached in this process (None: no run yet)."""
    return _last_time


def note_time(t: float | None) -> None:
    """Record the simulation time reached (the master calls it when a run stops)."""
    global _last_time
    _last_time = t


def check(where: str = "", time: float | None = None) -> None:
    """Raise :class:`~towfmu.errors.Interrupted` if a signal is pending (a safe point)."""
    if _pending is not None:
        _cancel_timer()
        raise Interrupted(_pending, time, where)


def acknowledge() -> None:
    """The signal was seen and the command is stopping: no forced exit after GRACE (a second
    signal still forces one). The flag stays set."""
    _cancel_timer()


def on_forced_exit(callback: Callable[[], None]) -> Callable[[], None]:
    """Run ``callback`` (no arguments, must not block) before a forced exit; returns it."""
    _forced_exit_callbacks.append(callback)
    return callback


def remove_forced_exit(callback: Callable[[], None]) -> None:
    if callback in _forced_exit_callbacks:
        _forced_exit_callbacks.remove(callback)


def _arm() -> None:
    """(Re)arm the one ITIMER_REAL for the nearest of: the end of GRACE, the watchdog's next tick."""
    if _ALARM is None:
        return
    delays = []
    if _grace_deadline is not None:
        delays.append(max(_grace_deadline - time.monotonic(), 0.001))
    if _watch is not None:
        delays.append(_watch.tick)
    signal.setitimer(signal.ITIMER_REAL, min(delays) if delays else 0.0)


def _cancel_timer() -> None:
    global _grace_deadline
    if _grace_deadline is not None:
        _grace_deadline = None
        _arm()


def _forced_exit(signum: int, line: str | None = None, code: int | None = None) -> None:
    """Run the forced-exit callbacks, write one line (default: the interrupt's) and leave with
    ``code`` (default: 128 + signum)."""
    for callback in reversed(list(_forced_exit_callbacks)):
        try:
            callback()
        except Exception:  # noqa: BLE001 - nothing may stop the exit
            pass
    try:
        if line is None:
            line = Interrupted(signum, _last_time, "no safe point reached: forced exit").describe()
        sys.stderr.write(line + "\n")
        sys.stderr.flush()
    finally:
        os._exit(exit_code(signum) if code is None else code)


def _handler(signum: int, frame: FrameType | None) -> None:
    global _pending, _grace_deadline
    if signum == _ALARM:
        now = time.monotonic()
        if _pending is not None and _grace_deadline is not None and now >= _grace_deadline:
            _forced_exit(_pending)  # GRACE passed without a safe point
        _arm()
        if _watch is not None:
            _watch.check(now)  # may raise StepTimeout here, in the main thread
        return
    if _pending is not None:  # a second signal: leave now
        _forced_exit(_pending)
    _pending = signum
    FLAG.value = int(signum)
    if GRACE > 0 and _ALARM is not None:
        _grace_deadline = time.monotonic() + GRACE
        _arm()


class _Watch:
    """The state of an active step watchdog (see step_watchdog)."""

    def __init__(self, timeout: float) -> None:
        self.timeout = float(timeout)
        self.tick = min(max(self.timeout / 4.0, 0.01), 5.0)
        self.seen = PROGRESS.value
        self.since = time.monotonic()
        self.fired: float | None = None  # when StepTimeout was raised
        self.fired_step: int | None = None

    def check(self, now: float) -> None:
        value = PROGRESS.value
        if value != self.seen:  # a step completed since the last tick
            self.seen, self.since = value, now
            return
        if self.fired is None:
            if now - self.since >= self.timeout:
                self.fired, self.fired_step = now, value + 1
                raise StepTimeout(f"macro step {value + 1} took longer than {self.timeout:g} s")
        elif _depth > 0 and now - self.fired >= max(self.timeout, 1.0):
            # the exception did not end the step (native code, or caught in the FMU): leave now
            at = "" if _last_time is None else f" after t = {_last_time:.6g}"
            _forced_exit(
                0,
                f"error: a macro step{at} did not end within {self.timeout:g} s (--step-timeout) and could not be "
                "stopped: forced exit",
                1,
            )


def step_timed_out() -> float | None:
    """The limit [s] if the active watchdog has fired, else None."""
    w = _watch
    return w.timeout if w is not None and w.fired is not None else None


class step_watchdog:
    """While the block runs, a macro step longer than ``timeout`` seconds (no change of
    :data:`PROGRESS`) raises StepTimeout in the main thread (see the module docstring).

    ``timeout`` None or <= 0: no watchdog. Does nothing outside the main thread or without
    SIGALRM. Not re-entrant (an inner block does nothing). Outside :class:`deferred_signals`
    (the API) it installs its own SIGALRM handler for the block."""

    def __init__(self, timeout: float | None = DEFAULT_STEP_TIMEOUT) -> None:
        self.timeout = timeout
        self._active = False
        self._previous: object = None

    def __enter__(self) -> step_watchdog:
        global _watch
        if (
            self.timeout is None
            or not self.timeout > 0
            or _ALARM is None
            or _watch is not None
            or threading.current_thread() is not threading.main_thread()
        ):
            return self
        self._active = True
        if signal.getsignal(_ALARM) is not _handler:
            self._previous = signal.signal(_ALARM, _handler)
        _watch = _Watch(self.timeout)
        _arm()
        return self

    def __exit__(self, *exc: object) -> None:
        global _watch
        if not self._active:
            return
        _watch = None
        _arm()
        if self._previous is not None:
            signal.signal(_ALARM, self._previous)  # type: ignore[arg-type]
            self._previous = None


def run_module_main(module: str, argv: list[str] | None = None) -> int:
    """Import ``module`` and return ``module.main(argv)`` with the signals deferred from the
    first line on (the command's imports load numpy, scipy and fmpy: a signal then is kept
    and honoured at the command's first safe point)."""
    import importlib

    with deferred_signals():
        return int(importlib.import_module(module).main(argv))


def leave(code: int) -> None:
    """End a command-line process with ``code``: run the atexit handlers (they remove the
    extracted FMUs, stop worker pools), flush stdout and stderr, then ``os._exit``, skipping the
    interpreter's final teardown, where objects of the pythonfmu FMUs embedded in this
    interpreter have been seen to corrupt the heap (glibc: "corrupted double-linked list",
    exit -6) after all results were written."""
    import atexit

    try:
        atexit._run_exitfuncs()
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except Exception:  # noqa: BLE001 - a closed pipe must not change the exit code
                pass
        os._exit(int(code))


class deferred_signals:
    """Within the block SIGINT and SIGTERM only set the flag :func:`pending` reads.

    Re-entrant (nested blocks share one flag); the outermost block restores the previous
    handlers and clears the flag. Does nothing outside the main thread.
    """

    def __enter__(self) -> deferred_signals:
        global _depth, _pending
        if threading.current_thread() is not threading.main_thread():
            self._active = False
            return self
        self._active = True
        if _depth == 0:
            _pending = None
            FLAG.value = 0
            for s in (*SIGNALS, _ALARM):
                if s is not None:
                    _previous[s] = signal.signal(s, _handler)
        _depth += 1
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        global _depth, _pending
        if not self._active:
            return
        _depth -= 1
        if _depth == 0:
            _cancel_timer()
            for s, previous in _previous.items():
                signal.signal(s, previous)  # type: ignore[arg-type]
            _previous.clear()
            _pending = None
            FLAG.value = 0

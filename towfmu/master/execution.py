"""A system set up once and run: instantiate, initialise, step, stop, clean up.

:class:`Execution` owns the FMU instances of one SystemDescription. It can be
run, reset and re-initialised with other start values (the extractor does
that), and it terminates and frees every instance on every way out (use it
as a context manager, or call close()).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Dict, List, Mapping, Optional, Sequence

import numpy as np

import towfmu.interrupts as interrupts
from towfmu.errors import FmuCallError, SimulationError, StepTimeout
from towfmu.fmu.catalog import fmu_path
from towfmu.master import hotloop
from towfmu.master.algorithms import Algorithm, make_algorithm
from towfmu.master.coupling import Coupling
from towfmu.master.fmu_instance import FmuInstance, check_system_fmus
from towfmu.master.observers import Observer, ProgressObserver, TimeSeriesRecorder
from towfmu.physics.units import NONDIMENSIONAL_UNITS, SIGNAL_KINDS, STATE_KINDS, Units
from towfmu.presentation.result_view import ResultView
from towfmu.system import SystemDescription

if TYPE_CHECKING:
    import pandas
    from matplotlib.figure import Figure


@dataclass(eq=False, repr=False)
class SimulationResult(ResultView):
    """A run's time series, in the scenario's units (SI for an SI scenario, else L and L/U).

    Attributes
    ----------
    time : ndarray, shape (n,)
        Output times [s or L/U].
    signals : dict of str to ndarray, shape (n,)
        Keyed by :data:`towfmu.names.SIGNAL_NAMES` (the states in their user order
        :data:`towfmu.names.STATE_NAMES`, then delta and gamma); angles in rad. ``run["y1"]`` is
        ``run.signals["y1"]`` and ``run["time"]`` is ``run.time``.
    completed : bool
        False if the run stopped early; ``message`` says why and when (an FMU failure:
        ``failure``; a signal: ``interrupted``).
    extras : dict
        ``extras["peaks"]``: max |value| of each signal over every output row (also those a bounded
        buffer dropped); ``extras["rows"]``: the rows made.

    Examples
    --------
    >>> run = towfmu.simulate("unstable", stop_time=1)
    >>> run.units["time"], run["y1"].shape, run.to_pandas().shape
    ('L/U', (11,), (11, 11))
    """

    time: np.ndarray
    signals: Dict[str, np.ndarray]
    completed: bool
    message: str
    stop_time_reached: float
    wall_time: float
    algorithm: str
    step_size: float
    n_steps: int = 0
    extras: Dict[str, object] = field(default_factory=dict)
    #: The FMU call that stopped the run, if one did.
    failure: Optional[FmuCallError] = None
    #: The signal number that interrupted the run, if one did.
    interrupted: Optional[int] = None
    #: The scenario's units (what ``units`` names); set by :func:`towfmu.simulate`.
    user_units: Units = NONDIMENSIONAL_UNITS

    def __getitem__(self, name: str) -> np.ndarray:
        """``run["time"]`` or a signal by name (``run["y1"]``)."""
        if name == "time":
            return self.time
        return self.signals[name]

    def keys(self) -> List[str]:
        """``["time", *signals]``: the names ``run[name]`` takes."""
        return ["time", *self.signals]

    def _unit_kinds(self) -> Dict[str, str]:
        kinds = {"time": "time", **{n: _signal_kind(n) for n in self.signals}}
        return {**kinds, "stop_time_reached": "time", "step_size": "time", "wall_time": "literal:s"}

    def _summary(self) -> Dict[str, object]:
        out: Dict[str, object] = {
            "completed": self.completed,
            "rows": int(self.time.size),
            "stop_time_reached": self.stop_time_reached,
            "step_size": self.step_size,
            "algorithm": self.algorithm,
            "wall_time": self.wall_time,
        }
        for n in self._peak_names():
            if n in self.signals and self.signals[n].size:
                out[f"max|{n}|"] = float(np.max(np.abs(self.signals[n])))
        if not self.completed:
            out["message"] = self.message[:120]
        return out

    @property
    def units(self) -> Dict[str, str]:  # the keys of ``run[...]`` too: max|y1| is in y1's unit
        u = super().units
        return {**u, **{f"max|{n}|": u[n] for n in self._peak_names() if n in u}}

    def _peak_names(self) -> tuple[str, ...]:
        """The signals whose peaks the summary shows: the leading and the last ship's offsets, the rudder."""
        n = 2
        while f"y{n + 1}" in self.signals:
            n += 1
        return ("y1", f"y{n}", "delta")

    def to_json_dict(self) -> Dict[str, object]:
        """The time series and the run's record as plain JSON types (the columns of ``timeseries.csv``
        with angles in rad), in the scenario's units; ``units`` names each."""
        return {
            "time": self.time.tolist(),
            "signals": {n: np.asarray(v).tolist() for n, v in self.signals.items()},
            "completed": bool(self.completed),
            "message": self.message,
            "stop_time_reached": float(self.stop_time_reached),
            "wall_time": float(self.wall_time),
            "algorithm": self.algorithm,
            "step_size": float(self.step_size),
            "n_steps": int(self.n_steps),
            "units": self.units,
        }

    def to_pandas(self) -> pandas.DataFrame:
        """One row per output time: ``time`` and every signal (the scenario's units, angles in rad)."""
        import pandas

        return pandas.DataFrame({"time": self.time, **{n: self.signals[n] for n in self.signals}})

    def plot(self) -> Figure:
        """The offsets, rudder angle, towline angle(s) and heading(s) against time (a matplotlib
        Figure of four axes; angles drawn in degrees): a pair's or a chain's (y1..yN, psi1..psiN,
        gamma1..gamma{N-1}). KeyError names the signals missing."""
        from towfmu.presentation.figures import simulation_figure

        return simulation_figure(self.time, self.signals, self.user_units.si, not self.completed)


def _signal_kind(name: str) -> str:
    """The kind of a recorded signal: a pair's (:data:`SIGNAL_KINDS`) or a chain's (``y3``, ``gamma2``)."""
    if name in SIGNAL_KINDS:
        return SIGNAL_KINDS[name]
    base = name.rstrip("0123456789")
    return STATE_KINDS.get(base, "angle")  # delta, gamma: angles


class Execution:
    """The instantiated system. Parameters come from the SystemDescription;
    ``initialize(overrides)`` may change them for one run."""

    def __init__(self, system: SystemDescription, fmu_dir: Optional[Path] = None) -> None:
        self.system = system
        self.instances: Dict[str, FmuInstance] = {}
        try:
            check_system_fmus(system, fmu_dir)  # each FMU what its slot needs, before instantiating
            for name, comp in system.components.items():
                self.instances[name] = FmuInstance(fmu_path(comp.fmu, fmu_dir), name)
            self.coupling = Coupling(system, self.instances)
        except BaseException:
            self.close()
            raise
        self.time = 0.0
        self._fresh = True
        self._programs: Dict[tuple, object] = {}

    def __enter__(self) -> Execution:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """End every instance as its state allows (a fatal one is leaked, never called)."""
        for inst in self.instances.values():
            inst.close()

    def initialize(
        self, start_time: float = 0.0, overrides: Optional[Mapping[str, Mapping[str, float]]] = None
    ) -> None:
        """(Re)initialise every instance with the system's parameters plus overrides."""
        overrides = overrides or {}
        for name, inst in self.instances.items():
            if not self._fresh:
                inst.reset()
            params = {**self.system.components[name].parameters, **overrides.get(name, {})}
            try:
                inst.setup(start_time, params)
            except FmuCallError as exc:
                raise SimulationError(f"initialisation failed: {exc.describe()}") from exc
        for _name, inst in self.instances.items():
            try:
                inst.exit_initialization()
            except FmuCallError as exc:
                raise SimulationError(f"initialisation failed: {exc.describe()}") from exc
        self._fresh = False
        self.time = start_time

    def run(
        self,
        stop_time: float,
        step_size: float,
        algorithm: Algorithm | str = "second-order",
        output_every: int = 1,
        observers: Sequence[Observer] = (),
        progress: Optional[Callable[[float, float], None]] = None,
        max_rows: Optional[int] = None,
        compiled: Optional[bool] = None,
        step_timeout: Optional[float] = interrupts.DEFAULT_STEP_TIMEOUT,
    ) -> SimulationResult:
        """Step from the current time to stop_time with a fixed step; the instances must be
        initialised. Never raises for an FMU failure, a guard or a signal: the result says
        completed=False and why (``message``; ``failure`` the FmuCallError, ``interrupted``
        the signal number), with every output row up to the last completed step. The
        observers see every row as it is made; ``max_rows`` bounds the rows kept in memory
        (see TimeSeriesRecorder).

        compiled: run the macro steps in the compiled hot loop (towfmu.master.hotloop; the
        same numbers, messages and stops as the Python loop, bit for bit); None (default):
        when it is available and the algorithm has a program, else the Python loop; False:
        the Python loop. result.extras["loop"] says which ran.

        step_timeout [s]: the step watchdog (towfmu.interrupts.step_watchdog; None or 0: none):
        a macro step that takes longer stops the run as an FMU failure (completed=False, the
        message names the FMU and the time, the rows up to the last completed step kept)."""
        algo = make_algorithm(algorithm) if isinstance(algorithm, str) else algorithm
        c = self.coupling
        algo.requirements(c)
        t0 = self.time
        n_steps = int(round((stop_time - t0) / step_size))
        if n_steps < 0 or not math.isclose(t0 + n_steps * step_size, stop_time, rel_tol=1e-9, abs_tol=1e-12):
            raise SimulationError(f"stop time {stop_time} is not a whole number of steps {step_size} from {t0}")
        program = None
        if compiled is not False:
            program = self._program(algo)
            if program is None and compiled:
                raise SimulationError(f"the compiled loop is unavailable: {hotloop.unavailable_reason() or algo.name}")
        recorder = TimeSeriesRecorder(output_every, max_rows)
        obs: List[Observer] = [recorder, *observers]
        if progress is not None:
            obs.append(ProgressObserver(progress, n_steps, stop_time))
        completed, message = True, "completed"
        failure: Optional[FmuCallError] = None
        signum: Optional[int] = None
        wall0 = _time.perf_counter()
        t = t0
        try:
            algo.start(c)
        except FmuCallError as exc:
            exc.time = t if exc.time is None else exc.time
            raise SimulationError(f"the initial exchange failed: {exc.describe()}") from exc
        sample0 = c.sample()
        for o in obs:
            o.started(t0, c.signal_names, sample0)
        final = None
        guard = self._stop_condition(c, t)
        k = 0
        if guard is not None:
            completed, message = False, guard
        else:
            interrupts.PROGRESS.value = 0
            with interrupts.step_watchdog(step_timeout):
                if program is None:
                    k, t, completed, message, failure = self._loop_python(algo, obs, t0, step_size, n_steps)
                else:
                    k, t, completed, message, failure = self._loop_compiled(program, obs, t0, step_size, n_steps)
        signum = interrupts.pending()
        if signum is not None and completed and k < n_steps:
            completed = False
            message = f"interrupted at t = {t:.6g}"
        if failure is None:
            final = c.sample()
        for o in obs:
            o.finished(t, final)
        self.time = t
        interrupts.note_time(t)
        times, signals = recorder.arrays()
        return SimulationResult(
            time=times,
            signals=signals,
            completed=completed,
            message=message,
            stop_time_reached=t,
            wall_time=_time.perf_counter() - wall0,
            algorithm=algo.name,
            step_size=step_size,
            n_steps=k,
            extras={
                "peaks": recorder.peaks,
                "rows": recorder.rows_seen,
                "stride": recorder.stride,
                "loop": "python" if program is None else "compiled",
            },
            failure=failure,
            interrupted=signum,
        )

    def _program(self, algo: Algorithm):
        """The compiled program of algo on this coupling (one per algorithm and settings), or None."""
        key = hotloop.algorithm_key(algo)
        if key not in self._programs:
            self._programs[key] = hotloop.compile_program(self.coupling, algo)
        return self._programs[key]

    def _loop_python(self, algo, obs, t0: float, step_size: float, n_steps: int):
        """The pure-Python loop (the fallback, and the reference of the compiled one):
        (last completed step, t, completed, message, failure)."""
        c = self.coupling
        sample = c.sample
        step = algo.step
        violated = c.violated_guard
        pending = interrupts.pending
        note_time = interrupts.note_time  # for the message of a forced exit (an FMU hangs)
        progress = interrupts.PROGRESS  # for the step watchdog
        completed, message, failure = True, "completed", None
        t = t0
        k = 0
        try:
            for k in range(1, n_steps + 1):
                if pending() is not None:
                    k -= 1
                    break
                step(c, t, step_size)
                progress.value = k
                t = t0 + k * step_size
                note_time(t)
                for o in obs:
                    o.stepped(k, t, sample)
                if violated() is not None:
                    completed, message = False, self._stop_condition(c, t)
                    break
        except FmuCallError as exc:
            k -= 1
            failure = exc
            if exc.time is None:
                exc.time = t
            completed = False
            message = _failure_message(exc, t, step_size)
        except StepTimeout:  # the watchdog fired in the master's own code, after a step too long
            k = int(progress.value)
            t = t0 + k * step_size
            completed, message = False, _timeout_message(None, t, step_size)
        return k, t, completed, message, failure

    def _loop_compiled(self, program, obs, t0: float, step_size: float, n_steps: int):
        """The compiled loop in chunks that end where an observer wants to be called; the
        signal flag is read in C before every macro step. Returns what _loop_python does."""
        c = self.coupling
        sample = c.sample
        intervals = [(o, max(1, int(getattr(o, "interval", 1)))) for o in obs]
        completed, message, failure = True, "completed", None
        t = t0
        k = 0
        while k < n_steps:
            if interrupts.pending() is not None:
                break
            nxt = min([((k // iv) + 1) * iv for _o, iv in intervals] + [n_steps])
            try:
                k, reason, _g = program.run(t0, step_size, k, nxt, interrupts.FLAG, interrupts.PROGRESS)
            except FmuCallError as exc:
                k = int(program.out[0])  # the last completed step
                t = t0 + k * step_size if k else t0
                failure = exc
                if exc.time is None:
                    exc.time = t
                completed = False
                message = _failure_message(exc, t, step_size)
                break
            except StepTimeout:  # the watchdog fired in the master's own code, after a step too long
                k = int(interrupts.PROGRESS.value)
                t = t0 + k * step_size if k else t0
                completed, message = False, _timeout_message(None, t, step_size)
                break
            t = t0 + k * step_size if k else t0
            interrupts.note_time(t)
            if reason == hotloop.RUN_STOPPED:  # a signal before step k + 1: no observer is due at k
                if interrupts.pending() is None:  # the C flag alone (set by other code than the handler)
                    completed, message = False, f"interrupted at t = {t:.6g}"
                break
            for o, iv in intervals:
                if k % iv == 0:
                    o.stepped(k, t, sample)
            if reason == hotloop.RUN_GUARD:
                completed, message = False, self._stop_condition(c, t)
                break
        return k, t, completed, message, failure

    @staticmethod
    def _stop_condition(c: Coupling, t: float) -> Optional[str]:
        """Why the run must stop at the cached values (a non-finite output, a guard), or None."""
        guard = c.violated_guard()
        if guard is None:
            return None
        bad = c.nonfinite_output()
        if bad is not None:
            return f"an FMU output is not finite: {bad} at t = {t:.6g}"
        return f"{guard} at t = {t:.6g}"


def _timeout_message(exc: Optional[FmuCallError], t: float, h: float) -> str:
    """The stop message of a step the watchdog ended: the FMU (if known) and the time."""
    limit = interrupts.step_timed_out() or interrupts.DEFAULT_STEP_TIMEOUT
    who = "a macro step" if exc is None else f"FMU {exc.instance!r} ({exc.fmu}) did not finish its step: it"
    return f"{who} took longer than {limit:g} s (the step watchdog, --step-timeout) in the step from t = {t:.6g} to {t + h:.6g}"


def _failure_message(exc: FmuCallError, t: float, h: float) -> str:
    """The stop message of a failed FMI call (the watchdog's, if it made the call fail)."""
    if interrupts.step_timed_out() is not None:
        return _timeout_message(exc, t, h)
    return f"{exc.describe()} (in the step from t = {t:.6g} to {t + h:.6g})"


def simulate(
    system: SystemDescription,
    stop_time: float,
    step_size: float,
    algorithm: Algorithm | str = "second-order",
    output_every: int = 1,
    fmu_dir: Optional[Path] = None,
    progress: Optional[Callable[[float, float], None]] = None,
    observers: Sequence[Observer] = (),
    max_rows: Optional[int] = None,
    step_timeout: Optional[float] = interrupts.DEFAULT_STEP_TIMEOUT,
) -> SimulationResult:
    """Instantiate, initialise, run and free a system in one call (see Execution.run)."""
    with Execution(system, fmu_dir) as ex:
        ex.initialize()
        return ex.run(stop_time, step_size, algorithm, output_every, observers, progress, max_rows,
                      step_timeout=step_timeout)  # fmt: skip

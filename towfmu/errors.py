"""Exceptions of towfmu.

Every error towfmu raises on purpose derives from :class:`TowfmuError`, so a
caller (the command line, a test) can tell an expected failure from a bug.
"""

from __future__ import annotations

__all__ = [
    "ClusterError",
    "ClusterLost",
    "FieldError",
    "FmuCallError",
    "FmuMismatchError",
    "FmuMissingError",
    "StepTimeout",
    "Interrupted",
    "MissingDependencyError",
    "ParameterError",
    "ScenarioError",
    "SimulationError",
    "TowfmuError",
]


class TowfmuError(Exception):
    """Base class of the errors towfmu raises on purpose."""


class FieldError(TowfmuError, ValueError):
    """An input is invalid: ``field`` is its dotted path (``towline.length``,
    ``ships.leading.Yv``), ``reason`` what is wrong with it; ``str(error)`` is
    ``"<field>: <reason>"``."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(field, reason)
        self.field = field
        self.reason = reason

    def __str__(self) -> str:
        return f"{self.field}: {self.reason}"


class ScenarioError(FieldError):
    """A scenario (file, dict or command-line override) or a study spec is invalid."""


class ParameterError(FieldError):
    """An input of the linear model (towfmu.linear, towfmu.criteria) is invalid."""


class FmuMissingError(TowfmuError):
    """An FMU is not there or cannot be loaded (typically: not built yet)."""


class FmuMismatchError(FmuMissingError):
    """An FMU is not what its slot needs (another model identifier, GUID or version, a variable
    missing or of another causality): one line naming the slot, the file and what differs."""


class StepTimeout(Exception):
    """Raised by the step watchdog (towfmu.interrupts.step_watchdog) in the main thread when a
    macro step takes longer than its limit; an Exception, so that an FMU's Python code that
    receives it returns a failed status to the master."""


class SimulationError(TowfmuError):
    """The co-simulation failed (an FMU refused a step, the master broke down, ...)."""


class ClusterError(TowfmuError):
    """Where a study's tasks were to run cannot be reached (a Dask scheduler address, ...)."""


class FmuCallError(SimulationError):
    """An FMU returned fmi2Discard, fmi2Error or fmi2Fatal (or its call could not be made).

    ``instance``: the instance name ("towline"); ``fmu``: its file name; ``function``: the FMI
    function ("fmi2DoStep"); ``status``: the fmi2Status (2 discard, 3 error, 4 fatal);
    ``time``: the communication point of the call (None if not known); ``log``: the last message
    the FMU logged during the call ("" if none).
    """

    STATUS_NAMES = {0: "fmi2OK", 1: "fmi2Warning", 2: "fmi2Discard", 3: "fmi2Error", 4: "fmi2Fatal", 5: "fmi2Pending"}

    def __init__(
        self, instance: str, fmu: str, function: str, status: int, time: float | None = None, log: str = ""
    ) -> None:
        self.instance, self.fmu, self.function = instance, fmu, function
        self.status, self.time, self.log = int(status), time, log
        super().__init__(self.describe())

    def __reduce__(self):  # picklable across worker processes
        return (type(self), (self.instance, self.fmu, self.function, self.status, self.time, self.log))

    @property
    def status_name(self) -> str:
        return self.STATUS_NAMES.get(self.status, f"status {self.status}")

    def describe(self) -> str:
        """One line: which FMU, which call, what status, at what time, its log message."""
        when = "" if self.time is None else f" at t = {self.time:.6g}"
        said = f": {' '.join(self.log.split())}" if self.log else " (the FMU logged no message)"
        return f"FMU {self.instance!r} ({self.fmu}) returned {self.status_name} from {self.function}{when}{said}"


class Interrupted(TowfmuError):
    """The run was interrupted by a signal (SIGINT, SIGTERM) and stopped at a macro step boundary.

    ``signum``: the signal number; ``time``: the simulation time reached (None before any run
    started); ``where``: what was running ("the run", "linearisation", "plotting", ...).
    """

    def __init__(self, signum: int, time: float | None = None, where: str = "") -> None:
        self.signum, self.time, self.where = int(signum), time, where
        #: What was computed before the interrupt, where the code that raised it has it.
        self.partial: object = None
        #: Set by a study: what it kept ("3 of 10 points in DIR/sweep.csv"); replaces the time.
        self.summary = ""
        super().__init__(self.describe())

    def __reduce__(self):  # picklable across worker processes
        return (type(self), (self.signum, self.time, self.where))

    def describe(self) -> str:
        if self.summary:
            return f"interrupted: {self.summary}"
        at = "t = 0 (before the run started)" if self.time is None else f"t = {self.time:.6g}"
        during = f" ({self.where})" if self.where else ""
        return f"interrupted at {at}{during}"


class ClusterLost(Interrupted):
    """The cluster a study ran on went away mid-run (the Dask scheduler died): the study stops like
    an interrupted one, keeping the tasks done (``partial``), but exits 1 (``exit_status``) with one
    line ``error: <reason>; <what was kept>``."""

    exit_status = 1

    def __init__(self, reason: str, where: str = "") -> None:
        self.reason = reason
        super().__init__(0, None, where)

    def __reduce__(self):
        return (type(self), (self.reason, self.where))

    def describe(self) -> str:
        kept = f"; {self.summary}" if getattr(self, "summary", "") else ""
        return f"error: {self.reason}{kept}"


class MissingDependencyError(FieldError):
    """An option needs an optional dependency that is not installed; ``reason`` names the extra.
    A command as the field reads on into the reason: ``towfmu uncertainty needs SALib: ...``
    (an option keeps the colon: ``--dask: needs distributed: ...``)."""

    def __str__(self) -> str:
        if self.field.startswith("towfmu ") and self.reason.startswith("needs "):
            return f"{self.field} {self.reason}"
        return super().__str__()

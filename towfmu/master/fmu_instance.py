"""One FMU instance on fmpy's thin FMI 2 layer, with prebuilt ctypes arrays.

fmpy's convenience getters build ctypes arrays on every call; the master's
hot loop instead calls fmpy's ``fmi2GetReal/fmi2SetReal/fmi2DoStep`` with
arrays built once here (a :class:`Port` per group of variables).

Every call that returns fmi2Discard, fmi2Error or fmi2Fatal raises
:class:`~towfmu.errors.FmuCallError` (which instance, which call, the status, the
time, the FMU's log message), and from then on the instance only accepts what
FMI 2.0 (section 2.1.3) allows:

- after fmi2Discard from fmi2DoStep: terminate and free (nothing else is tried);
- after fmi2Error: fmi2Reset or fmi2FreeInstance only (no fmi2Terminate, no
  getters);
- after fmi2Fatal: nothing at all, on any instance of the same FMU (the
  standard forbids it and pythonfmu segfaults in fmi2Terminate, fmi2FreeInstance
  and fmi2GetReal): the instance is leaked, its library stays loaded until the
  process ends. The extracted folder is still removed at exit.
"""

from __future__ import annotations

import atexit
import ctypes
import itertools
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2True

import towfmu.interrupts as interrupts
from towfmu._version import __version__
from towfmu.archives import ArchiveError, extract_archive
from towfmu.errors import FmuCallError, FmuMismatchError, FmuMissingError, SimulationError
from towfmu.fmu.catalog import FMUS, build_command

# Instance states (FMI 2.0 co-simulation state machine, as far as the master needs it).
INSTANTIATED, INITIALIZING, INITIALIZED, STEP_FAILED, ERROR, FATAL, FREED = (
    "instantiated", "initialising", "initialised", "step failed", "error", "fatal", "freed",
)  # fmt: skip
_DISCARD, _ERROR, _FATAL = 2, 3, 4

_EXTRACTED: Dict[Tuple[str, float], Tuple[str, object]] = {}
#: Unzip directories of FMUs one of whose instances returned fmi2Fatal: no call goes to them any more.
_FATAL_LIBRARIES: set = set()
#: Orders log messages across instances, so the newest one can be found.
_LOG_SEQUENCE = itertools.count()


def _cleanup_extracted() -> None:
    for directory, _ in _EXTRACTED.values():
        shutil.rmtree(directory, ignore_errors=True)
    _EXTRACTED.clear()


atexit.register(_cleanup_extracted)
interrupts.on_forced_exit(_cleanup_extracted)
_finalizer_registered = False


def _register_worker_cleanup() -> None:
    """A multiprocessing worker leaves by os._exit (no atexit): clean up by its finalizers."""
    global _finalizer_registered
    if not _finalizer_registered:
        import multiprocessing.util

        multiprocessing.util.Finalize(None, _cleanup_extracted, exitpriority=10)
        _finalizer_registered = True


def load_fmu(path: Path):
    """(unzip directory, model description) of an FMU, extracted once per process (within the
    archive limits of towfmu.archives; a failed extraction leaves no folder behind)."""
    path = Path(path)
    if not path.exists():
        raise FmuMissingError(f"FMU not found: {path} (build the FMUs with: {build_command()})")
    key = (str(path.resolve()), path.stat().st_mtime)
    if key not in _EXTRACTED:
        _register_worker_cleanup()
        try:
            directory = str(extract_archive(path, prefix="towfmu_fmu_"))
        except ArchiveError as exc:
            raise FmuMissingError(f"cannot read FMU {exc}") from exc
        try:
            md = read_model_description(directory)
        except Exception as exc:
            shutil.rmtree(directory, ignore_errors=True)
            raise FmuMissingError(f"cannot read FMU {path}: {exc}") from exc
        _EXTRACTED[key] = (directory, md)
    return _EXTRACTED[key]


#: The member every FMU built by towfmu has (the hash of its sources, towfmu.fmu.build).
OWN_MARKER = "resources/towfmu_build.txt"
#: The files whose foreign-FMU note was printed (once per file and process).
_NOTED: set = set()


def is_own_fmu(directory: str, md) -> bool:
    """Whether an extracted FMU was built by towfmu (one of its four, with its build record)."""
    identifier = md.coSimulation.modelIdentifier if md.coSimulation is not None else None
    return identifier in FMUS and (Path(directory) / OWN_MARKER).is_file()


def check_slot(slot, path: Path, directory: str, md, guids: Optional[Dict[str, str]] = None) -> Optional[str]:
    """Check an FMU against what its slot (towfmu.system.Slot) needs, before instantiating it.

    Raises FmuMismatchError (one line: the slot, the file, what differs) for another model
    identifier, a GUID the system fixes or that another file in the system already has (a copy),
    for towfmu's own FMUs another towfmu version, and for a variable the slot uses that is missing,
    not Real or of another causality. Returns a note for a foreign FMU that fits (None for towfmu's
    own). ``guids``: GUID -> file of the slots checked so far (updated)."""
    where = f"slot {slot.instance!r} ({slot.fmu}): {path}"
    rebuild = f"; rebuild the FMUs with {build_command()}"
    cosim = md.coSimulation
    identifier = cosim.modelIdentifier if cosim is not None else None
    if identifier != slot.fmu:
        what = "no co-simulation interface" if cosim is None else f"model identifier {identifier!r}"
        raise FmuMismatchError(f"{where} is not a {slot.fmu} FMU: it has {what}{rebuild}")
    guid = (md.guid or "").strip()
    if not guid:
        raise FmuMismatchError(f"{where} has no GUID")
    if slot.guid is not None and guid != slot.guid:
        raise FmuMismatchError(f"{where} has GUID {guid}, the system needs {slot.guid}")
    if guids is not None:
        other = guids.setdefault(guid, str(Path(path).resolve()))
        if other != str(Path(path).resolve()):
            raise FmuMismatchError(f"{where} has the GUID of {other} (GUID {guid}): a copy of another FMU{rebuild}")
    own = is_own_fmu(directory, md)
    if own and (md.version or "") != __version__:
        raise FmuMismatchError(
            f"{where} was built by towfmu {md.version or '(no version)'}, this is towfmu {__version__}{rebuild}"
        )
    variables = {v.name: v for v in md.modelVariables}
    for name, allowed in slot.variables.items():
        v = variables.get(name)
        if v is None:
            raise FmuMismatchError(f"{where} has no variable {name!r}")
        if v.type != "Real":
            raise FmuMismatchError(f"{where}: variable {name!r} is {v.type}, not Real")
        if allowed and v.causality not in allowed:
            a = "an" if v.causality[:1] in "aeiou" else "a"
            raise FmuMismatchError(
                f"{where}: variable {name!r} is {a} {v.causality}, the slot needs {' or '.join(allowed)}"
            )
    if own:
        return None
    return (
        f"slot {slot.instance!r}: {path} was not built by towfmu ({md.generationTool or 'unknown tool'}, GUID {guid}); "
        "its model identifier and variables fit, so it runs"
    )


def check_system_fmus(system, fmu_dir: Optional[Path] = None) -> List[str]:
    """check_slot for every instance of a SystemDescription (its FMUs loaded, not instantiated);
    returns the notes of foreign FMUs, each printed once to stderr as ``note: ...``."""
    from towfmu.fmu.catalog import fmu_path

    guids: Dict[str, str] = {}
    notes = []
    for name, comp in system.components.items():
        path = fmu_path(comp.fmu, fmu_dir)
        directory, md = load_fmu(path)
        note = check_slot(system.slot(name), path, directory, md, guids)
        if note is not None:
            notes.append(note)
            print_note(path, note)
    return notes


def print_note(path: Path, note: str) -> None:
    """``note: ...`` on stderr, once per FMU file and process."""
    if str(path) not in _NOTED:
        _NOTED.add(str(path))
        print(f"note: {note}", file=sys.stderr)


@dataclass(frozen=True)
class VariableInfo:
    name: str
    value_reference: int
    type: str
    causality: str
    dependencies: Optional[Tuple[str, ...]]  # outputs: inputs they depend on; None: unknown (all)
    #: The variable that is this one's time derivative (the model description's ``derivative``
    #: attribute, read the other way round), or None.
    derivative: Optional[str] = None


class Port:
    """A fixed group of Real variables read or written in one FMI call."""

    __slots__ = ("names", "vr", "values", "n")

    def __init__(self, names: Sequence[str], vrs: Sequence[int]) -> None:
        self.names = tuple(names)
        self.n = len(vrs)
        self.vr = (ctypes.c_uint * self.n)(*vrs)
        self.values = (ctypes.c_double * self.n)()


class FmuInstance:
    """An instantiated FMU: load, set parameters, initialise, step, save state, free.

    Messages the FMU logs are kept in ``messages`` (newest last, at most
    :data:`MAX_MESSAGES`), so a failing call can say why. ``state`` follows the
    FMI 2.0 state machine; a failed call raises FmuCallError and moves it to
    "step failed", "error" or "fatal", after which only the calls the standard
    allows are made (see the module docstring).
    """

    MAX_MESSAGES = 200

    def __init__(self, path: Path, instance_name: str) -> None:
        directory, md = load_fmu(path)
        if directory in _FATAL_LIBRARIES:
            raise SimulationError(
                f"{instance_name}: an instance of {Path(path).name} returned fmi2Fatal earlier in this process; "
                "FMI 2.0 allows no further call to this FMU"
            )
        self.path = Path(path)
        self.name = instance_name
        self.model_description = md
        self._directory = directory
        self.messages: List[str] = []
        self.last_log_sequence = -1
        self.variables: Dict[str, VariableInfo] = {}
        deps: Dict[str, Optional[Tuple[str, ...]]] = {}
        for unknown in md.outputs:
            d = unknown.dependencies
            # the inputs it feeds through from (the model description also lists the states)
            deps[unknown.variable.name] = None if d is None else tuple(v.name for v in d if v.causality == "input")
        rate_of = {v.derivative.name: v.name for v in md.modelVariables if v.derivative is not None}
        for v in md.modelVariables:
            self.variables[v.name] = VariableInfo(
                v.name, v.valueReference, v.type, v.causality, deps.get(v.name), rate_of.get(v.name)
            )
        self.can_get_set_state = bool(md.coSimulation.canGetAndSetFMUstate)
        self.failure: Optional[FmuCallError] = None
        self.state = FREED

        def log(env, instance, status, category, message):
            text = message.decode("utf-8", "replace") if message else ""
            self.messages.append(text)
            if len(self.messages) > self.MAX_MESSAGES:
                del self.messages[: -self.MAX_MESSAGES // 2]
            self.last_log_sequence = next(_LOG_SEQUENCE)

        self._log_callback = fmi2CallbackLoggerTYPE(log)  # kept alive as long as the instance
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = self._log_callback
        self._callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self._callbacks.freeMemory = defaultCallbacks.freeMemory
        self.fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=directory,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        try:
            self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception as exc:
            raise SimulationError(
                f"{instance_name}: cannot instantiate {self.path.name}: {self.last_message()} ({exc})"
            ) from exc
        self.state = INSTANTIATED
        self.component = self.fmu.component
        self._get_real = self.fmu.fmi2GetReal
        self._set_real = self.fmu.fmi2SetReal
        self._do_step = self.fmu.fmi2DoStep

    # -- failures -------------------------------------------------------------------
    @property
    def usable(self) -> bool:
        """Whether calls other than reset/free may still go to the instance."""
        return self.state in (INSTANTIATED, INITIALIZING, INITIALIZED) and self._directory not in _FATAL_LIBRARIES

    def _failed(self, exc: FMICallException, time: Optional[float] = None) -> FmuCallError:
        """Record a failed call (status from fmpy's exception) and the error to raise."""
        status = int(getattr(exc, "status", _ERROR))
        function = str(getattr(exc, "function", "an FMI call"))
        if status >= _FATAL:
            self.state = FATAL
            _FATAL_LIBRARIES.add(self._directory)
        elif status == _ERROR:
            self.state = ERROR
        elif function == "fmi2DoStep":
            self.state = STEP_FAILED
        else:
            self.state = ERROR  # a discarded call outside doStep: treated as an error
        log = self.messages[-1] if self.messages else ""
        self.failure = FmuCallError(self.name, self.path.name, function, status, time, log)
        if self.state in (ERROR, FATAL):
            self._drop_fast_calls()
        return self.failure

    def _drop_fast_calls(self) -> None:
        """Route the hot-loop calls to a refusal, so no call reaches a failed FMU by mistake."""

        def refused(*args):
            raise self._refuse("an FMI call")

        self._get_real = self._set_real = self._do_step = refused

    def _refuse(self, function: str) -> FmuCallError:
        """The error for a call the master must not make any more."""
        if self.failure is not None:
            return self.failure
        if self._directory in _FATAL_LIBRARIES:
            return FmuCallError(self.name, self.path.name, function, _FATAL, None,
                                "another instance of this FMU returned fmi2Fatal")  # fmt: skip
        return FmuCallError(self.name, self.path.name, function, _ERROR, None, f"the instance is {self.state}")

    # -- variables ------------------------------------------------------------------
    def info(self, name: str) -> VariableInfo:
        try:
            return self.variables[name]
        except KeyError:
            raise SimulationError(f"{self.name}: the FMU {self.path.name} has no variable {name!r}") from None

    def port(self, names: Sequence[str]) -> Port:
        """A prebuilt port for the Real variables `names`."""
        return Port(names, [self.info(n).value_reference for n in names])

    def read(self, port: Port) -> None:
        """Read the port's variables into port.values."""
        try:
            self._get_real(self.component, port.vr, port.n, port.values)
        except FMICallException as exc:
            raise self._failed(exc) from None

    def write(self, port: Port) -> None:
        """Write port.values to the port's variables."""
        try:
            self._set_real(self.component, port.vr, port.n, port.values)
        except FMICallException as exc:
            raise self._failed(exc) from None

    def set_parameters(self, values: Mapping[str, float]) -> None:
        """Set Real parameters (before initialisation)."""
        if not values:
            return
        names = list(values)
        for n in names:
            info = self.info(n)
            if info.causality not in ("parameter", "input"):
                raise SimulationError(f"{self.name}.{n} is a {info.causality}, not a parameter")
        port = self.port(names)
        port.values[:] = [float(values[n]) for n in names]
        self.write(port)

    def get(self, names: Sequence[str]) -> List[float]:
        """Read Real variables (not for the hot loop)."""
        port = self.port(names)
        self.read(port)
        return list(port.values)

    # -- life cycle -----------------------------------------------------------------
    def _call(self, function: str, call, time: Optional[float] = None):
        if not self.usable:
            raise self._refuse(function)
        try:
            return call()
        except FMICallException as exc:
            raise self._failed(exc, time) from None

    def setup(self, start_time: float, parameters: Mapping[str, float]) -> None:
        """setupExperiment, parameters, enter initialisation mode."""
        self._call("fmi2SetupExperiment", lambda: self.fmu.setupExperiment(startTime=start_time), start_time)
        if not self.usable:
            raise self._refuse("fmi2SetReal")
        self.set_parameters(parameters)
        self._call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode, start_time)
        self.state = INITIALIZING

    def exit_initialization(self) -> None:
        self._call("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)
        self.state = INITIALIZED

    def do_step(self, time: float, step: float) -> None:
        try:
            self._do_step(self.component, time, step, fmi2True)
        except FMICallException as exc:
            raise self._failed(exc, time) from None

    def reset(self) -> None:
        """fmi2Reset (allowed after fmi2Error too; never after fmi2Fatal)."""
        if self.state in (FATAL, FREED) or self._directory in _FATAL_LIBRARIES:
            raise self._refuse("fmi2Reset")
        try:
            self.fmu.reset()
        except FMICallException as exc:
            raise self._failed(exc) from None
        self.state, self.failure = INSTANTIATED, None
        self._rebind()

    def _rebind(self) -> None:
        self.component = self.fmu.component
        self._get_real = self.fmu.fmi2GetReal
        self._set_real = self.fmu.fmi2SetReal
        self._do_step = self.fmu.fmi2DoStep

    def get_state(self) -> ctypes.c_void_p:
        state = ctypes.c_void_p()
        self._call("fmi2GetFMUstate", lambda: self.fmu.fmi2GetFMUstate(self.component, ctypes.byref(state)))
        return state

    def set_state(self, state: ctypes.c_void_p) -> None:
        self._call("fmi2SetFMUstate", lambda: self.fmu.fmi2SetFMUstate(self.component, state))

    def free_state(self, state: ctypes.c_void_p) -> None:
        """fmi2FreeFMUstate; skipped (the state leaks until fmi2FreeInstance) once the instance failed."""
        if not self.usable or not state:
            return
        try:
            self.fmu.fmi2FreeFMUstate(self.component, ctypes.byref(state))
        except FMICallException as exc:
            self._failed(exc)

    def last_message(self) -> str:
        return self.messages[-1] if self.messages else "no message from the FMU"

    def close(self) -> None:
        """End the instance the way its state allows; safe to call twice, never raises.

        Initialised or step failed: terminate, then free. Instantiated, initialising or
        error: free only. Fatal (or another instance of the FMU was): nothing, the
        instance is leaked rather than crash the process.
        """
        state = self.state
        if state == FREED:
            return
        self.state = FREED
        if state == FATAL or self._directory in _FATAL_LIBRARIES:
            self._drop()
            return
        if state in (INITIALIZED, STEP_FAILED):
            try:
                self.fmu.terminate()
            except Exception:  # noqa: BLE001 - an FMU failing to terminate is still freed
                pass
        try:
            self.fmu.freeInstance()
        except Exception:  # noqa: BLE001
            pass
        self._drop()

    def _drop(self) -> None:
        """Forget the component so no further call can reach the FMU."""
        self.component = None
        self._drop_fast_calls()


__all__ = ["FMICallException", "FmuCallError", "FmuInstance", "Port", "VariableInfo", "load_fmu"]

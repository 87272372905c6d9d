"""The FMI 2.0 side of a component, inside the FMUs: variables, states of the instance, guarded calls.

This is the one module of the bundled package that imports pythonfmu; the rest
of towfmu never imports it.

``attach(slave, component, step=...)`` registers the component's VariableSpecs with
pythonfmu and binds every FMI entry point pythonfmu calls (do_step, get/set real,
integer, boolean, string, setup_experiment, enter/exit initialisation, terminate,
get/set FMU state) on the slave instance to an :class:`FmiCore`, which

- follows the FMI 2.0 co-simulation state machine (instantiated, initialisation
  mode, step mode, step failed, terminated, error) and refuses a call made in the
  wrong state with fmi2Error;
- refuses with fmi2Error: negative, zero, NaN or infinite step sizes; NaN or
  infinite inputs and parameters; unknown value references; setReal on outputs;
  fixed parameters after initialisation; a parameter outside its domain;
- refuses with fmi2Error a doStep whose currentCommunicationPoint is not the FMU's own
  time (where its last step ended, or the start time), to within :data:`TIME_TOLERANCE`;
- returns fmi2Discard for a step the component cannot complete (StepRefused: too many
  substeps, the towline past 90 degrees), with the reason logged; the instance stays
  usable for fmi2SetFMUstate, fmi2Reset and the getters;
- saves in an FMU state everything the instance's future depends on: mode, time, the
  component's states and held inputs, every parameter, and the FMU's identity (model
  identifier, towfmu version, build hash: resources/towfmu_identity.txt); restoring it
  into any instance of the same FMU continues exactly, into another FMU or build is
  refused with fmi2Error;
- never lets a Python exception (KeyboardInterrupt included) out of an entry point:
  it becomes fmi2Error with a log message naming the call and the exception;
- logs every refusal with the category of its status (logStatusError,
  logStatusDiscard, ...) and a text naming the call, the variable, its value
  reference, the value and the reason.

Statuses: built by towfmu (towfmu/fmu/native), the FMU's C wrapper passes
``fmi_status=True`` to the slave and takes the integer each entry point returns as
the fmi2Status of the call (getters return their values, or a status instead).
Under pythonfmu's own wrapper (no C++ compiler at build time) only doStep can
report anything but fmi2OK (False -> fmi2Discard), so the core falls back to that
protocol: refusals are still logged, with their true category.

Values pass through the component's own attributes (getattr/setattr by name), so
a component may turn any of them into a property (a unit scale, say).
"""

from __future__ import annotations

import math
from operator import attrgetter
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status
from pythonfmu.logmsg import LogMsg

from .components import StepRefused

_CAUSALITY = {
    "parameter": Fmi2Causality.parameter,
    "input": Fmi2Causality.input,
    "output": Fmi2Causality.output,
}
_VARIABILITY = {
    "fixed": Fmi2Variability.fixed,
    "tunable": Fmi2Variability.tunable,
    "continuous": Fmi2Variability.continuous,
    "discrete": Fmi2Variability.discrete,
}
_TYPES = {"Real": Real, "Boolean": Boolean}

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
_STATUS_ENUM = {
    WARNING: Fmi2Status.warning,
    DISCARD: Fmi2Status.discard,
    ERROR: Fmi2Status.error,
    FATAL: Fmi2Status.fatal,
}
CATEGORIES = {
    WARNING: "logStatusWarning",
    DISCARD: "logStatusDiscard",
    ERROR: "logStatusError",
    FATAL: "logStatusFatal",
}

# The instance's states (FMI 2.0, co-simulation state machine).
INSTANTIATED = "instantiated"
INITIALIZATION = "initialization mode"
STEP_MODE = "step mode"
STEP_FAILED = "step failed"
TERMINATED = "terminated"
ERROR_STATE = "error"
_MODES = (INSTANTIATED, INITIALIZATION, STEP_MODE, STEP_FAILED, TERMINATED, ERROR_STATE)
# Where the getters may be called: everywhere but after an error they are for
# inspection only; FMI 2.0 allows them in every state of a live instance.
_AFTER_ERROR = "after fmi2Error only fmi2Reset, fmi2FreeInstance, fmi2SetFMUstate and the getters are allowed"


def _interrupted() -> str:
    """A KeyboardInterrupt reached the FMU's code: it is answered with fmi2Error, and the
    interrupt handed back to the host's Python (raised again once the FMI call has returned;
    ignored where Python handles no SIGINT, as in a host without Python)."""
    import _thread

    try:
        _thread.interrupt_main()
    except BaseException:  # noqa: BLE001
        pass
    return "interrupted (KeyboardInterrupt inside the FMU; passed on to the host); the instance is in the error state"


#: How far a doStep's currentCommunicationPoint may be from the FMU's time (relative to max(1, |t|)):
#: a master adding up steps (t += h) and one multiplying (t0 + k h) differ by rounding only.
TIME_TOLERANCE = 1e-9
#: resources/towfmu_identity.txt: "<model identifier> <towfmu version> <build hash>" (towfmu's build).
IDENTITY_FILE = "towfmu_identity.txt"
_IDENTITIES: Dict[str, List[str]] = {}


def fmu_identity(slave) -> List[str]:
    """[model identifier, version, build hash] of the FMU the slave runs in (from its resources folder;
    the slave's class name, its version and '' when the file is missing)."""
    import os

    folder = getattr(slave, "resources", None) or ""
    if folder not in _IDENTITIES:
        try:
            with open(os.path.join(folder, IDENTITY_FILE), encoding="utf-8") as f:
                words = f.read().split()
        except OSError:
            words = []
        if len(words) != 3:
            words = [type(slave).__name__, str(getattr(type(slave), "version", "") or ""), ""]
        _IDENTITIES[folder] = words
    return list(_IDENTITIES[folder])


_ASSIGNERS: Dict[Tuple[str, ...], Callable] = {}


def _assigner(names: Tuple[str, ...]) -> Callable:
    """f(model, values) doing ``model.<names[0]>, ... = values`` (attribute stores without a
    setattr call each: the setReal fast path). The names are the component's variable names."""
    assign = _ASSIGNERS.get(names)
    if assign is None:
        if not all(n.isidentifier() for n in names):
            raise ValueError(f"not attribute names: {names}")
        targets = ", ".join(f"model.{n}" for n in names)
        namespace: Dict[str, Any] = {}
        exec(f"def assign(model, values):\n    {targets}, = values\n", namespace)  # noqa: S102
        assign = _ASSIGNERS[names] = namespace["assign"]
    return assign


def _attribute_reader(names: Sequence[str]) -> Callable:
    """f(model) -> [model.<name> for name in names] (one attrgetter call)."""
    if len(names) == 1:
        one = attrgetter(names[0])

        def getter(model):
            return [one(model)]

    else:
        many = attrgetter(*names)

        def getter(model):
            return list(many(model))

    return getter


def _fmt(value: Any) -> str:
    return f"{value:.17g}" if isinstance(value, float) else repr(value)


class FmiCore:
    """The FMI 2.0 behaviour of one FMU instance around one component.

    component: the plain-Python component (towfmu.physics.components), whose
    ``variables()`` list its interface and whose attributes hold the values.
    step(h): advances the component across a communication step of length h from
    ``self.time``; returns None or an error message; may raise StepRefused (->
    fmi2Discard). initialize(): called on leaving initialisation mode. statuses: True when the C wrapper
    takes integer statuses (towfmu's build), False for pythonfmu's own wrapper.
    """

    def __init__(
        self,
        slave,  # only its log queue is kept: no reference cycle, so a freed instance goes at once
        component,
        step: Optional[Callable[[float], Optional[str]]] = None,
        initialize: Optional[Callable[[], None]] = None,
        statuses: bool = False,
    ) -> None:
        self._queue = slave.log_queue
        self.identity = fmu_identity(slave)
        self.model = component
        self._step = step or (lambda h: None)
        self._initialize = initialize or (lambda: None)
        self.statuses = statuses
        self._ok = OK if statuses else None  # what a successful call returns
        self.mode = INSTANTIATED
        self.time = 0.0
        specs = component.variables()
        self.specs = specs
        self.by_vr = {vr: spec for vr, spec in enumerate(specs)}  # pythonfmu numbers them in order, from 0
        self._real_names = {vr: s.name for vr, s in self.by_vr.items() if s.type == "Real"}
        self._bool_names = {vr: s.name for vr, s in self.by_vr.items() if s.type == "Boolean"}
        inputs = {vr: s.name for vr, s in self.by_vr.items() if s.type == "Real" and s.causality == "input"}
        params = {vr: s.name for vr, s in self.by_vr.items() if s.type == "Real" and s.causality == "parameter"}
        tunable = {vr: n for vr, n in params.items() if self.by_vr[vr].variability == "tunable"}
        self._parameters = params
        self._parameter_names = tuple(params.values())
        self._settable_by_mode = {
            INSTANTIATED: {**params, **inputs},
            INITIALIZATION: {**params, **inputs},
            STEP_MODE: {**tunable, **inputs},
        }
        self._settable: Dict[int, str] = self._settable_by_mode[INSTANTIATED]
        self._get_cache: Dict[Tuple[int, ...], Callable] = {}
        self._set_cache: Dict[Tuple[int, ...], Callable] = {}
        self._get_last = self._get_last_getter = None  # the last value references read, and how
        self._set_last = self._set_last_names = None  # the last ones written, and their names
        self._validate = getattr(component, "validate", None)

    # -- status and log -----------------------------------------------------------------
    def _report(self, status: int, call: str, text: str) -> None:
        """Queue a log message for the C wrapper (as pythonfmu's Fmi2Slave.log does)."""
        self._queue.append(LogMsg(_STATUS_ENUM[status], CATEGORIES[status], f"{call}: {text}"))

    def _refuse(self, call: str, text: str, status: int = ERROR):
        """Log, change state as FMI 2.0 says for `status`, return it in the wrapper's protocol."""
        self._report(status, call, text)
        if status == ERROR:
            self.mode = ERROR_STATE
        return self._status(status)

    def _status(self, status: int):
        if self.statuses:
            return status
        return None

    def _failed(self, call: str, exc: BaseException):
        """An exception from the component (or an interrupt): fmi2Error, never a raise."""
        if isinstance(exc, KeyboardInterrupt):
            text = _interrupted()
        else:
            text = f"{type(exc).__name__}: {exc}"
        try:
            self._report(ERROR, call, f"t = {_fmt(self.time)}: {text}")
        except BaseException:  # noqa: BLE001 - even logging must not raise out of the FMU
            pass
        self.mode = ERROR_STATE
        return self._status(ERROR)

    def _mode_refusal(self, call: str, allowed: Sequence[str]):
        if self.mode == ERROR_STATE:
            return self._refuse(call, f"refused in the error state: {_AFTER_ERROR}")
        return self._refuse(call, f"refused in {self.mode}: allowed only in {' or '.join(allowed)}")

    # -- life cycle -------------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time, tolerance):
        call = "fmi2SetupExperiment"
        try:
            if self.mode != INSTANTIATED:
                return self._mode_refusal(call, (INSTANTIATED,))
            if not math.isfinite(start_time):
                return self._refuse(call, f"refused: startTime = {_fmt(start_time)} is not finite")
            if stop_time is not None and not (math.isfinite(stop_time) and stop_time >= start_time):
                return self._refuse(
                    call, f"refused: stopTime = {_fmt(stop_time)} is not finite or before startTime = {start_time:g}"
                )
            if tolerance is not None and not (math.isfinite(tolerance) and tolerance > 0.0):
                return self._refuse(call, f"refused: tolerance = {_fmt(tolerance)} is not a positive finite number")
            self.time = float(start_time)
            return self._status(OK)
        except BaseException as exc:  # noqa: BLE001 - nothing escapes an FMI entry point
            return self._failed(call, exc)

    def enter_initialization_mode(self):
        call = "fmi2EnterInitializationMode"
        try:
            if self.mode != INSTANTIATED:
                return self._mode_refusal(call, (INSTANTIATED,))
            self._set_mode(INITIALIZATION)
            return self._status(OK)
        except BaseException as exc:  # noqa: BLE001
            return self._failed(call, exc)

    def exit_initialization_mode(self):
        call = "fmi2ExitInitializationMode"
        try:
            if self.mode != INITIALIZATION:
                return self._mode_refusal(call, (INITIALIZATION,))
            self._initialize()
            self._set_mode(STEP_MODE)
            return self._status(OK)
        except BaseException as exc:  # noqa: BLE001
            return self._failed(call, exc)

    def terminate(self):
        call = "fmi2Terminate"
        try:
            if self.mode not in (STEP_MODE, STEP_FAILED):
                return self._mode_refusal(call, (STEP_MODE, STEP_FAILED))
            self._set_mode(TERMINATED)
            return self._status(OK)
        except BaseException as exc:  # noqa: BLE001
            return self._failed(call, exc)

    def _set_mode(self, mode: str) -> None:
        self.mode = mode
        self._settable = self._settable_by_mode.get(mode, {})
        self._set_cache = {}
        self._set_last = self._set_last_names = None

    # -- stepping -------------------------------------------------------------------------
    def do_step(self, current_time, step_size):
        try:
            if (
                self.mode is STEP_MODE
                and 0.0 < step_size < math.inf
                and (current_time == self.time or self._near(current_time))
            ):
                self.time = current_time
                error = self._step(step_size)
                if error is None:
                    self.time = current_time + step_size
                    return True if not self.statuses else OK
                return self._step_failed(f"t = {_fmt(current_time)}, h = {_fmt(step_size)}: {error}", ERROR)
            return self._do_step_refusal(current_time, step_size)
        except StepRefused as exc:
            return self._step_failed(f"t = {_fmt(current_time)}, h = {_fmt(step_size)}: {exc}", DISCARD)
        except BaseException as exc:  # noqa: BLE001
            try:
                text = _interrupted() if isinstance(exc, KeyboardInterrupt) else f"{type(exc).__name__}: {exc}"
                return self._step_failed(f"t = {_fmt(current_time)}, h = {_fmt(step_size)}: {text}", ERROR)
            except BaseException:  # noqa: BLE001
                self.mode = ERROR_STATE
                return False if not self.statuses else ERROR

    def _near(self, t) -> bool:
        """Whether t is the FMU's time but for rounding (TIME_TOLERANCE)."""
        return math.isfinite(t) and abs(t - self.time) <= TIME_TOLERANCE * max(1.0, abs(self.time))

    def _do_step_refusal(self, t, h):
        if self.mode != STEP_MODE:
            if self.mode == ERROR_STATE:
                return self._step_failed(f"refused in the error state: {_AFTER_ERROR}", ERROR)
            return self._step_failed(f"refused in {self.mode}: allowed only in {STEP_MODE}", ERROR)
        if not (isinstance(h, float) and 0.0 < h < math.inf):
            return self._step_failed(f"refused: communicationStepSize = {_fmt(h)} must be positive and finite", ERROR)
        if not math.isfinite(t):
            return self._step_failed(f"refused: currentCommunicationPoint = {_fmt(t)} is not finite", ERROR)
        return self._step_failed(
            f"refused: currentCommunicationPoint = {_fmt(t)} is not the FMU's time {_fmt(self.time)} (where its "
            "last step ended): a step starts where the previous one ended, or at a time restored by fmi2SetFMUstate",
            ERROR,
        )

    def _step_failed(self, text: str, status: int):
        """A doStep that did not complete. Under pythonfmu's own wrapper False is all doStep can
        return (fmi2Discard), so the message then carries that category too."""
        if not self.statuses:
            status = DISCARD
        self._report(status, "fmi2DoStep", text)
        self.mode = ERROR_STATE if status == ERROR else STEP_FAILED
        if self.statuses:
            return status
        return False

    # -- Real values (the hot path) -----------------------------------------------------
    def get_real(self, vrs):
        try:
            if vrs is self._get_last:  # towfmu's wrapper passes the same tuple for the same references
                getter = self._get_last_getter
            else:
                getter = self._get_lookup(vrs)
                if getter is None:
                    key = tuple(vrs)
                    return self._get_refusal("fmi2GetReal", key, self._real_names, "Real")
            values = getter(self.model)
            if math.isfinite(sum(values)):
                return values
            return self._check_outputs(tuple(vrs), values)
        except BaseException as exc:  # noqa: BLE001
            return self._failed_get("fmi2GetReal", exc, len(vrs), math.nan)

    def _get_lookup(self, vrs) -> Optional[Callable]:
        key = vrs if type(vrs) is tuple else tuple(vrs)
        getter = self._get_cache.get(key)
        if getter is None:
            getter = self._real_getter(key)
            if getter is None:
                return None
        self._get_last, self._get_last_getter = vrs, getter
        return getter

    def _real_getter(self, key: Tuple[int, ...]) -> Optional[Callable]:
        try:
            names = [self._real_names[vr] for vr in key]
        except KeyError:
            return None
        reader = getattr(self.model, "real_reader", None)  # a component's own reader of a group
        getter = (reader(names) if reader is not None else None) or _attribute_reader(names)
        self._get_cache[key] = getter
        return getter

    def _check_outputs(self, key, values):
        for vr, x in zip(key, values, strict=False):
            if not math.isfinite(x):
                name = self._real_names[vr]
                return self._refuse_get(
                    "fmi2GetReal",
                    f"{name} (vr {vr}) = {_fmt(x)} is not finite (t = {_fmt(self.time)}, {self.mode})",
                    len(key),
                    math.nan,
                )
        return values  # the sum overflowed; every value is finite

    def set_real(self, vrs, values):
        try:
            if vrs is self._set_last:  # towfmu's wrapper passes the same tuple for the same references
                assign = self._set_last_names
            else:
                assign = self._set_lookup(vrs)
            if assign is not None and math.isfinite(sum(values)):
                assign(self.model, values)
                return self._ok
            return self._set_refusal(tuple(vrs), values)
        except BaseException as exc:  # noqa: BLE001
            return self._failed("fmi2SetReal", exc)

    def _set_lookup(self, vrs) -> Optional[Callable]:
        key = vrs if type(vrs) is tuple else tuple(vrs)
        names = self._set_cache.get(key)
        if names is None:
            names = self._real_setter(key)
            if names is None:
                return None
        self._set_last, self._set_last_names = vrs, names
        return names

    def _real_setter(self, key: Tuple[int, ...]) -> Optional[Callable]:
        """A function setting the values of these value references on the component, cached, if all
        may be set now without a check beyond finiteness (inputs); None sends the call down the
        checking path."""
        try:
            names = tuple(self._settable[vr] for vr in key)
        except KeyError:
            return None
        if any(vr in self._parameters for vr in key):  # parameters are checked one by one
            return None
        assign = _assigner(names)
        self._set_cache[key] = assign
        return assign

    def _set_refusal(self, key, values):
        """The slow path of set_real: find what is wrong, or set the values one by one after checking them."""
        call = "fmi2SetReal"
        if len(values) != len(key):
            return self._refuse(call, f"refused: {len(key)} value references but {len(values)} values")
        if self.mode not in self._settable_by_mode:
            return self._mode_refusal(call, (INSTANTIATED, INITIALIZATION, STEP_MODE))
        checked = []
        for vr, x in zip(key, values, strict=False):
            spec = self.by_vr.get(vr)
            if spec is None or spec.type != "Real":
                return self._refuse(call, f"refused: {self._no_variable(vr, 'Real')} (value {_fmt(x)})")
            what = f"{spec.name} (vr {vr})"
            if spec.causality == "output":
                return self._refuse(call, f"refused: {what} is an output, calculated by the FMU: it cannot be set")
            if vr not in self._settable:
                return self._refuse(
                    call, f"refused: {what} is a {spec.variability} parameter: it cannot be set in {self.mode}"
                )
            if not math.isfinite(x):
                return self._refuse(call, f"refused: {what} = {_fmt(x)} is not finite")
            if spec.causality == "parameter" and self._validate is not None:
                reason = self._validate(spec.name, x)
                if reason is not None:
                    return self._refuse(call, f"refused: {what} = {_fmt(x)}: {reason}")
            checked.append((spec.name, x))
        for name, x in checked:
            setattr(self.model, name, x)
        return self._status(OK)

    # -- the other types --------------------------------------------------------------------
    def get_boolean(self, vrs):
        try:
            names = [self._bool_names.get(vr) for vr in vrs]
            if None in names:
                return self._get_refusal("fmi2GetBoolean", tuple(vrs), self._bool_names, "Boolean")
            return [bool(getattr(self.model, n)) for n in names]
        except BaseException as exc:  # noqa: BLE001
            return self._failed_get("fmi2GetBoolean", exc, len(vrs), False)

    def get_integer(self, vrs):
        try:
            return self._get_refusal("fmi2GetInteger", tuple(vrs), {}, "Integer")
        except BaseException as exc:  # noqa: BLE001
            return self._failed_get("fmi2GetInteger", exc, len(vrs), 0)

    def get_string(self, vrs):
        try:
            return self._get_refusal("fmi2GetString", tuple(vrs), {}, "String")
        except BaseException as exc:  # noqa: BLE001
            return self._failed_get("fmi2GetString", exc, len(vrs), "")

    def set_boolean(self, vrs, values):
        return self._set_other("fmi2SetBoolean", "Boolean", vrs, values)

    def set_integer(self, vrs, values):
        return self._set_other("fmi2SetInteger", "Integer", vrs, values)

    def set_string(self, vrs, values):
        return self._set_other("fmi2SetString", "String", vrs, values)

    def _set_other(self, call, kind, vrs, values):
        """No Boolean, Integer or String variable can be set (the Booleans are outputs)."""
        try:
            if not vrs:
                return self._status(OK)
            vr, x = vrs[0], values[0] if values else None
            spec = self.by_vr.get(vr)
            if spec is not None and spec.type == kind:
                return self._refuse(call, f"refused: {spec.name} (vr {vr}) is an output: it cannot be set")
            return self._refuse(call, f"refused: {self._no_variable(vr, kind)} (value {x!r})")
        except BaseException as exc:  # noqa: BLE001
            return self._failed(call, exc)

    def _no_variable(self, vr, kind: str) -> str:
        spec = self.by_vr.get(vr)
        if spec is None:
            return f"no variable has value reference {vr}"
        return f"vr {vr} is {spec.name}, a {spec.type}, not a {kind}"

    def _get_refusal(self, call, key, names, kind):
        bad = next((vr for vr in key if vr not in names), None)
        return self._refuse_get(call, f"refused: {self._no_variable(bad, kind)}", len(key), None)

    def _refuse_get(self, call, text, n, filler):
        status = self._refuse(call, text)
        if self.statuses:
            return status
        return [math.nan if filler is None else filler] * n  # pythonfmu's wrapper reads n values

    def _failed_get(self, call, exc, n, filler):
        status = self._failed(call, exc)
        if self.statuses:
            return status
        return [filler] * n

    # -- FMU state ------------------------------------------------------------------------------
    def _parameter_values(self) -> Dict[str, float]:
        model = self.model
        return {name: getattr(model, name) for name in self._parameter_names}

    def get_fmu_state(self):
        """[mode, time, the component's states and held inputs, {parameter: value}, identity]:
        all the instance's future depends on."""
        try:
            if self.mode == ERROR_STATE:
                self._refuse("fmi2GetFMUstate", f"refused in the error state: {_AFTER_ERROR}")
                return None
            return [self.mode, self.time, self.model.get_state(), self._parameter_values(), self.identity]
        except BaseException as exc:  # noqa: BLE001
            self._failed("fmi2GetFMUstate", exc)
            return None

    def set_fmu_state(self, state):
        call = "fmi2SetFMUstate"
        try:
            if self.mode == TERMINATED:
                return self._mode_refusal(call, (INSTANTIATED, INITIALIZATION, STEP_MODE, STEP_FAILED, ERROR_STATE))
            try:
                mode, time, values, parameters, identity = state
                ok = mode in _MODES and mode != ERROR_STATE and math.isfinite(time) and isinstance(parameters, dict)
                mode = _MODES[_MODES.index(mode)] if ok else mode  # the constant itself (a deserialized copy)
            except (TypeError, ValueError):
                ok, identity = False, None
            if not ok:
                return self._refuse(call, f"refused: not an FMU state of this FMU: {state!r:.200}")
            if list(identity) != self.identity:
                mine, theirs = " ".join(self.identity), " ".join(map(str, identity))
                return self._refuse(
                    call, f"refused: a state of another FMU or build ({theirs}), not of this one ({mine})"
                )
            if set(parameters) != set(self._parameter_names):
                return self._refuse(call, "refused: the state's parameters are not this FMU's")
            changed = parameters != self._parameter_values()
            for name, value in parameters.items() if changed else ():
                setattr(self.model, name, value)
            if mode in (STEP_MODE, STEP_FAILED) and (changed or self.mode not in (STEP_MODE, STEP_FAILED, ERROR_STATE)):
                self._initialize()  # the coefficients and scale from the state's parameters
            self.model.set_state(values)
            self._set_mode(mode)
            self.time = float(time)
            return self._status(OK)
        except BaseException as exc:  # noqa: BLE001
            return self._failed(call, exc)


def _state_to_bytes(state) -> bytes:
    import json

    try:
        return json.dumps(state).encode("utf-8")
    except BaseException:  # noqa: BLE001 - the C wrappers take empty bytes as a failure
        return b""


def _state_from_bytes(data: bytes):
    import json

    try:
        state = json.loads(bytes(data).decode("utf-8"))
        return state if isinstance(state, list) and len(state) == 5 else None
    except BaseException:  # noqa: BLE001
        return None


_ENTRY_POINTS = (
    "setup_experiment",
    "enter_initialization_mode",
    "exit_initialization_mode",
    "terminate",
    "do_step",
    "get_real",
    "set_real",
    "get_integer",
    "set_integer",
    "get_boolean",
    "set_boolean",
    "get_string",
    "set_string",
)


def register_component(slave, component) -> List:
    """Register every variable of `component` with pythonfmu (in the order of
    ``component.variables()``, so value reference = index): a getter and (for
    parameters and inputs) a setter on the component. Returns the specs."""
    slave.variable_specs = component.variables()
    for spec in slave.variable_specs:
        kwargs = {
            "causality": _CAUSALITY[spec.causality],
            "variability": _VARIABILITY[spec.variability],
            "description": spec.description,
            "getter": (lambda n=spec.name: getattr(component, n)),
        }
        if spec.causality == "output":
            kwargs["initial"] = Fmi2Initial.exact if not spec.depends_on else Fmi2Initial.calculated
        else:
            kwargs["setter"] = lambda value, n=spec.name: setattr(component, n, value)
        slave.register_variable(_TYPES[spec.type](spec.name, **kwargs))
    return slave.variable_specs


def attach(slave, component, fmi_status: bool = False) -> FmiCore:
    """Register `component`'s variables on the pythonfmu `slave` and bind every FMI
    entry point of the slave instance to a new FmiCore (see the module docstring)
    stepping ``component.step(h)`` and initialising with ``component.initialize()``
    (if it has one). fmi_status: the keyword towfmu's C wrapper passes to the slave."""
    register_component(slave, component)
    core = FmiCore(slave, component, component.step, getattr(component, "initialize", None), statuses=bool(fmi_status))
    for name in _ENTRY_POINTS:
        setattr(slave, name, getattr(core, name))
    slave._get_fmu_state = core.get_fmu_state
    slave._set_fmu_state = core.set_fmu_state
    slave.fmi_core = core
    return core


# pythonfmu calls these on the class (not the instance) to (de)serialize an FMU state.
state_to_bytes = staticmethod(_state_to_bytes)
state_from_bytes = staticmethod(_state_from_bytes)

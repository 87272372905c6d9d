"""The four FMUs under a hostile host (issue 9, part 1), through fmpy's low-level API.

Every refusal FMI 2.0 calls for returns its status (fmi2Error; fmi2Discard for a step
that would need too many substeps) with a log message of the same category naming
the call, the variable and the value; the instance then resets and runs again.
FMUs built from the real scripts with a fault added (towfmu.fmu.faults) fail as
their fault says and leave the process (and the instance) usable.
"""

from __future__ import annotations

import math
import time
import zipfile
from pathlib import Path

import pytest
from raw_host import CATEGORY, DISCARD, ERROR, FATAL, OK, RawFmu, Unzipped

from towfmu.fmu.build import WRAPPER_MEMBER
from towfmu.fmu.catalog import FMUS, fmu_path

NAN, INF = math.nan, math.inf
# Per FMU: an input, a fixed parameter, an output, and a parameter value outside its domain.
ROLES = {
    "LeadingHull": dict(input="tension", param="Yv", output="y", domain=("max_substep", 0.0, "positive")),
    "TrailingHull": dict(input="gamma", param="Nr", output="psi", domain=("max_substep", -1.0, "positive")),
    "MiddleHull": dict(input="gamma_astern", param="Yv", output="r", domain=("max_substep", 0.0, "positive")),
    "Towline": dict(input="y1", param="length", output="gamma", domain=("length", 0.0, "positive")),
    "Controller": dict(input="psi1", param="k_psi", output="delta", domain=("rudder_limit", -0.1, "negative")),
}

# (case, phase the instance is brought to, action, expected status, words the message must hold)
CASES = [
    ("doStep before initialisation", "instantiated", lambda f, r: f.step(0.0, 0.01), ERROR, ["instantiated"]),
    ("doStep in initialisation mode", "init", lambda f, r: f.step(0.0, 0.01), ERROR, ["initialization mode"]),
    ("exit initialisation without enter", "instantiated", lambda f, r: f.exit(), ERROR, ["instantiated"]),
    ("enter initialisation twice", "init", lambda f, r: f.enter(), ERROR, ["initialization mode"]),
    ("terminate before initialisation", "instantiated", lambda f, r: f.terminate(), ERROR, ["instantiated"]),
    ("doStep after terminate", "terminated", lambda f, r: f.step(0.01, 0.01), ERROR, ["terminated"]),
    ("setReal after terminate", "terminated", lambda f, r: f.set_real([r["input"]], [0.1]), ERROR, ["terminated"]),
    ("setupExperiment in step mode", "step", lambda f, r: f.setup(), ERROR, ["step mode"]),
    ("negative step", "step", lambda f, r: f.step(0.0, -0.01), ERROR, ["-0.01", "positive"]),
    ("zero step", "step", lambda f, r: f.step(0.0, 0.0), ERROR, ["= 0", "positive"]),
    ("NaN step", "step", lambda f, r: f.step(0.0, NAN), ERROR, ["nan"]),
    ("infinite step", "step", lambda f, r: f.step(0.0, INF), ERROR, ["inf"]),
    ("NaN time", "step", lambda f, r: f.step(NAN, 0.01), ERROR, ["nan", "currentCommunicationPoint"]),
    ("NaN start time", "instantiated", lambda f, r: f.setup(NAN), ERROR, ["startTime", "nan"]),
    ("NaN input", "step", lambda f, r: f.set_real([r["input"]], [NAN]), ERROR, ["{input}", "nan", "not finite"]),
    ("infinite input", "step", lambda f, r: f.set_real([r["input"]], [-INF]), ERROR, ["{input}", "-inf"]),
    ("NaN parameter", "instantiated", lambda f, r: f.set_real([r["param"]], [NAN]), ERROR, ["{param}", "nan"]),
    ("infinite parameter", "init", lambda f, r: f.set_real([r["param"]], [INF]), ERROR, ["{param}", "inf"]),
    (
        "parameter outside its domain",
        "instantiated",
        lambda f, r: f.set_real([r["domain"][0]], [r["domain"][1]]),
        ERROR,
        ["{domain0}", "{domain2}"],
    ),
    (
        "fixed parameter after initialisation",
        "step",
        lambda f, r: f.set_real([r["param"]], [0.5]),
        ERROR,
        ["{param}", "fixed parameter", "step mode"],
    ),  # fmt: skip
    ("setReal on an output", "step", lambda f, r: f.set_real([r["output"]], [0.5]), ERROR, ["{output}", "output"]),
    ("setReal unknown value reference", "step", lambda f, r: f.set_real([9999], [0.5]), ERROR, ["9999"]),
    ("getReal unknown value reference", "step", lambda f, r: f.get_real([r["output"], 9999])[0], ERROR, ["9999"]),
    ("getBoolean on a Real", "step", lambda f, r: f.get_boolean([r["output"]])[0], ERROR, ["{output}", "Real"]),
    ("setBoolean", "step", lambda f, r: f.set_boolean([r["output"]], [1]), ERROR, ["{output}"]),
    ("getInteger (there are none)", "step", lambda f, r: f.get_integer([0])[0], ERROR, ["Integer"]),
    ("a bad state to deserialize", "step", lambda f, r: f.deserialize(b"not a state")[0], ERROR, ["not a state"]),
]


def _wrapper(path: Path) -> str:
    with zipfile.ZipFile(path) as z:
        return z.read(WRAPPER_MEMBER).decode()


@pytest.fixture(scope="module")
def unzipped(fmu_dir):
    out = {name: Unzipped(fmu_path(name, fmu_dir)) for name in FMUS}
    if not all(_wrapper(u.path).startswith("towfmu native") for u in out.values()):
        pytest.skip("the FMUs were built with pythonfmu's own wrapper (no C++ compiler): no fmi2Error possible")
    return out


def _bring_to(f: RawFmu, phase: str) -> None:
    assert f.reset() == OK
    if phase == "instantiated":
        return
    assert f.setup() == OK and f.enter() == OK
    if phase == "init":
        return
    assert f.exit() == OK
    if phase == "terminated":
        assert f.step(0.0, 0.01) == OK and f.terminate() == OK


def _still_works(f: RawFmu) -> None:
    assert f.reset() == OK
    assert f.initialize() == OK, f.messages[-3:]
    assert f.step(0.0, 0.01) == OK, f.messages[-3:]
    status, values = f.get_real([0])
    assert status == OK and all(math.isfinite(v) for v in values)


@pytest.mark.parametrize("fmu", list(FMUS))
def test_hostile_host_table(unzipped, fmu):
    """Every case of CASES on one instance: status, one message of the status' category naming
    the variable and value, and the instance resets and runs after each."""
    roles = ROLES[fmu]
    words = {**roles, "domain0": roles["domain"][0], "domain2": roles["domain"][2]}
    f = RawFmu(unzipped[fmu])
    failures = []
    try:
        for case, phase, action, expected, must in CASES:
            _bring_to(f, phase)
            before = len(f.messages)
            status = action(f, roles)
            new = f.messages[before:]
            texts = " | ".join(m[2] for m in new)
            wanted = [w.format(**words) for w in must]
            if status != expected:
                failures.append(f"{case}: status {status}, expected {expected} ({texts})")
            elif not new or new[-1][0] != expected or new[-1][1] != CATEGORY[expected]:
                failures.append(f"{case}: log {new[-1:]} does not carry status {expected} / {CATEGORY[expected]}")
            elif not all(w in new[-1][2] for w in wanted):
                failures.append(f"{case}: message {new[-1][2]!r} lacks one of {wanted}")
            _still_works(f)
    finally:
        f.free()
    assert not failures, "\n".join(failures)


@pytest.mark.parametrize("fmu", ["LeadingHull", "TrailingHull"])
def test_huge_step_is_discarded_at_once(unzipped, fmu):
    """A step of 1e6 would need 1e8 substeps: fmi2Discard well under a second, state unchanged."""
    f = RawFmu(unzipped[fmu])
    try:
        assert f.initialize() == OK
        before = f.get_real(["v", "r", "psi", "y"])[1]
        t0 = time.perf_counter()
        status = f.step(0.0, 1e6)
        elapsed = time.perf_counter() - t0
        assert status == DISCARD and elapsed < 0.2
        assert f.last[:2] == (DISCARD, CATEGORY[DISCARD]) and "substeps" in f.last[2]
        assert f.get_real(["v", "r", "psi", "y"]) == (OK, before)
        assert f.step(0.0, 0.01) == ERROR  # FMI 2.0: after a failed step, only a state restore goes on
        _still_works(f)
        # the longest step still taken: MAX_SUBSTEPS substeps of max_substep
        assert f.reset() == OK and f.initialize() == OK
        t0 = time.perf_counter()
        assert f.step(0.0, 200.0) == OK
        assert time.perf_counter() - t0 < 1.0
    finally:
        f.free()


def test_state_round_trip_and_restore_after_error(unzipped):
    """fmi2GetFMUstate / serialize / deserialize / fmi2SetFMUstate bring a failed instance back."""
    f = RawFmu(unzipped["LeadingHull"])
    try:
        assert f.initialize() == OK
        assert f.set_real(["tension", "gamma"], [0.005, 0.1]) == OK
        for k in range(10):
            assert f.step(0.01 * k, 0.01) == OK
        status, state = f.get_state()
        assert status == OK
        status, data = f.serialize(state)
        assert status == OK and data
        saved = f.get_real(["v", "r", "psi", "y"])[1]
        assert f.set_real(["tension"], [NAN]) == ERROR  # now in the error state
        assert f.step(0.1, 0.01) == ERROR and "error state" in f.last[2]
        status, copy = f.deserialize(data)
        assert status == OK
        assert f.set_state(copy) == OK
        assert f.get_real(["v", "r", "psi", "y"]) == (OK, saved)
        assert f.step(0.1, 0.01) == OK
        assert f.free_state(state) == OK and f.free_state(copy) == OK
    finally:
        f.free()


def test_outputs_follow_parameters_in_initialisation(unzipped):
    """Refusals did not break FMI's initialisation: y_start set in initialisation mode is read back."""
    f = RawFmu(unzipped["TrailingHull"])
    try:
        assert f.setup() == OK and f.enter() == OK
        assert f.set_real(["y_start"], [0.25]) == OK
        assert f.get_real(["y"]) == (OK, [0.25])
        assert f.exit() == OK and f.get_real(["y"]) == (OK, [0.25])
    finally:
        f.free()


# ------------------------------------------------------------------------------ injected faults
@pytest.fixture(scope="module")
def faulty(tmp_path_factory, unzipped):
    from towfmu.fmu.faults import build_faulty_fmu

    root = tmp_path_factory.mktemp("faulty")
    built = {}
    for name in FMUS:
        built[(name, "raise")] = Unzipped(build_faulty_fmu(name, "raise", root / f"{name}_raise"))
    for name in ("LeadingHull", "Towline"):
        for kind in ("fatal", "nan"):
            built[(name, kind)] = Unzipped(build_faulty_fmu(name, kind, root / f"{name}_{kind}"))
    return built


def _run_to_fault(f: RawFmu, h: float = 0.5):
    """Steps from 0 until one does not return OK (the fault is at t >= 5); (t, status)."""
    assert f.initialize() == OK
    t = 0.0
    while t < 10.0:
        status = f.step(t, h)
        if status != OK:
            return t, status
        t += h
    return t, OK


@pytest.mark.parametrize("fmu", list(FMUS))
def test_exception_in_each_fmu_is_an_error(faulty, fmu):
    f = RawFmu(faulty[(fmu, "raise")])
    try:
        t, status = _run_to_fault(f)
        assert (t, status) == (5.0, ERROR)
        assert f.last[:2] == (ERROR, CATEGORY[ERROR])
        assert "RuntimeError" in f.last[2] and "injected fault" in f.last[2] and "t = 5" in f.last[2]
        assert f.step(t, 0.5) == ERROR  # the error state holds
        assert f.get_real([0])[0] == OK  # inspection is still allowed
        assert f.terminate() == ERROR
        assert f.reset() == OK and _run_to_fault(f) == (5.0, ERROR)  # reset: a new run, same fault
    finally:
        f.free()


@pytest.mark.parametrize("fmu", ["LeadingHull", "Towline"])
def test_unguarded_exception_is_fatal_and_safe(faulty, fmu):
    """An exception out of the slave's own do_step: fmi2Fatal; later calls refused (no crash); freed."""
    f = RawFmu(faulty[(fmu, "fatal")])
    try:
        assert _run_to_fault(f) == (5.0, FATAL)
        assert f.last[0] == FATAL and "escaped" in f.last[2]
        assert f.get_real([0])[0] == ERROR and f.terminate() == ERROR and f.step(5.0, 0.5) == ERROR
    finally:
        f.free()


@pytest.mark.parametrize("fmu", ["LeadingHull", "Towline"])
def test_nan_output_fault(faulty, fmu):
    f = RawFmu(faulty[(fmu, "nan")])
    output = ROLES[fmu]["output"]
    try:
        assert f.initialize() == OK
        t = 0.0
        while t < 5.0:
            assert f.step(t, 0.5) == OK
            t += 0.5
        status, values = f.get_real([output])
        assert status == OK and math.isnan(values[0])
    finally:
        f.free()


def test_keyboard_interrupt_inside_the_fmu_is_an_error():
    """FmiCore alone (no FMU): a KeyboardInterrupt raised by the model becomes fmi2Error."""
    from towfmu.physics.components import Controller
    from towfmu.physics.fmi_variables import ERROR as CORE_ERROR
    from towfmu.physics.fmi_variables import FmiCore

    class Slave:
        log_queue: list = []

    def interrupted(h):
        raise KeyboardInterrupt

    slave = Slave()
    core = FmiCore(slave, Controller(), step=interrupted, statuses=True)
    assert core.enter_initialization_mode() == OK and core.exit_initialization_mode() == OK
    import signal

    old = signal.signal(signal.SIGINT, lambda *a: None)  # the interrupt is handed back to the host
    try:
        assert core.do_step(0.0, 0.01) == CORE_ERROR
    finally:
        signal.signal(signal.SIGINT, old)
    last = slave.log_queue[-1]
    assert last.category == "logStatusError" and "KeyboardInterrupt" in last.msg

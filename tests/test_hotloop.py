"""The compiled hot loop (towfmu.master.hotloop) against the pure-Python loop: bit for bit."""

from __future__ import annotations

import copy
import dataclasses
import os
import signal

import numpy as np
import pytest

import towfmu.interrupts as interrupts
from towfmu.master import Execution, hotloop
from towfmu.master.algorithms import GaussSeidel, Jacobi, PredictorCorrector, SecondOrder
from towfmu.master.observers import Observer
from towfmu.scenario import GAIN_NAMES, load_scenario, parse_scenario
from towfmu.system import towing_pair

pytestmark = pytest.mark.skipif(hotloop.library() is None, reason=f"no compiled loop: {hotloop.unavailable_reason()}")

ALGORITHMS = {
    "gauss-seidel": GaussSeidel,
    "jacobi": lambda: Jacobi(initial_propagation=True),
    "jacobi-ecos": lambda: Jacobi(initial_propagation=False),
    "second-order": SecondOrder,
    "predictor-corrector": PredictorCorrector,
    "predictor-corrector-x2": lambda: PredictorCorrector(corrections=2),
}


class EveryStep(Observer):
    """Records k at every call: the compiled loop must call an interval-1 observer at every step."""

    def __init__(self, interval=1):
        self.interval = interval
        self.calls = []

    def stepped(self, k, t, sample_fn):
        if k % self.interval == 0:
            self.calls.append((k, t, tuple(sample_fn())))


def both(system, fmu_dir, stop, h, algorithm, every=1, observers=()):
    out = {}
    with Execution(system, fmu_dir) as ex:
        for compiled in (False, True):
            obs = [EveryStep(o) for o in observers]
            ex.initialize()
            r = ex.run(stop, h, ALGORITHMS[algorithm](), every, observers=obs, compiled=compiled)
            assert r.extras["loop"] == ("compiled" if compiled else "python")
            out[compiled] = (r, [o.calls for o in obs])
    return out


def assert_same(a, b):
    assert (a.completed, a.message, a.n_steps, a.stop_time_reached) == (
        b.completed,
        b.message,
        b.n_steps,
        b.stop_time_reached,
    )
    np.testing.assert_array_equal(a.time, b.time)
    assert a.signals.keys() == b.signals.keys()
    for name in a.signals:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


@pytest.fixture(scope="module")
def scenarios(scenarios_dir):
    return lambda name: load_scenario(scenarios_dir / f"{name}.json")


@pytest.mark.parametrize("algorithm", list(ALGORITHMS))
def test_bit_for_bit_on_the_unstable_case(fmu_dir, scenarios, algorithm):
    out = both(towing_pair(scenarios("unstable")), fmu_dir, 20.0, 0.02, algorithm, every=5, observers=(1, 3, 7))
    assert_same(out[True][0], out[False][0])
    assert out[True][1] == out[False][1]  # observers saw the same steps, times and values
    assert len(out[True][1][0]) == 1000


def wrong_sign(sc):
    data = copy.deepcopy(sc.source)
    data["name"] = "wrong_sign"
    gains = [-g for g in sc.controller.resolved_gains(sc.leading)]
    data["controller"] = {"gains": dict(zip(GAIN_NAMES, gains, strict=True)), "rudder_limit": 0.4}
    return parse_scenario(data)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi", "second-order", "predictor-corrector"])
def test_same_early_stop(fmu_dir, scenarios, algorithm):
    """A guard stop (the towline past 90 degrees) or a refused step (Jacobi: the towline FMU
    refuses the step after): the same message, step, time and data in both loops."""
    out = both(towing_pair(wrong_sign(scenarios("stable"))), fmu_dir, 20.0, 0.01, algorithm, every=10, observers=(4,))
    r = out[True][0]
    assert not r.completed
    assert_same(r, out[False][0])
    assert out[True][1] == out[False][1]


@pytest.mark.parametrize("algorithm", ["second-order", "predictor-corrector"])
def test_a_refused_step_frees_the_states_and_the_run_goes_on(fmu_dir, scenarios, algorithm):
    """Past 90 degrees with the guard lifted: an FMU refuses a step (for the predictor-corrector
    inside the rollback, with FMU states held); the compiled loop reports it like the Python loop
    and the execution stays usable."""
    system = dataclasses.replace(towing_pair(wrong_sign(scenarios("stable"))), guards=())
    out = both(system, fmu_dir, 20.0, 0.01, algorithm, every=10)
    r = out[True][0]
    assert not r.completed and r.failure is not None and "fmi2DoStep" in r.message, r.message
    assert (r.failure.instance, r.failure.function, r.failure.status) == (
        out[False][0].failure.instance,
        out[False][0].failure.function,
        out[False][0].failure.status,
    )
    assert_same(r, out[False][0])


def test_a_signal_stops_both_loops_at_the_same_step(fmu_dir, scenarios):
    """SIGINT during a run (deferred by towfmu.interrupts): both loops stop before the next step."""

    class SignalAt(Observer):
        def __init__(self, k):
            self.k = k

        def stepped(self, k, t, sample_fn):
            if k == self.k:
                os.kill(os.getpid(), signal.SIGINT)

    res = {}
    with Execution(towing_pair(scenarios("unstable")), fmu_dir) as ex:
        for compiled in (False, True):
            with interrupts.deferred_signals():
                ex.initialize()
                res[compiled] = ex.run(10.0, 0.01, "gauss-seidel", 10, observers=[SignalAt(37)], compiled=compiled)
    assert res[True].n_steps == 37 and not res[True].completed and "interrupted" in res[True].message
    assert res[True].interrupted == signal.SIGINT
    assert_same(res[True], res[False])


def test_the_compiled_loop_reads_the_flag_before_every_macro_step(fmu_dir, scenarios):
    """The flag set inside a chunk (here by an observer at step 30 of a 10-step chunk grid, as the
    signal handler does inside an FMU call): the C loop stops before step 31."""

    class FlagAt(Observer):
        interval = 10

        def stepped(self, k, t, sample_fn):
            if k == 30:
                interrupts.FLAG.value = int(signal.SIGINT)

    try:
        with Execution(towing_pair(scenarios("unstable")), fmu_dir) as ex:
            ex.initialize()
            r = ex.run(10.0, 0.01, "gauss-seidel", 7, observers=[FlagAt()], compiled=True)
    finally:
        interrupts.FLAG.value = 0
    assert r.n_steps == 30 and not r.completed and r.stop_time_reached == pytest.approx(0.3)

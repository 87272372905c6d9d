"""One long run to its limit cycle: co-simulated (or on the reference ODE), extended while the
envelope changes, the cycle checked for stability."""

from __future__ import annotations

import math
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional, Union

import numpy as np
from numpy.typing import NDArray

import towfmu.interrupts as interrupts
from towfmu.errors import Interrupted, ScenarioError, SimulationError
from towfmu.master.execution import SimulationResult
from towfmu.nonlinear.motion import (
    DEFAULT_MIN_WINDOW,
    DEFAULT_TOLERANCE,
    DEFAULT_WINDOW,
    PERTURBATION,
    MotionVerdict,
    classify_motion,
    envelope,
)
from towfmu.nonlinear.normal_form import HopfPoint, LinearPrediction, linear_prediction, nearest_hopf
from towfmu.physics.units import NONDIMENSIONAL_UNITS, Units
from towfmu.presentation.result_view import ResultView
from towfmu.scenario import Scenario

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: The perturbations' gap must shrink below this factor (stable) or grow above its inverse (unstable).
CHECK_RATIO = 0.9

#: Default communication step of :func:`limit_cycle` [time units]. Against the monolithic reference
#: the second-order master's coupling error (second order in the step) is, on the stable cycle at
#: l = 4, xp1 = 0, xp2 = 0.25, TC = 3.7: 0.1% in amplitude and 0.006% in period at 0.04 (0.03% and
#: 0.001% at 0.02; the predictor-corrector: 0.37% and 0.03% at 0.04); on the saturated cycle at
#: T = 0.02, TC = 8: 0.25% and 0.02% (tests/test_nonlinear.py checks 1% and 0.5%).
DEFAULT_STEP = 0.04

# --------------------------------------------------------------------------- one long run


@dataclass(eq=False, repr=False)
class LimitCycleResult(ResultView):
    """:func:`limit_cycle`'s answer: ``verdict`` the motion; ``linear`` the linear prediction at the
    scenario; ``hopf`` the nearest Hopf point in TC (None for given gains or none found) and
    ``normal_form`` its cycle at this TC (amplitudes, period) where it has one; ``segments`` the
    stop times of the successive runs [time units] (the adaptive extension); ``wall_time`` [s];
    ``engine`` "cosim" or "reference"; ``step_size`` [time units]; ``result`` the whole run.

    Examples
    --------
    >>> lc = towfmu.limit_cycle("stable", engine="reference", max_time=150, hopf=False)
    >>> lc.verdict.verdict, lc.to_json_dict()["engine"]
    ('decays', 'reference')
    """

    scenario: str
    tc: Optional[float]
    initial: dict[str, float]
    verdict: MotionVerdict
    linear: LinearPrediction
    hopf: Optional[HopfPoint]
    normal_form: Optional[tuple[dict[str, float], float]]
    segments: list[float]
    wall_time: float
    engine: str
    step_size: float
    result: Optional[SimulationResult] = field(default=None, repr=False)
    #: The scenario's units (``to_json_dict``, ``units``); set by :func:`towfmu.limit_cycle`.
    user_units: Units = NONDIMENSIONAL_UNITS

    def _unit_kinds(self) -> dict[str, str]:
        return {"tc": "time", "step_size": "time", "period": "time", "degree_of_stability": "rate",
                "wall_time": "literal:s"}  # fmt: skip

    def _summary(self) -> dict[str, Any]:
        u = self.user_units
        v = self.verdict
        out: dict[str, Any] = {"scenario": self.scenario, "verdict": v.verdict,
                               "degree_of_stability": self.linear.degree * u.factor("rate")}  # fmt: skip
        if self.tc is not None:
            out["tc"] = self.tc * u.factor("time")
        period = getattr(v, "period", None)
        if period is not None:
            out["period"] = period * u.factor("time")
        out["engine"] = self.engine
        out["segments"] = len(self.segments)
        out["wall_time"] = self.wall_time
        return out

    def to_json_dict(self) -> dict[str, Any]:
        """``motion.json`` of ``towfmu limit-cycle`` (:func:`towfmu.presentation.nonlinear.limit_cycle_json`)."""
        from towfmu.presentation.nonlinear import limit_cycle_json

        return limit_cycle_json(self, self.user_units)

    def plot(self) -> Figure:
        """The whole run's time series (:meth:`SimulationResult.plot`); needs ``keep_result``."""
        if self.result is None:
            raise ValueError("the result was not kept (limit_cycle(..., keep_result=True))")
        return self.result.plot()

    def describe(self, units: Units = NONDIMENSIONAL_UNITS) -> str:
        """The report of ``towfmu limit-cycle SCENARIO`` (:func:`towfmu.presentation.nonlinear.limit_cycle_text`)."""
        from towfmu.nonlinear.motion import PERTURBATION
        from towfmu.presentation.nonlinear import limit_cycle_text

        return limit_cycle_text(self, units, PERTURBATION)


def _run_cosim(scenario: Scenario, h: float, master: str, fmu_dir: Optional[Path]) -> Any:
    """A generator of the co-simulation extended to successive stop times (send the stop time,
    receive the concatenated result)."""
    from towfmu.master.execution import Execution
    from towfmu.system import towing_chain, towing_pair

    system = towing_pair(scenario) if scenario.n_ships == 2 else towing_chain(scenario)
    with Execution(system, fmu_dir) as ex:
        ex.initialize()
        parts: list[SimulationResult] = []
        stop = yield None
        while True:
            n = int(round(stop / h))
            r = ex.run(n * h, h, master, 1)
            if r.interrupted is not None:  # a signal: the run stopped at a macro step, not the motion
                raise Interrupted(r.interrupted, r.stop_time_reached, f"limit-cycle run of {scenario.name}")
            parts.append(r)
            stop = yield _concat(parts)


def _concat(parts: Sequence[SimulationResult]) -> SimulationResult:
    if len(parts) == 1:
        return parts[0]
    last = parts[-1]
    time = np.concatenate([parts[0].time] + [p.time[1:] for p in parts[1:]])
    sig = {k: np.concatenate([parts[0].signals[k]] + [p.signals[k][1:] for p in parts[1:]]) for k in last.signals}
    return SimulationResult(
        time=time, signals=sig, completed=last.completed, message=last.message,
        stop_time_reached=last.stop_time_reached, wall_time=sum(p.wall_time for p in parts),
        algorithm=last.algorithm, step_size=last.step_size, n_steps=sum(p.n_steps for p in parts),
    )  # fmt: skip


def _run_reference(scenario: Scenario, stop: float, h: float) -> SimulationResult:
    from towfmu.engines.reference import solve_reference

    n = int(round(stop / h))
    interrupts.check(f"reference run of {scenario.name}")
    res = solve_reference(scenario, t_eval=np.linspace(0.0, n * h, n + 1), rtol=1e-10, atol=1e-12)
    res.step_size = h
    return res


def _run_once(scenario: Scenario, stop: float, engine: str, h: float, master: str, fmu_dir: Optional[Path]
              ) -> SimulationResult:  # fmt: skip
    if engine == "reference":
        return _run_reference(scenario, stop, h)
    gen = _run_cosim(scenario, h, master, fmu_dir)
    next(gen)
    try:
        return gen.send(stop)
    finally:
        gen.close()


def _check_cycle(scenario: Scenario, res: SimulationResult, v: MotionVerdict, engine: str, h: float, master: str,
                 fmu_dir: Optional[Path], window_periods: int) -> MotionVerdict:  # fmt: skip
    """Is the cycle ``v`` found at the end of ``res`` stable? Three runs from its final state: as it
    is, and scaled by 1 + PERTURBATION and 1 - PERTURBATION; the gap between each perturbed envelope
    and the unperturbed one must shrink (stable) or grows (unstable: the motion lingers on a saddle
    cycle, e.g. below a subcritical Hopf point)."""
    final = {k: float(res.signals[k][-1]) for k in scenario.state_names}
    period = v.period or 1.0
    duration = max(20.0 * period, window_periods * period, DEFAULT_MIN_WINDOW, 0.5 * float(res.time[-1]))
    envs: dict[float, NDArray] = {}
    diverged: list[float] = []
    for sign in (0.0, 1.0, -1.0):
        try:
            sc = scenario.with_changes(initial={k: x * (1.0 + sign * PERTURBATION) for k, x in final.items()})
        except ScenarioError:  # the towline would start past 90 degrees
            diverged.append(sign)
            continue
        r = _run_once(sc, duration, engine, h, master, fmu_dir)
        if not r.completed:
            diverged.append(sign)
            continue
        envs[sign] = envelope(r.time, r.signals[v.signal])[1]
    if 0.0 in diverged:
        return replace(v, verdict="undecided", settled=False, stability="unstable", perturbation_ratio=math.inf,
                       check_time=duration, evidence=f"{v.evidence}; but the motion leaves it (the towline passes "
                       "90 degrees in the continued run): an unstable cycle")  # fmt: skip
    ratios = []
    for sign in (1.0, -1.0):
        if sign not in envs:
            continue
        n = min(envs[sign].size, envs[0.0].size)
        if n < 8:
            continue
        gap = envs[sign][:n] - envs[0.0][:n]
        g0, g1 = abs(float(np.mean(gap[:2]))), abs(float(np.mean(gap[n - 2 : n])))
        ratios.append(g1 / g0 if g0 > 0.0 else math.nan)
    finite = [x for x in ratios if math.isfinite(x)]
    ratio = max(finite) if finite else math.nan
    note = ""
    if diverged:
        gmax = math.degrees(v.max_gamma) if v.max_gamma is not None else math.nan
        note = (f"; a perturbation of {PERTURBATION:g} outward makes the towline pass 90 degrees: the cycle "
                f"grazes the towline limit (largest towline angle {gmax:.1f} deg)")  # fmt: skip
    if finite and ratio > 1.0 / CHECK_RATIO:
        return replace(v, verdict="undecided", settled=False, stability="unstable", perturbation_ratio=ratio,
                       check_time=duration, evidence=f"{v.evidence}; but perturbations of it grow: the motion "
                       f"lingers on an unstable cycle (a saddle) and will leave it{note}")  # fmt: skip
    if finite and ratio < CHECK_RATIO:
        return replace(v, stability="stable", perturbation_ratio=ratio, check_time=duration,
                       evidence=f"{v.evidence}; perturbations die out{note}")  # fmt: skip
    return replace(v, settled=False, stability="inconclusive", perturbation_ratio=ratio, check_time=duration,
                   evidence=f"{v.evidence}; stability not confirmed: perturbations neither grow nor shrink "
                   f"measurably in the check{note}")  # fmt: skip


def limit_cycle(
    scenario: Scenario,
    *,
    step_size: float = DEFAULT_STEP,
    master: str = "second-order",
    initial_time: Optional[float] = None,
    max_time: float = 2000.0,
    growth: float = 1.6,
    signal: str = "y2",
    tolerance: float = DEFAULT_TOLERANCE,
    window_periods: int = DEFAULT_WINDOW,
    engine: str = "cosim",
    fmu_dir: Optional[Union[str, Path]] = None,
    hopf: Union[bool, HopfPoint, None] = True,
    keep_result: bool = True,
) -> LimitCycleResult:
    """Run the scenario from its initial state long enough to classify its motion.

    The first run lasts ``initial_time`` (default: max(200, 25 linear periods), at most
    ``max_time``) [time units]; while the verdict is "grows" or "undecided" (or a decay only by its
    trend) the run is extended by the factor ``growth``, up to ``max_time``. A cycle is checked for
    stability (runs from its final state and from it scaled by 1 +- :data:`PERTURBATION`, for
    max(20 periods, half the run): the gaps must shrink by :data:`CHECK_RATIO`); an unstable one
    (lingering on a saddle cycle) becomes "undecided", an unconfirmed one is extended. engine "cosim": the
    FMUs with ``master`` at ``step_size`` [time units], every step recorded; "reference": the
    monolithic :func:`towfmu.reference.solve_reference` (rtol 1e-10), much faster, the same
    equations. ``hopf``: True to find the nearest Hopf point in TC and its normal form (needs a
    time constant), False/None for none, or a :class:`HopfPoint` already found.
    """
    if engine not in ("cosim", "reference"):
        raise ScenarioError("engine", f"must be 'cosim' or 'reference', not {engine!r}")
    if not (step_size > 0.0 and math.isfinite(step_size)):
        raise ScenarioError("step_size", f"must be > 0, got {step_size:g}")
    if not (max_time > 0.0 and math.isfinite(max_time)):
        raise ScenarioError("stop_time", f"must be > 0, got {max_time:g}")
    if growth <= 1.0:
        raise ScenarioError("growth", f"must be > 1, got {growth:g}")
    wall0 = _time.perf_counter()
    lin = linear_prediction(scenario)
    if initial_time is None:
        initial_time = max(200.0, 25.0 * lin.period) if lin.period else 200.0
    stop = min(max_time, initial_time)
    segments: list[float] = []
    limit = scenario.controller.rudder_limit

    def classify(res: SimulationResult) -> MotionVerdict:
        return classify_motion(res, signal, tolerance, window_periods, rudder_limit=limit, linear_rate=lin.degree)

    fdir = None if fmu_dir is None else Path(fmu_dir)
    gen = None
    if engine == "cosim":
        gen = _run_cosim(scenario, step_size, master, fdir)
        next(gen)
    try:
        while True:
            res = gen.send(stop) if gen is not None else _run_reference(scenario, stop, step_size)
            segments.append(float(res.stop_time_reached))
            v = classify(res)
            if v.verdict == "limit cycle" and res.completed:
                v = _check_cycle(scenario, res, v, engine, step_size, master, fdir, window_periods)
            if (v.settled and v.verdict != "grows") or not res.completed or stop >= max_time:
                break
            stop = min(max_time, stop * growth)
    finally:
        if gen is not None:
            gen.close()
    if res.time.size and not res.completed and "towline" not in (res.message or ""):
        raise SimulationError(f"{scenario.name}: {res.message}")
    hp: Optional[HopfPoint] = None
    if isinstance(hopf, HopfPoint):
        hp = hopf
    elif hopf:
        hp = nearest_hopf(scenario)
    nf = hp.cycle(lin.eigenvalue) if hp is not None else None
    return LimitCycleResult(
        scenario=scenario.name, tc=scenario.controller.time_constant,
        initial={k: v for k, v in scenario.initial.items() if v != 0.0}, verdict=v, linear=lin, hopf=hp,
        normal_form=nf, segments=segments, wall_time=_time.perf_counter() - wall0, engine=engine,
        step_size=step_size, result=res if keep_result else None,
    )  # fmt: skip

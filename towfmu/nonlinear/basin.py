"""The basin edge: the largest initial offset that returns to straight-line towing, by bisection."""

from __future__ import annotations

import time as _time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

from towfmu.master.execution import SimulationResult
from towfmu.nonlinear.cycle import limit_cycle
from towfmu.nonlinear.motion import CYCLE_SIGNALS, MotionVerdict, envelope
from towfmu.nonlinear.normal_form import linear_prediction, with_time_constant
from towfmu.physics.units import NONDIMENSIONAL_UNITS, Units
from towfmu.scenario import Scenario

# --------------------------------------------------------------------------- the basin edge


@dataclass
class BasinEdge:
    """:func:`basin_edge`'s answer at one TC: the initial offset ``state`` (y1) between ``inside``
    (the largest start whose motion returns to straight-line towing, or stays) and ``outside`` (the
    smallest that diverges or grows) [ship lengths]; ``found`` False if even ``outside`` (the upper
    end searched) stays inside. Near the edge the motion shadows the unstable cycle for a long
    time: ``cycle_amplitude`` (of ``signal``) and ``cycle_period`` are the envelope where it changes
    least along the two last runs (their mean; None unless it stays within 10% of it for
    :data:`MIN_LINGER_PERIODS` periods or more), ``cycle_amplitudes`` every signal's half swing over
    that period, ``linger`` how long it stays within 10% [time units]; ``runs`` the (start,
    verdict, stop time) of the bisection."""

    tc: Optional[float]
    state: str
    inside: float
    outside: float
    found: bool
    signal: str
    cycle_amplitude: Optional[float]
    cycle_period: Optional[float]
    linger: Optional[float]
    runs: list[tuple[float, str, float]]
    engine: str
    wall_time: float
    cycle_amplitudes: dict[str, float] = field(default_factory=dict)
    eigenvalue: complex = 0j

    def describe(self, units: Units = NONDIMENSIONAL_UNITS) -> str:
        """One line (:func:`towfmu.presentation.nonlinear.basin_edge_text`)."""
        from towfmu.presentation.nonlinear import basin_edge_text

        return basin_edge_text(self, units)


#: A basin edge reports the unstable cycle only if the motion lingers on it this many periods.
MIN_LINGER_PERIODS = 3.0


def _outside(v: MotionVerdict) -> bool:
    if v.verdict in ("diverges", "grows", "limit cycle"):
        return True
    if v.verdict == "undecided":
        return bool((v.late_rate or 0.0) > 0.0)
    return False


def _plateau(result: SimulationResult, signal: str) -> Optional[tuple[dict[str, float], float, float]]:
    """(amplitude of every signal, period, linger time) where the envelope of ``signal`` changes
    least per period."""
    tA, A, tP, P = envelope(result.time, result.signals[signal])
    if A.size < 8 or P.size < 4:
        return None
    per = float(np.median(P))
    k = max(2, int(round(2 * per / max(np.median(np.diff(tA)), 1e-12))))  # samples in about one period
    if A.size <= 2 * k:
        return None
    slope = np.abs(np.log(A[k:]) - np.log(A[:-k])) / (tA[k:] - tA[:-k])
    j = int(np.argmin(slope)) + k // 2
    a = float(A[j])
    near = np.abs(A / a - 1.0) <= 0.1
    # the contiguous stretch around j within 10% of a
    lo, hi = j, j
    while lo > 0 and near[lo - 1]:
        lo -= 1
    while hi < A.size - 1 and near[hi + 1]:
        hi += 1
    pj = float(P[np.argmin(np.abs(tP - tA[j]))])
    m = np.abs(result.time - tA[j]) <= 0.5 * pj
    amps = {n: 0.5 * float(np.ptp(np.asarray(result.signals[n])[m])) for n in CYCLE_SIGNALS if n in result.signals}
    amps[signal] = a
    return amps, pj, float(tA[hi] - tA[lo])


def basin_edge(
    scenario: Scenario,
    lo: float = 0.0,
    hi: Optional[float] = None,
    state: str = "y1",
    rel_tol: float = 2e-3,
    engine: str = "reference",
    max_time: float = 3000.0,
    signal: str = "y2",
    **options: Any,
) -> BasinEdge:
    """The largest initial offset of ``state`` (all other states zero) from which the pair returns
    to straight-line towing, by bisection to ``rel_tol`` between ``lo`` and ``hi`` (default
    0.95 l, short of a towline at 90 degrees) [ship lengths].

    Below a subcritical Hopf point this edge is the unstable cycle's stable manifold: it shrinks to
    zero at TC_crit. Each run is :func:`limit_cycle` with ``engine`` (default "reference", the
    monolithic solve: some 12 long runs) and ``max_time``; ``options`` go to it. A start counts as
    outside if it diverges, grows, settles on another cycle, or is undecided but growing at the end.
    """
    wall0 = _time.perf_counter()
    if hi is None:
        hi = 0.95 * scenario.towlines[0].length
    zero = {k: 0.0 for k in scenario.initial}
    runs: list[tuple[float, str, float]] = []
    last: dict[bool, SimulationResult] = {}

    def run(a: float) -> bool:
        r = limit_cycle(
            scenario.with_changes(initial={**zero, state: a}), engine=engine, max_time=max_time, hopf=False,
            signal=signal, **options,
        )  # fmt: skip
        out = _outside(r.verdict)
        runs.append((a, r.verdict.verdict, r.verdict.stop_time))
        if r.result is not None:
            last[out] = r.result
        return out

    if not run(hi):
        return BasinEdge(scenario.controller.time_constant, state, hi, hi, False, signal, None, None, None, runs,
                         engine, _time.perf_counter() - wall0)  # fmt: skip
    while hi - lo > rel_tol * hi:
        mid = 0.5 * (lo + hi)
        if run(mid):
            hi = mid
        else:
            lo = mid
    plats = [p for p in (_plateau(r, signal) for r in last.values()) if p is not None]
    amp = per = linger = None
    amps: dict[str, float] = {}
    plats = [p for p in plats if p[2] >= MIN_LINGER_PERIODS * p[1]]
    if plats:
        amps = {k: float(np.mean([p[0][k] for p in plats])) for k in plats[0][0]}
        amp = amps[signal]
        per = float(np.mean([p[1] for p in plats]))
        linger = float(max(p[2] for p in plats))
    return BasinEdge(scenario.controller.time_constant, state, lo, hi, True, signal, amp, per, linger, runs, engine,
                     _time.perf_counter() - wall0, amps)  # fmt: skip


def _edge_task(scenario: Scenario, tc: float, options: Mapping[str, Any]) -> BasinEdge:
    sc = with_time_constant(scenario, tc)
    e = basin_edge(sc, **options)
    e.eigenvalue = linear_prediction(sc).eigenvalue
    return e

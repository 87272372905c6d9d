"""The Hopf diagram: limit cycles across TC (small and large starts), basin edges, the normal form."""

from __future__ import annotations

import math
import time as _time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np
from numpy.typing import NDArray

from towfmu.errors import Interrupted, ScenarioError
from towfmu.nonlinear.basin import BasinEdge, _edge_task
from towfmu.nonlinear.cycle import DEFAULT_STEP, limit_cycle
from towfmu.nonlinear.motion import MotionVerdict
from towfmu.nonlinear.normal_form import HopfPoint, hopf_points, linear_prediction, with_time_constant
from towfmu.physics.units import NONDIMENSIONAL_UNITS, Units
from towfmu.scenario import Scenario

# --------------------------------------------------------------------------- across TC


@dataclass
class HopfRow:
    """One run of a Hopf diagram: ``tc``, ``start`` the initial offset y1(0) [ship lengths],
    ``degree`` / ``frequency`` the linear critical pair there, the verdict and its numbers."""

    tc: float
    start: float
    degree: float
    frequency: float
    verdict: MotionVerdict
    stop_time: float
    wall_time: float


@dataclass
class HopfDiagram:
    """:func:`hopf_diagram`'s result: the base scenario's name and T, l, xp1, xp2, the Hopf
    point(s) in TC, one :class:`HopfRow` per (TC, start), the starts, and timing."""

    name: str
    tension: float
    length: float
    xp1: float
    xp2: float
    rudder_limit: float
    hopf: list[HopfPoint]
    rows: list[HopfRow]
    starts: tuple[float, ...]
    signal: str
    engine: str
    step_size: float
    max_time: float
    elapsed: float
    executor: str
    curve_tc: NDArray = field(default_factory=lambda: np.zeros(0))
    curve_eigenvalue: NDArray = field(default_factory=lambda: np.zeros(0, dtype=complex))
    edges: list[BasinEdge] = field(default_factory=list)
    n_ships: int = 2  # a chain's: tension, length, xp1, xp2 are then its first line's

    @property
    def tc_crit(self) -> Optional[float]:
        """The Hopf point in the diagram's TC range (the nearest to it), or None."""
        if not self.hopf:
            return None
        tcs = [r.tc for r in self.rows] or [1.0]
        mid = 0.5 * (min(tcs) + max(tcs))
        return min(self.hopf, key=lambda p: abs(p.tc - mid)).tc

    def point(self) -> Optional[HopfPoint]:
        """The Hopf point of :attr:`tc_crit`."""
        c = self.tc_crit
        return next((p for p in self.hopf if p.tc == c), None)

    def summary(self, units: Units = NONDIMENSIONAL_UNITS) -> str:
        """What the diagram shows, in a few lines (:func:`towfmu.presentation.nonlinear.hopf_diagram_text`)."""
        from towfmu.presentation.nonlinear import hopf_diagram_text

        return hopf_diagram_text(self, units)


def _diagram_task(
    scenario: Scenario, tc: float, start: float, options: Mapping[str, Any], hopf: Optional[HopfPoint]
) -> HopfRow:
    sc = with_time_constant(scenario, tc).with_changes(initial={k: 0.0 for k in scenario.initial} | {"y1": start})
    r = limit_cycle(sc, hopf=hopf if hopf is not None else False, keep_result=False, **options)
    return HopfRow(tc, start, r.linear.degree, r.linear.frequency, r.verdict, r.verdict.stop_time, r.wall_time)


def hopf_diagram(
    base_scenario: Scenario,
    tc_values: Sequence[float],
    initial_amplitudes: Optional[Sequence[float]] = None,
    executor: Any = None,
    edges: Optional[Sequence[float]] = None,
    edge_options: Optional[Mapping[str, Any]] = None,
    **options: Any,
) -> HopfDiagram:
    """Cycle amplitude against TC at the base scenario's T, l, xp1, xp2 (every line's, a chain's)
    and rudder limit.

    For each TC in ``tc_values`` and each initial offset y1(0) in ``initial_amplitudes`` [ship
    lengths] (all other states zero, as the thesis' runs) :func:`limit_cycle` classifies the
    motion; ``options`` go to it (step_size, max_time, engine, tolerance, ...). Default starts:
    (0.01, 0.5 l), the thesis' offset and a large one. The Hopf point(s) in TC come from the closed
    form (:func:`hopf_points`). ``edges``: TC values at which to find the basin edge
    (:func:`basin_edge`, with ``edge_options``) too. ``executor``: a
    :class:`towfmu.studies.executors.Executor` (default: inline).
    """
    from towfmu.studies.executors import InlineExecutor

    tcs = [float(t) for t in tc_values]
    if not tcs:
        raise ScenarioError("tc", "no TC values")
    for t in tcs:
        if not (t > 0.0 and math.isfinite(t)):
            raise ScenarioError("tc", f"must be > 0, got {t:g}")
    if initial_amplitudes is None:
        initial_amplitudes = (0.01, 0.5 * base_scenario.towlines[0].length)
    starts = tuple(float(a) for a in initial_amplitudes)
    if not starts:
        raise ScenarioError("starts", "no initial offsets")
    t0 = _time.perf_counter()
    hopf = hopf_points(base_scenario, (min(0.05, 0.5 * min(tcs)), max(20.0, 2.0 * max(tcs))))
    tasks = []
    for tc in tcs:
        near = min(hopf, key=lambda p: abs(math.log(p.tc / tc))) if hopf else None
        for a in starts:
            tasks.append((base_scenario, tc, a, dict(options), near))
    ex = executor if executor is not None else InlineExecutor(progress=False)
    edge_tcs = [float(t) for t in (edges or ())]
    etasks = [(base_scenario, tc, dict(edge_options or {})) for tc in edge_tcs]
    interrupted: Optional[Interrupted] = None
    try:
        out = ex.map(_any_task, [(_diagram_task, t) for t in tasks] + [(_edge_task, t) for t in etasks],
                     desc="hopf diagram")  # fmt: skip
    except Interrupted as exc:  # keep the runs done (the others are left out of the tables)
        interrupted = exc
        out = list(exc.partial or [None] * (len(tasks) + len(etasks)))
    rows = [r for r in out[: len(tasks)] if r is not None]
    edge_list = [e for e in out[len(tasks) :] if e is not None]
    lo, hi = min(tcs), max(tcs)
    pad = 0.05 * (hi - lo if hi > lo else hi)
    curve = np.linspace(max(lo - pad, 1e-3), hi + pad, 121)
    eig = np.array([linear_prediction(with_time_constant(base_scenario, t)).eigenvalue for t in curve])
    tow = base_scenario.towlines[0]
    diagram = HopfDiagram(
        name=base_scenario.name, tension=tow.tension, length=tow.length, xp1=tow.attachment_leading,
        xp2=tow.attachment_trailing, rudder_limit=base_scenario.controller.rudder_limit, hopf=hopf, rows=rows,
        starts=starts, signal=options.get("signal", "y2"), engine=options.get("engine", "cosim"),
        step_size=options.get("step_size", DEFAULT_STEP), max_time=options.get("max_time", 2000.0),
        elapsed=_time.perf_counter() - t0, executor=ex.description, curve_tc=curve, curve_eigenvalue=eig,
        edges=edge_list, n_ships=base_scenario.n_ships,
    )  # fmt: skip
    if interrupted is not None:
        interrupted.partial = diagram
        raise interrupted
    return diagram


def _any_task(fn: Any, args: tuple) -> Any:
    return fn(*args)

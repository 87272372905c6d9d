"""From a scenario to a co-simulation result in one call."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable, Optional, Sequence

from towfmu.errors import ScenarioError
from towfmu.interrupts import DEFAULT_STEP_TIMEOUT
from towfmu.master import SimulationResult, simulate
from towfmu.master.observers import Observer
from towfmu.scenario import Scenario
from towfmu.system import SystemDescription, towing_chain


def simulate_scenario(
    scenario: Scenario,
    fmu_dir: Optional[Path] = None,
    algorithm: Optional[str] = None,
    progress: Optional[Callable[[float, float], None]] = None,
    step_size: Optional[float] = None,
    output_interval: Optional[float] = None,
    system: Optional[SystemDescription] = None,
    observers: Sequence[Observer] = (),
    max_rows: Optional[int] = None,
    step_timeout: Optional[float] = DEFAULT_STEP_TIMEOUT,
) -> SimulationResult:
    """Co-simulate a scenario with its master algorithm (or `algorithm`), its step (or
    `step_size`) and its output interval (or `output_interval`), which must be a whole
    number of steps. `system` (default towing_chain(scenario): the pair, or a chain) is what runs, e.g. the
    one read from an SSP package. `observers` see every output row as it is made (e.g.
    towfmu.output.stream.CsvStream); `max_rows` bounds the rows the result keeps in memory;
    `step_timeout` [s] the step watchdog (a longer macro step stops the run as an FMU failure)."""
    sim = scenario.simulation
    h = step_size or sim.step_size
    interval = output_interval or sim.output_interval
    every = int(round(interval / h))
    if every < 1 or not math.isclose(every * h, interval, rel_tol=1e-9):
        raise ScenarioError("simulation.output_interval", f"{interval:g} is not a whole number of steps {h:g}")
    return simulate(
        system or towing_chain(scenario),
        sim.stop_time,
        h,
        algorithm or sim.master,
        every,
        fmu_dir=fmu_dir,
        progress=progress,
        observers=observers,
        max_rows=max_rows,
        step_timeout=step_timeout,
    )

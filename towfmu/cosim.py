"""From a scenario to a co-simulation result in one call."""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Optional

from .master import SimulationResult, simulate
from .scenario import Scenario
from .system import towing_pair


def simulate_scenario(
    scenario: Scenario,
    fmu_dir: Optional[Path] = None,
    algorithm: Optional[str] = None,
    progress: Optional[Callable[[float, float], None]] = None,
    step_size: Optional[float] = None,
) -> SimulationResult:
    """Co-simulate a scenario with its master algorithm (or `algorithm`) and step
    (or `step_size`); outputs every scenario.simulation.output_interval."""
    sim = scenario.simulation
    h = step_size or sim.step_size
    every = max(1, int(round(sim.output_interval / h)))
    return simulate(
        towing_pair(scenario),
        sim.stop_time,
        h,
        algorithm or sim.master,
        every,
        fmu_dir=fmu_dir,
        progress=progress,
    )

"""A user's script, checked by ``mypy --strict`` in tests/test_typing.py (never run by pytest:
its name does not start with test_). Every name below must have a concrete type."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

import towfmu


def degree_after_tension(tension: float) -> float:
    lin: towfmu.LinearModel = towfmu.linearize("unstable", method="analytic", tension=tension)
    a: NDArray[np.float64] = lin.A
    assert a.shape == (8, 8)
    return lin.degree_of_stability


def final_offset() -> float:
    run = towfmu.simulate("unstable", stop_time=1)
    completed: bool = run.completed
    units: dict[str, str] = run.units
    assert completed and units["y1"] == "L"
    return float(run["y1"][-1])


def study() -> int:
    s: towfmu.SweepResult = towfmu.sweep("appendix_i")
    r: towfmu.RegionResult = towfmu.stability_region("appendix_l", workers=1)
    d: towfmu.DesignResult = towfmu.design_autopilot("unstable_tc12")
    u: towfmu.UncertaintyResult = towfmu.uncertainty("stable", spread=0.2, samples=100)
    h: towfmu.HopfPoints = towfmu.hopf_points("unstable")
    rep = towfmu.stability_report("unstable", margins=False)  # a pair's report, or a chain's
    lc: towfmu.LimitCycleResult = towfmu.limit_cycle("stable", engine="reference")
    with towfmu.Session() as session:
        run: towfmu.SimulationResult = session.simulate("unstable", stop_time=1)
    text: str = rep.format() if isinstance(rep, towfmu.StabilityReport) else str(rep.to_json_dict())
    return (
        len(s.zero_crossings())
        + r.value.size
        + d.gains.size
        + u.valid
        + len(h)
        + len(text)
        + len(lc.segments)
        + run.n_steps
    )

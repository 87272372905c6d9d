"""A chain's run for the terminal and as plots (issue 20): the pair's :mod:`towfmu.output.results`
generalised to N ships (the CSV itself is written by :mod:`towfmu.output.stream` with the chain's
signal names).

Offsets in ship lengths of the leading ship (m for an SI scenario), angles in degrees, times
nondimensional (s for an SI scenario).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from towfmu.names import chain_towline_angle_names
from towfmu.outdir import save_figure
from towfmu.output.results import motion_trend
from towfmu.presentation.figures import chain_plots, draw_chain_signals
from towfmu.scenario import Scenario

__all__ = ["ChainSummary", "format_chain_summary", "summarize_chain", "write_chain_plots"]


@dataclass(frozen=True)
class ChainSummary:
    """Key numbers of a chain's run, in the run's own units (offsets in m and times in s for an SI
    run, ship lengths and L/U otherwise; angles in degrees); the text is
    :func:`towfmu.presentation.chain.chain_summary_text`."""

    name: str
    ship_names: tuple[str, ...]
    algorithm: str
    step_size: float
    stop_time: float
    t_end: float
    completed: bool
    message: str
    final_y: tuple[float, ...]
    peak_y: tuple[float, ...]
    peak_delta_deg: float
    rudder_limit_deg: float
    rudder_saturated: bool
    peak_gamma_deg: dict
    trend: str
    mode_period: float | None
    si: bool


def _peak(result: Any, name: str) -> float:
    exact = dict(getattr(result, "extras", None) or {}).get("peaks") or {}
    if name in exact:
        return float(exact[name])
    x = np.asarray(result.signals[name], dtype=float)
    return float(np.max(np.abs(x))) if x.size else math.nan


def summarize_chain(result: Any, scenario: Scenario, mode_period: float | None = None) -> ChainSummary:
    """The key numbers of a chain's run; ``mode_period``: the least-damped mode's period in the run's
    time unit (the envelope is "too short" under 4 of them)."""
    n = scenario.n_ships
    time = np.asarray(result.time, dtype=float)
    ys = [np.asarray(result.signals[f"y{k}"], dtype=float) for k in range(1, n + 1)]
    limit = math.degrees(scenario.controller.rudder_limit)
    delta = math.degrees(_peak(result, "delta"))
    span = None if mode_period is None else 4.0 * mode_period
    sim = scenario.simulation
    return ChainSummary(
        name=scenario.name,
        ship_names=tuple(s.name for s in scenario.ships),
        algorithm=str(getattr(result, "algorithm", sim.master)),
        step_size=sim.step_size,
        stop_time=sim.stop_time,
        t_end=float(getattr(result, "stop_time_reached", time[-1] if time.size else 0.0)),
        completed=bool(result.completed),
        message=str(getattr(result, "message", "")),
        final_y=tuple(float(abs(y[-1])) if y.size else math.nan for y in ys),
        peak_y=tuple(_peak(result, f"y{k}") for k in range(1, n + 1)),
        peak_delta_deg=delta,
        rudder_limit_deg=limit,
        rudder_saturated=bool(delta >= limit * (1.0 - 1e-9)),
        peak_gamma_deg={g: math.degrees(_peak(result, g)) for g in chain_towline_angle_names(n)},
        trend=motion_trend(time, np.vstack(ys), min_span=span) if time.size else "too short",
        mode_period=mode_period,
        si=scenario.is_si,
    )


def format_chain_summary(result: Any, scenario: Scenario, mode_period: float | None = None) -> str:
    """:func:`summarize_chain` as text (:func:`towfmu.presentation.chain.chain_summary_text`)."""
    from towfmu.presentation.chain import chain_summary_text

    return chain_summary_text(summarize_chain(result, scenario, mode_period))


def write_chain_plots(
    result: Any, out_dir: str | Path, scenario: Scenario, between: Callable[[], None] | None = None
) -> list[Path]:
    """offsets.png (y1 .. yN), rudder.png (delta), towlines.png (gamma per line), headings.png
    (psi1 .. psiN) in ``out_dir``; returns their paths."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    n, si = scenario.n_ships, scenario.is_si
    time = np.asarray(result.time, dtype=float)
    plots = chain_plots(n, [s.name for s in scenario.ships], si)
    paths = []
    for stem, plot in plots.items():
        if between is not None:
            between()
        fig = Figure(figsize=(7.0, 4.0), layout="constrained")
        FigureCanvasAgg(fig)
        draw_chain_signals(fig.add_subplot(), plot, time, result.signals, si, scenario.name, not result.completed)
        path = out_dir / f"{stem}.png"
        save_figure(fig, path, dpi=110)
        paths.append(path)
    return paths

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
    names = [s.name for s in scenario.ships]
    plots = {
        "offsets": ("Ship offsets vs. time", "offset y [m]" if si else "offset y [ship lengths]",
                    [(f"y{k}", f"y{k} ({names[k - 1]})") for k in range(1, n + 1)], False),
        "rudder": ("Leading ship rudder angle vs. time", "rudder angle delta [deg]", [("delta", "delta")], True),
        "towlines": ("Towline angles vs. time", "towline angle gamma [deg]",
                     [(g, f"{g} (line {j})") for j, g in enumerate(chain_towline_angle_names(n), start=1)], True),
        "headings": ("Heading angles vs. time", "heading psi [deg]",
                     [(f"psi{k}", f"psi{k} ({names[k - 1]})") for k in range(1, n + 1)], True),
    }  # fmt: skip
    paths = []
    for stem, (caption, ylabel, curves, degrees) in plots.items():
        if between is not None:
            between()
        fig = Figure(figsize=(7.0, 4.0), layout="constrained")
        FigureCanvasAgg(fig)
        ax = fig.add_subplot()
        for name, label in curves:
            y = np.asarray(result.signals[name], dtype=float)
            ax.plot(time, np.degrees(y) if degrees else y, label=label, linewidth=1.0)
        if not result.completed and time.size:
            ax.axvline(time[-1], color="tab:red", linestyle="--", linewidth=0.8, label="run stopped")
        ax.set_xlabel("time t [s]" if si else "time t [ship lengths at towing speed]")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{scenario.name}: {caption}")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
        path = out_dir / f"{stem}.png"
        save_figure(fig, path, dpi=110)
        paths.append(path)
    return paths

"""A chain's run for the terminal and as plots (issue 20): the pair's :mod:`towfmu.output.results`
generalised to N ships (the CSV itself is written by :mod:`towfmu.output.stream` with the chain's
signal names).

Offsets in ship lengths of the leading ship (m for an SI scenario), angles in degrees, times
nondimensional (s for an SI scenario).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from towfmu.names import chain_towline_angle_names
from towfmu.outdir import save_figure
from towfmu.output.results import motion_trend
from towfmu.scenario import Scenario

__all__ = ["format_chain_summary", "write_chain_plots"]

_TREND = {
    "decays": "decays (the offsets' envelope shrinks: stable)",
    "grows": "grows (the offsets' envelope widens: unstable)",
    "steady": "steady (the offsets' envelope neither shrinks nor widens by 10%)",
    "too short": "too short a run to tell",
}


def _peak(result: Any, name: str) -> float:
    exact = dict(getattr(result, "extras", None) or {}).get("peaks") or {}
    if name in exact:
        return float(exact[name])
    x = np.asarray(result.signals[name], dtype=float)
    return float(np.max(np.abs(x))) if x.size else math.nan


def format_chain_summary(result: Any, scenario: Scenario, mode_period: float | None = None) -> str:
    """A few lines: the run, each ship's final and peak offset, the rudder, each line's peak angle,
    the envelope of all offsets (decays / grows / steady; "too short" under 4 periods of
    ``mode_period``, the least-damped mode's period in the run's time unit)."""
    n = scenario.n_ships
    t_unit = " s" if scenario.is_si else ""
    offset = "m" if scenario.is_si else "ship lengths"
    time = np.asarray(result.time, dtype=float)
    t_end = float(getattr(result, "stop_time_reached", time[-1] if time.size else 0.0))
    sim = scenario.simulation
    lines = [
        f"scenario     {scenario.name} (a chain of {n} ships: {', '.join(s.name for s in scenario.ships)})",
        f"master       {getattr(result, 'algorithm', sim.master)}, step {sim.step_size:g}{t_unit}, "
        f"to t = {sim.stop_time:g}{t_unit}",
        f"run          completed to t = {t_end:g}{t_unit}"
        if result.completed
        else f"run          STOPPED EARLY at t = {t_end:g}{t_unit}: {result.message}",
    ]
    for k in range(1, n + 1):
        y = np.asarray(result.signals[f"y{k}"], dtype=float)
        final = float(abs(y[-1])) if y.size else math.nan
        lines.append(f"{f'|y{k}|':<13}final {final:.4g}, peak {_peak(result, f'y{k}'):.4g} {offset}")
    limit = math.degrees(scenario.controller.rudder_limit)
    delta = math.degrees(_peak(result, "delta"))
    sat = f" (saturated at the {limit:.3g} deg limit)" if delta >= limit * (1 - 1e-9) else ""
    lines.append(f"|delta|      peak {delta:.4g} deg{sat}")
    for name in chain_towline_angle_names(n):
        lines.append(f"{f'|{name}|':<13}peak {math.degrees(_peak(result, name)):.4g} deg")
    ys = np.vstack([np.asarray(result.signals[f"y{k}"], dtype=float) for k in range(1, n + 1)])
    span = None if mode_period is None else 4.0 * mode_period
    trend = motion_trend(time, ys, min_span=span) if time.size else "too short"
    lines.append(f"envelope     {_TREND[trend]}")
    return "\n".join(lines)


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

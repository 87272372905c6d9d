"""The figures of a run's time series (matplotlib, no pyplot): the thesis' five plots, one axes each.

:func:`draw_signals` draws one of :data:`PLOTS` into an axes; ``towfmu run`` writes each as a PNG
(:func:`towfmu.output.results.write_plots`) and ``SimulationResult.plot()`` puts them in one figure.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Optional

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["PLOTS", "chain_plots", "draw_chain_signals", "draw_signals", "eigenvalue_figure", "simulation_figure"]

#: The plots of the thesis (Figs. 4-8 and 9-13): file stem -> (title, y label, signals, in degrees).
PLOTS: dict[str, tuple[str, str, tuple[str, ...], bool]] = {
    "offsets": ("Ship offsets vs. time", "offset y [ship lengths]", ("y1", "y2"), False),
    "rudder": ("Leading ship rudder angle vs. time", "rudder angle delta [deg]", ("delta",), True),
    "towline": ("Towline angle vs. time", "towline angle gamma [deg]", ("gamma",), True),
    "heading_leading": ("Leading ship heading angle vs. time", "heading psi1 [deg]", ("psi1",), True),
    "heading_trailing": ("Trailing ship heading angle vs. time", "heading psi2 [deg]", ("psi2",), True),
}


def draw_signals(
    ax: Any,
    stem: str,
    time: NDArray[Any],
    signals: dict[str, NDArray[Any]],
    si: bool = False,
    title: Optional[str] = None,
    ship_names: tuple[str, str] = ("SLICE", "Kaimalino"),
    stopped_early: bool = False,
) -> None:
    """Draw the plot ``stem`` of :data:`PLOTS` into ``ax``: time (n,) [L/U, or s with ``si``],
    signals name -> (n,) [angles in rad, drawn in degrees; offsets in L, or m with ``si``]."""
    caption, ylabel, names, degrees = PLOTS[stem]
    labels = {
        "y1": f"y1 (leading, {ship_names[0]})",
        "y2": f"y2 (trailing, {ship_names[1]})",
        "psi1": f"psi1 ({ship_names[0]})",
        "psi2": f"psi2 ({ship_names[1]})",
    }
    if si and stem == "offsets":
        ylabel = "offset y [m]"
    for name in names:
        y = np.degrees(signals[name]) if degrees else signals[name]
        ax.plot(time, y, label=labels.get(name, name), linewidth=1.2)
    if stopped_early and time.size:
        ax.axvline(time[-1], color="tab:red", linestyle="--", linewidth=0.8, label="run stopped")
    ax.set_xlabel("time t [s]" if si else "time t [ship lengths at towing speed]")
    ax.set_ylabel(ylabel)
    ax.set_title(f"{title}: {caption}" if title else caption)
    ax.grid(True, alpha=0.3)
    if len(names) > 1 or stopped_early or names[0] in ("psi1", "psi2"):
        ax.legend(loc="best", fontsize="small")


def chain_plots(
    n: int, ship_names: Optional[Sequence[str]] = None, si: bool = False
) -> dict[str, tuple[str, str, list[tuple[str, str]], bool]]:
    """A chain of ``n`` ships' four plots: file stem -> (title, y label, [(signal, label)], in degrees):
    offsets y1..yN, the rudder, the towline angles gamma1..gamma{N-1}, the headings psi1..psiN."""
    from towfmu.names import chain_towline_angle_names

    names = list(ship_names) if ship_names is not None else [""] * n
    tag = {1: "leading", n: "last"}

    def label(stem: str, k: int) -> str:
        who = names[k - 1] or tag.get(k, f"ship {k}")
        return f"{stem}{k} ({who})"

    return {
        "offsets": ("Ship offsets vs. time", "offset y [m]" if si else "offset y [ship lengths]",
                    [(f"y{k}", label("y", k)) for k in range(1, n + 1)], False),
        "rudder": ("Leading ship rudder angle vs. time", "rudder angle delta [deg]", [("delta", "delta")], True),
        "towlines": ("Towline angles vs. time", "towline angle gamma [deg]",
                     [(g, f"{g} (line {j})") for j, g in enumerate(chain_towline_angle_names(n), start=1)], True),
        "headings": ("Heading angles vs. time", "heading psi [deg]",
                     [(f"psi{k}", label("psi", k)) for k in range(1, n + 1)], True),
    }  # fmt: skip


def draw_chain_signals(
    ax: Any,
    plot: tuple[str, str, list[tuple[str, str]], bool],
    time: NDArray[Any],
    signals: dict[str, NDArray[Any]],
    si: bool = False,
    title: Optional[str] = None,
    stopped_early: bool = False,
) -> None:
    """Draw one of :func:`chain_plots`' plots into ``ax`` (time (n,) [L/U, or s with ``si``])."""
    caption, ylabel, curves, degrees = plot
    for name, text in curves:
        y = np.asarray(signals[name], dtype=float)
        ax.plot(time, np.degrees(y) if degrees else y, label=text, linewidth=1.0)
    if stopped_early and time.size:
        ax.axvline(time[-1], color="tab:red", linestyle="--", linewidth=0.8, label="run stopped")
    ax.set_xlabel("time t [s]" if si else "time t [ship lengths at towing speed]")
    ax.set_ylabel(ylabel)
    ax.set_title(f"{title}: {caption}" if title else caption)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")


def _n_ships(signals: dict[str, NDArray[Any]]) -> int:
    n = 0
    while f"y{n + 1}" in signals:
        n += 1
    return n


def simulation_figure(
    time: NDArray[Any], signals: dict[str, NDArray[Any]], si: bool = False, stopped_early: bool = False
) -> Figure:
    """One matplotlib Figure with four of the plots: a pair's offsets, rudder, towline and leading
    heading; a chain's (signals y1..yN, psi1..psiN, delta, gamma1..) offsets, rudder, towline angles
    and headings (:func:`chain_plots`). KeyError names the signals missing."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from towfmu.names import chain_signal_names

    n = _n_ships(signals)
    missing = [name for name in chain_signal_names(max(n, 2)) if name not in signals]
    if missing:
        raise KeyError(f"the result has no signals {missing}")
    fig = Figure(figsize=(10.0, 6.5), layout="constrained")
    FigureCanvasAgg(fig)
    if n == 2:
        for i, stem in enumerate(("offsets", "rudder", "towline", "heading_leading")):
            draw_signals(fig.add_subplot(2, 2, i + 1), stem, time, signals, si, stopped_early=stopped_early)
        return fig
    for i, plot in enumerate(chain_plots(n, si=si).values()):
        draw_chain_signals(fig.add_subplot(2, 2, i + 1), plot, time, signals, si, stopped_early=stopped_early)
    return fig


def eigenvalue_figure(eigenvalues: NDArray[Any], title: str = "", unit: str = "per L/U") -> Figure:
    """The eigenvalues (n,) complex in the complex plane, the unstable half shaded (a Figure)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0, 4.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    z = np.asarray(eigenvalues, dtype=complex)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.axhline(0.0, color="k", lw=0.5)
    ax.plot(z.real, z.imag, "x", color="tab:blue", ms=8, mew=2)
    lo, hi = ax.get_xlim()
    ax.axvspan(0.0, max(hi, 0.0), color="tab:red", alpha=0.06, lw=0)
    ax.set_xlim(lo, max(hi, 0.0))
    ax.set_xlabel(f"real part [{unit}]")
    ax.set_ylabel(f"imaginary part [{unit}]")
    ax.set_title(f"eigenvalues{': ' + title if title else ''}")
    ax.grid(True, alpha=0.3)
    return fig

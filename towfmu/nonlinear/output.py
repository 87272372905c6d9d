"""The Hopf diagram and basin edges as CSV tables and a figure."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Optional, Union

import numpy as np
from numpy.typing import NDArray

from towfmu.names import chain_state_names, chain_towline_angle_names
from towfmu.nonlinear.diagram import HopfDiagram
from towfmu.nonlinear.motion import CYCLE_SIGNALS
from towfmu.outdir import replacing, save_figure
from towfmu.physics.units import NONDIMENSIONAL_UNITS, SIGNAL_KINDS, Units
from towfmu.presentation.nonlinear import _line_text, edge_row, hopf_row, signal_factor

#: The possible verdicts of :func:`classify_motion`.
VERDICTS = ("decays", "limit cycle", "grows", "diverges", "undecided")

# --------------------------------------------------------------------------- output

HOPF_CSV_COLUMNS = (
    "tc", "y1_start", "degree", "linear_period", "verdict", "settled", "stop_time", "divergence_time", "period",
    "change_per_period", "A_y1", "A_y2", "A_psi1", "A_psi2", "A_delta", "A_gamma", "peak_y2", "peak_delta",
    "rudder_saturates",
    "saturated_fraction", "first_saturation", "max_gamma_deg", "normal_form_A_y2", "normal_form_A_delta",
    "wall_time_s",
)  # fmt: skip


def chain_cycle_signals(n_ships: int) -> tuple[str, ...]:
    """The signals whose amplitudes hopf.csv / hopf_edges.csv give: :data:`CYCLE_SIGNALS` for a
    pair; a chain's y1..yN, psi1..psiN, delta, gamma1..gamma{N-1}."""
    if n_ships == 2:
        return CYCLE_SIGNALS
    return (*chain_state_names(n_ships)[: 2 * n_ships], "delta", *chain_towline_angle_names(n_ships))


def _chain_columns(columns: tuple[str, ...], n_ships: int) -> tuple[str, ...]:
    """A pair's column list with the amplitude columns of every chain signal and y2 -> yN."""
    if n_ships == 2:
        return columns
    last = f"y{n_ships}"
    out: list[str] = []
    for c in columns:
        if c == "A_y1":
            out += [f"A_{s}" for s in chain_cycle_signals(n_ships)]
        elif c.startswith("A_"):
            continue
        else:
            out.append(c.replace("y2", last))
    return tuple(out)


def hopf_csv_columns(n_ships: int = 2) -> tuple[str, ...]:
    """hopf.csv's columns: :data:`HOPF_CSV_COLUMNS` for a pair; a chain's amplitudes of every
    ship's offset and heading, delta and every towline angle, peak and normal form of yN."""
    return _chain_columns(HOPF_CSV_COLUMNS, n_ships)


def edge_csv_columns(n_ships: int = 2) -> tuple[str, ...]:
    """hopf_edges.csv's columns (:data:`EDGE_CSV_COLUMNS` for a pair; a chain's as :func:`hopf_csv_columns`)."""
    return _chain_columns(EDGE_CSV_COLUMNS, n_ships)


def _f(x: Optional[float]) -> str:
    return "" if x is None or not math.isfinite(x) else repr(float(x))


def _cell(x: object) -> object:
    """A float (or None) as its exact shortest text; a verdict, flag or count as it is."""
    return _f(x) if isinstance(x, float) or x is None else x


def write_hopf_csv(diagram: HopfDiagram, path: Union[str, Path], units: Units = NONDIMENSIONAL_UNITS) -> Path:
    """One row per run (columns :data:`HOPF_CSV_COLUMNS`; amplitudes over the last period: of the
    cycle for "limit cycle", of the last swing before the stop for "diverges"); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        n = diagram.n_ships
        w.writerow(hopf_csv_columns(n))
        for r in diagram.rows:
            w.writerow([_cell(c) for c in hopf_row(diagram, r, chain_cycle_signals(n), units, f"y{n}")])
    return path


EDGE_CSV_COLUMNS = (
    "tc", "degree", "edge_inside_y1", "edge_outside_y1", "found", "cycle_period", "linger", "A_y1", "A_y2",
    "A_psi1", "A_psi2", "A_delta", "A_gamma", "normal_form_A_y2", "normal_form_A_delta", "normal_form_period",
    "runs", "wall_time_s",
)  # fmt: skip


def write_edges_csv(diagram: HopfDiagram, path: Union[str, Path], units: Units = NONDIMENSIONAL_UNITS) -> Path:
    """One row per basin edge (columns :data:`EDGE_CSV_COLUMNS`; A_*: the unstable cycle the motion
    lingers on, empty if it does not linger; normal_form_*: the normal form's cycle there)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        n = diagram.n_ships
        w.writerow(edge_csv_columns(n))
        for e in diagram.edges:
            w.writerow([_cell(c) for c in edge_row(diagram, e, chain_cycle_signals(n), units, f"y{n}")])
    return path


_MARKERS = {
    "limit cycle": ("o", "tab:green"),
    "decays": ("v", "tab:blue"),
    "grows": ("^", "tab:orange"),
    "diverges": ("X", "tab:red"),
    "undecided": ("s", "tab:gray"),
}


def plot_hopf(diagram: HopfDiagram, path: Union[str, Path], units: Units = NONDIMENSIONAL_UNITS) -> Path:
    """Two panels against TC: the amplitude of y2 and of delta of where each run ends up (0 for
    "decays", the cycle's for "limit cycle", the last period's for "undecided" and "grows";
    "diverges" in a band at the top: no bounded motion), markers by verdict (filled: the small
    start, open and shifted right: the large one), TC_crit marked, the rudder limit on the delta
    panel, the normal form's branch (solid: stable cycle, dashed: unstable) and the simulated
    unstable cycles of the basin edges (diamonds); returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    sig = diagram.signal
    fig, axes = plt.subplots(2, 1, figsize=(7.5, 7.4), sharex=True, constrained_layout=True)
    hp = diagram.point()
    ft, fl = units.factor("time"), units.factor("length")
    fa = {sig: signal_factor(sig, units), "delta": 1.0}  # amplitudes in the scenario's units
    grid = diagram.curve_tc * ft
    nf_curve: dict[str, NDArray] = {}
    if hp is not None and grid.size:
        amps = [hp.cycle(complex(z)) for z in diagram.curve_eigenvalue]
        nf_curve = {k: np.array([a[0][k] * fa[k] if a else np.nan for a in amps]) for k in (sig, "delta")}
    tcs = sorted({r.tc * ft for r in diagram.rows})
    dx = 0.12 * (min(np.diff(tcs)) if len(tcs) > 1 else 0.05 * tcs[0])
    unbounded = ("diverges",)
    for ax, name in zip(axes, (sig, "delta"), strict=True):
        bounded = [0.0 if r.verdict.verdict == "decays" else r.verdict.amplitude.get(name, 0.0) * fa[name]
                   for r in diagram.rows if r.verdict.verdict not in unbounded]  # fmt: skip
        edges = [(e.tc * ft, e.cycle_amplitudes[name] * fa[name]) for e in diagram.edges if name in e.cycle_amplitudes]
        curve = nf_curve.get(name, np.zeros(0))
        top = max(bounded + [b for _, b in edges] + [float(np.nanmax(curve)) if np.isfinite(curve).any() else 0.0]
                  + ([diagram.rudder_limit] if name == "delta" else []) + [1e-3])  # fmt: skip
        band = 1.1 * top
        if curve.size and hp is not None:
            kind = "unstable" if hp.l1 > 0 else "stable"
            ax.plot(grid, curve, "--" if hp.l1 > 0 else "-", color="k", lw=1.0, label=f"normal form: {kind} cycle")
        for i, start in enumerate(diagram.starts):
            for v_name in VERDICTS:
                pts = [
                    (r.tc * ft + i * dx, r.verdict)
                    for r in diagram.rows
                    if r.start == start and r.verdict.verdict == v_name
                ]
                if not pts:
                    continue
                m, c = _MARKERS[v_name]
                ys = [band if v_name in unbounded else 0.0 if v_name == "decays"
                      else v.amplitude.get(name, math.nan) * fa[name] for _, v in pts]  # fmt: skip
                ax.plot([x for x, _ in pts], ys, m, ls="none", ms=8 if i == 0 else 10, color=c,
                        mfc=c if i == 0 else "none", mew=1.5, label=f"{v_name}, y1(0) = {start * fl:g}")  # fmt: skip
        if edges:
            ax.plot([a for a, _ in edges], [b for _, b in edges], "D", color="tab:purple", mfc="none", ms=8, mew=1.5,
                    label="unstable cycle, simulated (basin edge)")  # fmt: skip
        if name == "delta":
            ax.axhline(diagram.rudder_limit, color="tab:red", lw=0.8, ls="-.", label="rudder limit")
        ax.axhspan(1.04 * top, 1.22 * top, color="tab:red", alpha=0.07, lw=0)
        ax.text(0.995, 1.2 * top, "diverges: the towline passed 90 deg", ha="right",
                va="top", fontsize=6.5, transform=ax.get_yaxis_transform(), color="tab:red")  # fmt: skip
        ax.set_ylim(0.0, 1.22 * top)
        if hp is not None:
            ax.axvline(hp.tc * ft, color="k", lw=0.8, ls=":")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, 0.84))
    if hp is not None:
        axes[1].annotate(f"TC_crit = {hp.tc * ft:.4f} ({hp.kind})", (hp.tc * ft, 0.02), xycoords=("data", "axes fraction"),
                         xytext=(4, 2), textcoords="offset points", fontsize=8)  # fmt: skip
    sig_unit = (
        units.unit(SIGNAL_KINDS.get(sig, "dimensionless"))
        if units.si
        else ("ship lengths" if sig.startswith("y") else "rad")
    )
    axes[0].set_ylabel(f"amplitude of {sig} [{sig_unit}]")
    axes[1].set_ylabel("amplitude of delta [rad]")
    axes[1].set_xlabel("control time constant TC [s]" if units.si else "control time constant TC")
    if units.si:
        title = (f"{diagram.name}: {_line_text(diagram)}T = {diagram.tension * units.factor('force'):g} N, l = {diagram.length * fl:g} m, "
                 f"xp1 = {diagram.xp1 * fl:g} m, xp2 = {diagram.xp2 * fl:g} m, rudder limit {diagram.rudder_limit:g} rad "
                 f"({diagram.engine}, step {diagram.step_size * ft:g} s)")  # fmt: skip
    else:
        title = (f"{diagram.name}: {_line_text(diagram)}T = {diagram.tension:g}, l = {diagram.length:g}, xp1 = {diagram.xp1:g}, "
                 f"xp2 = {diagram.xp2:g}, rudder limit {diagram.rudder_limit:g} rad "
                 f"({diagram.engine}, step {diagram.step_size:g})")  # fmt: skip
    fig.suptitle(title, fontsize=9)
    save_figure(fig, path, dpi=120)
    plt.close(fig)
    return path

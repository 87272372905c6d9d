"""The Hopf diagram and basin edges as CSV tables and a figure."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Optional, Union

import numpy as np
from numpy.typing import NDArray

from towfmu.nonlinear.diagram import HopfDiagram
from towfmu.nonlinear.motion import CYCLE_SIGNALS
from towfmu.outdir import replacing, save_figure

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


def _f(x: Optional[float]) -> str:
    return "" if x is None or not math.isfinite(x) else repr(float(x))


def write_hopf_csv(diagram: HopfDiagram, path: Union[str, Path]) -> Path:
    """One row per run (columns :data:`HOPF_CSV_COLUMNS`; amplitudes over the last period: of the
    cycle for "limit cycle", of the last swing before the stop for "diverges"); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    hp = diagram.point()
    with replacing(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(HOPF_CSV_COLUMNS)
        for r in diagram.rows:
            v = r.verdict
            nf = hp.cycle(complex(r.degree, r.frequency)) if hp is not None else None
            a = v.amplitude
            w.writerow([
                _f(r.tc), _f(r.start), _f(r.degree), _f(2 * math.pi / r.frequency if r.frequency else None),
                v.verdict, v.settled, _f(v.stop_time), _f(v.divergence_time), _f(v.period), _f(v.change_per_period),
                *(_f(a.get(k)) for k in CYCLE_SIGNALS), _f(v.peak.get("y2")), _f(v.peak.get("delta")),
                "" if v.saturated is None else v.saturated,
                _f(v.saturated_fraction), _f(v.first_saturation),
                _f(math.degrees(v.max_gamma) if v.max_gamma is not None else None),
                _f(nf[0]["y2"] if nf else None), _f(nf[0]["delta"] if nf else None), _f(r.wall_time),
            ])  # fmt: skip
    return path


EDGE_CSV_COLUMNS = (
    "tc", "degree", "edge_inside_y1", "edge_outside_y1", "found", "cycle_period", "linger", "A_y1", "A_y2",
    "A_psi1", "A_psi2", "A_delta", "A_gamma", "normal_form_A_y2", "normal_form_A_delta", "normal_form_period",
    "runs", "wall_time_s",
)  # fmt: skip


def write_edges_csv(diagram: HopfDiagram, path: Union[str, Path]) -> Path:
    """One row per basin edge (columns :data:`EDGE_CSV_COLUMNS`; A_*: the unstable cycle the motion
    lingers on, empty if it does not linger; normal_form_*: the normal form's cycle there)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    hp = diagram.point()
    with replacing(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(EDGE_CSV_COLUMNS)
        for e in diagram.edges:
            nf = hp.cycle(e.eigenvalue) if hp is not None and e.eigenvalue else None
            w.writerow([
                _f(e.tc), _f(e.eigenvalue.real if e.eigenvalue else None), _f(e.inside), _f(e.outside), e.found,
                _f(e.cycle_period), _f(e.linger), *(_f(e.cycle_amplitudes.get(k)) for k in CYCLE_SIGNALS),
                _f(nf[0]["y2"] if nf else None), _f(nf[0]["delta"] if nf else None), _f(nf[1] if nf else None),
                len(e.runs), _f(e.wall_time),
            ])  # fmt: skip
    return path


_MARKERS = {
    "limit cycle": ("o", "tab:green"),
    "decays": ("v", "tab:blue"),
    "grows": ("^", "tab:orange"),
    "diverges": ("X", "tab:red"),
    "undecided": ("s", "tab:gray"),
}


def plot_hopf(diagram: HopfDiagram, path: Union[str, Path]) -> Path:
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
    grid = diagram.curve_tc
    nf_curve: dict[str, NDArray] = {}
    if hp is not None and grid.size:
        amps = [hp.cycle(complex(z)) for z in diagram.curve_eigenvalue]
        nf_curve = {k: np.array([a[0][k] if a else np.nan for a in amps]) for k in (sig, "delta")}
    tcs = sorted({r.tc for r in diagram.rows})
    dx = 0.12 * (min(np.diff(tcs)) if len(tcs) > 1 else 0.05 * tcs[0])
    unbounded = ("diverges",)
    for ax, name in zip(axes, (sig, "delta"), strict=True):
        bounded = [0.0 if r.verdict.verdict == "decays" else r.verdict.amplitude.get(name, 0.0)
                   for r in diagram.rows if r.verdict.verdict not in unbounded]  # fmt: skip
        edges = [(e.tc, e.cycle_amplitudes[name]) for e in diagram.edges if name in e.cycle_amplitudes]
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
                    (r.tc + i * dx, r.verdict) for r in diagram.rows if r.start == start and r.verdict.verdict == v_name
                ]
                if not pts:
                    continue
                m, c = _MARKERS[v_name]
                ys = [band if v_name in unbounded else 0.0 if v_name == "decays" else v.amplitude.get(name, math.nan)
                      for _, v in pts]  # fmt: skip
                ax.plot([x for x, _ in pts], ys, m, ls="none", ms=8 if i == 0 else 10, color=c,
                        mfc=c if i == 0 else "none", mew=1.5, label=f"{v_name}, y1(0) = {start:g}")  # fmt: skip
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
            ax.axvline(hp.tc, color="k", lw=0.8, ls=":")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, 0.84))
    if hp is not None:
        axes[1].annotate(f"TC_crit = {hp.tc:.4f} ({hp.kind})", (hp.tc, 0.02), xycoords=("data", "axes fraction"),
                         xytext=(4, 2), textcoords="offset points", fontsize=8)  # fmt: skip
    axes[0].set_ylabel(f"amplitude of {sig} [ship lengths]")
    axes[1].set_ylabel("amplitude of delta [rad]")
    axes[1].set_xlabel("control time constant TC")
    fig.suptitle(
        f"{diagram.name}: T = {diagram.tension:g}, l = {diagram.length:g}, xp1 = {diagram.xp1:g}, "
        f"xp2 = {diagram.xp2:g}, rudder limit {diagram.rudder_limit:g} rad "
        f"({diagram.engine}, step {diagram.step_size:g})",
        fontsize=9,
    )
    save_figure(fig, path, dpi=120)
    plt.close(fig)
    return path

"""PNG plots of sweeps and stability regions (matplotlib, Agg backend).

* :func:`plot_sweep`: the degree of stability against the varied parameter, one curve per series
  combination, the zero line marked (as the thesis' Appendices A-C).
* :func:`plot_region`: with a family (several curves, as Figure 14) the crossings against x, one
  colour per family value, the stable side of each curve tinted in its colour; with a single
  combination, the degree-of-stability map itself (blue stable, red unstable) with its zero contour
  and the exact crossings as dots. Where the classical criteria (trailing ship alone) call the pair
  stable but the coupled 8x8 is unstable the plot is hatched ``//``; the reverse ``\\\\``.

The results are in the model's units; the axes, values and titles in the base scenario's
(:mod:`towfmu.presentation`: SI for an SI base).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Union

import numpy as np

from towfmu.outdir import save_figure
from towfmu.presentation import axis_label, degree_label, parameter_value_text
from towfmu.studies.parameters import GEOMETRY_PARAMETERS, base_value, parameter

if TYPE_CHECKING:  # pragma: no cover
    from towfmu.studies.region import RegionResult
    from towfmu.studies.sweep import SweepResult

__all__ = ["plot_region", "plot_sweep"]


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _value_label(name: str, v: float, units: Any) -> str:
    """``$l$ = 200 m``: a model value of a parameter, in the base's units."""
    p = parameter(name)
    text = parameter_value_text(name, v, units, digits=6)
    return p.symbol + text[text.index(" = ") :]


def _fixed_text(spec: Any, varied: set[str]) -> str:
    units = spec.base.user_units
    parts = []
    for name in GEOMETRY_PARAMETERS:
        if name in varied:
            continue
        v = base_value(spec.base, name)
        parts.append(_value_label(name, v, units) if v is not None else "fixed gains")
    for name in spec.fixed:
        if name not in GEOMETRY_PARAMETERS:
            parts.append(_value_label(name, base_value(spec.base, name), units))
    return ", ".join(parts)


def plot_sweep(result: SweepResult, path: Union[str, Path]) -> Path:
    """Degree of stability against the varied parameter; returns the path written."""
    plt = _pyplot()
    fig = sweep_figure(result)
    out = Path(path)
    save_figure(fig, out, dpi=130)
    plt.close(fig)
    return out


def sweep_figure(result: SweepResult) -> Any:
    """The sweep's figure (a matplotlib Figure, open: close it with ``pyplot.close``)."""
    plt = _pyplot()
    spec = result.spec
    units = spec.base.user_units
    fx, fr = units.parameter_factor(spec.vary.name), units.factor("rate")
    fig, ax = plt.subplots(figsize=(7.5, 4.8), constrained_layout=True)
    for combo, d in zip(result.combinations, result.degree, strict=False):
        label = ", ".join(_value_label(k, v, units) for k, v in combo.items()) or None
        ax.plot(result.x * fx, d * fr, lw=1.6, label=label)
    ax.axhline(0.0, color="k", lw=0.8, ls="--")
    lo, hi = ax.get_ylim()
    ax.axhspan(0.0, max(hi, 0.0), color="tab:red", alpha=0.06, lw=0)
    ax.set_ylim(lo, hi)
    ax.text(0.99, 0.98, "unstable (> 0)", transform=ax.transAxes, ha="right", va="top", color="tab:red", fontsize=9)
    ax.set_xlabel(axis_label(spec.vary.parameter, units))
    ax.set_ylabel(degree_label(units))
    varied = {spec.vary.name, *(a.name for a in spec.series)}
    ax.set_title(f"{spec.name}: degree of stability vs {spec.vary.parameter.symbol}\n{_fixed_text(spec, varied)}",
                 fontsize=10)  # fmt: skip
    ax.grid(True, alpha=0.3)
    if any(result.combinations[0]):
        ax.legend(fontsize=8)
    return fig


def _hatch(ax: Any, x: np.ndarray, y: np.ndarray, mask: np.ndarray, hatch: str, color: Any) -> bool:
    if not mask.any() or x.size < 2 or y.size < 2:
        return False
    cs = ax.contourf(x, y, mask.T.astype(float), levels=[0.5, 1.5], colors="none", hatches=[hatch])
    cs.set_edgecolor(color)
    cs.set_linewidth(0.0)
    return True


def plot_region(result: RegionResult, path: Union[str, Path]) -> Path:
    """The region plot (see the module docstring); returns the path written."""
    plt = _pyplot()
    fig = region_figure(result)
    out = Path(path)
    save_figure(fig, out, dpi=130)
    plt.close(fig)
    return out


def region_figure(result: RegionResult) -> Any:
    """The region's figure (a matplotlib Figure, open: close it with ``pyplot.close``)."""
    plt = _pyplot()
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.patches import Patch

    spec = result.spec
    units = spec.base.user_units
    fx, fy, fr = units.parameter_factor(spec.x.name), units.parameter_factor(spec.y.name), units.factor("rate")
    x, y = spec.x.values * fx, result.y * fy
    combos = spec.combinations()
    nx = x.size
    fig, ax = plt.subplots(figsize=(8, 5.6), constrained_layout=True)
    handles: list[Any] = []
    single = len(combos) == 1
    hatched_miss = hatched_pess = False
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for c, combo in enumerate(combos):
        color = "k" if single else colors[c % len(colors)]
        rows = slice(c * nx, (c + 1) * nx)
        D = result.degree[rows] * fr
        if single and nx >= 2:
            lim = float(np.max(np.abs(D))) or 1.0
            mesh = ax.pcolormesh(x, y, D.T, cmap="RdBu_r", norm=TwoSlopeNorm(0.0, -lim, lim), shading="nearest")
            fig.colorbar(mesh, ax=ax, label=f"{degree_label(units)}: < 0 stable, > 0 unstable")
            if D.min() < 0.0 < D.max():
                ax.contour(x, y, D.T, levels=[0.0], colors="k", linewidths=1.0)
        elif nx >= 2 and D.min() < 0.0:
            ax.contourf(x, y, D.T, levels=[min(float(D.min()), -1.0) - 1.0, 0.0], colors=[color], alpha=0.10)
        if result.classical is not None:
            cl = result.classical[rows]
            # One neutral colour for every curve: identical hatches overlap exactly, so the plot shows
            # the union (for a family: above the lowest curve, classical and coupled differ for some value).
            hatched_miss |= _hatch(ax, x, y, cl & (D > 0.0), "//", "0.3")
            hatched_pess |= _hatch(ax, x, y, ~cl & (D < 0.0), "\\\\", "0.3")
        sel = (result.point >= c * nx) & (result.point < (c + 1) * nx)
        px = x[result.point[sel] - c * nx]
        py = result.value[sel] * fy
        label = ", ".join(_value_label(k, v, units) for k, v in combo.items()) or "crossings"
        counts = np.bincount(result.point[sel] - c * nx, minlength=nx)
        if not single and np.all(counts == 1):
            (line,) = ax.plot(px, py, color=color, lw=1.8, label=label)
            handles.append(line)
        elif py.size:
            handles.append(ax.scatter(px, py, s=9 if single else 7, color=color, zorder=3, label=label))
    if single:
        handles.append(plt.Line2D([], [], color="k", lw=1.0, label="zero contour of the scan"))
    else:
        handles.append(Patch(facecolor="0.5", alpha=0.25, label="stable side (tinted per curve)"))
    if hatched_miss:
        handles.append(Patch(facecolor="none", edgecolor="0.3", hatch="//",
                             label="classical criteria: stable, coupled: unstable"))  # fmt: skip
    if hatched_pess:
        handles.append(Patch(facecolor="none", edgecolor="0.3", hatch="\\\\",
                             label="classical criteria: unstable, coupled: stable"))  # fmt: skip
    ax.legend(handles=handles, fontsize=8, loc="best", framealpha=0.85)
    if not single:
        box = {"facecolor": "white", "alpha": 0.8, "lw": 0}
        ax.text(0.98, 0.03, "stable below each curve, unstable above", transform=ax.transAxes, ha="right", va="bottom", fontsize=9,
                color="0.15", bbox=box)  # fmt: skip
    ax.set_xlim(x[0], x[-1]) if nx >= 2 else None
    ax.set_ylim(y[0], y[-1])
    ax.set_xlabel(axis_label(spec.x.parameter, units))
    ax.set_ylabel(axis_label(spec.y.parameter, units))
    varied = {spec.x.name, spec.y.name, *(a.name for a in spec.family)}
    root = "exact root" if result.root == "exact" else "grid interpolation (thesis)"
    ax.set_title(f"{spec.name}: critical {spec.y.parameter.symbol} vs {spec.x.parameter.symbol} "
                 f"({result.method}, {root})\n{_fixed_text(spec, varied)}", fontsize=10)  # fmt: skip
    ax.grid(True, alpha=0.3)
    return fig

"""What ``towfmu design`` writes: design.json, the margin maps (CSV, PNG) and the rudder effort plot.

* ``design.json``: ``{"controller": {"gains": {...}}, "worst_degree_of_stability", "worst_at",
  "effort", "effort_limit", "pole_placement": {the same for the reference gains, with its
  "time_constant"}, "best_pole_placement": {...}, "stable_everywhere", "envelope", "solver"}``.
  The ``controller`` block is one a scenario accepts as it is; ``effort`` is the peak rudder angle
  [rad] of :mod:`towfmu.control.effort` (``effort_detail``: per initial condition).
* ``margin_map.csv``: one row per point of the map's axes (the first two ranged envelope
  parameters; the worst over every other parameter and uncertainty sample): the degree of stability
  of the design, of the reference pole placement and of the best single pole placement.
* ``margin_map.png``: the design's map beside the pole placement's, same colour scale, zero contour.
* ``rudder.png``: delta(t) of the design and of the reference for the four initial conditions.

The design runs in the model's units; every number written here is in the base scenario's: for an
SI base the gains in rad/rad, rad.s/m, s, rad/m (``controller`` pastes into the SI scenario as it
is), the envelope in N, m, m/s, times in s, and besides each ``worst_degree_of_stability`` (per
L/U, the model's) its ``worst_degree_of_stability_per_second``.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any, Union

import numpy as np
from numpy.typing import NDArray

from towfmu.control.effort import EFFORT_HORIZON, EFFORT_INITIAL_CONDITIONS, Effort, rudder_history
from towfmu.names import GAIN_NAMES
from towfmu.outdir import replacing, save_figure, write_text
from towfmu.physics.units import GAIN_KINDS, Units
from towfmu.presentation import unit_suffix
from towfmu.studies.design import DesignResult, Reference
from towfmu.studies.design_spec import ENVELOPE_KINDS, ENVELOPE_PARAMETERS

__all__ = ["design_json", "map_axes", "margin_map", "write_design"]

_LABELS = {
    "tension": "towline tension $T$",
    "length": "towline length $l$",
    "attachment_leading": "leading attachment $x_{p1}$",
    "attachment_trailing": "trailing attachment $x_{p2}$",
    "speed": "speed $u$",
}
_ND_UNITS = {
    "length": " [ship lengths]",
    "attachment_leading": " [ship lengths]",
    "attachment_trailing": " [ship lengths]",
}


def _label(name: str, units: Units) -> str:
    """An axis label of an envelope parameter in the base's units."""
    if units.si:
        return f"{_LABELS[name]} [{units.unit(ENVELOPE_KINDS[name])}]"
    return _LABELS[name] + _ND_UNITS.get(name, "")


def _effort_json(e: Effort, units: Units) -> dict[str, Any]:
    t = units.factor("time")
    return {
        "peak_rudder_angle": e.peak,
        "initial_condition": e.worst_initial_condition,
        "per_initial_condition": {n: float(p) for (n, _), p in zip(EFFORT_INITIAL_CONDITIONS, e.peaks, strict=True)},
        "peak_time": {n: float(x) * t for (n, _), x in zip(EFFORT_INITIAL_CONDITIONS, e.times, strict=True)},
        "leading_ship_abscissa": e.abscissa * units.factor("rate"),
    }


def _gains(k: NDArray, units: Units) -> dict[str, float]:
    """The gains in the base's units (what its ``controller.gains`` takes)."""
    return {n: float(v) * units.factor(GAIN_KINDS[n]) for n, v in zip(GAIN_NAMES, k, strict=True)}


def _at(at: dict[str, Any], units: Units) -> dict[str, Any]:
    """An envelope point in the base's units (``sample`` is an index)."""
    return {k: float(v) * units.factor(ENVELOPE_KINDS[k]) if k in ENVELOPE_KINDS else v for k, v in at.items()}


def _worst(d: float, units: Units) -> dict[str, float]:
    out = {"worst_degree_of_stability": d}
    if units.si:
        out["worst_degree_of_stability_per_second"] = d * units.factor("rate")
    return out


def _reference_json(ref: Reference, units: Units) -> dict[str, Any]:
    return {
        "time_constant": ref.time_constant * units.factor("time"),
        "controller": {"gains": _gains(ref.gains, units)},
        **_worst(ref.worst_degree_of_stability, units),
        "worst_at": _at(ref.worst_at, units),
        "stable_everywhere": ref.worst_degree_of_stability < 0.0,
        "effort": ref.effort.peak,
        "effort_detail": _effort_json(ref.effort, units),
    }


def _effort_from(result: DesignResult, units: Units) -> str:
    e = result.spec.effort
    if e.time_constant is not None:
        return f"pole placement at TC = {e.time_constant * units.factor('time'):g}{unit_suffix('time', units) if units.si else ''}"
    return e.describe()


def design_json(result: DesignResult) -> dict[str, Any]:
    """The content of design.json (see the module)."""
    spec = result.spec
    units = spec.base.user_units
    env: dict[str, Any] = {k: [float(x) * units.factor(ENVELOPE_KINDS[k]) for x in spec.axes[k]]
                           for k in ENVELOPE_PARAMETERS}  # fmt: skip
    if spec.uncertainty is not None:
        u = spec.uncertainty
        env["uncertainty"] = {"spread": u.spread, "samples": u.samples, "seed": u.seed,
                              "distribution": u.distribution, "coefficients": list(u.coefficients)}  # fmt: skip
        if u.source is not None:
            env["uncertainty"]["spec"] = u.source.to_json_dict()
    s = result.solver
    out = {
        "name": spec.name,
        "controller": {"gains": _gains(result.gains, units)},
        **_worst(result.worst_degree_of_stability, units),
        "worst_at": _at(result.worst_at, units),
        "stable_everywhere": result.stable_everywhere,
        "effort": result.effort.peak,
        "effort_limit": result.effort_limit,
        "effort_limit_from": _effort_from(result, units),
        "effort_detail": _effort_json(result.effort, units),
        "pole_placement": _reference_json(result.pole_placement, units),
        "best_pole_placement": None
        if result.best_pole_placement is None
        else _reference_json(result.best_pole_placement, units),
        "envelope": env,
        "plants": int(np.prod(result.grid_shape)),
        "solver": {
            "method": "screened multistart; log-sum-exp smoothed max (SLSQP); epigraph SLSQP; Nelder-Mead finish",
            "starts": spec.starts,
            "best_start": s.start,
            "evaluations": s.evaluations,
            "seconds": result.seconds,
        },  # fmt: skip
    }
    if units.si:
        out["units"] = {
            "gains": {n: units.unit(GAIN_KINDS[n]) for n in GAIN_NAMES},
            "envelope": {k: units.unit(ENVELOPE_KINDS[k]) for k in ENVELOPE_PARAMETERS},
            "time_constant": "s",
            "worst_degree_of_stability": "per L/U (the model's); worst_degree_of_stability_per_second in 1/s",
            "effort": "rad",
            "leading_ship_abscissa": "1/s",
            "peak_time": "s",
        }
    return out


def map_axes(result: DesignResult) -> tuple[str, ...]:
    """The margin map's axes: the first two ranged envelope parameters (possibly fewer)."""
    return result.spec.ranged[:2]


def margin_map(result: DesignResult, degrees: NDArray) -> NDArray[np.float64]:
    """Degrees of the grid's shape reduced to the map's axes (max over every other axis); with no
    ranged parameter, the degree of each uncertainty sample (or the single plant)."""
    axes = map_axes(result)
    keep = [ENVELOPE_PARAMETERS.index(a) for a in axes]
    if not keep:
        keep = [5]
    drop = tuple(i for i in range(degrees.ndim) if i not in keep)
    return degrees.max(axis=drop) if drop else degrees


def _write_csv(result: DesignResult, path: Path) -> Path:
    axes = map_axes(result)
    maps = {"degree_design": margin_map(result, result.degrees),
            "degree_pole_placement": margin_map(result, result.pole_placement.degrees)}  # fmt: skip
    if result.best_pole_placement is not None:
        maps["degree_best_pole_placement"] = margin_map(result, result.best_pole_placement.degrees)
    units = result.spec.base.user_units
    maps = {k: v * units.factor("rate") for k, v in maps.items()}
    if axes:
        values = [result.spec.axes[a] * units.factor(ENVELOPE_KINDS[a]) for a in axes]
        mesh = np.meshgrid(*values, indexing="ij")
        header = list(axes)
        cols = [m.ravel() for m in mesh]
    else:
        header = ["sample"]
        cols = [np.arange(next(iter(maps.values())).size)]
    with replacing(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header + list(maps))
        for i in range(cols[0].size):
            w.writerow([f"{c[i]:.12g}" for c in cols] + [f"{m.ravel()[i]:.12g}" for m in maps.values()])
    return path


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _plot_map(result: DesignResult, path: Path) -> Path:
    plt = _pyplot()
    fig = margin_map_figure(result)
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


def margin_map_figure(result: DesignResult) -> Any:
    """The margin over the envelope, the design beside pole placement (a matplotlib Figure, open)."""
    plt = _pyplot()
    axes = map_axes(result)
    units = result.spec.base.user_units
    fr = units.factor("rate")
    design = margin_map(result, result.degrees) * fr
    ref = margin_map(result, result.pole_placement.degrees) * fr
    tc = result.pole_placement.time_constant * units.factor("time")
    ru, tu = unit_suffix("rate", units) if units.si else "", unit_suffix("time", units) if units.si else ""
    titles = (f"designed gains (worst {result.worst_degree_of_stability * fr:+.4g}{ru})",
              f"pole placement TC = {tc:.4g}{tu} (worst {result.pole_placement.worst_degree_of_stability * fr:+.4g}{ru})")  # fmt: skip
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True, constrained_layout=True)
    if len(axes) == 2:
        x = result.spec.axes[axes[0]] * units.factor(ENVELOPE_KINDS[axes[0]])
        y = result.spec.axes[axes[1]] * units.factor(ENVELOPE_KINDS[axes[1]])
        vmax = float(np.max(np.abs(np.concatenate([design.ravel(), ref.ravel()]))))
        for ax, data, title in zip(axs, (design, ref), titles, strict=True):
            im = ax.pcolormesh(y, x, data, cmap="RdBu_r", vmin=-vmax, vmax=vmax, shading="nearest")
            if data.min() < 0.0 < data.max():
                ax.contour(y, x, data, levels=[0.0], colors="k", linewidths=1.5)
            ax.set_xlabel(_label(axes[1], units))
            ax.set_title(title, fontsize=10)
        axs[0].set_ylabel(_label(axes[0], units))
        fig.colorbar(
            im, ax=axs, label=f"degree of stability{' [1/s]' if units.si else ''} (worst over the rest of the envelope)"
        )
    elif len(axes) == 1:
        x = result.spec.axes[axes[0]] * units.factor(ENVELOPE_KINDS[axes[0]])
        for ax, data, title in zip(axs, (design, ref), titles, strict=True):
            ax.plot(x, data, "o-")
            ax.axhline(0.0, color="k", lw=0.8)
            ax.set_xlabel(_label(axes[0], units))
            ax.set_title(title, fontsize=10)
        axs[0].set_ylabel("degree of stability")
    else:
        bins = np.linspace(min(design.min(), ref.min()), max(design.max(), ref.max()), 40)
        for ax, data, title in zip(axs, (design, ref), titles, strict=True):
            ax.hist(data.ravel(), bins=bins)
            ax.axvline(0.0, color="k", lw=0.8)
            ax.set_xlabel("degree of stability (one per uncertainty sample)")
            ax.set_title(title, fontsize=10)
        axs[0].set_ylabel("samples")
    fig.suptitle(f"{result.spec.name}: margin over the envelope (negative: stable)")
    return fig


def _plot_rudder(result: DesignResult, path: Path) -> Path:
    plt = _pyplot()
    t = np.linspace(0.0, EFFORT_HORIZON, 1001)
    units = result.spec.base.user_units
    lead = result.spec.base.leading
    fig, axs = plt.subplots(1, 4, figsize=(13, 3.4), sharey=True, constrained_layout=True)
    hist = {"design": rudder_history(lead, result.gains, t),
            f"pole placement TC = {result.pole_placement.time_constant * units.factor('time'):.4g}"
            f"{unit_suffix('time', units) if units.si else ''}":
                rudder_history(lead, result.pole_placement.gains, t)}  # fmt: skip
    for i, (name, _) in enumerate(EFFORT_INITIAL_CONDITIONS):
        for label, d in hist.items():
            axs[i].plot(t * units.factor("time"), d[:, i], label=label)
        axs[i].axhline(result.effort_limit, color="k", ls=":", lw=0.8)
        axs[i].axhline(-result.effort_limit, color="k", ls=":", lw=0.8)
        axs[i].set_title(f"from {name}(0)", fontsize=10)
        axs[i].set_xlabel(f"time [{units.unit('time')}]")
    axs[0].set_ylabel("rudder angle $\\delta$ [rad]")
    axs[0].legend(fontsize=8)
    fig.suptitle(f"leading ship alone: effort {result.effort.peak:.4f} rad (limit {result.effort_limit:.4f})")
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


def write_design(result: DesignResult, out_dir: Union[str, Path], plot: bool = True) -> list[Path]:
    """Write design.json, margin_map.csv and (``plot``) margin_map.png, rudder.png into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    p = out / "design.json"
    write_text(p, json.dumps(design_json(result), indent=2) + "\n")
    files = [p, _write_csv(result, out / "margin_map.csv")]
    if plot:
        files += [_plot_map(result, out / "margin_map.png"), _plot_rudder(result, out / "rudder.png")]
    return files

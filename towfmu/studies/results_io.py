"""Study results as files and text: a region (region.csv, map.csv, region.json, region.png) and a
sweep (sweep.csv, sweep.json, sweep.png).

The results are in the model's units; every number written here is in the base scenario's units
(SI for an SI base: the parameters by :meth:`~towfmu.physics.units.Units.parameter_factor`, the
degree of stability and the critical frequency in 1/s); the JSON's ``units`` names them.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any, Union

import numpy as np

from towfmu.outdir import replacing, write_text
from towfmu.studies.classical import classical_stable
from towfmu.studies.crossing import DIRECTIONS, XTOL
from towfmu.studies.region import RegionResult
from towfmu.studies.sweep import SweepResult

# --------------------------------------------------------------------------- output


def _fmt(x: float) -> str:
    return "" if not np.isfinite(x) else repr(float(x))


def _units_entry(units: Any, names: list[str]) -> dict[str, str]:
    """The unit of each column: the parameters', the degree's and the critical frequency's."""
    out = {n: units.parameter_unit(n) for n in names}
    out["degree_of_stability"] = units.unit("rate")
    out["critical_frequency"] = units.unit("rate")
    return out


def _classical_at_crossings(result: RegionResult) -> list[str]:
    if result.classical is None:
        return [""] * result.value.size
    vals = {n: result.outer_values[result.point, i] for i, n in enumerate(result.outer_names)}
    vals[result.y_name] = result.value
    ok = classical_stable(result.spec.base, vals) if result.value.size else np.zeros(0, bool)
    return ["stable" if s else "unstable" for s in np.broadcast_to(ok, result.value.shape)]


def region_rows(result: RegionResult) -> tuple[list[str], list[list[str]]]:
    """The header and rows of region.csv: one row per crossing, one per point without crossing."""
    units = result.spec.base.user_units
    fo = [units.parameter_factor(n) for n in result.outer_names]
    fy, fr = units.parameter_factor(result.y_name), units.factor("rate")
    ycol = f"{result.y_name}_crit"
    header = [*result.outer_names, ycol, "direction", "status", "critical_frequency", "n_crossings", "classical"]
    crossing_classical = _classical_at_crossings(result)
    counts = np.bincount(result.point, minlength=len(result.outer_values))
    by_point: dict[int, list[int]] = {}
    for c, p in enumerate(result.point):
        by_point.setdefault(int(p), []).append(c)
    rows = []
    for p, coords in enumerate(result.outer_values):
        lead = [_fmt(v * f) for v, f in zip(coords, fo, strict=True)]
        if p in by_point:
            for c in by_point[p]:
                rows.append([*lead, _fmt(result.value[c] * fy), DIRECTIONS[int(result.direction[c])], "crossing",
                             _fmt(result.frequency[c] * fr), str(counts[p]), crossing_classical[c]])  # fmt: skip
        else:
            if result.classical is None:
                cl = ""
            else:
                row = result.classical[p]
                cl = "stable" if row.all() else "unstable" if not row.any() else "mixed"
            rows.append([*lead, "", "", str(result.status[p]), "", "0", cl])
    return header, rows


def write_region(result: RegionResult, out_dir: Union[str, Path], plot: bool = True) -> list[Path]:
    """Write region.csv, map.csv (the scanned degree of stability), region.json and region.png."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    header, rows = region_rows(result)
    path = out / "region.csv"
    with replacing(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    written.append(path)
    path = out / "map.csv"
    units = result.spec.base.user_units
    fo = [units.parameter_factor(n) for n in result.outer_names]
    fy, fr = units.parameter_factor(result.y_name), units.factor("rate")
    with replacing(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow([*result.outer_names, result.y_name, "degree_of_stability", "classical"])
        for p, coords in enumerate(result.outer_values):
            lead = [_fmt(v * f) for v, f in zip(coords, fo, strict=True)]
            for j, yv in enumerate(result.y):
                cl = "" if result.classical is None else ("stable" if result.classical[p, j] else "unstable")
                w.writerow([*lead, _fmt(yv * fy), _fmt(result.degree[p, j] * fr), cl])
    written.append(path)
    path = out / "region.json"
    write_text(path, json.dumps(region_summary(result), indent=2) + "\n")
    written.append(path)
    if plot:
        from towfmu.studies.plots import plot_region

        written.append(plot_region(result, out / "region.png"))
    return written


def region_summary(result: RegionResult) -> dict[str, Any]:
    """A JSON-able summary: the spec, the base scenario, the options, the counts and the timing."""
    counts = {s: int(np.sum(result.status == s)) for s in ("crossing", "stable throughout", "unstable throughout")}
    return {
        "spec": result.spec.source,
        "base": result.spec.base.source,
        "method": result.method,
        "extraction": result.extra.get("extraction") if result.method == "cosim" else None,
        "root": result.root,
        "solver": result.solver,
        "xtol": XTOL * result.spec.base.user_units.parameter_factor(result.y_name) if result.root == "exact" else None,
        "outer_parameters": list(result.outer_names),
        "scanned_parameter": result.y_name,
        "points": len(result.outer_values),
        "crossings": int(result.value.size),
        "status_counts": counts,
        "classical_vs_coupled": result.classical_differs(),
        "elapsed_s": result.elapsed,
        "executor": result.executor,
        "units": _units_entry(result.spec.base.user_units, [*result.outer_names, result.y_name]),
    }


def describe_region(result: RegionResult) -> str:
    """A few lines for the terminal (:func:`towfmu.presentation.studies.region_text`)."""
    from towfmu.presentation.studies import region_text

    return region_text(result)


def _nan_or(fn: Any, d: Any) -> float | None:
    """fn over the computed points (an interrupted sweep leaves NaN), None when there are none."""
    return float(fn(d)) if np.any(~np.isnan(d)) else None


def write_sweep(result: SweepResult, out_dir: Union[str, Path], plot: bool = True) -> list[Path]:
    """Write sweep.csv, sweep.json and (unless ``plot`` is False) sweep.png into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = [a.name for a in result.spec.series]
    units = result.spec.base.user_units
    fs = {n: units.parameter_factor(n) for n in names}
    fx, fr = units.parameter_factor(result.spec.vary.name), units.factor("rate")
    path = out / "sweep.csv"
    with replacing(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow([*names, result.spec.vary.name, "degree_of_stability", "critical_frequency", "verdict"])
        for c, combo in enumerate(result.combinations):
            for j, x in enumerate(result.x):
                d = result.degree[c, j]
                if np.isnan(d):  # not computed (an interrupted sweep)
                    continue
                verdict = "stable" if d < -1e-9 else "unstable" if d > 1e-9 else "marginal"
                w.writerow([*(repr(combo[n] * fs[n]) for n in names), repr(float(x) * fx), repr(float(d) * fr),
                            repr(float(result.frequency[c, j]) * fr), verdict])  # fmt: skip
    files = [path]
    path = out / "sweep.json"
    summary = sweep_summary(result)
    write_text(path, json.dumps(summary, indent=2) + "\n")
    files.append(path)
    if plot:
        from towfmu.studies.plots import plot_sweep

        files.append(plot_sweep(result, out / "sweep.png"))
    return files


def sweep_summary(result: SweepResult) -> dict[str, Any]:
    """sweep.json: the spec, the base, per curve its zero crossings and degree range, in the base's units."""
    names = [a.name for a in result.spec.series]
    units = result.spec.base.user_units
    fs = {n: units.parameter_factor(n) for n in names}
    fx, fr = units.parameter_factor(result.spec.vary.name), units.factor("rate")
    return {
        "spec": result.spec.source,
        "base": result.spec.base.source,
        "method": result.method,
        "extraction": result.extraction if result.method == "cosim" else None,
        "curves": [
            {
                "series": {n: v * fs[n] for n, v in combo.items()},
                "zero_crossings": [{**z, "value": z["value"] * fx} for z in zc],
                "max_degree": _nan_or(lambda a: np.nanmax(a) * fr, d),
                "min_degree": _nan_or(lambda a: np.nanmin(a) * fr, d),
            }
            for combo, zc, d in zip(result.combinations, result.zero_crossings(), result.degree, strict=False)
        ],  # fmt: skip
        "points": int(result.degree.size),
        "elapsed_s": result.elapsed,
        "executor": result.executor,
        "units": _units_entry(units, [*names, result.spec.vary.name]),
    }


def describe_sweep(result: SweepResult) -> str:
    """A few lines for the terminal (:func:`towfmu.presentation.studies.sweep_text`)."""
    from towfmu.presentation.studies import sweep_text

    return sweep_text(result)

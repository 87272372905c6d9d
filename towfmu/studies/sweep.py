"""Sweeps: the degree of stability against one parameter, one curve per series combination.

    python -m towfmu.sweep SPEC.json [--out DIR] [--method analytic|cosim] [--workers N] [--dask ADDRESS]

Writes ``DIR/sweep.csv`` (one row per point: the series parameters, the varied one,
``degree_of_stability`` [per nondimensional time], ``critical_frequency`` (|Im| of the critical
eigenvalue, rad per nondimensional time) and ``verdict``), ``DIR/sweep.json`` (the spec, the base, the
zero crossings by linear interpolation, the timing) and ``DIR/sweep.png`` (like the thesis' Appendices
A-C). The thesis' Appendices I, J, K are ``scenarios/studies/appendix_{i,j,k}.json``.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np
from numpy.typing import NDArray

from towfmu.errors import FmuMissingError
from towfmu.studies.executors import Executor, make_executor
from towfmu.studies.parameters import ModelSpec, get_model
from towfmu.studies.spec import (
    StudyArgumentParser,
    SweepSpec,
    add_execution_options,
    executor_from_args,
    load_spec,
    output_dir,
    run_cli,
)

__all__ = ["CHUNK_POINTS", "SweepResult", "describe_sweep", "main", "run_sweep", "sweep_task", "write_sweep"]

#: Points per task: analytic (batched) and cosim (one linearisation each).
CHUNK_POINTS = {"analytic": 20000, "cosim": 4}
PROG = "python -m towfmu.sweep"


def sweep_task(model_spec: ModelSpec, names: tuple[str, ...], values: NDArray) -> tuple[NDArray, NDArray]:
    """(degree, critical frequency) at the points ``values`` (k, len(names)), with the model of
    ``model_spec`` (created once per worker process and reused)."""
    model = get_model(model_spec)
    return model.spectrum({n: values[:, i] for i, n in enumerate(names)})


@dataclass
class SweepResult:
    """A computed sweep: ``combinations`` (the series values of each curve), ``x`` (n,) the varied
    parameter, ``degree`` and ``frequency`` (n_curves, n) [per nondimensional time, rad per
    nondimensional time]; ``elapsed`` [s]; ``executor``."""

    spec: SweepSpec
    method: str
    combinations: list[dict[str, float]]
    x: NDArray
    degree: NDArray
    frequency: NDArray
    elapsed: float = 0.0
    executor: str = ""
    extraction: str = "derivatives"

    def zero_crossings(self) -> list[list[dict[str, Any]]]:
        """Per curve, the sign changes of the degree along x by linear interpolation (as the
        thesis read them off its plots): [{"value", "direction"}]."""
        out = []
        for d in self.degree:
            j = np.nonzero((d[1:] > 0.0) != (d[:-1] > 0.0))[0]
            cur = []
            for k in j:
                x0, x1, d0, d1 = self.x[k], self.x[k + 1], d[k], d[k + 1]
                cur.append({"value": float(x0 - d0 * (x1 - x0) / (d1 - d0)),
                            "direction": "stable->unstable" if d1 > d0 else "unstable->stable"})  # fmt: skip
            out.append(cur)
        return out


def run_sweep(
    spec: SweepSpec,
    *,
    method: Optional[str] = None,
    executor: Optional[Executor] = None,
    fmu_dir: Optional[Union[str, Path]] = None,
    extraction: Optional[str] = None,
) -> SweepResult:
    """Evaluate a sweep (the spec's method unless overridden); identical results on every executor."""
    method = method or spec.method
    t0 = time.perf_counter()
    combos = spec.combinations()
    names = tuple(a.name for a in spec.series) + (spec.vary.name,)
    rows = [[*c.values(), x] for c in combos for x in spec.vary.values]
    pts = np.array(rows, dtype=float).reshape(len(rows), len(names))
    mspec = ModelSpec.of(method, spec.base, None if fmu_dir is None else str(fmu_dir), extraction or spec.extraction)
    size = CHUNK_POINTS[method]
    tasks = [(mspec, names, pts[s : s + size]) for s in range(0, len(pts), size)]
    own = executor is None
    ex = executor if executor is not None else make_executor()
    try:
        parts = ex.map(sweep_task, tasks, desc=f"sweep {spec.name}")
    finally:
        if own:
            ex.close()
    shape = (len(combos), len(spec.vary))
    degree = np.concatenate([np.ravel(p[0]) for p in parts]).reshape(shape)
    freq = np.concatenate([np.ravel(p[1]) for p in parts]).reshape(shape)
    return SweepResult(spec, method, combos, spec.vary.values, degree, freq, time.perf_counter() - t0, ex.description,
                       mspec.extraction)  # fmt: skip


def write_sweep(result: SweepResult, out_dir: Union[str, Path], plot: bool = True) -> list[Path]:
    """Write sweep.csv, sweep.json and (unless ``plot`` is False) sweep.png into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = [a.name for a in result.spec.series]
    path = out / "sweep.csv"
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow([*names, result.spec.vary.name, "degree_of_stability", "critical_frequency", "verdict"])
        for c, combo in enumerate(result.combinations):
            for j, x in enumerate(result.x):
                d = result.degree[c, j]
                verdict = "stable" if d < -1e-9 else "unstable" if d > 1e-9 else "marginal"
                w.writerow([*(repr(combo[n]) for n in names), repr(float(x)), repr(float(d)),
                            repr(float(result.frequency[c, j])), verdict])  # fmt: skip
    files = [path]
    path = out / "sweep.json"
    summary = {
        "spec": result.spec.source,
        "base": result.spec.base.source,
        "method": result.method,
        "extraction": result.extraction if result.method == "cosim" else None,
        "curves": [
            {"series": combo, "zero_crossings": zc, "max_degree": float(np.max(d)), "min_degree": float(np.min(d))}
            for combo, zc, d in zip(result.combinations, result.zero_crossings(), result.degree, strict=False)
        ],  # fmt: skip
        "points": int(result.degree.size),
        "elapsed_s": result.elapsed,
        "executor": result.executor,
    }
    path.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    files.append(path)
    if plot:
        from towfmu.studies.plots import plot_sweep

        files.append(plot_sweep(result, out / "sweep.png"))
    return files


def describe_sweep(result: SweepResult) -> str:
    """A few lines for the terminal: per curve, the range of the degree and its zero crossings."""
    s = result.spec
    lines = [f"sweep {s.name}: degree of stability against {s.vary.name} ({len(s.vary)} values, "
             f"{len(result.combinations)} curve(s)); {result.method}, {result.elapsed:.2f} s on {result.executor}"]  # fmt: skip
    for combo, zc, d in zip(result.combinations, result.zero_crossings(), result.degree, strict=False):
        label = ", ".join(f"{k} = {v:g}" for k, v in combo.items()) or "base"
        cross = "; ".join(f"{c['direction']} at {s.vary.name} = {c['value']:.5g}" for c in zc) or (
            "stable throughout" if np.all(d < 0) else "unstable throughout" if np.all(d > 0) else "no sign change"
        )
        lines.append(f"  {label}: degree in [{d.min():.4g}, {d.max():.4g}]; {cross}")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m towfmu.sweep``."""
    p = StudyArgumentParser(
        prog=PROG,
        description=(
            "Degree of stability (largest real part of the 8x8's eigenvalues; positive is unstable) against one "
            "parameter (l, T, TC, xp1, xp2 or a ship coefficient) for one or more values of the others, from a sweep "
            "spec. Writes DIR/sweep.csv, DIR/sweep.json and DIR/sweep.png. Exit status: 0 done, 1 could not run, "
            "2 invalid input."
        ),
        epilog="Example: python -m towfmu.sweep scenarios/studies/appendix_i.json --out results/appendix_i",
    )
    p.add_argument("spec", metavar="SPEC", help="sweep spec JSON (e.g. scenarios/studies/appendix_i.json)")
    add_execution_options(p)
    return p


def _run(args: argparse.Namespace) -> tuple[str, list[Path]]:
    spec = load_spec(args.spec, kind="sweep")
    out = output_dir(args, spec.name)
    with executor_from_args(args) as ex:
        try:
            result = run_sweep(spec, method=args.method, executor=ex, fmu_dir=args.fmu_dir, extraction=args.extraction)  # type: ignore[arg-type]
        except ImportError as exc:
            raise FmuMissingError(f"method: the co-simulation extractor is not available ({exc})") from None
    return describe_sweep(result), write_sweep(result, out, plot=not args.no_plot)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``python -m towfmu.sweep``; returns the exit status."""
    return run_cli(build_parser(), argv, _run)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

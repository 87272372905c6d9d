"""Sweeps: the degree of stability against one parameter, one curve per series combination.

    python -m towfmu sweep SPEC.json [--out DIR] [--method analytic|cosim] [--workers N] [--dask ADDRESS]

Writes ``DIR/sweep.csv`` (one row per point: the series parameters, the varied one,
``degree_of_stability`` [per nondimensional time], ``critical_frequency`` (|Im| of the critical
eigenvalue, rad per nondimensional time) and ``verdict``), ``DIR/sweep.json`` (the spec, the base, the
zero crossings by linear interpolation, the timing) and ``DIR/sweep.png`` (like the thesis' Appendices
A-C). The thesis' Appendices I, J, K are ``scenarios/studies/appendix_{i,j,k}.json``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np
from numpy.typing import NDArray

from towfmu.errors import Interrupted
from towfmu.studies.executors import Executor, make_executor
from towfmu.studies.parameters import ModelSpec, get_model
from towfmu.studies.spec import (
    SweepSpec,
)

__all__ = ["CHUNK_POINTS", "SweepResult", "run_sweep", "sweep_task"]

#: Points per task: analytic (batched) and cosim (one linearisation each).
CHUNK_POINTS = {"analytic": 20000, "cosim": 4}
PROG = "towfmu sweep"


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
    interrupted: Optional[Interrupted] = None
    try:
        parts = ex.map(sweep_task, tasks, desc=f"sweep {spec.name}")
    except Interrupted as exc:  # keep the points done: NaN where a task did not finish
        interrupted = exc
        parts = list(exc.partial or [None] * len(tasks))
    finally:
        if own:
            ex.close()
    shape = (len(combos), len(spec.vary))
    parts = [p if p is not None else (np.full(len(t[2]), np.nan),) * 2 for p, t in zip(parts, tasks, strict=True)]
    degree = np.concatenate([np.ravel(p[0]) for p in parts]).reshape(shape)
    freq = np.concatenate([np.ravel(p[1]) for p in parts]).reshape(shape)
    result = SweepResult(spec, method, combos, spec.vary.values, degree, freq, time.perf_counter() - t0,
                         ex.description, mspec.extraction)  # fmt: skip
    if interrupted is not None:
        interrupted.partial = result
        raise interrupted
    return result

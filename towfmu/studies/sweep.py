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
from typing import TYPE_CHECKING, Any, Optional, Union

import numpy as np
from numpy.typing import NDArray

from towfmu.errors import Interrupted
from towfmu.physics.units import Units
from towfmu.presentation.result_view import ResultView
from towfmu.studies.executors import Executor, make_executor
from towfmu.studies.parameters import ModelSpec, get_model
from towfmu.studies.spec import (
    SweepSpec,
)

if TYPE_CHECKING:
    import pandas
    from matplotlib.figure import Figure

__all__ = ["CHUNK_POINTS", "SweepResult", "run_sweep", "sweep_task"]

#: Points per task: analytic (batched) and cosim (one linearisation each).
CHUNK_POINTS = {"analytic": 20000, "cosim": 4}
PROG = "towfmu sweep"


def sweep_task(model_spec: ModelSpec, names: tuple[str, ...], values: NDArray) -> tuple[NDArray, NDArray]:
    """(degree, critical frequency) at the points ``values`` (k, len(names)), with the model of
    ``model_spec`` (created once per worker process and reused)."""
    model = get_model(model_spec)
    return model.spectrum({n: values[:, i] for i, n in enumerate(names)})


@dataclass(eq=False, repr=False)
class SweepResult(ResultView):
    """A computed sweep, in the model's units (``to_json_dict``/``to_pandas``: the base's).

    Attributes
    ----------
    combinations : list of dict
        The series parameters' values of each curve (one empty dict without series).
    x : ndarray, shape (n,)
        The varied parameter's values [model units].
    degree : ndarray, shape (n_curves, n)
        The degree of stability at each point [per L/U] (NaN: not computed).
    frequency : ndarray, shape (n_curves, n)
        |Im| of the critical eigenvalue [rad per L/U].
    elapsed : float
        Wall time [s]; ``executor`` where it ran.

    Examples
    --------
    >>> res = towfmu.sweep({"base": "unstable", "vary": {"parameter": "tc", "values": [0.5, 2.0]}})
    >>> res.to_pandas().columns.tolist(), res.units["degree"]
    (['tc', 'degree', 'frequency'], 'U/L')
    """

    spec: SweepSpec
    method: str
    combinations: list[dict[str, float]]
    x: NDArray
    degree: NDArray
    frequency: NDArray
    elapsed: float = 0.0
    executor: str = ""
    extraction: str = "derivatives"

    def _user_units(self) -> Units:
        return self.spec.base.user_units

    def _unit_kinds(self) -> dict[str, str]:
        names = [a.name for a in self.spec.series] + [self.spec.vary.name]
        return {**{n: f"parameter:{n}" for n in names}, "x": f"parameter:{self.spec.vary.name}",
                "degree": "rate", "frequency": "rate", "elapsed": "literal:s"}  # fmt: skip

    def _summary(self) -> dict[str, Any]:
        fr = self._user_units().factor("rate")
        d = self.degree[np.isfinite(self.degree)] * fr
        crossings = sum(len(c) for c in self.zero_crossings())
        return {"name": self.spec.name, "vary": self.spec.vary.name, "points": int(self.x.size),
                "curves": len(self.combinations), "method": self.method,
                "degree": f"[{d.min():.4g}, {d.max():.4g}]" if d.size else "none computed",
                "zero_crossings": crossings, "elapsed": self.elapsed}  # fmt: skip

    def to_json_dict(self) -> dict[str, Any]:
        """``sweep.json`` (:func:`towfmu.studies.results_io.sweep_summary`), in the base's units."""
        from towfmu.studies.results_io import sweep_summary

        return sweep_summary(self)

    def to_pandas(self) -> pandas.DataFrame:
        """One row per point: the series parameters, the varied one, ``degree`` and ``frequency``
        (the base scenario's units)."""
        import pandas

        u = self._user_units()
        fx, fr = u.parameter_factor(self.spec.vary.name), u.factor("rate")
        rows = []
        for c, combo in enumerate(self.combinations):
            for j, x in enumerate(self.x):
                rows.append({**{k: v * u.parameter_factor(k) for k, v in combo.items()},
                             self.spec.vary.name: float(x) * fx, "degree": float(self.degree[c, j]) * fr,
                             "frequency": float(self.frequency[c, j]) * fr})  # fmt: skip
        return pandas.DataFrame(rows)

    def plot(self) -> Figure:
        """The degree of stability against the varied parameter, one curve per combination (the
        figure ``towfmu sweep`` writes; a matplotlib Figure)."""
        from towfmu.studies.plots import sweep_figure

        return sweep_figure(self)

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

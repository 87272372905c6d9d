"""Stability regions: where the degree of stability changes sign, in one parameter, over others.

For each *outer point* (a combination of the ``family`` parameters and one ``x`` value) the degree
of stability is scanned on the ``y`` grid (one batched evaluation for the closed form); every sign
change brackets a crossing, which is then found

* ``root="exact"`` (default): by a bracketing root finder on the degree of stability itself, to
  :data:`XTOL` in y. ``solver="batched"`` refines all brackets at once with
  ``scipy.optimize.elementwise.find_root`` (Chandrupatla's method, the vectorised counterpart of
  Brent's: inverse quadratic interpolation safeguarded by bisection); ``solver="brentq"`` calls
  ``scipy.optimize.brentq`` per bracket. ``"auto"``: batched for the closed form, brentq for the
  co-simulation (one FMU linearisation per evaluation either way).
* ``root="grid"``: as the thesis' Appendix L, by linear interpolation of the degree between the two
  grid points of each sign change (``H_old * H_new <= 0``), which reproduces the thesis' values.

Every crossing is reported, with its direction as y increases (``stable->unstable`` or
``unstable->stable``) and the frequency |Im| of the critical eigenvalue there (0: a real eigenvalue
crosses, a divergence; > 0: a complex pair crosses, an oscillatory loss of stability, where limit
cycles are to be expected). An outer point with no sign change is ``stable throughout`` or
``unstable throughout`` the y range. Two crossings closer than one y step are missed (they cancel in
the scan): refine the grid where the map shows a narrow tongue.

For a pair where neither parameter is TC (e.g. xp1 x xp2 at fixed l, T, TC) the same holds: the
crossings are exact boundary points in the second parameter, and the scan itself is the degree of
stability map, written to ``map.csv`` and drawn with its zero contour (see :mod:`towfmu.studies.plots`).

The classical criteria (the trailing ship alone, :mod:`towfmu.criteria`) are evaluated on the same
grid; :func:`classical_vs_coupled` compares the two verdicts for one scenario.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional, Union

import numpy as np
from numpy.typing import NDArray

from towfmu.errors import Interrupted, ScenarioError
from towfmu.physics.units import Units
from towfmu.presentation.result_view import ResultView
from towfmu.studies.classical import classical_stable
from towfmu.studies.crossing import crossings
from towfmu.studies.executors import Executor, make_executor
from towfmu.studies.parameters import ModelSpec, get_model, parameter
from towfmu.studies.spec import (
    ROOTS,
    SOLVERS,
    RegionSpec,
    parse_spec,
)

if TYPE_CHECKING:
    import pandas
    from matplotlib.figure import Figure

#: The status of an outer point that an interrupt left undone.
NOT_COMPUTED = "not computed (interrupted)"
#: Model evaluations per task for the closed form (a task is a chunk of outer points).
CHUNK_EVALUATIONS = 16384


def region_task(
    model_spec: ModelSpec,
    outer_names: tuple[str, ...],
    outer_values: NDArray,
    y_name: str,
    y: NDArray,
    root: str,
    solver: str,
) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
    """One task (a chunk of outer points, (k, len(outer_names))): :func:`crossings` with the model of
    ``model_spec`` (created once per worker process and reused)."""
    model = get_model(model_spec)
    outer = {n: outer_values[:, i] for i, n in enumerate(outer_names)}
    return crossings(model, outer, y_name, y, root, solver)


# --------------------------------------------------------------------------- the region


@dataclass(eq=False, repr=False)
class RegionResult(ResultView):
    """A computed region, in the model's units (``to_json_dict``/``to_pandas``: the base's).

    outer_names / outer_values (n, m): the outer points (family parameters, then x); y_name, y (ny,);
    degree (n, ny): the scan (the degree of stability map); point, value, direction, frequency (c,):
    the crossings (point index, y at the crossing, +1 stable->unstable / -1, |Im| of the critical
    eigenvalue); status (n,): "crossing", "stable throughout" or "unstable throughout";
    classical (n, ny) bool or None: the classical verdict on the grid; elapsed [s]; executor.

    Examples
    --------
    >>> reg = towfmu.stability_region({"base": "unstable", "x": {"parameter": "length", "values": [1.0]},
    ...                                "y": {"parameter": "tc", "start": 0.2, "stop": 4.0, "step": 0.2}}, workers=1)
    >>> [round(float(v), 4) for v in reg.value], reg.units["value"]
    ([1.0037], 'L/U')
    """

    spec: RegionSpec
    method: str
    root: str
    solver: str
    outer_names: tuple[str, ...]
    outer_values: NDArray
    y_name: str
    y: NDArray
    degree: NDArray
    point: NDArray
    value: NDArray
    direction: NDArray
    frequency: NDArray
    status: NDArray
    classical: Optional[NDArray]
    elapsed: float = 0.0
    executor: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def family_names(self) -> tuple[str, ...]:
        """The family parameters (the outer names but x)."""
        return self.outer_names[:-1]

    def crossings_at(self, **point: float) -> list[float]:
        """The crossing values at the outer point with these parameter values (canonical names or
        aliases; unnamed family parameters match any value), ascending."""
        mask = np.ones(len(self.outer_values), dtype=bool)
        for key, v in point.items():
            i = self.outer_names.index(parameter(key).name)
            mask &= np.isclose(self.outer_values[:, i], v, rtol=0.0, atol=1e-12)
        idx = np.nonzero(mask)[0]
        if idx.size == 0:
            raise KeyError(f"no outer point with {point}")
        return [float(x) for x in self.value[np.isin(self.point, idx)]]

    def classical_differs(self) -> dict[str, int]:
        """Grid counts: classical stable & coupled unstable ("classical_misses"), classical unstable
        & coupled stable ("classical_pessimistic"), and the grid size ("points")."""
        if self.classical is None:
            return {}
        coupled_stable = self.degree < 0.0
        return {
            "classical_misses": int(np.sum(self.classical & ~coupled_stable)),
            "classical_pessimistic": int(np.sum(~self.classical & coupled_stable)),
            "points": int(self.degree.size),
        }

    def _user_units(self) -> Units:
        return self.spec.base.user_units

    def _unit_kinds(self) -> dict[str, str]:
        names = [*self.outer_names, self.y_name]
        return {**{n: f"parameter:{n}" for n in names}, "value": f"parameter:{self.y_name}",
                "y": f"parameter:{self.y_name}", "degree": "rate", "frequency": "rate",
                "elapsed": "literal:s"}  # fmt: skip

    def _summary(self) -> dict[str, Any]:
        counts = {f"points_{st.replace(' ', '_')}": int(np.sum(self.status == st))
                  for st in ("stable throughout", "unstable throughout")}  # fmt: skip
        return {"name": self.spec.name, "scanned": self.y_name, "over": ", ".join(self.outer_names),
                "points": len(self.outer_values), "crossings": int(self.value.size), **counts,
                "method": self.method, "root": self.root, "elapsed": self.elapsed}  # fmt: skip

    def to_json_dict(self) -> dict[str, Any]:
        """``region.json`` (:func:`towfmu.studies.results_io.region_summary`) plus the crossings, in
        the base's units."""
        from towfmu.studies.results_io import region_summary

        df = self._crossing_rows()
        return {**region_summary(self), "crossing_rows": df}

    def _crossing_rows(self) -> list[dict[str, Any]]:
        u = self._user_units()
        fy, fr = u.parameter_factor(self.y_name), u.factor("rate")
        rows = []
        for c, p in enumerate(self.point):
            coords = self.outer_values[int(p)]
            rows.append({**{n: float(v) * u.parameter_factor(n) for n, v in zip(self.outer_names, coords, strict=True)},
                         f"{self.y_name}_crit": float(self.value[c]) * fy, "direction": int(self.direction[c]),
                         "critical_frequency": float(self.frequency[c]) * fr})  # fmt: skip
        return rows

    def to_pandas(self) -> pandas.DataFrame:
        """One row per crossing: the outer point's parameters, ``<y>_crit``, ``direction`` (+1
        stable->unstable) and ``critical_frequency`` (the base scenario's units)."""
        import pandas

        cols = [*self.outer_names, f"{self.y_name}_crit", "direction", "critical_frequency"]
        return pandas.DataFrame(self._crossing_rows(), columns=cols)

    def plot(self) -> Figure:
        """The region's figure (the one ``towfmu region`` writes; a matplotlib Figure)."""
        from towfmu.studies.plots import region_figure

        return region_figure(self)


def _chunks(n: int, size: int) -> list[tuple[int, int]]:
    return [(s, min(n, s + size)) for s in range(0, n, size)]


def find_region(
    spec: RegionSpec,
    *,
    method: Optional[str] = None,
    root: Optional[str] = None,
    solver: Optional[str] = None,
    executor: Optional[Executor] = None,
    fmu_dir: Optional[Union[str, Path]] = None,
    extraction: Optional[str] = None,
) -> RegionResult:
    """Compute a region (see the module docstring); the spec's method/root/solver unless overridden.

    executor: where the tasks run (default: inline for a single task, else a local process pool,
    closed afterwards). The chunking depends on the spec and method only, so every executor gives
    identical results.
    """
    method = method or spec.method
    root = root or spec.root
    solver = solver or spec.solver
    if root not in ROOTS:
        raise ScenarioError("root", f"unknown root {root!r}; known: {', '.join(ROOTS)}")
    if solver not in SOLVERS:
        raise ScenarioError("solver", f"unknown solver {solver!r}; known: {', '.join(SOLVERS)}")
    t0 = time.perf_counter()
    names = tuple(a.name for a in spec.family) + (spec.x.name,)
    rows = [[*combo.values(), xv] for combo in spec.combinations() for xv in spec.x.values]
    outer = np.array(rows, dtype=float).reshape(len(rows), len(names))
    y = spec.y.values
    mspec = ModelSpec.of(method, spec.base, None if fmu_dir is None else str(fmu_dir), extraction or spec.extraction)
    per_task = max(1, CHUNK_EVALUATIONS // y.size) if method == "analytic" else 1
    tasks = [(mspec, names, outer[s:e], spec.y.name, y, root, solver) for s, e in _chunks(len(outer), per_task)]
    own = executor is None
    ex = executor if executor is not None else make_executor()
    interrupted: Optional[Interrupted] = None
    try:
        parts = ex.map(region_task, tasks, desc=f"region {spec.name}")
    except Interrupted as exc:  # keep the outer points done; the others are "not computed"
        interrupted = exc
        parts = list(exc.partial or [None] * len(tasks))
    finally:
        if own:
            ex.close()
    chunks = _chunks(len(outer), per_task)
    parts = [p if p is not None else _not_computed(e - s, y.size) for p, (s, e) in zip(parts, chunks, strict=True)]
    degree = np.concatenate([p[0] for p in parts], axis=0)
    offsets = np.cumsum([0] + [e - s for s, e in chunks])[:-1]
    point = np.concatenate([p[1] + off for p, off in zip(parts, offsets, strict=False)]).astype(np.intp)
    value = np.concatenate([p[2] for p in parts])
    direction = np.concatenate([p[3] for p in parts]).astype(int)
    frequency = np.concatenate([p[4] for p in parts])
    order = np.lexsort((value, point))
    point, value, direction, frequency = point[order], value[order], direction[order], frequency[order]
    counts = np.bincount(point, minlength=len(outer))
    status = np.where(counts > 0, "crossing", np.where(degree[:, 0] > 0.0, "unstable throughout", "stable throughout"))
    status = np.where(np.isnan(degree[:, 0]), NOT_COMPUTED, status)
    classical = None
    if spec.classical:
        vals = {n: outer[:, i, None] for i, n in enumerate(names)}
        vals[spec.y.name] = y[None, :]
        classical = np.array(np.broadcast_to(classical_stable(spec.base, vals), degree.shape))
    result = RegionResult(
        spec=spec, method=method, root=root, solver=solver, outer_names=names, outer_values=outer,
        y_name=spec.y.name, y=y, degree=degree, point=point, value=value, direction=direction,
        frequency=frequency, status=status.astype(object), classical=classical,
        elapsed=time.perf_counter() - t0, executor=ex.description, extra={"extraction": mspec.extraction},
    )  # fmt: skip
    if interrupted is not None:
        interrupted.partial = result
        raise interrupted
    return result


def _not_computed(k: int, ny: int) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
    """A task's result for ``k`` outer points that an interrupt left undone: NaN degrees, no crossings."""
    empty = np.zeros(0)
    return np.full((k, ny), np.nan), empty.astype(np.intp), empty, empty.astype(int), empty


# --------------------------------------------------------------------------- scripted use, CLI


def figure14_spec(
    tensions: Sequence[float] = (0.005, 0.0075, 0.01),
    lengths: Union[Sequence[float], NDArray] = tuple(np.round(0.1 + 0.01 * np.arange(191), 12)),
    tc: Union[tuple[float, float, float], Sequence[float], NDArray] = (0.1, 2.0, 0.01),
    root: str = "exact",
    name: str = "region",
    base: Any = None,
    **fixed: float,
) -> RegionSpec:
    """The spec of a Figure 14-like region: critical TC against l, one curve per tension.

    tc: (start, stop, step) or the grid values; fixed: other parameters (e.g. ``xp2=0.3``).
    """
    if isinstance(tc, tuple) and len(tc) == 3:
        y: dict[str, Any] = {"parameter": "tc", "start": tc[0], "stop": tc[1], "step": tc[2]}
    else:
        y = {"parameter": "tc", "values": [float(v) for v in tc]}
    data: dict[str, Any] = {
        "study": "region",
        "name": name,
        "x": {"parameter": "length", "values": [float(v) for v in lengths]},
        "y": y,
        "family": {"tension": [float(t) for t in tensions]},
        "root": root,
    }
    if fixed:
        data["fixed"] = dict(fixed)
    if base is not None:
        data["base"] = base
    return parse_spec(data, origin="<figure14>", kind="region", base_dir=Path.cwd())  # type: ignore[return-value]

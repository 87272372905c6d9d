"""Coefficient uncertainty: what 10-30 % errors in the hydrodynamic derivatives do to the verdict.

The uncertain parameters (by default the hydrodynamic derivatives Yv, Yr, Nv, Nr, Yvdot, Yrdot,
Nvdot, Nrdot of both ships and the leading ship's rudder Ydelta, Ndelta) are sampled around the
scenario's values, relative to them: p = p0 (1 + e), with e

* ``normal``: e ~ N(0, s^2), s the *spread* (a relative standard deviation), or e ~ N(0, C) with a
  relative covariance C given in the spec file;
* ``uniform``: e ~ U(-s, s), s the relative half-width.

Every sample's degree of stability (the largest real part of the closed-form 8x8's eigenvalues,
:mod:`towfmu.linear.closed_form`, batched; per time unit L/U) is computed; the probability of
instability P(D > 0) comes with its 95 % Wilson interval (and the Clopper-Pearson one). The gains:
``retune`` (default) places the autopilot's poles on each sample's own coefficients (the same TC:
the autopilot designer had the sample's coefficients), ``nominal`` keeps the gains designed on the
scenario's coefficients (the ship differs from the model the autopilot was designed on).

Also: the histogram of D; the critical TC of the first ``tc_samples`` samples (the crossing in TC
nearest the scenario's, by the shared finder :mod:`towfmu.studies.crossing`); Sobol first- and
total-order indices of D (SALib's Saltelli/Sobol' sampling and estimator, independent marginals);
and a probability-of-instability map over (l, TC) or (T, TC), common random numbers at every point.

Reproducibility: the samples of chunk i come from ``SeedSequence(seed, spawn_key=(i,))`` and the
chunks depend on the sample count only, so the local pool, a Dask cluster and this process give
bit-identical results. Nondimensional throughout (conversion belongs at the edges).

The spec is :mod:`towfmu.studies.uncertainty_spec`, the intervals and quantiles
:mod:`towfmu.studies.sample_stats`, the SALib wrapper :mod:`towfmu.studies.sobol`; their names are
re-exported here.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Optional

import numpy as np
from numpy.typing import NDArray

from towfmu.control.gains import CONTROLLABILITY_TOL, controllability_ratio, plant_matrices, pole_placement_gains
from towfmu.errors import ScenarioError
from towfmu.physics.units import NONDIMENSIONAL_UNITS, Units
from towfmu.presentation.result_view import ResultView
from towfmu.scenario import Scenario, parse_scenario
from towfmu.studies.sample_stats import clopper_pearson, histogram, quantiles, wilson_interval
from towfmu.studies.sobol import sobol_indices
from towfmu.studies.uncertainty_spec import (
    CLARKE_CAP,
    DEFAULT_PARAMETERS,
    DEFAULT_SPREAD,
    DISTRIBUTIONS,
    GAIN_MODES,
    UncertaintySpec,
    clarke_spread,
    for_chain,
    load_uncertainty_spec,
    parse_spread,
)

if TYPE_CHECKING:
    import pandas
    from matplotlib.figure import Figure

__all__ = [
    "CHUNK_SAMPLES",
    "CLARKE_CAP",
    "DEFAULT_PARAMETERS",
    "DEFAULT_SOBOL_N",
    "SOBOL_OUTPUTS",
    "DEFAULT_SPREAD",
    "DISTRIBUTIONS",
    "FAILURE_REASONS",
    "GAIN_MODES",
    "RegionProbability",
    "SampleModel",
    "UncertaintyResult",
    "UncertaintySpec",
    "clarke_spread",
    "clopper_pearson",
    "critical_tc_samples",
    "check_nominal",
    "draw_samples",
    "failure_codes",
    "load_uncertainty_spec",
    "parse_spread",
    "probability_region",
    "run_uncertainty",
    "sobol_indices",
    "wilson_interval",
]

#: Samples per task (the chunks depend on the sample count only: bit-identical on any executor).
CHUNK_SAMPLES = 25_000
#: The Sobol indices are computed for these functions of the degree of stability D (the same
#: evaluations): D itself (its variance is dominated by the tails) and the instability indicator
#: 1[D > 0] (whose mean is the probability of instability).
SOBOL_OUTPUTS = {"degree": lambda y: y, "unstable": lambda y: (y > 0.0).astype(float)}
#: Default Sobol base sample count (n (d + 2) evaluations: 81,920 for the 18 default coefficients).
DEFAULT_SOBOL_N = 4096
#: Why a sample is left out of the statistics: code -> reason (code 0: a valid sample). The sample's
#: coefficients describe no tow the closed form can evaluate (or no autopilot the thesis' pole
#: placement can design); the nominal scenario itself failing so is an input error (exit 2).
FAILURE_REASONS = {
    1: "singular added-mass matrix ((m - Yvdot)(Iz - Nrdot) = Nvdot Yrdot on a ship)",
    2: "uncontrollable from the rudder (pole placement impossible)",
    3: "non-finite closed-loop matrix",
}
#: A ship's added-mass determinant smaller than this fraction of its two terms counts as singular.
SINGULAR_TOL = 1e-12


# --------------------------------------------------------------------------- the model and the samples


class SampleModel:
    """The closed form at a batch of points (a model for :func:`towfmu.studies.crossing.crossings`).

    gains "retune": pole placement on each point's leading-ship coefficients (as
    :class:`~towfmu.studies.parameters.AnalyticModel`); "nominal": on the base scenario's, for the
    point's TC. A base controller with fixed gains keeps them in both modes.
    """

    method = "analytic"
    batched = True

    def __init__(self, base: Scenario, gains: str = "retune") -> None:
        self.base = base
        self.gains = gains
        # "nominal": the samples' matrices take the base's gains, so no placement on a sample's own
        # coefficients (which may be uncontrollable) is attempted: a base with fixed (placeholder) gains.
        self._fixed = dataclasses.replace(base, controller=dataclasses.replace(
            base.controller, time_constant=None, gains=(0.0, 0.0, 0.0, 0.0)))  # fmt: skip

    def matrices(self, values: Mapping[str, Any]) -> NDArray[np.float64]:
        """(..., 8, 8) in the thesis' state order (a chain's (..., 4N, 4N) in the chain's)."""
        from towfmu.studies.parameters import closed_form_inputs, closed_form_matrices

        tc = values.get("tc", self.base.controller.time_constant)
        if self.gains == "nominal" and tc is not None:
            inputs = closed_form_inputs(self._fixed, {k: v for k, v in values.items() if k != "tc"})
            inputs["gains"] = pole_placement_gains(self.base.leading, tc)
        else:
            inputs = closed_form_inputs(self.base, values)
        return closed_form_matrices(inputs)

    def degree(self, values: Mapping[str, Any]) -> NDArray[np.float64]:
        """The degree of stability (...)."""
        return np.linalg.eigvals(self.matrices(values)).real.max(axis=-1)

    def checked_degree(self, values: Mapping[str, NDArray]) -> tuple[NDArray[np.float64], NDArray[np.int8]]:
        """(degree (n,), failure code (n,)) of n samples (values: name -> (n,)); a failed sample's
        degree is NaN, its code a key of :data:`FAILURE_REASONS` (0: valid)."""
        codes = failure_codes(self.base, values, self.gains)
        D = np.full(codes.shape, np.nan)
        ok = np.nonzero(codes == 0)[0]
        if ok.size:
            M = self.matrices({k: np.asarray(v)[ok] for k, v in values.items()})
            finite = np.all(np.isfinite(M), axis=(-2, -1))
            codes[ok[~finite]] = 3
            if np.any(finite):
                D[ok[finite]] = np.linalg.eigvals(M[finite]).real.max(axis=-1)
        return D, codes

    def spectrum(self, values: Mapping[str, Any]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(degree, |Im| of the critical eigenvalue)."""
        from towfmu.studies.parameters import critical_eigenvalue

        return critical_eigenvalue(self.matrices(values))


def _ship_coefficients(base: Scenario, values: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Every ship's coefficients (model units; ships[0], the leading, first) with the ship
    parameters of ``values`` (model units, as the samples are drawn) replacing the base's; other
    parameters are ignored."""
    from towfmu.studies.parameters import parameter

    ships: list[dict[str, Any]] = [dict(s.coefficients()) for s in base.ships]
    for name, v in values.items():
        p = parameter(name)
        if p.ship is not None:
            ships[p.ship_index or 0][p.coefficient or ""] = np.asarray(v, dtype=float)
    return ships


def failure_codes(base: Scenario, values: Mapping[str, Any], gains: str = "retune") -> NDArray[np.int8]:
    """Why each of n samples (values: parameter name -> (n,), model units) cannot be evaluated:
    codes (n,) of :data:`FAILURE_REASONS`, 0 for a valid sample. Checked: each ship's added-mass
    determinant and, when the autopilot is placed on each sample (gains "retune" with a TC), the
    controllability of the leading ship from its rudder (the test of
    :func:`towfmu.control.gains.place_single_input`)."""
    ships = _ship_coefficients(base, values)
    lead = ships[0]
    n = max([np.size(v) for v in values.values()] + [1])
    codes = np.zeros(n, dtype=np.int8)
    for c in ships:
        a = (np.asarray(c["m"]) - c["Yvdot"]) * (np.asarray(c["Iz"]) - c["Nrdot"])
        b = np.asarray(c["Nvdot"]) * c["Yrdot"]
        singular = np.broadcast_to(~(np.abs(a - b) > SINGULAR_TOL * (np.abs(a) + np.abs(b))), (n,))
        codes[singular & (codes == 0)] = 1
    if gains == "retune" and base.controller.time_constant is not None:
        ok = np.nonzero(codes == 0)[0]
        sub = {k: (np.broadcast_to(v, (n,))[ok] if np.ndim(v) else v) for k, v in lead.items() if k != "name"}
        ratio = controllability_ratio(*plant_matrices(sub)) if ok.size else np.zeros(0)
        codes[ok[~(np.broadcast_to(ratio, ok.shape) > CONTROLLABILITY_TOL)]] = 2
    return codes


def failure_counts(codes: NDArray) -> dict[str, int]:
    """{reason: number of samples} of the failed samples (codes of :func:`failure_codes`)."""
    return {FAILURE_REASONS[int(c)]: int(np.sum(codes == c)) for c in np.unique(codes) if c != 0}


@functools.lru_cache(maxsize=8)
def _model(base_json: str, gains: str) -> SampleModel:
    return SampleModel(parse_scenario(json.loads(base_json), origin="<uncertainty base>"), gains)


def _nominal(base: Scenario, names: Sequence[str]) -> NDArray[np.float64]:
    from towfmu.studies.parameters import base_value

    out = []
    for n in names:
        v = base_value(base, n)
        if v is None:
            raise ScenarioError(f"parameters.{n}", "the scenario's ship has no such coefficient")
        out.append(float(v))
    return np.asarray(out)


def _chunks(n: int, size: int = CHUNK_SAMPLES) -> list[tuple[int, int]]:
    return [(s, min(n, s + size)) for s in range(0, n, size)]


def _relative(spec: UncertaintySpec, chunk: int, n: int) -> NDArray[np.float64]:
    """The relative deviations e (n, d) of chunk ``chunk`` (its own seeded stream)."""
    rng = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(chunk,)))
    d = len(spec.parameters)
    if spec.distribution == "uniform":
        return (2.0 * rng.random((n, d)) - 1.0) * np.asarray(spec.spreads)
    z = rng.standard_normal((n, d))
    L = spec.cholesky()
    return z * np.asarray(spec.spreads) if L is None else z @ L.T


def relative_deviations(spec: UncertaintySpec) -> NDArray[np.float64]:
    """The relative deviations e (samples, d) of every sample, in the spec's parameter order (each
    sample is nominal * (1 + e)); the same seeded streams as :func:`draw_samples`."""
    return np.concatenate([_relative(spec, i, e - s) for i, (s, e) in enumerate(_chunks(spec.samples))])


def draw_samples(base: Scenario, spec: UncertaintySpec, start: int = 0, stop: Optional[int] = None) -> NDArray:
    """The parameter values of samples [start, stop) (default all), shape (n, d), in spec order."""
    stop = spec.samples if stop is None else min(stop, spec.samples)
    nominal = _nominal(base, spec.parameters)
    parts = []
    for i, (s, e) in enumerate(_chunks(spec.samples)):
        if e <= start or s >= stop:
            continue
        x = nominal * (1.0 + _relative(spec, i, e - s))
        parts.append(x[max(start, s) - s : min(stop, e) - s])
    return np.concatenate(parts) if parts else np.zeros((0, len(spec.parameters)))


def _degree_task(base_json: str, spec: UncertaintySpec, chunk: int, n: int) -> tuple[NDArray, NDArray]:
    """(degree (n,), failure code (n,)) of chunk ``chunk``."""
    base = _model(base_json, spec.gains).base
    x = _nominal(base, spec.parameters) * (1.0 + _relative(spec, chunk, n))
    values = {name: x[:, j] for j, name in enumerate(spec.parameters)}
    return _model(base_json, spec.gains).checked_degree(values)


class _SobolEvaluator:
    """X (m, d) of parameter values -> degree of stability (m,), NaN for a failed sample; picklable."""

    def __init__(self, base_json: str, names: tuple[str, ...], gains: str) -> None:
        self.base_json, self.names, self.gains = base_json, names, gains

    def __call__(self, X: NDArray) -> NDArray:
        return _model(self.base_json, self.gains).checked_degree({n: X[:, j] for j, n in enumerate(self.names)})[0]


def _sobol_problem(base: Scenario, spec: UncertaintySpec) -> dict[str, Any]:
    nominal = _nominal(base, spec.parameters)
    if spec.distribution == "uniform":
        lo = nominal * (1.0 - np.asarray(spec.spreads))
        hi = nominal * (1.0 + np.asarray(spec.spreads))
        bounds = [[float(min(a, b)), float(max(a, b))] for a, b in zip(lo, hi, strict=True)]
        dists = ["unif"] * len(nominal)
    else:
        sd = np.abs(nominal) * spec.standard_deviations()
        bounds = [[float(m), float(s)] for m, s in zip(nominal, sd, strict=True)]
        dists = ["norm"] * len(nominal)
    keep = [i for i, b in enumerate(bounds) if (b[1] > 0.0 if dists[i] == "norm" else b[1] > b[0])]
    return {
        "num_vars": len(keep),
        "names": [spec.parameters[i] for i in keep],
        "bounds": [bounds[i] for i in keep],
        "dists": [dists[i] for i in keep],
    }


# --------------------------------------------------------------------------- critical TC


def _tc_task(base_json: str, spec: UncertaintySpec, X: NDArray, tc0: float) -> NDArray[np.float64]:
    from towfmu.studies.crossing import crossings

    model = _model(base_json, spec.gains)
    grid = np.geomspace(tc0 / 20.0, tc0 * 20.0, 81)  # as the margins' TC scan, every third point
    outer = {n: X[:, j] for j, n in enumerate(spec.parameters)}
    _, pts, roots, _, _ = crossings(model, outer, "tc", grid)
    out = np.full(len(X), np.nan)
    if roots.size:
        dist = np.abs(np.log(roots / tc0))
        for i in range(len(X)):  # the crossing nearest tc0 for each sample (few crossings per sample)
            sel = np.nonzero(pts == i)[0]
            if sel.size:
                out[i] = roots[sel[np.argmin(dist[sel])]]
    return out


def critical_tc_samples(base: Scenario, spec: UncertaintySpec, count: int, executor: Any = None) -> NDArray:
    """The critical TC (the crossing in TC nearest the scenario's TC, NaN if none in [TC/20, 20 TC]
    or the sample failed, :func:`failure_codes`) of the first ``count`` samples; needs a TC controller."""
    tc0 = base.controller.time_constant
    if tc0 is None:
        raise ScenarioError("controller", "the critical TC needs a controller given by its time constant")
    X = draw_samples(base, spec, 0, count)
    ok = failure_codes(base, {n: X[:, j] for j, n in enumerate(spec.parameters)}, spec.gains) == 0
    out = np.full(len(X), np.nan)
    Xv = X[ok]
    base_json = json.dumps(base.source, sort_keys=True)
    tasks = [(base_json, spec, Xv[s:e], float(tc0)) for s, e in _chunks(len(Xv), 500)]
    ex = executor if executor is not None else _inline()
    if tasks:
        out[ok] = np.concatenate(ex.map(_tc_task, tasks, desc="critical TC"))
    return out


def _inline() -> Any:
    from towfmu.studies.executors import InlineExecutor

    return InlineExecutor(progress=False)


# --------------------------------------------------------------------------- region of probability


@dataclass
class RegionProbability:
    """P(D > 0) on a grid: ``x_name`` ("length" or "tension"), ``x`` (nx,), ``tc`` (ny,),
    ``probability`` (nx, ny), ``nominal_degree`` (nx, ny) the degree at the scenario's
    coefficients, ``samples`` per point, the operating point (x0, tc0)."""

    x_name: str
    x: NDArray
    tc: NDArray
    probability: NDArray
    nominal_degree: NDArray
    samples: int
    x0: float
    tc0: float

    def to_json_dict(self, units: Units = NONDIMENSIONAL_UNITS) -> dict[str, Any]:
        """JSON-ready, in ``units`` (x and TC in theirs, the nominal degree a rate)."""
        fx, ft, fr = units.parameter_factor(self.x_name), units.factor("time"), units.factor("rate")
        return {"x_name": self.x_name, "x": (self.x * fx).tolist(), "tc": (self.tc * ft).tolist(),
                "probability": self.probability.tolist(), "nominal_degree": (self.nominal_degree * fr).tolist(),
                "samples": self.samples, "operating_point": [self.x0 * fx, self.tc0 * ft]}  # fmt: skip


def _region_task(base_json: str, spec: UncertaintySpec, X: NDArray, x_name: str, xv: float,
                 tc: NDArray) -> tuple[NDArray, NDArray]:  # fmt: skip
    model = _model(base_json, spec.gains)
    vals = {n: X[:, j, None] for j, n in enumerate(spec.parameters)}
    vals[x_name] = np.float64(xv)
    vals["tc"] = tc[None, :]
    D = model.degree(vals)
    nominal = model.degree({x_name: np.float64(xv), "tc": tc})
    return np.mean(D > 0.0, axis=0), nominal


def probability_region(base: Scenario, spec: UncertaintySpec, x_name: str = "length", samples: int = 1000,
                       nx: int = 25, ny: int = 25, x: Optional[NDArray] = None, tc: Optional[NDArray] = None,
                       executor: Any = None) -> RegionProbability:  # fmt: skip
    """P(D > 0) over (x_name, TC), x_name "length" or "tension"; the first ``samples`` samples at
    every grid point (common random numbers), the failed ones (:func:`failure_codes`; they do not
    depend on the tension, the length or TC) left out: ``samples`` of the result counts the valid
    ones. Default grids: geometric over [v/4, 4 v]."""
    from towfmu.studies.parameters import base_value

    if x_name not in ("length", "tension"):
        raise ScenarioError("--region", f"expected length or tension, got {x_name!r}")
    tc0 = base.controller.time_constant
    if tc0 is None:
        raise ScenarioError("controller", "the (x, TC) region needs a controller given by its time constant")
    x0 = float(base_value(base, x_name))
    xs = np.geomspace(x0 / 4.0, x0 * 4.0, nx) if x is None else np.asarray(x, dtype=float)
    tcs = np.geomspace(tc0 / 4.0, tc0 * 4.0, ny) if tc is None else np.asarray(tc, dtype=float)
    X = draw_samples(base, spec, 0, samples)
    X = X[failure_codes(base, {n: X[:, j] for j, n in enumerate(spec.parameters)}, spec.gains) == 0]
    base_json = json.dumps(base.source, sort_keys=True)
    ex = executor if executor is not None else _inline()
    parts = ex.map(_region_task, [(base_json, spec, X, x_name, float(v), tcs) for v in xs], desc="region")
    P = np.stack([p[0] for p in parts])
    N = np.stack([p[1] for p in parts])
    return RegionProbability(x_name, xs, tcs, P, N, len(X), x0, float(tc0))


# --------------------------------------------------------------------------- the whole study


@dataclass(eq=False, repr=False)
class UncertaintyResult(ResultView):
    """Everything :func:`run_uncertainty` computes (see :meth:`to_json_dict` for the fields).

    Attributes
    ----------
    degree : ndarray, shape (samples,)
        Each sample's degree of stability [per L/U].
    nominal_degree : float
        The nominal scenario's [per L/U].
    unstable : int
        Valid samples with a degree > 0; ``probability`` = unstable / valid.
    wilson, clopper_pearson : tuple of float
        95 % intervals of the probability.
    tc_crit : ndarray, shape (k,), or None
        Each sample's critical control time constant [L/U] (NaN: none in range).
    sobol : dict or None
        The Sobol indices of the degree and of 1[D > 0].
    user_units : Units
        The scenario's units, in which :meth:`describe` and :meth:`to_json_dict` present the numbers.

    Examples
    --------
    >>> u = towfmu.uncertainty("stable", spread=0.1, samples=200, tc_samples=0, seed=1)
    >>> u.to_pandas().shape, u.units["degree"]
    ((200, 2), 'U/L')
    """

    scenario: str
    spec: UncertaintySpec
    nominal_degree: float
    degree: NDArray
    unstable: int
    wilson: tuple[float, float]
    clopper_pearson: tuple[float, float]
    tc_crit: Optional[NDArray]
    tc0: Optional[float]
    sobol: Optional[dict[str, Any]]
    region: Optional[RegionProbability]
    elapsed: dict[str, float]
    executor: str
    notes: list[str] = field(default_factory=list)
    #: The stages computed so far, and whether every stage asked for is done.
    stages: list[str] = field(default_factory=lambda: ["samples"])
    complete: bool = False
    #: The scenario's units, in which :meth:`describe` and :meth:`to_json_dict` present the numbers
    #: (computed in the model's: degrees per L/U, TC in L/U).
    user_units: Units = NONDIMENSIONAL_UNITS
    #: Each sample's failure code (:data:`FAILURE_REASONS`; 0 valid), (samples,); None: all valid.
    failures: Optional[NDArray] = None

    @property
    def valid(self) -> int:
        """The number of valid samples (the statistics are over these)."""
        return int(self.degree.size if self.failures is None else np.sum(self.failures == 0))

    @property
    def failed(self) -> int:
        """The number of samples left out (:data:`FAILURE_REASONS`)."""
        return int(self.degree.size - self.valid)

    def failure_reasons(self) -> dict[str, int]:
        """{reason: count} of the samples left out."""
        return {} if self.failures is None else failure_counts(self.failures)

    @property
    def probability(self) -> float:
        """P(D > 0) = unstable / valid samples (NaN if no sample is valid)."""
        return self.unstable / self.valid if self.valid else float("nan")

    def failure_sentence(self) -> str:
        """The samples left out, why, and what the statistics are over (one sentence)."""
        why = "; ".join(f"{c} {r}" for r, c in self.failure_reasons().items())
        return (f"{self.failed} of {self.degree.size} samples ({why}); the probability, its interval "
                f"and the quantiles are over the {self.valid} valid samples")  # fmt: skip

    def describe(self) -> str:
        """A few lines for the terminal."""
        n = self.degree.size
        lo, hi = self.wilson
        s = self.spec
        u = self.user_units
        r, t_ = u.factor("rate"), u.factor("time")
        ru, tu = (" 1/s", " s") if u.si else ("", "")
        spreads = sorted(set(s.spreads))
        sp = f"{spreads[0]:.0%}" if len(spreads) == 1 else f"{min(spreads):.0%}-{max(spreads):.0%}"
        lines = [
            f"uncertainty {self.scenario}: {n} samples of {len(s.parameters)} coefficients, {s.distribution} "
            f"spread {sp}, gains {s.gains}, seed {s.seed}; {self.elapsed.get('samples', 0):.2f} s on {self.executor}",
            f"  nominal degree of stability {self.nominal_degree * r:.6g}{ru} "
            f"({'stable' if self.nominal_degree < 0 else 'unstable'})",
            f"  P(unstable) = {self.probability:.4g} ({self.unstable} of {self.valid}"
            f"{' valid' if self.failed else ''}); 95 % Wilson interval "
            f"[{lo:.4g}, {hi:.4g}] (+-{(hi - lo) / 2:.2g} from the sample count)",
        ]
        if self.failed:
            lines.append(f"  left out of the statistics: {self.failure_sentence()}")
        q = quantiles(self.degree * r)
        lines.append(f"  degree of stability: median {q['median']:.4g}, 5-95 % [{q['p05']:.4g}, {q['p95']:.4g}]{ru}")
        if self.tc_crit is not None:
            t = self.tc_crit[np.isfinite(self.tc_crit)]
            if t.size:
                qt = quantiles(t * t_)
                some = "" if t.size == self.tc_crit.size else f", {t.size} with a crossing in the range"
                lines.append(f"  critical TC ({self.tc_crit.size} samples{some}, nominal TC {self.tc0 * t_:g}{tu}): median "
                             f"{qt['median']:.4g}, 5-95 % [{qt['p05']:.4g}, {qt['p95']:.4g}]{tu}; "
                             f"P(TC_crit < TC) = {np.mean(t < self.tc0):.3g}{' of those' if some else ''}")  # fmt: skip
        if self.sobol is not None:
            for key, what in (("degree", "D"), ("unstable", "1[D > 0]")):
                so = self.sobol[key]
                order = np.argsort(so["ST"])[::-1][:4]
                top = ", ".join(f"{so['names'][i]} S1 {so['S1'][i]:.2f} ST {so['ST'][i]:.2f}" for i in order)
                lines.append(f"  Sobol indices of {what} (n = {so['n']}, largest total first): {top}")
        if self.region is not None:
            r = self.region
            lines.append(f"  region: P(unstable) over ({r.x_name}, TC), {r.probability.shape[0]}x"
                         f"{r.probability.shape[1]} points, {r.samples} samples each")  # fmt: skip
        lines += [f"  note: {n_}" for n_ in self.notes]
        return "\n".join(lines)

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-ready (uncertainty.json), in the scenario's units."""
        u = self.user_units
        r, t_ = u.factor("rate"), u.factor("time")
        out: dict[str, Any] = {
            "scenario": self.scenario,
            "spec": self.spec.to_json_dict(),
            "nominal_degree_of_stability": self.nominal_degree * r,
            "samples": int(self.degree.size),
            "valid_samples": self.valid,
            "failed_samples": {
                "count": self.failed,
                "reasons": self.failure_reasons(),
                "note": ("left out of the statistics: " + self.failure_sentence())
                if self.failed
                else "every sample is valid",
            },
            "unstable": int(self.unstable),
            "probability_of_instability": self.probability if self.valid else None,
            "wilson_95": list(self.wilson),
            "clopper_pearson_95": list(self.clopper_pearson),
            "degree_of_stability": {**quantiles(self.degree * r), "histogram": histogram(self.degree * r)},
            "critical_tc": None,
            "sobol": self.sobol,
            "region": None if self.region is None else self.region.to_json_dict(u),
            "elapsed_s": dict(self.elapsed),
            "executor": self.executor,
            "notes": list(self.notes),
            "stages_done": list(self.stages),
            "complete": self.complete,
            "units": "SI (degree of stability in 1/s; TC in s)"
            if u.si
            else "nondimensional (degree of stability per time unit L/U; TC in L/U)",
        }
        if self.tc_crit is not None:
            t = self.tc_crit * t_
            fin = t[np.isfinite(t)]
            bad = 0 if self.failures is None else int(np.sum(self.failures[: t.size] != 0))
            out["critical_tc"] = {"samples": int(t.size), "failed_samples": bad,
                                  "none_in_range": int(t.size - fin.size - bad),
                                  "nominal_tc": self.tc0 * t_, **quantiles(fin), "histogram": histogram(fin, 40),
                                  "below_nominal": float(np.mean(fin < self.tc0 * t_)) if fin.size else None}  # fmt: skip
        return out

    def _unit_kinds(self) -> dict[str, str]:
        return {"nominal_degree": "rate", "median_degree": "rate", "degree": "rate", "tc_crit": "time", "tc0": "time"}

    def _summary(self) -> dict[str, Any]:
        u = self.user_units
        lo, hi = self.wilson
        return {"scenario": self.scenario, "samples": int(self.degree.size), "valid": self.valid,
                "probability": self.probability, "wilson_95": f"[{lo:.4g}, {hi:.4g}]",
                "nominal_degree": self.nominal_degree * u.factor("rate"),
                "median_degree": float(np.nanmedian(self.degree)) * u.factor("rate") if self.degree.size else None,
                "stages": ",".join(self.stages), "complete": self.complete}  # fmt: skip

    def to_pandas(self) -> pandas.DataFrame:
        """One row per sample: ``degree`` (the scenario's rate unit), ``failure`` code (0 valid) and,
        where computed, ``tc_crit`` (its time unit)."""
        import pandas

        u = self.user_units
        cols: dict[str, Any] = {"degree": self.degree * u.factor("rate")}
        cols["failure"] = np.zeros(self.degree.size, dtype=np.int8) if self.failures is None else self.failures
        if self.tc_crit is not None:
            tc = np.full(self.degree.size, np.nan)
            tc[: self.tc_crit.size] = self.tc_crit * u.factor("time")
            cols["tc_crit"] = tc
        return pandas.DataFrame(cols)

    def plot(self) -> Figure:
        """A histogram of the samples' degree of stability (a matplotlib Figure)."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        u = self.user_units
        fig = Figure(figsize=(6.5, 4.0), layout="constrained")
        FigureCanvasAgg(fig)
        a = fig.add_subplot()
        d = self.degree[np.isfinite(self.degree)] * u.factor("rate")
        a.hist(d, bins=60, color="tab:blue", alpha=0.8)
        a.axvline(0.0, color="tab:red", lw=1.0, ls="--")
        a.set_xlabel(f"degree of stability [{u.unit('rate')}]")
        a.set_ylabel("samples")
        a.set_title(f"{self.scenario}: P(unstable) = {self.probability:.3g}")
        return fig


def check_nominal(base: Scenario, spec: UncertaintySpec) -> float:
    """The nominal scenario's degree of stability, after checking that every uncertain parameter
    exists. Its failure (e.g. a leading ship uncontrollable from its rudder) is the input's fault:
    ScenarioError / ParameterError (exit 2), before any sampling; a *sample* that fails is counted
    and left out instead (:data:`FAILURE_REASONS`)."""
    from towfmu.studies.parameters import AnalyticModel

    _nominal(base, spec.parameters)
    return float(AnalyticModel(base).degree({}))


def run_uncertainty(
    base: Scenario,
    spec: UncertaintySpec,
    executor: Any = None,
    tc_samples: int = 2000,
    sobol_n: Optional[int] = DEFAULT_SOBOL_N,
    region: Optional[str] = None,
    region_samples: int = 1000,
    region_grid: tuple[int, int] = (25, 25),
    on_stage: Optional[Callable[[UncertaintyResult], None]] = None,
) -> UncertaintyResult:
    """The whole study (see the module docstring). executor: default this process; tc_samples: 0
    to skip the critical TC; sobol_n: the Sobol base count (None to skip); region: "length" or
    "tension" for the probability map (None to skip); on_stage: called with the result so far
    after each stage (samples, critical TC, Sobol, region), e.g. to keep it on disk."""
    ex = executor if executor is not None else _inline()
    spec = for_chain(spec, base.n_ships)  # a chain's default: every ship's coefficients
    base_json = json.dumps(base.source, sort_keys=True)
    nominal_degree = check_nominal(base, spec)
    t0 = time.perf_counter()
    tasks = [(base_json, spec, i, e - s) for i, (s, e) in enumerate(_chunks(spec.samples))]
    parts = ex.map(_degree_task, tasks, desc="samples")
    D = np.concatenate([p[0] for p in parts])
    codes = np.concatenate([p[1] for p in parts])
    n_valid = int(np.sum(codes == 0))
    k = int(np.sum(D[codes == 0] > 0.0))
    tc0 = base.controller.time_constant
    res = UncertaintyResult(base.name, spec, nominal_degree, D, k, wilson_interval(k, n_valid),
                            clopper_pearson(k, n_valid) if n_valid else (0.0, 1.0), None, tc0, None, None,
                            {"samples": time.perf_counter() - t0}, getattr(ex, "description", "executor"),
                            failures=codes)  # fmt: skip
    stages = ["samples"]
    res.stages = stages
    res.user_units = base.user_units

    def done(stage: str, t1: float) -> None:
        res.elapsed[stage] = time.perf_counter() - t1
        stages.append(stage)
        if on_stage is not None:
            on_stage(res)

    if on_stage is not None:
        on_stage(res)
    if tc_samples and tc0 is not None:
        t1 = time.perf_counter()
        res.tc_crit = critical_tc_samples(base, spec, min(tc_samples, spec.samples), ex)
        done("critical_tc", t1)
    elif tc_samples:
        res.notes.append("fixed gains: no critical TC distribution")
    if sobol_n:
        t1 = time.perf_counter()
        problem = _sobol_problem(base, spec)
        try:
            res.sobol = sobol_indices(problem, _SobolEvaluator(base_json, tuple(problem["names"]), spec.gains),
                                      sobol_n, spec.seed, ex, outputs=SOBOL_OUTPUTS)  # fmt: skip
        except ValueError as exc:  # every Saltelli block failed
            res.notes.append(f"no Sobol indices: {exc}")
        dropped = res.sobol["degree"]["blocks_dropped"] if res.sobol else 0
        if dropped:
            res.notes.append(f"Sobol indices: {dropped} of {sobol_n} Saltelli blocks (d + 2 = "
                             f"{problem['num_vars'] + 2} evaluations each) held a failed sample and were "
                             f"dropped whole; the indices are over the remaining {sobol_n - dropped}")  # fmt: skip
        if spec.covariance is not None:
            res.notes.append("Sobol indices assume independent inputs: the covariance's correlations are left out")
        done("sobol", t1)
    if region is not None:
        t1 = time.perf_counter()
        res.region = probability_region(base, spec, region, region_samples, *region_grid, executor=ex)
        done("region", t1)
    res.complete = True
    if on_stage is not None:
        on_stage(res)
    return res

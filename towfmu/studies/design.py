"""Autopilot design for the tow (issue 13): four gains that keep the pair stable over an envelope.

:func:`design_autopilot` finds the leading ship's full-state gains (k_psi, k_v, k_r, k_y) that
minimise the worst degree of stability (the largest real part of the closed form's 8x8
eigenvalues, :mod:`towfmu.linear.closed_form`) over every plant of an envelope (a grid of tension,
length, attachment points and speed, times coefficient-uncertainty samples), subject to the rudder
effort of :mod:`towfmu.control.effort` not exceeding a limit and the leading ship's own closed
loop being stable. The optimiser is :func:`towfmu.control.design.minimise_worst`; the pieces it
minimises the max of are the real parts of every eigenvalue of every plant, with their exact
gradients from the eigenvector formula d lambda = w^H dA v / (w^H v) (the 8x8 is affine in K:
A(K) = A0 - b k^T, b = (0, 0, C1v, C1r, 0, 0, 0, 0), k the gains placed in the columns of psi1,
v1, r1, y1).

It starts from pole placement (the reference: the time constant of the effort limit) and compares
with it and with the best single pole-placement time constant within the limit.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from towfmu.control.design import Constraint, MinimaxResult, minimise_worst
from towfmu.control.effort import EFFORT_INITIAL_CONDITIONS, Effort, closed_loop_matrix, leading_plant, rudder_effort
from towfmu.control.gains import pole_placement_gains
from towfmu.control.plant import rudder_arrays
from towfmu.errors import ScenarioError
from towfmu.names import GAIN_NAMES, STATE_ORDER
from towfmu.physics.units import GAIN_KINDS, Units
from towfmu.presentation.result_view import ResultView
from towfmu.studies.design_spec import ENVELOPE_PARAMETERS, DesignSpec

if TYPE_CHECKING:
    import pandas
    from matplotlib.figure import Figure

__all__ = [
    "LEADING_MARGIN",
    "TC_SCAN",
    "DesignResult",
    "PlantSet",
    "Reference",
    "design_autopilot",
    "plant_inputs",
    "probability_of_instability",
]

#: The leading ship's own closed loop must have all eigenvalues left of -LEADING_MARGIN.
LEADING_MARGIN = 1e-6
#: The time constants scanned for the best pole placement (then refined) [nondimensional time].
TC_SCAN = np.round(np.geomspace(0.1, 10.0, 121), 6)
#: Columns of the 8x8 that the gains multiply, in GAIN_NAMES (psi1, v1, r1, y1).
_GAIN_COLUMNS = tuple(STATE_ORDER.index(s) for s in ("psi1", "v1", "r1", "y1"))
#: The optimiser's effort constraint is limit x (1 - EFFORT_SLACK), so that its tolerance (~1e-9)
#: never takes the design past the limit itself.
EFFORT_SLACK = 1e-8
#: Screened starts closer than this (max |difference| / scale) to a kept start are dropped.
START_SEPARATION = 1e-2
#: Plants of the screening set: the reference's worst ones, plus random ones.
SCREEN_PLANTS = 16


def plant_inputs(spec: DesignSpec, factors: Optional[Mapping[str, NDArray]] = None) -> dict[str, Any]:
    """The inputs of :func:`coupled_matrix` on the envelope grid, broadcast to shape
    ``(n_tension, n_length, n_xp1, n_xp2, n_speed, n_samples)`` (n_samples = 1 without uncertainty).

    factors: ``"leading.Yv"`` -> multiplicative factors (n_samples,), default the spec's
    uncertainty (index 0 the nominal ship). A chain's base (N > 2) gives
    :func:`towfmu.linear.chain.chain_matrix`'s inputs: the envelope's tension, length and
    attachments are those of the first line (``towlines[0]``), the other lines keep the base's, the
    speed is every ship's, factors may name any ship (``ships[2].Nv``).
    """
    from towfmu.studies.parameters import parameter

    axes = [spec.axes[k] for k in ENVELOPE_PARAMETERS]
    if factors is None and spec.uncertainty is not None:
        factors = spec.uncertainty.factors()
    n_s = 1 if not factors else len(next(iter(factors.values())))
    grids = np.meshgrid(*axes, np.arange(n_s), indexing="ij", sparse=True)
    T, L, xp1, xp2, u = grids[:5]
    base = spec.base
    ships = []
    for k, ship in enumerate(base.ships):
        c: dict[str, Any] = dict(
            ship.coefficients(), name="leading" if k == 0 else "trailing" if k == 1 else f"ships[{k}]"
        )
        for name, f in (factors or {}).items():
            p = parameter(name)
            if p.ship_index == k:
                c[p.coefficient or ""] = c[p.coefficient or ""] * np.asarray(f, dtype=float).reshape((1,) * 5 + (-1,))
        c["u"] = u
        ships.append(c)
    if base.n_ships == 2:
        return {"leading": ships[0], "trailing": ships[1], "tension": T, "length": L,
                "xp1": xp1, "xp2": xp2}  # fmt: skip
    rest = base.towlines[1:]
    return {"ships": ships, "tensions": [T, *(t.tension for t in rest)], "lengths": [L, *(t.length for t in rest)],
            "xa": [xp1, *(t.attachment_leading for t in rest)], "xf": [xp2, *(t.attachment_trailing for t in rest)]}  # fmt: skip


class PlantSet:
    """The envelope's plants as A(K) = A0 - b k^T, flattened to P plants; ``shape`` is the grid's.

    inputs: from :func:`plant_inputs`.
    """

    def __init__(self, inputs: Mapping[str, Any]) -> None:
        from towfmu.studies.parameters import closed_form_matrices

        chain = "ships" in inputs
        a0 = closed_form_matrices({**inputs, "gains": np.zeros(4)})
        c1v, c1r = rudder_arrays(inputs["ships"][0] if chain else inputs["leading"])
        n = a0.shape[-1]
        self.columns = (0, 1, 2, 3) if chain else _GAIN_COLUMNS  # psi1, v1, r1, y1 (the chain's order)
        rows = (1, 2) if chain else (2, 3)  # v1, r1
        self.shape: tuple[int, ...] = a0.shape[:-2]
        self.A0 = a0.reshape(-1, n, n)
        b = np.zeros(self.shape + (n,))
        b[..., rows[0]] = np.broadcast_to(c1v, self.shape)
        b[..., rows[1]] = np.broadcast_to(c1r, self.shape)
        self.b = b.reshape(-1, n)

    def subset(self, index: ArrayLike) -> PlantSet:
        """The plants at the flat indices ``index`` (a flat PlantSet: shape (len(index),))."""
        idx = np.asarray(index, dtype=int)
        out = object.__new__(PlantSet)
        out.A0, out.b, out.shape, out.columns = self.A0[idx], self.b[idx], (idx.size,), self.columns
        return out

    @property
    def size(self) -> int:
        """The number of plants P."""
        return self.A0.shape[0]

    def matrices(self, gains: ArrayLike) -> NDArray[np.float64]:
        """The closed-loop 8x8s (P, 8, 8) for gains (k_psi, k_v, k_r, k_y)."""
        k = np.zeros(self.A0.shape[-1])
        k[list(self.columns)] = np.asarray(gains, dtype=float)
        return self.A0 - self.b[:, :, None] * k[None, None, :]

    def degrees(self, gains: ArrayLike) -> NDArray[np.float64]:
        """The degree of stability of each plant (P,) [per nondimensional time]."""
        return np.linalg.eigvals(self.matrices(gains)).real.max(axis=-1)

    def pieces(self, gains: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Re of every eigenvalue of every plant (8P,) and its gradient in K (8P, 4)."""
        w, V = np.linalg.eig(self.matrices(gains))
        try:
            W = np.linalg.inv(V)  # rows: left eigenvectors with w^H v = 1
        except np.linalg.LinAlgError:
            W = np.linalg.pinv(V)
        wb = np.einsum("pkj,pj->pk", W, self.b)  # (P, 8 eigenvalues)
        vc = V[:, list(self.columns), :]  # (P, 4 gains, n eigenvalues)
        jac = -(wb[:, None, :] * vc).real  # d Re lambda_k / d K_i
        return w.real.reshape(-1), np.swapaxes(jac, 1, 2).reshape(-1, 4)

    def pole_placement_degrees(self, leading: Any, time_constants: ArrayLike) -> NDArray[np.float64]:
        """Degrees (n_tc, P) with the pole-placement gains of each time constant."""
        K = pole_placement_gains(leading, np.asarray(time_constants, dtype=float))  # (n_tc, 4)
        k = np.zeros((K.shape[0], self.A0.shape[-1]))
        k[:, list(self.columns)] = K
        out = np.empty((K.shape[0], self.size))
        for i in range(K.shape[0]):  # one batched eigvals per time constant (P plants)
            A = self.A0 - self.b[:, :, None] * k[i][None, None, :]
            out[i] = np.linalg.eigvals(A).real.max(axis=-1)
        return out


@dataclass
class Reference:
    """Pole placement at ``time_constant``: its gains, worst degree over the envelope, where, effort."""

    time_constant: float
    gains: NDArray[np.float64]
    worst_degree_of_stability: float
    worst_at: dict[str, Any]
    effort: Effort
    degrees: NDArray[np.float64] = field(repr=False)


@dataclass(eq=False, repr=False)
class DesignResult(ResultView):
    """What :func:`design_autopilot` found.

    gains: (k_psi, k_v, k_r, k_y) [rad per unit state]; worst_degree_of_stability over the envelope
    [per nondimensional time] and ``worst_at`` (the envelope point: parameter -> value, and the
    uncertainty sample, 0 the nominal ship); effort (:class:`towfmu.control.effort.Effort`) and
    effort_limit [rad]; degrees: every plant's degree, shape ``grid_shape``; pole_placement: the
    reference (the limit's time constant); best_pole_placement: the best single time constant
    within the limit; solver: the optimiser's record; seconds: wall time.

    Examples
    --------
    >>> d = towfmu.design_autopilot({"base": "unstable", "effort": {"pole_placement_time_constant": 1.2},
    ...                              "starts": 1, "candidates": 8})
    >>> d.to_pandas().index.tolist()
    ['design', 'pole_placement', 'best_pole_placement']
    """

    spec: DesignSpec
    gains: NDArray[np.float64]
    worst_degree_of_stability: float
    worst_at: dict[str, Any]
    effort: Effort
    effort_limit: float
    degrees: NDArray[np.float64] = field(repr=False)
    pole_placement: Reference
    best_pole_placement: Optional[Reference]
    solver: MinimaxResult
    seconds: float

    @property
    def grid_shape(self) -> tuple[int, ...]:
        """(n_tension, n_length, n_xp1, n_xp2, n_speed, n_samples)."""
        return self.degrees.shape

    @property
    def stable_everywhere(self) -> bool:
        """Every plant of the envelope is stable with the designed gains."""
        return self.worst_degree_of_stability < 0.0

    def controller(self) -> dict[str, Any]:
        """The block a scenario accepts as its ``controller``: ``{"gains": {...}}``."""
        return {"gains": {k: float(v) for k, v in zip(GAIN_NAMES, self.gains, strict=True)}}

    def _user_units(self) -> Units:
        return self.spec.base.user_units

    def _unit_kinds(self) -> dict[str, str]:
        return {**{n: GAIN_KINDS[n] for n in GAIN_NAMES}, "worst_degree_of_stability": "model:rate",
                "effort": "angle", "effort_limit": "angle", "seconds": "literal:s"}  # fmt: skip

    def _summary(self) -> dict[str, Any]:
        u = self._user_units()
        return {"name": self.spec.name,
                **{n: float(k) * u.factor(GAIN_KINDS[n]) for n, k in zip(GAIN_NAMES, self.gains, strict=True)},
                "worst_degree_of_stability": self.worst_degree_of_stability,
                "stable_everywhere": self.stable_everywhere, "effort": self.effort.peak,
                "effort_limit": self.effort_limit, "plants": int(np.prod(self.grid_shape)),
                "seconds": self.seconds}  # fmt: skip

    def to_json_dict(self) -> dict[str, Any]:
        """``design.json`` (:func:`towfmu.studies.design_output.design_json`), in the base's units."""
        from towfmu.studies.design_output import design_json

        return design_json(self)

    def to_pandas(self) -> pandas.DataFrame:
        """One row per gain set: the design, pole placement and the best pole placement, with the
        worst degree of stability [per L/U] and the peak rudder angle [rad] (gains in the base's units)."""
        import pandas

        u = self._user_units()
        rows = []
        for label, k, worst, effort in [("design", self.gains, self.worst_degree_of_stability, self.effort),
                                        *[(name, r.gains, r.worst_degree_of_stability, r.effort)
                                          for name, r in (("pole_placement", self.pole_placement),
                                                          ("best_pole_placement", self.best_pole_placement))
                                          if r is not None]]:  # fmt: skip
            rows.append({"design": label, **{n: float(x) * u.factor(GAIN_KINDS[n])
                                             for n, x in zip(GAIN_NAMES, k, strict=True)},
                         "worst_degree_of_stability": worst, "effort": effort.peak})  # fmt: skip
        return pandas.DataFrame(rows).set_index("design")

    def plot(self) -> Figure:
        """The margin over the envelope, the design beside pole placement (the figure
        ``towfmu design`` writes as margin_map.png; a matplotlib Figure)."""
        from towfmu.studies.design_output import margin_map_figure

        fig: Figure = margin_map_figure(self)
        return fig


def worst_point(spec: DesignSpec, degrees: NDArray) -> tuple[float, dict[str, Any]]:
    """(max degree, the envelope point where it is) of degrees of the grid's shape."""
    idx = np.unravel_index(int(np.argmax(degrees)), degrees.shape)
    at: dict[str, Any] = {k: float(spec.axes[k][i]) for k, i in zip(ENVELOPE_PARAMETERS, idx[:5], strict=True)}
    if spec.uncertainty is not None:
        at["sample"] = int(idx[5])
    return float(degrees[idx]), at


def _reference(spec: DesignSpec, plants: PlantSet, tc: float) -> Reference:
    gains = pole_placement_gains(spec.base.leading, tc)
    degrees = plants.degrees(gains).reshape(plants.shape)
    worst, at = worst_point(spec, degrees)
    return Reference(float(tc), gains, worst, at, rudder_effort(spec.base.leading, gains), degrees)


def _tc_for_angle(leading: Any, angle: float) -> float:
    """The smallest scanned TC whose pole placement effort is within ``angle`` (refined by bisection)."""
    efforts = np.array([rudder_effort(leading, pole_placement_gains(leading, tc)).peak for tc in TC_SCAN])
    ok = np.nonzero(efforts <= angle)[0]
    if ok.size == 0:
        raise ScenarioError("effort.angle", f"{angle:g} rad is below the effort of pole placement at every TC in "
                            f"[{TC_SCAN[0]:g}, {TC_SCAN[-1]:g}] (least {efforts.min():.4g} rad)")  # fmt: skip
    j = int(ok[0])
    if j == 0:
        return float(TC_SCAN[0])
    lo, hi = float(TC_SCAN[j - 1]), float(TC_SCAN[j])
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if rudder_effort(leading, pole_placement_gains(leading, mid)).peak <= angle:
            hi = mid
        else:
            lo = mid
    return hi


def _best_pole_placement(spec: DesignSpec, plants: PlantSet, limit: float, ref_tc: float) -> Optional[Reference]:
    """The single pole-placement TC with the least worst degree among those within the effort limit
    (:data:`TC_SCAN` and the reference ``ref_tc``, then refined between the best one's neighbours)."""
    import scipy.optimize

    lead = spec.base.leading
    scan = np.unique(np.append(TC_SCAN, ref_tc))
    efforts = np.array([rudder_effort(lead, pole_placement_gains(lead, tc)).peak for tc in scan])
    ok = efforts <= limit * (1.0 + 1e-12)
    if not np.any(ok):
        return None
    worst = plants.pole_placement_degrees(lead, scan[ok]).max(axis=1)
    tcs = scan[ok]
    j = int(np.argmin(worst))
    lo, hi = tcs[max(j - 1, 0)], tcs[min(j + 1, tcs.size - 1)]

    def f(tc: float) -> float:
        K = pole_placement_gains(lead, tc)
        if rudder_effort(lead, K).peak > limit * (1.0 + 1e-12):
            return math.inf
        return float(plants.degrees(K).max())

    best_tc = float(tcs[j])
    if hi > lo:
        res = scipy.optimize.minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": 1e-6})
        if res.fun < f(best_tc):
            best_tc = float(res.x)
    return _reference(spec, plants, best_tc)


def _leading_abscissa(leading: Any, K: NDArray) -> tuple[NDArray, NDArray]:
    """max Re eig(A - B K) of the leading ship alone and its gradient (eigenvector formula)."""
    _, B = leading_plant(leading)
    w, V = np.linalg.eig(closed_loop_matrix(leading, K))
    k = int(np.argmax(w.real))
    W = np.linalg.inv(V)
    grad = -(W[k] @ B) * V[:, k]  # dA/dK_i = -B e_i^T
    return np.array([w[k].real]), grad.real[None, :]


def _effort_box(limit: float) -> NDArray[np.float64]:
    """|k_i| <= limit / x0_i: at t = 0 the rudder is -k_i x0_i, so no admissible gain lies outside."""
    x0 = np.array([max(ic) for _, ic in EFFORT_INITIAL_CONDITIONS])
    return limit / x0


def _box_candidates(spec: DesignSpec, limit: float, box: NDArray, count: int) -> list[NDArray]:
    """``count`` seeded random gain sets in the effort box that are admissible (leading loop stable,
    effort within the limit)."""
    lead = spec.base.leading
    rng = np.random.default_rng(spec.seed)
    A, B = leading_plant(lead)
    out: list[NDArray] = []
    for _ in range(100):
        cand = rng.uniform(-1.0, 1.0, size=(4 * count, 4)) * box
        alpha = np.linalg.eigvals(A[None] - B[None, :, None] * cand[:, None, :]).real.max(axis=-1)
        for k in cand[alpha < -max(LEADING_MARGIN, spec.leading_decay)]:
            if len(out) < count and rudder_effort(lead, k).peak <= limit:
                out.append(k)
        if len(out) >= count:
            break
    return out


def _screen_set(plants: PlantSet, reference: Reference, seed: int) -> PlantSet:
    """A few plants for screening the starts: the reference's worst, and random others."""
    order = np.argsort(reference.degrees.reshape(-1))[::-1]
    if plants.size <= SCREEN_PLANTS:
        return plants
    rng = np.random.default_rng(seed)
    pick = list(order[: SCREEN_PLANTS // 2])
    rest = np.setdiff1d(np.arange(plants.size), pick)
    pick += list(rng.choice(rest, size=SCREEN_PLANTS - len(pick), replace=False))
    return plants.subset(pick)


def design_autopilot(spec: DesignSpec, *, candidates: Optional[int] = None) -> DesignResult:
    """Design the gains for ``spec``; see the module. Deterministic for a given spec (seeded starts).

    candidates: random admissible gain sets screened for the multistart besides pole placement
    (default: the spec's ``candidates``).

    BLAS runs single-threaded meanwhile: the work is thousands of 4x4 and 8x8 problems, for which
    OpenBLAS's threads cost far more than they give (40x slower on a loaded machine).
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _design(spec, spec.candidates if candidates is None else candidates)


def _design(spec: DesignSpec, n_candidates: int) -> DesignResult:
    t0 = time.perf_counter()
    lead = spec.base.leading
    plants = PlantSet(plant_inputs(spec))
    if spec.effort.time_constant is not None:
        ref_tc = spec.effort.time_constant
        limit = rudder_effort(lead, pole_placement_gains(lead, ref_tc)).peak
    else:
        limit = float(spec.effort.angle)  # type: ignore[arg-type]
        ref_tc = _tc_for_angle(lead, limit)
    reference = _reference(spec, plants, ref_tc)
    best_pp = _best_pole_placement(spec, plants, limit, ref_tc)

    def effort_con(K: NDArray) -> tuple[NDArray, NDArray]:
        e = rudder_effort(lead, K, gradient=True)
        return e.peaks - limit * (1.0 - EFFORT_SLACK), e.gradients  # type: ignore[return-value]

    def leading_con(K: NDArray) -> tuple[NDArray, NDArray]:
        a, g = _leading_abscissa(lead, K)
        return a + max(LEADING_MARGIN, spec.leading_decay), g

    starts = [reference.gains]
    if best_pp is not None and best_pp.time_constant != ref_tc:
        starts.append(best_pp.gains)
    box = _effort_box(limit)
    scale = np.maximum(np.abs(reference.gains), 0.05 * box)
    tol = limit * EFFORT_SLACK  # a constraint violation still counted feasible (pole placement's own)
    constraints = [Constraint(effort_con, "rudder effort"), Constraint(leading_con, "leading ship stable")]
    # Screening: a short smoothed search from many starts on a few plants; the best ends go on.
    candidates = starts + _box_candidates(spec, limit, box, n_candidates)
    screen = minimise_worst(_screen_set(plants, reference, spec.seed).pieces, np.array(candidates), constraints,
                            scale=scale, smoothing=(1e-2, 1e-3), max_iterations=50, polish=False, tol=tol)  # fmt: skip
    ranked = sorted(range(len(candidates)), key=lambda i: (not screen.ends[i][2], screen.ends[i][1]))
    for i in ranked:  # the best screened ends, skipping any that the screening took to the same point
        x = screen.ends[i][0]
        if len(starts) < spec.starts and all(np.max(np.abs((x - s) / scale)) > START_SEPARATION for s in starts):
            starts.append(x)
    solver = minimise_worst(plants.pieces, np.array(starts[: spec.starts]), constraints, scale=scale, tol=tol)
    decay = max(LEADING_MARGIN, spec.leading_decay) * (1.0 - 1e-6)

    def admissible(e: Effort) -> bool:
        return e.peak <= limit and e.abscissa < -decay

    gains, effort = solver.x, rudder_effort(lead, solver.x)
    ref_ok = admissible(reference.effort)
    if not admissible(effort):
        if not ref_ok:
            raise ScenarioError("leading_decay", f"no gains found within the effort limit whose leading-ship loop "
                                f"decays faster than {spec.leading_decay:g} (pole placement at TC = {ref_tc:g} "
                                f"decays at {-reference.effort.abscissa:.4g})")  # fmt: skip
        gains, effort = reference.gains, reference.effort  # keep pole placement
    degrees = plants.degrees(gains).reshape(plants.shape)
    worst, at = worst_point(spec, degrees)
    if ref_ok and worst > reference.worst_degree_of_stability:  # never worse than the start
        gains, effort, degrees = reference.gains, reference.effort, reference.degrees
        worst, at = reference.worst_degree_of_stability, reference.worst_at
    return DesignResult(spec=spec, gains=np.asarray(gains, dtype=float), worst_degree_of_stability=worst, worst_at=at,
                        effort=effort, effort_limit=float(limit), degrees=degrees, pole_placement=reference,
                        best_pole_placement=best_pp, solver=solver, seconds=time.perf_counter() - t0)  # fmt: skip


def probability_of_instability(spec: DesignSpec, gains: ArrayLike, samples: int, seed: int) -> dict[str, float]:
    """P(degree > 0) of fixed ``gains`` over ``samples`` fresh draws of the spec's uncertainty
    (seed ``seed``; the nominal ship left out) at every envelope grid point: the fraction, its
    Wilson 95 % interval and the count."""
    if spec.uncertainty is None:
        raise ScenarioError("envelope.uncertainty", "missing: no uncertainty to sample")
    factors = spec.uncertainty.factors(samples, seed)
    factors = {k: v[1:] for k, v in factors.items()}
    degrees = PlantSet(plant_inputs(spec, factors)).degrees(gains)
    n = degrees.size
    k = int(np.count_nonzero(degrees > 0.0))
    p = k / n
    z = 1.959963984540054
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return {"probability": p, "low": max(centre - half, 0.0), "high": min(centre + half, 1.0), "unstable": k,
            "samples": n}  # fmt: skip

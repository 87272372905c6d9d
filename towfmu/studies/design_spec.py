"""Autopilot design specs (``towfmu design SPEC.json``): the envelope, the effort limit, validated first.

::

    {"name": "unstable_tow",                          # optional: defaults to the file's stem
     "base": "../unstable.json",                      # a scenario file (relative to the spec) or object
     "envelope": {"tension": [0.005, 0.01],           # [lo, hi]: a range sampled on `grid` points
                  "length": [0.2, 2.0],
                  "attachment_leading": 0.5,          # a number: fixed
                  "attachment_trailing": {"values": [0.4, 0.5]},   # an explicit list
                  "speed": [0.9, 1.1],                # u of both ships (1: the towing speed)
                  "uncertainty": {"spread": 0.2, "samples": 100, "seed": 1}},
     "effort": {"pole_placement_time_constant": 1.2}, # or {"angle": 0.5} [rad]
     "leading_decay": 0.0,                            # optional: the leading ship's own loop decays faster
     "grid": 10,                                      # points per range (default 10)
     "starts": 6, "candidates": 24, "seed": 0}         # optimiser: full starts, screened random starts, seed

Every value is in the base scenario's units: for an SI base (``"units": "SI"``) the tension in N,
the length and attachments in m (an attachment within [0, its ship's length]), ``speed`` in m/s
(both ships' speed, the prime coefficients and the nondimensional tension held: u = speed / U),
``pole_placement_time_constant`` in s and ``leading_decay`` in 1/s; they are converted to the model's
nondimensional units once the base is read (:data:`ENVELOPE_KINDS`), and the design runs in those.

A list ``[lo, hi]`` of two numbers is a range (``grid`` points, ends included); a list of one or
of three or more numbers, or ``{"values": [...]}``, is the list of values itself; a number is a
fixed value; a missing entry keeps the base scenario's value. The base's controller is not used
(the gains are what is designed); its ships and towline are. ``uncertainty`` is either the spec of
``towfmu uncertainty`` (``{"spec": "uncertainty.json", "samples": 100, "seed": 1}`` or just the path:
per-coefficient spreads, a covariance, Clarke's scatter; sampled by the same seeded streams), or a box
of relative spread on the hydrodynamic coefficients: ``spread`` (0.2 = +-20 %), ``samples`` (random points, plus the nominal one), ``seed``,
``distribution`` ``"uniform"`` (default, the box) or ``"normal"`` (``spread`` is then one standard
deviation), ``coefficients``: which (default :data:`UNCERTAIN_COEFFICIENTS`, on both ships; the
rudder derivatives only on the leading ship).

``leading_decay`` (default 0): every eigenvalue of the leading ship's own closed loop (towline left
out) must lie left of -leading_decay (and of -1e-6 in any case); the issue's measure asks only that
it be stable.

Every violation is a :class:`~towfmu.errors.ScenarioError` naming the dotted field.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np
from numpy.typing import NDArray

from towfmu.errors import ScenarioError
from towfmu.names import name_problem
from towfmu.scenario import ATTACHMENT_RANGE, Scenario, parse_scenario, read_scenario_json
from towfmu.scenario.validation import check_object, number, type_name
from towfmu.studies.spec import base_scenario_dict
from towfmu.studies.spec_quantities import read_quantities
from towfmu.studies.uncertainty import relative_deviations
from towfmu.studies.uncertainty_spec import UncertaintySpec, load_uncertainty_spec

__all__ = [
    "DEFAULT_GRID",
    "ENVELOPE_KINDS",
    "ENVELOPE_PARAMETERS",
    "UNCERTAIN_COEFFICIENTS",
    "DesignSpec",
    "EffortLimit",
    "Uncertainty",
    "load_design_spec",
    "parse_design_spec",
]

#: Points per range when the spec gives no ``grid``.
DEFAULT_GRID = 10
#: The envelope parameters, in the order of the margin map's axes.
ENVELOPE_PARAMETERS = ("tension", "length", "attachment_leading", "attachment_trailing", "speed")
#: The kind (:data:`towfmu.physics.units.KINDS`) of each envelope parameter.
ENVELOPE_KINDS = {"tension": "force", "length": "length", "attachment_leading": "length",
                  "attachment_trailing": "length", "speed": "speed"}  # fmt: skip
#: The coefficients an uncertainty box perturbs by default (hydrodynamic derivatives; mass,
#: inertia and speed are known).
UNCERTAIN_COEFFICIENTS = ("Yv", "Yr", "Nv", "Nr", "Yvdot", "Yrdot", "Nvdot", "Nrdot", "Ydelta", "Ndelta")
#: The largest grid and sample count accepted (catches a mistyped number).
MAX_PLANTS = 2_000_000
_TOP_KEYS = ("name", "description", "base", "envelope", "effort", "leading_decay", "grid", "starts", "candidates",
             "seed")  # fmt: skip
_DEFAULT_SHIPS = {"leading": "SLICE", "trailing": "Kaimalino"}
_LOWER = {"tension": (0.0, True), "length": (0.0, True), "speed": (0.0, True)}


@dataclass(frozen=True)
class Uncertainty:
    """A box (or normal cloud) of relative coefficient uncertainty; see the module."""

    spread: float
    samples: int
    seed: int = 0
    distribution: str = "uniform"
    coefficients: tuple[str, ...] = UNCERTAIN_COEFFICIENTS
    #: An uncertainty spec of ``towfmu uncertainty`` (per-coefficient spreads, a covariance, Clarke's
    #: scatter) to sample from instead of the box; its ``gains`` mode is not used (the gains are designed).
    source: Optional[UncertaintySpec] = None

    def factors(self, n: Optional[int] = None, seed: Optional[int] = None) -> dict[str, NDArray[np.float64]]:
        """Multiplicative factors per ``"leading.Yv"``-style name, shape (n + 1,): index 0 is the
        nominal ship (factor 1), 1..n the random samples (``n`` defaults to ``samples``)."""
        n = self.samples if n is None else n
        if self.source is not None:  # the uncertainty command's own sampler, same seeded streams
            spec = dataclasses.replace(self.source, samples=n, seed=self.seed if seed is None else seed)
            e = relative_deviations(spec)
            return {name: np.concatenate([[1.0], 1.0 + e[:, j]]) for j, name in enumerate(spec.parameters)}
        rng = np.random.default_rng(self.seed if seed is None else seed)
        names = [f"{role}.{c}" for role in ("leading", "trailing") for c in self.coefficients
                 if not (role == "trailing" and c in ("Ydelta", "Ndelta"))]  # fmt: skip
        if self.distribution == "uniform":
            draws = rng.uniform(-1.0, 1.0, size=(n, len(names)))
        else:
            draws = rng.standard_normal(size=(n, len(names)))
        out = {}
        for j, name in enumerate(names):
            out[name] = np.concatenate([[1.0], 1.0 + self.spread * draws[:, j]])
        return out


@dataclass(frozen=True)
class EffortLimit:
    """The rudder-effort limit: the effort of pole placement at ``time_constant``, or ``angle`` [rad]."""

    time_constant: Optional[float] = None
    angle: Optional[float] = None

    def describe(self) -> str:
        """``pole placement at TC = 1.2`` or ``0.5 rad``."""
        if self.time_constant is not None:
            return f"pole placement at TC = {self.time_constant:g}"
        return f"{self.angle:g} rad"


@dataclass(frozen=True)
class DesignSpec:
    """A validated design spec: ``axes`` envelope parameter -> values (1-D; length 1 when fixed),
    in :data:`ENVELOPE_PARAMETERS` order; ``ranged``: the names given as ranges or lists of more
    than one value (the margin map's axes); ``uncertainty`` or None."""

    name: str
    description: str
    base: Scenario
    axes: dict[str, NDArray[np.float64]] = field(repr=False)
    ranged: tuple[str, ...]
    uncertainty: Optional[Uncertainty]
    effort: EffortLimit
    grid: int
    starts: int
    seed: int
    candidates: int
    leading_decay: float
    origin: str
    source: dict = field(repr=False)

    @property
    def n_plants(self) -> int:
        """The number of plants: grid points times (uncertainty samples + 1)."""
        n = int(np.prod([v.size for v in self.axes.values()]))
        return n * (1 if self.uncertainty is None else self.uncertainty.samples + 1)


def _int(value: Any, path: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise ScenarioError(path, f"expected a whole number, got {type_name(value)} {value!r}")
    if not lo <= value <= hi:
        raise ScenarioError(path, f"must be in [{lo}, {hi}], got {value}")
    return int(value)


def _check_values(name: str, v: NDArray, path: str, si: bool = False) -> NDArray:
    if name in _LOWER and np.any(v <= 0.0):
        raise ScenarioError(path, f"{name} must be > 0, got {v[v <= 0.0][0]:g}")
    if name.startswith("attachment") and si:
        if np.any(v < 0.0):
            raise ScenarioError(path, f"must be in [0, the ship's length] m from amidships, got {v[v < 0.0][0]:g}")
    elif name.startswith("attachment"):
        lo, hi = ATTACHMENT_RANGE
        bad = (v < lo) | (v > hi)
        if np.any(bad):
            raise ScenarioError(path, f"must be in [{lo:g}, {hi:g}] ship lengths from amidships, got {v[bad][0]:g}")
    return v


def _envelope_values(name: str, value: Any, path: str, grid: int, si: bool = False) -> tuple[NDArray[np.float64], bool]:
    """(values, given as a range or list) of one envelope entry."""
    if isinstance(value, Mapping):
        obj = check_object(value, path, ("values",), root="spec")
        if "values" not in obj:
            raise ScenarioError(f"{path}.values", "missing")
        value = obj["values"]
        if not isinstance(value, list) or not value:
            raise ScenarioError(f"{path}.values", "expected a non-empty list of numbers")
        arr = np.array([number(x, f"{path}.values[{i}]") for i, x in enumerate(value)])
        if np.unique(arr).size != arr.size:
            raise ScenarioError(f"{path}.values", "values must be distinct")
        return _check_values(name, arr, f"{path}.values", si), arr.size > 1
    if isinstance(value, list):
        if not value:
            raise ScenarioError(path, "empty: give [lo, hi], a list of values, or a number")
        arr = np.array([number(x, f"{path}[{i}]") for i, x in enumerate(value)])
        if arr.size == 2:
            lo, hi = float(arr[0]), float(arr[1])
            if hi < lo:
                raise ScenarioError(f"{path}[1]", f"the upper end must be >= the lower ({lo:g}), got {hi:g}")
            arr = np.array([lo]) if hi == lo else np.linspace(lo, hi, grid)
        elif np.unique(arr).size != arr.size:
            raise ScenarioError(path, "values must be distinct")
        return _check_values(name, arr, path, si), arr.size > 1
    return _check_values(name, np.array([number(value, path)]), path, si), False


def _uncertainty(value: Any, path: str, base_dir: Optional[Path] = None) -> Uncertainty:
    if isinstance(value, str):
        value = {"spec": value}
    if isinstance(value, Mapping) and "spec" in value:  # the uncertainty command's spec, reused
        obj = check_object(value, path, ("spec", "samples", "seed"), root="spec")
        source = obj["spec"]
        if isinstance(source, str) and base_dir is not None and not Path(source).is_absolute():
            source = base_dir / source
        try:
            u = load_uncertainty_spec(source)
        except ScenarioError as exc:
            raise ScenarioError(f"{path}.spec.{exc.field}", exc.reason) from None
        samples = _int(obj.get("samples", 100), f"{path}.samples", 1, MAX_PLANTS)
        seed = _int(obj.get("seed", u.seed), f"{path}.seed", 0, 2**32 - 1)
        return Uncertainty(max(u.spreads), samples, seed, u.distribution, (), source=u)
    obj = check_object(value, path, ("spread", "samples", "seed", "distribution", "coefficients"), root="spec")
    if "spread" not in obj:
        raise ScenarioError(f"{path}.spread", "missing (a relative spread, e.g. 0.2 for +-20 %)")
    spread = number(obj["spread"], f"{path}.spread")
    if not 0.0 < spread < 1.0:
        raise ScenarioError(f"{path}.spread", f"must be in (0, 1) (a fraction: 0.2 is +-20 %), got {spread:g}")
    samples = _int(obj.get("samples", 100), f"{path}.samples", 1, MAX_PLANTS)
    seed = _int(obj.get("seed", 0), f"{path}.seed", 0, 2**32 - 1)
    dist = obj.get("distribution", "uniform")
    if dist not in ("uniform", "normal"):
        raise ScenarioError(f"{path}.distribution", f"expected 'uniform' or 'normal', got {dist!r}")
    coefficients = UNCERTAIN_COEFFICIENTS
    if "coefficients" in obj:
        c = obj["coefficients"]
        if not isinstance(c, list) or not c:
            raise ScenarioError(f"{path}.coefficients", "expected a non-empty list of coefficient names")
        for i, name in enumerate(c):
            if name not in UNCERTAIN_COEFFICIENTS:
                raise ScenarioError(f"{path}.coefficients[{i}]",
                                    f"unknown {name!r}; known: {', '.join(UNCERTAIN_COEFFICIENTS)}")  # fmt: skip
        coefficients = tuple(c)
    return Uncertainty(spread, samples, seed, dist, coefficients)


def _effort(value: Any) -> EffortLimit:
    obj = check_object(value, "effort", ("pole_placement_time_constant", "angle"), root="spec")
    if len(obj) != 1:
        raise ScenarioError("effort", "give exactly one of pole_placement_time_constant and angle")
    if "angle" in obj:
        a = number(obj["angle"], "effort.angle")
        if a <= 0.0:
            raise ScenarioError("effort.angle", f"must be > 0 rad, got {a:g}")
        return EffortLimit(angle=a)
    tc = number(obj["pole_placement_time_constant"], "effort.pole_placement_time_constant")
    if tc <= 0.0:
        raise ScenarioError("effort.pole_placement_time_constant", f"must be > 0, got {tc:g}")
    return EffortLimit(time_constant=tc)


def _base(value: Any, base_dir: Optional[Path], axes: Mapping[str, NDArray]) -> Scenario:
    d, where = base_scenario_dict(value, base_dir)
    d.setdefault("name", "design")
    d["ships"] = {**_DEFAULT_SHIPS, **dict(d.get("ships", {}))} if isinstance(d.get("ships", {}), Mapping) \
        else d["ships"]  # fmt: skip
    d.setdefault("simulation", {"stop_time": 0.0, "step_size": 0.01})
    d["controller"] = d.get("controller") or {"time_constant": 1.0}  # not used: the gains are designed
    line = None if isinstance(d.get("ships"), list) else d.setdefault("towline", {})  # a chain gives towlines
    if isinstance(line, Mapping):
        line = d["towline"] = dict(line)
        for name in ("tension", "length", "attachment_leading", "attachment_trailing"):
            if name not in line and name in axes:
                line[name] = float(axes[name][0])
    try:
        return parse_scenario(d, origin="<design base>")
    except ScenarioError as exc:
        suffix = where[len("base") :]
        raise ScenarioError(f"base.{exc.field}", f"{exc.reason}{suffix}") from None


def parse_design_spec(data: Any, origin: str = "<dict>", base_dir: Optional[Path] = None) -> DesignSpec:
    """Validate a design spec (JSON-like dict); ``origin`` a file path (its stem is the default
    name) or ``"<dict>"``; ``base_dir``: where a base scenario path is relative to. Raises ScenarioError."""
    obj = check_object(read_quantities(data, base_dir), "", _TOP_KEYS, root="spec")  # "120 kN" with an SI base
    if "name" in obj:
        name = obj["name"]
        if name_problem(name) is not None:
            raise ScenarioError("name", name_problem(name))
    else:
        name = Path(origin).stem if not origin.startswith("<") else "design"
    description = obj.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError("description", f"expected a string, got {type_name(description)}")
    grid = _int(obj.get("grid", DEFAULT_GRID), "grid", 2, 10_000)
    starts = _int(obj.get("starts", 6), "starts", 1, 1000)
    candidates = _int(obj.get("candidates", 24), "candidates", 0, 100_000)
    seed = _int(obj.get("seed", 0), "seed", 0, 2**32 - 1)
    if "effort" not in obj:
        raise ScenarioError("effort", 'missing: the rudder-effort limit, e.g. {"pole_placement_time_constant": 1.2}')
    effort = _effort(obj["effort"])
    leading_decay = number(obj.get("leading_decay", 0.0), "leading_decay")
    if leading_decay < 0.0:
        raise ScenarioError("leading_decay", f"must be >= 0 (a decay rate), got {leading_decay:g}")
    env = check_object(obj.get("envelope", {}), "envelope", (*ENVELOPE_PARAMETERS, "uncertainty"), root="spec")
    try:
        si = base_scenario_dict(obj.get("base"), base_dir)[0].get("units") is not None
    except ScenarioError:
        si = False  # reported by _base
    given: dict[str, NDArray] = {}
    ranged = []
    for key in ENVELOPE_PARAMETERS:
        if key in env:
            values, is_range = _envelope_values(key, env[key], f"envelope.{key}", grid, si)
            given[key] = values
            if is_range:
                ranged.append(key)
    uncertainty = _uncertainty(env["uncertainty"], "envelope.uncertainty", base_dir) if "uncertainty" in env else None
    base = _base(obj.get("base"), base_dir, given)
    # The boundary: the envelope, the effort's TC and the decay were read in the base's units.
    units = base.user_units
    given = {k: v / units.factor(ENVELOPE_KINDS[k]) for k, v in given.items()}
    for key, ship in (("attachment_leading", "leading"), ("attachment_trailing", "trailing")):
        top = units.own_length(ship)
        if key in given and np.any(given[key] > top * (1.0 + 1e-12)):
            bad = float(given[key][given[key] > top * (1.0 + 1e-12)][0]) * units.factor("length")
            raise ScenarioError(f"envelope.{key}", f"must be in [0, {top * units.factor('length'):g}] m from "
                                f"amidships (the ship's length), got {bad:g}")  # fmt: skip
    if effort.time_constant is not None:
        effort = EffortLimit(time_constant=units.from_user(effort.time_constant, "time"))
    leading_decay = units.from_user(leading_decay, "rate")
    line = base.towlines[0]  # a chain's envelope is its first line's (the others keep the base's)
    defaults = {"tension": line.tension, "length": line.length, "attachment_leading": line.attachment_leading,
                "attachment_trailing": line.attachment_trailing, "speed": None}  # fmt: skip
    axes: dict[str, NDArray] = {}
    for key in ENVELOPE_PARAMETERS:
        if key in given:
            axes[key] = given[key]
        elif key != "speed":
            axes[key] = np.array([defaults[key]])
    if "speed" not in given and any(s.u != base.leading.u for s in base.ships):
        raise ScenarioError("envelope.speed", "the base's ships have different speeds u; give the speed")
    axes["speed"] = given.get("speed", np.array([base.leading.u]))
    spec = DesignSpec(name=name, description=description, base=base, axes=axes, ranged=tuple(ranged),
                      uncertainty=uncertainty, effort=effort, grid=grid, starts=starts, seed=seed, candidates=candidates, leading_decay=leading_decay, origin=origin,
                      source=copy.deepcopy(dict(obj)))  # fmt: skip
    if spec.n_plants > MAX_PLANTS:
        raise ScenarioError("grid", f"{spec.n_plants:.3g} plants; at most {MAX_PLANTS:.0e} (coarsen the envelope)")
    return spec


def load_design_spec(path: Union[str, Path]) -> DesignSpec:
    """Read and validate a design spec file, or the bundled spec of a bare name (``"unstable_tc12"``);
    raises ScenarioError."""
    from towfmu.scenario.bundled import resolve_design_path

    p = resolve_design_path(path)
    return parse_design_spec(read_scenario_json(p), origin=str(p), base_dir=p.parent)

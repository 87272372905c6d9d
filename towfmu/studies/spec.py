"""Study specs: JSON files that say what to sweep or which stability region to map, validated first.

A **sweep** (``python -m towfmu sweep``)::

    {"study": "sweep", "name": "appendix_i", "description": "...",
     "base": "../stable.json",                       # or an embedded scenario-like object, or omitted
     "fixed": {"tension": 0.01, "tc": 2.0},          # parameters set on the base
     "vary": {"parameter": "length", "start": 0.1, "stop": 2.0, "step": 0.01},
     "series": {"tension": [0.005, 0.01]},           # optional: one curve per combination
     "method": "analytic",                           # or "cosim"
     "extraction": "derivatives"}                    # cosim only: or "step-map"

A **region** (``python -m towfmu region``)::

    {"study": "region", "name": "appendix_l",
     "fixed": {"xp1": 0.5, "xp2": 0.5},
     "x": {"parameter": "length", "start": 0.1, "stop": 2.0, "step": 0.01},
     "y": {"parameter": "tc", "start": 0.1, "stop": 2.0, "step": 0.01},   # scanned; crossings are in y
     "family": {"tension": [0.005, 0.0075, 0.01]},  # optional: one curve per combination
     "root": "exact",                               # or "grid" (the thesis' linear interpolation)
     "solver": "auto",                              # "batched" | "brentq" (how "exact" refines)
     "method": "analytic", "classical": true}

Axes (``vary``, ``x``, ``y``) are ``{"parameter": NAME, ...}`` with exactly one of ``"values": [...]``
(strictly increasing), ``"start"/"stop"/"step"`` (inclusive of ``stop`` when it is a whole number of
steps away, like MATLAB's ``start:step:stop``) or ``"start"/"stop"/"num"``. ``series``/``family``
map parameter names to a list of values or such a range object. Parameter names are those of
:mod:`towfmu.studies.parameters` (``tension`` / ``T``, ``length`` / ``l``, ``tc`` / ``TC``, ``xp1``,
``xp2``, ``leading.Yv``, ``trailing.Nr``, ...); each may appear once across ``fixed`` and the axes.

``base`` is a scenario file (path relative to the spec file; its ``simulation`` and ``initial``
blocks are ignored) or an object with any of the scenario keys ``ships``, ``towline``, ``controller``
(and ``initial``, ``simulation``, ``description``), missing entries defaulting to SLICE towing
Kaimalino with the attachments at 0.5 and a 0.4 rad rudder limit; tension, length and TC then come
from ``fixed`` or the axes. Every violation is a :class:`~towfmu.errors.ScenarioError` naming the
dotted field (``vary.step``, ``base.towline.length``, ``family.tension[2]``).
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from itertools import product
from pathlib import Path, PurePath
from typing import Any, Optional, Union

import numpy as np
from numpy.typing import NDArray

from towfmu.errors import ScenarioError
from towfmu.names import name_problem
from towfmu.scenario import (
    Scenario,
    check_gains,
    parse_scenario,
    read_scenario_json,
    resolve_scenario_path,
    resolve_spec_path,
)
from towfmu.scenario.validation import check_object
from towfmu.scenario.validation import number as _number
from towfmu.scenario.validation import type_name as _type_name
from towfmu.studies.parameters import EXTRACTIONS, METHODS, AnalyticModel, Parameter, attachment_limit, parameter
from towfmu.studies.spec_quantities import read_quantities

__all__ = [
    "base_scenario_dict",
    "MAX_EVALUATIONS",
    "ROOTS",
    "SOLVERS",
    "Axis",
    "RegionSpec",
    "SweepSpec",
    "load_spec",
    "parse_axis_text",
    "parse_spec",
]

#: Crossing methods: the exact root, or the thesis' linear interpolation on the grid (Appendix L).
ROOTS = ("exact", "grid")
#: How "exact" refines a bracket: auto (batched for analytic, brentq for cosim), batched, brentq.
SOLVERS = ("auto", "batched", "brentq")
#: Upper bound on the number of model evaluations of a scan (catches a mistyped step).
MAX_EVALUATIONS = 20_000_000
#: Decimals kept on range values (so that 0.1 + 7*0.01 prints as 0.17).
RANGE_DECIMALS = 12

_AXIS_KEYS = ("parameter", "values", "start", "stop", "step", "num")
_COMMON_KEYS = ("study", "name", "description", "base", "fixed", "method", "extraction")
_SWEEP_KEYS = (*_COMMON_KEYS, "vary", "series")
_REGION_KEYS = (*_COMMON_KEYS, "x", "y", "family", "root", "solver", "classical")
_BASE_KEYS = ("name", "description", "ships", "towline", "towlines", "controller", "initial", "simulation",
              "units", "speed", "speed_knots", "water_density")  # fmt: skip
_DEFAULT_SHIPS = {"leading": "SLICE", "trailing": "Kaimalino"}
_DEFAULT_SIMULATION = {"stop_time": 0.0, "step_size": 0.01}


@dataclass(frozen=True)
class Axis:
    """A parameter and its values (1-D float array) [model units: the spec's values, read in the base
    scenario's units, are converted once the base is known (:func:`parse_spec`)]."""

    parameter: Parameter
    values: NDArray[np.float64] = field(repr=False)
    where: str = ""

    @property
    def name(self) -> str:
        """The canonical parameter name."""
        return self.parameter.name

    def __len__(self) -> int:
        return int(self.values.size)


@dataclass(frozen=True)
class _SpecBase:
    name: str
    description: str
    base: Scenario
    fixed: dict[str, float]
    method: str
    origin: str
    source: dict
    extraction: str


@dataclass(frozen=True)
class SweepSpec(_SpecBase):
    """A validated sweep: the degree of stability against ``vary`` for every combination of ``series``."""

    vary: Axis = None  # type: ignore[assignment]
    series: tuple[Axis, ...] = ()

    kind = "sweep"

    def combinations(self) -> list[dict[str, float]]:
        """The series combinations (name -> value), in order; one empty dict without series."""
        return _combinations(self.series)


@dataclass(frozen=True)
class RegionSpec(_SpecBase):
    """A validated region: the crossings of the degree of stability in ``y`` at each ``x`` for every
    combination of ``family``; ``root`` "exact" or "grid"; ``solver``; ``classical``: compare with the
    classical criteria."""

    x: Axis = None  # type: ignore[assignment]
    y: Axis = None  # type: ignore[assignment]
    family: tuple[Axis, ...] = ()
    root: str = "exact"
    solver: str = "auto"
    classical: bool = True

    kind = "region"

    def combinations(self) -> list[dict[str, float]]:
        """The family combinations (name -> value), in order; one empty dict without a family."""
        return _combinations(self.family)


Spec = Union[SweepSpec, RegionSpec]


def _check_object(value: Any, path: str, allowed: Sequence[str]) -> Mapping[str, Any]:
    return check_object(value, path, allowed, root="spec")


def _combinations(axes: Sequence[Axis]) -> list[dict[str, float]]:
    if not axes:
        return [{}]
    return [dict(zip((a.name for a in axes), (float(v) for v in combo), strict=False))
            for combo in product(*(a.values for a in axes))]  # fmt: skip


# --------------------------------------------------------------------------- helpers


def _choice(obj: Mapping[str, Any], key: str, choices: Sequence[str], default: str) -> str:
    value = obj.get(key, default)
    if not isinstance(value, str):
        raise ScenarioError(key, f"expected a string, got {_type_name(value)}")
    if value not in choices:
        raise ScenarioError(key, f"unknown {key} {value!r}; known: {', '.join(choices)}")
    return value


def _range(start: float, stop: float, step: float, path: str) -> NDArray[np.float64]:
    if step <= 0.0:
        raise ScenarioError(f"{path}.step", f"must be > 0, got {step:g}")
    if stop < start:
        raise ScenarioError(f"{path}.stop", f"must be >= start ({start:g}), got {stop:g}")
    count = (stop - start) / step
    if count + 1 > MAX_EVALUATIONS:
        raise ScenarioError(f"{path}.step", f"{step:g} gives {count:.3g} values; at most {MAX_EVALUATIONS:.0e}")
    n = int(math.floor(count + 1e-9)) + 1
    return np.round(start + step * np.arange(n), RANGE_DECIMALS)


def _values(value: Any, path: str, *, increasing: bool) -> NDArray[np.float64]:
    """A list of numbers or a range object {start, stop, step|num} -> 1-D array."""
    if isinstance(value, Mapping):
        obj = _check_object(value, path, ("start", "stop", "step", "num"))
        return _range_object(obj, path)
    if not isinstance(value, list):
        raise ScenarioError(path, f"expected a list of numbers or {{start, stop, step}}, got {_type_name(value)}")
    if not value:
        raise ScenarioError(path, "empty: give at least one value")
    arr = np.array([_number(v, f"{path}[{i}]") for i, v in enumerate(value)])
    if increasing and np.any(np.diff(arr) <= 0.0):
        i = int(np.nonzero(np.diff(arr) <= 0.0)[0][0]) + 1
        raise ScenarioError(f"{path}[{i}]", f"values must be strictly increasing ({arr[i - 1]:g} then {arr[i]:g})")
    if not increasing and np.unique(arr).size != arr.size:
        raise ScenarioError(path, "values must be distinct")
    return arr


def _range_object(obj: Mapping[str, Any], path: str) -> NDArray[np.float64]:
    for key in ("start", "stop"):
        if key not in obj:
            raise ScenarioError(f"{path}.{key}", "missing")
    start, stop = _number(obj["start"], f"{path}.start"), _number(obj["stop"], f"{path}.stop")
    if ("step" in obj) == ("num" in obj):
        raise ScenarioError(path, "give exactly one of step and num with start and stop")
    if "step" in obj:
        return _range(start, stop, _number(obj["step"], f"{path}.step"), path)
    num = obj["num"]
    if isinstance(num, bool) or not isinstance(num, int):
        raise ScenarioError(f"{path}.num", f"expected a whole number, got {_type_name(num)} {num!r}")
    if num < 1 or (num == 1 and stop != start):
        raise ScenarioError(f"{path}.num", f"must be >= 2 (or 1 with start == stop), got {num}")
    if stop < start:
        raise ScenarioError(f"{path}.stop", f"must be >= start ({start:g}), got {stop:g}")
    if num > MAX_EVALUATIONS:
        raise ScenarioError(f"{path}.num", f"at most {MAX_EVALUATIONS:.0e}")
    return np.round(np.linspace(start, stop, num), RANGE_DECIMALS)


def _axis(value: Any, path: str, *, min_values: int = 1, si: bool = False) -> Axis:
    obj = _check_object(value, path, _AXIS_KEYS)
    if "parameter" not in obj:
        raise ScenarioError(f"{path}.parameter", "missing")
    p = parameter(obj["parameter"], f"{path}.parameter")
    if "values" in obj:
        extra = [k for k in ("start", "stop", "step", "num") if k in obj]
        if extra:
            raise ScenarioError(f"{path}.{extra[0]}", "give either values or start/stop/step, not both")
        values = _values(obj["values"], f"{path}.values", increasing=True)
    elif "start" in obj or "stop" in obj or "step" in obj or "num" in obj:
        values = _range_object(obj, path)
    else:
        raise ScenarioError(path, "missing values (give values, or start/stop with step or num)")
    if values.size < min_values:
        raise ScenarioError(path, f"needs at least {min_values} values to bracket a crossing, got {values.size}")
    where = f"{path}.values" if "values" in obj else path
    return Axis(p, (_unbounded(p) if si else p).check(values, where), where)


def _si_base(value: Any, base_dir: Optional[Path]) -> bool:
    """Whether the base is an SI scenario (its errors are reported later, by :func:`_build_base`)."""
    try:
        return base_scenario_dict(value, base_dir)[0].get("units") is not None
    except ScenarioError:
        return False


def _unbounded(p: Parameter) -> Parameter:
    """The parameter without its upper bound (an attachment's depends on the base's ship length and
    units: checked in :func:`_to_model`)."""
    return dataclasses.replace(p, upper=None)


def _to_model(a: Axis, base: Scenario) -> Axis:
    """An axis read in the base scenario's units, in the model's (an attachment checked against its
    ship's own length)."""
    units = base.user_units
    f = units.parameter_factor(a.name)
    values = np.asarray(a.values, dtype=float) / f
    if a.name in ("xp1", "xp2"):
        top = attachment_limit(base, a.name)
        bad = values > top * (1.0 + 1e-12)
        if np.any(bad):
            unit = f" {units.parameter_unit(a.name)}" if units.si else ""
            raise ScenarioError(a.where, f"{a.name} must be <= {top * f:g}{unit}, got {values[bad][0] * f:g}{unit}")
    return dataclasses.replace(a, values=values)


def _family(value: Any, path: str, si: bool = False) -> tuple[Axis, ...]:
    obj = _check_object(value, path, list(value) if isinstance(value, Mapping) else ())
    if not obj:
        raise ScenarioError(path, "empty: name at least one parameter, or leave the key out")
    axes = []
    for key, v in obj.items():
        p = parameter(key, f"{path}.{key}")
        where = f"{path}.{key}"
        axes.append(Axis(p, (_unbounded(p) if si else p).check(_values(v, where, increasing=False), where), where))
    return tuple(axes)


def _fixed(value: Any, si: bool = False) -> dict[str, float]:
    """The fixed parameters as given (the base's units: an SI base's attachments are checked by its
    scenario, in metres)."""
    obj = _check_object(value, "fixed", list(value) if isinstance(value, Mapping) else ())
    out: dict[str, float] = {}
    for key, v in obj.items():
        p = parameter(key, f"fixed.{key}")
        p = _unbounded(p) if si else p
        if p.name in out:
            raise ScenarioError(f"fixed.{key}", f"{p.name} is given twice (as an alias)")
        out[p.name] = float(p.check(_number(v, f"fixed.{key}"), f"fixed.{key}"))
    return out


# --------------------------------------------------------------------------- base scenario


def base_scenario_dict(value: Any, base_dir: Optional[Path]) -> tuple[dict, str]:
    """A study's ``base`` (None, a Scenario, a path relative to ``base_dir``, or a scenario object) as a
    scenario-like dict, and where it came from (for error messages). Raises ScenarioError."""
    if value is None:
        return {}, "base"
    if isinstance(value, Scenario):  # an already validated scenario: its normalised source
        return copy.deepcopy(dict(value.source)), "base"
    if isinstance(value, PurePath):
        value = str(value)
    if isinstance(value, str):
        path = Path(value)
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        if not path.is_file() and Path(value).name == value and not Path(value).suffix:
            try:  # a bare name that is no file beside the spec: the bundled scenario of that name
                path = resolve_scenario_path(value)
            except ScenarioError as exc:
                raise ScenarioError("base", exc.reason) from None
        try:
            data = read_scenario_json(path)
        except ScenarioError as exc:
            raise ScenarioError("base", f"{exc.reason} ({path})") from None
        if not isinstance(data, Mapping):
            raise ScenarioError("base", f"{path} is not a scenario (expected an object)")
        return copy.deepcopy(dict(data)), f"base ({path})"
    obj = _check_object(value, "base", _BASE_KEYS)
    return copy.deepcopy(dict(obj)), "base"


def _set_parameter(d: dict, name: str, value: float) -> None:
    """Write a canonical parameter into a scenario-like dict."""
    p = parameter(name)
    if p.ship is not None and "units" in d:  # an SI base: prime coefficients on the ship's own length
        ship = d.get("ships", {}).get(p.ship)
        if not isinstance(ship, Mapping) or not isinstance(ship.get("coefficients"), Mapping):
            raise ScenarioError(f"base.ships.{p.ship}", f"{name}: only a ship given by length and coefficients can "
                                "have a coefficient varied")  # fmt: skip
        ship = dict(ship)
        block = "rudder" if p.coefficient in ("Ydelta", "Ndelta") else "coefficients"
        ship[block] = {**ship.get(block, {}), p.coefficient: value}
        d["ships"][p.ship] = ship
    elif p.ship is not None:
        ships = d.setdefault("ships", dict(_DEFAULT_SHIPS))
        ship = ships.get(p.ship, _DEFAULT_SHIPS[p.ship])
        ship = {"base": ship} if isinstance(ship, str) else dict(ship)
        ship[p.coefficient] = value
        ships[p.ship] = ship
    elif name == "tc":
        ctrl = d.setdefault("controller", {})
        if isinstance(ctrl, dict):
            ctrl.pop("gains", None)
            ctrl["time_constant"] = value
    else:
        key = {"tension": "tension", "length": "length", "xp1": "attachment_leading", "xp2": "attachment_trailing"}
        line = d.setdefault("towline", {})
        if isinstance(line, dict):
            line[key[name]] = value


def _check_replaced(d: dict, name: str, where: str) -> None:
    """A base entry that ``fixed`` replaces must still be valid: a typo in the base (a
    ``towline.tension: "x"``) is reported, not silently overwritten."""
    p = parameter(name)
    suffix = where[len("base") :]
    if p.ship is not None:
        ship = d.get("ships", {}).get(p.ship)
        section, obj, key = f"ships.{p.ship}", ship, p.coefficient
    elif name == "tc":
        section, obj, key = "controller", d.get("controller"), "time_constant"
    else:
        key = {"tension": "tension", "length": "length", "xp1": "attachment_leading", "xp2": "attachment_trailing"}[
            name
        ]
        section, obj = "towline", d.get("towline")
    if isinstance(obj, Mapping) and key in obj:
        try:
            _number(obj[key], f"base.{section}.{key}")
        except ScenarioError as exc:
            raise ScenarioError(
                exc.field, f"{exc.reason}{suffix} (fixed.{name} replaces it, but it must be valid)"
            ) from None


def _has_parameter(d: dict, name: str) -> bool:
    if name == "tc":
        ctrl = d.get("controller")
        return isinstance(ctrl, Mapping) and ("time_constant" in ctrl or "gains" in ctrl)
    if name in ("tension", "length"):
        line = d.get("towline")
        return isinstance(line, Mapping) and name in line
    return True  # attachments and ship coefficients have defaults


def _build_base(spec_name: str, value: Any, base_dir: Optional[Path], fixed: Mapping[str, float],
                axes: Sequence[Axis]) -> Scenario:  # fmt: skip
    d, where = base_scenario_dict(value, base_dir)
    d["name"] = spec_name
    if isinstance(d.get("ships"), list):  # a chain (or a pair as a list): a complete scenario
        return _build_chain_base(d, where, fixed)
    if "units" in d and "ships" not in d:
        raise ScenarioError("base.ships", "missing: an SI base gives both ships")
    d.setdefault("ships", dict(_DEFAULT_SHIPS))
    d.setdefault("simulation", dict(_DEFAULT_SIMULATION))
    for key in ("towline", "controller"):
        d.setdefault(key, {})
    # Validate the base's own sections as they are before filling them in (better messages).
    for key in ("ships", "towline", "controller"):
        if not isinstance(d[key], Mapping):
            raise ScenarioError(f"base.{key}", f"expected an object, got {_type_name(d[key])}")
        d[key] = dict(d[key])
    d["ships"] = {**_DEFAULT_SHIPS, **d["ships"]}
    for name, v in fixed.items():
        _check_replaced(d, name, where)
        _set_parameter(d, name, v)
    for axis in axes:
        if not _has_parameter(d, axis.name):
            _set_parameter(d, axis.name, float(axis.values[0]))
    for name in ("tension", "length", "tc"):
        if not _has_parameter(d, name):
            raise ScenarioError(f"fixed.{name}", f"missing: the {where} gives no {name}; set it in fixed or vary it")
    try:
        scenario = parse_scenario(d, origin="<study base>")
        check_gains(scenario)
    except ScenarioError as exc:
        suffix = where[len("base") :]
        raise ScenarioError(f"base.{exc.field}", f"{exc.reason}{suffix}") from None
    return scenario


def _build_chain_base(d: dict, where: str, fixed: Mapping[str, float]) -> Scenario:
    """A base written with a list of ships (a chain, issue 20): parsed as it is (it must be a
    complete scenario), then ``fixed`` (in its units) applied through the parameter registry."""
    from towfmu.studies.parameters import apply_to_scenario, model_values

    d.setdefault("simulation", dict(_DEFAULT_SIMULATION))
    suffix = where[len("base") :]
    try:
        scenario = parse_scenario(d, origin="<study base>")
        check_gains(scenario)
        if fixed:
            scenario = apply_to_scenario(scenario, {k: float(v) for k, v in model_values(scenario, fixed).items()})
    except ScenarioError as exc:
        field = exc.field if exc.field.startswith(("fixed", "parameter")) else f"base.{exc.field}"
        raise ScenarioError(field, f"{exc.reason}{suffix}") from None
    return scenario


def _dry_run(base: Scenario, axes: Sequence[Axis]) -> None:
    """Evaluate the closed form along each axis (others at base): catches, before anything runs, a
    singular added-mass matrix or a rudder that cannot steer at some value."""
    model = AnalyticModel(base)
    for axis in axes:
        try:
            model.matrices({axis.name: axis.values})
        except ValueError as exc:
            reason = getattr(exc, "reason", str(exc))
            raise ScenarioError(axis.where or axis.name, f"the linear model fails for these {axis.name} values: "
                                f"{reason}") from None  # fmt: skip


# --------------------------------------------------------------------------- parse


def _unique(entries: Sequence[tuple[str, str]]) -> None:
    seen: dict[str, str] = {}
    for name, where in entries:
        if name in seen:
            raise ScenarioError(where, f"{name} is already given in {seen[name]}")
        seen[name] = where


def parse_spec(data: Any, origin: str = "<dict>", kind: Optional[str] = None,
               base_dir: Optional[Path] = None) -> Spec:  # fmt: skip
    """Validate a study spec (JSON-like dict); ``kind`` "sweep"/"region" if the caller needs one.

    ``origin``: a file path (its stem is the default name) or ``"<dict>"``; ``base_dir``: where a
    base scenario path is relative to. Raises :class:`ScenarioError`.
    """
    if not isinstance(data, Mapping):
        raise ScenarioError("spec", f"expected an object, got {_type_name(data)}")
    data = read_quantities(data, base_dir)  # "120 kN" with an SI base
    study = data.get("study", kind)
    if study is None:
        study = "region" if "y" in data else "sweep"
    if study not in ("sweep", "region"):
        raise ScenarioError("study", f"expected 'sweep' or 'region', got {study!r}")
    if kind is not None and study != kind:
        raise ScenarioError("study", f"this is a {study} spec; run it with towfmu {study}")
    obj = _check_object(data, "", _SWEEP_KEYS if study == "sweep" else _REGION_KEYS)

    if "name" in obj:
        name = obj["name"]
        if name_problem(name) is not None:
            raise ScenarioError("name", name_problem(name))
    elif not origin.startswith("<"):
        name = Path(origin).stem
    else:
        name = study
    description = obj.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError("description", f"expected a string, got {_type_name(description)}")
    method = _choice(obj, "method", METHODS, "analytic")
    extraction = _choice(obj, "extraction", EXTRACTIONS, "derivatives")
    si = _si_base(obj.get("base"), base_dir)
    fixed = _fixed(obj.get("fixed", {}), si=si)

    if study == "sweep":
        if "vary" not in obj:
            raise ScenarioError("vary", "missing")
        vary = _axis(obj["vary"], "vary", si=si)
        series = _family(obj["series"], "series", si=si) if "series" in obj else ()
        _unique([(n, f"fixed.{n}") for n in fixed] + [(vary.name, "vary")] + [(a.name, f"series.{a.name}")
                                                                               for a in series])  # fmt: skip
        axes: tuple[Axis, ...] = (vary, *series)
        n_eval = len(vary) * int(np.prod([len(a) for a in series] or [1]))
    else:
        for key in ("x", "y"):
            if key not in obj:
                raise ScenarioError(key, "missing")
        x = _axis(obj["x"], "x", si=si)
        y = _axis(obj["y"], "y", min_values=2, si=si)
        family = _family(obj["family"], "family", si=si) if "family" in obj else ()
        _unique([(n, f"fixed.{n}") for n in fixed] + [(x.name, "x"), (y.name, "y")]
                + [(a.name, f"family.{a.name}") for a in family])  # fmt: skip
        axes = (x, y, *family)
        n_eval = len(x) * len(y) * int(np.prod([len(a) for a in family] or [1]))
        root = _choice(obj, "root", ROOTS, "exact")
        solver = _choice(obj, "solver", SOLVERS, "auto")
        classical = obj.get("classical", True)
        if not isinstance(classical, bool):
            raise ScenarioError("classical", f"expected true or false, got {_type_name(classical)}")
    if n_eval > MAX_EVALUATIONS:
        raise ScenarioError(study if study == "sweep" else "y", f"{n_eval:.3g} evaluations; at most "
                            f"{MAX_EVALUATIONS:.0e} (coarsen a range)")  # fmt: skip

    base = _build_base(name, obj.get("base"), base_dir, fixed, axes)
    # The boundary: the axes were read in the base's units (SI for an SI base); the study runs in the model's.
    axes = tuple(_to_model(a, base) for a in axes)
    if study == "sweep":
        vary, series = axes[0], axes[1:]
    else:
        x, y, family = axes[0], axes[1], axes[2:]
    _dry_run(base, axes)
    common = dict(name=name, description=description, base=base, fixed=fixed, method=method, origin=origin,
                  source=_normalised(obj, name, study, method), extraction=extraction)  # fmt: skip
    if study == "sweep":
        return SweepSpec(**common, vary=vary, series=series)
    return RegionSpec(**common, x=x, y=y, family=family, root=root, solver=solver, classical=classical)


def _normalised(obj: Mapping[str, Any], name: str, study: str, method: str) -> dict:
    out = {k: copy.deepcopy(v) for k, v in obj.items()}
    out.update(study=study, name=name, method=method)
    return out


def load_spec(path: Union[str, Path], kind: Optional[str] = None) -> Spec:
    """Read and validate a spec file, or the bundled spec of a bare name (``"appendix_i"``; ``kind``:
    require "sweep" or "region"); raises ScenarioError."""
    p = resolve_spec_path(path)
    data = read_scenario_json(p)
    return parse_spec(data, origin=str(p), kind=kind, base_dir=p.parent)


def parse_axis_text(text: str, field: str, default_step: Optional[float] = None) -> NDArray[np.float64]:
    """Command-line values: ``start:stop:step``, ``start:stop`` (with ``default_step``) or ``a,b,c``."""
    t = text.strip()
    try:
        return _parse_axis_text(t, text, field, default_step)
    except ScenarioError as exc:
        if exc.field == field:
            raise
        raise ScenarioError(field, f"{exc.field.rsplit('.', 1)[-1]} {exc.reason}") from None


def _parse_axis_text(t: str, text: str, field: str, default_step: Optional[float]) -> NDArray[np.float64]:
    try:
        parts = [float(p) for p in (t.split(":") if ":" in t else t.split(",")) if p.strip()]
    except ValueError:
        raise ScenarioError(field, f"not a number or start:stop:step: {text!r}") from None
    if not parts:
        raise ScenarioError(field, "empty")
    if not all(math.isfinite(v) for v in parts):
        raise ScenarioError(field, f"must be finite, got {text!r}")
    if ":" in t:
        if len(parts) == 2 and default_step is not None:
            parts.append(default_step)
        if len(parts) != 3:
            raise ScenarioError(field, f"expected start:stop:step, got {text!r}")
        return _range(parts[0], parts[1], parts[2], field)
    return np.array(parts)

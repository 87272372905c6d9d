"""Scenarios: what to simulate, read from JSON and validated before anything runs.

A scenario file looks like this (all quantities nondimensional: lengths in ship
lengths, time in the time one ship length takes at the towing speed, angles in
radians)::

    {"name": "stable", "description": "...",
     "ships": {"leading": "SLICE", "trailing": "Kaimalino"},
     "towline": {"tension": 0.005, "length": 1.2,
                 "attachment_leading": 0.5, "attachment_trailing": 0.5},
     "controller": {"time_constant": 1.0, "rudder_limit": 0.4},
     "initial": {"y1": 0.01},
     "simulation": {"stop_time": 200, "step_size": 0.01, "output_interval": 0.1,
                    "master": "second-order"}}

Rules (every violation raises :class:`towfmu.errors.ScenarioError` naming the
dotted field path):

- ``name``: letters, digits, ``.``, ``_``, ``-`` (it names the default output
  directory ``results/<name>/``); defaults to the file's stem when loaded from a
  file. ``description``: optional text.
- ``ships.leading`` / ``ships.trailing``: a ship name from
  :data:`towfmu.physics.ships.SHIPS`, or a dict of coefficients ``m, Iz, Yv, Yr,
  Nv, Nr, Yvdot, Yrdot, Nvdot, Nrdot`` (required), ``u`` (default 1), ``Ydelta,
  Ndelta`` (required on the leading ship, which carries the rudder; accepted but
  unused on the trailing ship) and an optional ``name``; or ``{"base": "SLICE",
  "Yv": -0.08, ...}`` to override some coefficients of a named ship.
  ``m``, ``Iz`` and ``u`` must be > 0 and the added-mass matrix must be regular.
- ``towline``: ``tension`` T > 0, ``length`` l > 0; attachments (ship lengths from
  amidships: aft on the leading ship, forward on the trailing ship; 0.5 is the
  stern/bow) in [0, 1]: 0 is amidships, 0.5 the end of the hull, values up to 1
  allow a towing boom half a ship length beyond it. A negative value would put
  the point on the wrong half of the hull, so the towline would cross its own ship.
- ``controller``: exactly one of ``time_constant`` (> 0; gains by pole placement)
  and ``gains`` ``{"k_psi", "k_v", "k_r", "k_y"}`` (any finite values), plus
  ``rudder_limit`` (rad, > 0, default 0.4).
- ``initial``: any of ``y1, y2, psi1, psi2, v1, v2, r1, r2`` (missing = 0); the
  towline must start short of 90 degrees (|sin gamma| < 1).
- ``simulation``: ``stop_time`` >= 0 (0: nothing to integrate), ``step_size`` > 0,
  ``output_interval`` > 0 (default: the step size), a whole number of steps;
  the stop time must be a whole number of output intervals (hence of steps), at
  most :data:`MAX_STEPS` steps; ``master`` one of :data:`MASTERS`.

Numbers must be JSON numbers (not booleans, not strings), finite; unknown keys
are rejected at every level with a "did you mean" suggestion.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from towfmu.control.gains import pole_placement_gains
from towfmu.errors import ScenarioError
from towfmu.names import GAIN_NAMES, MASTER_NAMES, STATE_NAMES
from towfmu.physics.equations import hull_coefficients, towline_sin_gamma
from towfmu.physics.ships import (
    HULL_COEFFICIENT_NAMES,
    RUDDER_COEFFICIENT_NAMES,
    SHIPS,
    ShipData,
)
from towfmu.physics.units import NONDIMENSIONAL, Scale, Units
from towfmu.scenario.bundled import resolve_scenario_path
from towfmu.scenario.validation import check_object as _check_object
from towfmu.scenario.validation import join as _join
from towfmu.scenario.validation import number as _number
from towfmu.scenario.validation import parse_int as _parse_int
from towfmu.scenario.validation import suggest as _suggest
from towfmu.scenario.validation import type_name as _type_name

__all__ = [
    "ATTACHMENT_RANGE",
    "GAIN_NAMES",
    "MASTERS",
    "MAX_STEPS",
    "STATE_NAMES",
    "Controller",
    "Scenario",
    "Simulation",
    "Towline",
    "check_gains",
    "load_scenario",
    "loads_scenario_json",
    "parse_scenario",
    "parse_simulation",
    "read_scenario_json",
    "scenario_to_dict",
]

MASTERS = MASTER_NAMES
#: Upper bound on the number of steps of a run (catches a mistyped step size).
MAX_STEPS = 100_000_000
#: Relative tolerance of "a whole number of steps".
STEP_TOLERANCE = 1e-9
#: Range of the towline attachment points [ship lengths from amidships].
ATTACHMENT_RANGE = (0.0, 1.0)

_REQUIRED_HULL = tuple(n for n in HULL_COEFFICIENT_NAMES if n != "u")
_SHIP_KEYS = (*HULL_COEFFICIENT_NAMES, *RUDDER_COEFFICIENT_NAMES, "name", "base")
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")


# --------------------------------------------------------------------------- dataclasses


@dataclass(frozen=True)
class Towline:
    """The towline: constant ``tension`` T, straight ``length`` l [ship lengths],
    attachment points [ship lengths from amidships] aft on the leading ship
    (xp1) and forward on the trailing ship (xp2)."""

    tension: float
    length: float
    attachment_leading: float = 0.5
    attachment_trailing: float = 0.5


@dataclass(frozen=True)
class Controller:
    """The leading ship's full-state feedback delta = -(k_psi psi1 + k_v v1 + k_r r1 + k_y y1).

    Exactly one of ``time_constant`` (gains by pole placement, poles
    b, b-0.05, b-0.10, b-0.15 with b = -1/TC) and ``gains`` (k_psi, k_v, k_r,
    k_y) is set. ``rudder_limit`` is the rudder saturation [rad].
    """

    time_constant: float | None
    gains: tuple[float, float, float, float] | None
    rudder_limit: float = 0.4

    def resolved_gains(self, leading: ShipData) -> tuple[float, float, float, float]:
        """The gains (k_psi, k_v, k_r, k_y): as given, or by pole placement on ``leading``."""
        if self.gains is not None:
            return self.gains
        if self.time_constant is None:
            raise ScenarioError("controller", "neither time_constant nor gains is set")
        k = pole_placement_gains(leading, self.time_constant)
        k_psi, k_v, k_r, k_y = (float(x) for x in k)
        return (k_psi, k_v, k_r, k_y)


@dataclass(frozen=True)
class Simulation:
    """Time grid of a run: ``stop_time``, ``step_size`` (communication step) and
    ``output_interval`` in the FMUs' time, seconds (for a nondimensional scenario,
    L/U = 1 s: nondimensional time); ``master``: the algorithm."""

    stop_time: float
    step_size: float
    output_interval: float
    master: str = MASTERS[0]

    @property
    def n_steps(self) -> int:
        """Number of communication steps from 0 to ``stop_time``."""
        return round(self.stop_time / self.step_size)

    @property
    def output_every(self) -> int:
        """Number of steps between two output rows."""
        return round(self.output_interval / self.step_size)

    @property
    def n_outputs(self) -> int:
        """Number of output rows of a complete run (t = 0 included)."""
        return self.n_steps // self.output_every + 1


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. The ships, towline, controller and ``initial`` (all of
    :data:`STATE_NAMES`) are nondimensional, on the reference length (the leading
    ship's); ``simulation`` is in seconds; ``scale`` (L, U, rho) converts
    (:mod:`towfmu.physics.units`): the thesis' scenarios have the unit scale.
    ``units``: None (the nondimensional form) or "SI" (a dimensional scenario);
    ``ship_lengths``: (L1, L2) [m]; ``notes``: warnings of the reading (e.g. a hull
    outside Clarke's range). ``source`` is the normalised scenario (defaults filled
    in, in the units it was given) as a JSON-able dict, which :func:`parse_scenario`
    accepts back."""

    name: str
    description: str
    leading: ShipData
    trailing: ShipData
    towline: Towline
    controller: Controller
    initial: dict[str, float] = field(hash=False)
    simulation: Simulation
    source: dict = field(hash=False, repr=False)
    scale: Scale = NONDIMENSIONAL
    units: str | None = None
    ship_lengths: tuple[float, float] = (1.0, 1.0)
    notes: tuple[str, ...] = ()

    @property
    def is_si(self) -> bool:
        """True for a dimensional (SI) scenario."""
        return self.units == "SI"

    @property
    def user_units(self) -> Units:
        """The scenario's own units at the boundary (SI through ``scale``, or nondimensional):
        every reader and presenter converts with it (:class:`towfmu.physics.units.Units`)."""
        return Units(self.scale, self.is_si, tuple(self.ship_lengths))

    def with_changes(self, **changes: Any) -> Scenario:
        """A re-validated copy with some fields replaced (``source`` is rebuilt).

        Besides the dataclass fields (``towline=Towline(...)``, ...) a few
        shortcuts are accepted: ``stop_time``, ``step_size``, ``output_interval``,
        ``master`` (into ``simulation``), ``tension``, ``length`` (into
        ``towline``) and ``initial`` as a partial dict (merged).
        """
        if "source" in changes:
            raise TypeError("source is derived from the other fields; it cannot be replaced")
        sim_keys = {f.name for f in dataclasses.fields(Simulation)}
        line_keys = {"tension", "length", "attachment_leading", "attachment_trailing"}
        sim = {k: changes.pop(k) for k in list(changes) if k in sim_keys}
        line = {k: changes.pop(k) for k in list(changes) if k in line_keys}
        if "initial" in changes:
            changes["initial"] = {**self.initial, **changes["initial"]}
        new = dataclasses.replace(self, **changes)
        if sim:
            new = dataclasses.replace(new, simulation=dataclasses.replace(new.simulation, **sim))
        if line:
            new = dataclasses.replace(new, towline=dataclasses.replace(new.towline, **line))
        return parse_scenario(scenario_to_dict(new), origin=f"<{self.name} with changes>")


# --------------------------------------------------------------------------- loading


class _JsonObject(dict):
    """A JSON object that remembers keys given more than once."""

    duplicates: tuple[str, ...] = ()


def _object_pairs(pairs: list[tuple[str, Any]]) -> _JsonObject:
    obj = _JsonObject()
    dup = []
    for key, value in pairs:
        if key in obj:
            dup.append(key)
        obj[key] = value
    obj.duplicates = tuple(dup)
    return obj


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario JSON file, or the bundled scenario of a bare name
    (``"unstable"``, see :mod:`towfmu.scenario.bundled`); raises ScenarioError."""
    path = resolve_scenario_path(path)
    return parse_scenario(read_scenario_json(path), origin=str(path))


def read_scenario_json(path: str | Path) -> Any:
    """The JSON content of a scenario file, not yet validated; raises ScenarioError
    if the file is missing, unreadable or not JSON (with line and column)."""
    where = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(where, "no such file") from None
    except IsADirectoryError:
        raise ScenarioError(where, "is a directory, not a scenario file") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(where, f"not a UTF-8 text file ({exc.reason})") from None
    except OSError as exc:
        raise ScenarioError(where, f"cannot read ({exc.strerror or exc})") from None
    return loads_scenario_json(text, where)


def loads_scenario_json(text: str, where: str = "<string>") -> Any:
    """Parse JSON text (keeping track of duplicate keys); raises ScenarioError with line/col."""
    try:
        return json.loads(text, object_pairs_hook=_object_pairs, parse_int=_parse_int)
    except json.JSONDecodeError as exc:
        raise ScenarioError(where, f"not valid JSON: {exc.msg} at line {exc.lineno}, column {exc.colno}") from None
    except RecursionError:
        raise ScenarioError(where, "not valid JSON: nested too deeply") from None


# --------------------------------------------------------------------------- helpers


def _get_number(obj: Mapping[str, Any], key: str, path: str, default: float | None = None) -> float:
    if key not in obj:
        if default is None:
            raise ScenarioError(_join(path, key), "missing")
        return default
    return _number(obj[key], _join(path, key))


def _positive(x: float, path: str, what: str = "") -> float:
    if x <= 0.0:
        raise ScenarioError(path, f"must be > 0{what}, got {x:g}")
    return x


def _whole_multiple(x: float, unit: float) -> bool:
    k = x / unit
    return abs(k - round(k)) <= STEP_TOLERANCE * max(1.0, abs(k))


# --------------------------------------------------------------------------- sections


def _parse_ship(value: Any, path: str, role: str) -> ShipData:
    if isinstance(value, str):
        if value not in SHIPS:
            raise ScenarioError(path, _unknown_ship(value))
        ship = SHIPS[value]
    elif isinstance(value, Mapping):
        obj = _check_object(value, path, _SHIP_KEYS)
        base: ShipData | None = None
        if "base" in obj:
            b = obj["base"]
            if not isinstance(b, str):
                raise ScenarioError(_join(path, "base"), f"expected a ship name, got {_type_name(b)}")
            if b not in SHIPS:
                raise ScenarioError(_join(path, "base"), _unknown_ship(b))
            base = SHIPS[b]
        coeffs: dict[str, Any] = {}
        for key in (*HULL_COEFFICIENT_NAMES, *RUDDER_COEFFICIENT_NAMES):
            if key in obj:
                coeffs[key] = _number(obj[key], _join(path, key))
            elif base is not None:
                coeffs[key] = getattr(base, key)
            elif key in _REQUIRED_HULL:
                raise ScenarioError(_join(path, key), "missing")
        if "name" in obj:
            name = obj["name"]
            if not isinstance(name, str) or not name.strip():
                raise ScenarioError(_join(path, "name"), "expected a non-empty string")
        elif base is not None:
            changed = sorted(k for k in coeffs if coeffs[k] != getattr(base, k))
            name = f"{base.name} ({', '.join(changed)} changed)" if changed else base.name
        else:
            name = "custom"
        ship = ShipData(**coeffs, name=name)
        for key in ("m", "Iz", "u"):
            _positive(getattr(ship, key), _join(path, key))
        if (ship.Ydelta is None) != (ship.Ndelta is None):
            missing = "Ndelta" if ship.Ndelta is None else "Ydelta"
            raise ScenarioError(_join(path, missing), "missing (Ydelta and Ndelta go together)")
    else:
        raise ScenarioError(path, f"expected a ship name or an object of coefficients, got {_type_name(value)}")
    try:
        hull_coefficients(
            ship.m, ship.Iz, ship.Yv, ship.Yr, ship.Nv, ship.Nr,
            ship.Yvdot, ship.Yrdot, ship.Nvdot, ship.Nrdot, ship.u,
        )  # fmt: skip
    except ValueError as exc:
        raise ScenarioError(path, str(exc)) from None
    if role == "leading" and not ship.has_rudder:
        if isinstance(value, str) or "base" in value:
            raise ScenarioError(
                path, f"{ship.name} has no rudder coefficients; the leading ship needs Ydelta and Ndelta"
            )
        raise ScenarioError(_join(path, "Ydelta"), "missing (the leading ship carries the rudder)")
    return ship


def _unknown_ship(name: str) -> str:
    close = _suggest(name, list(SHIPS), cutoff=0.5)
    hint = f" (did you mean {close!r}?)" if close else ""
    return f"unknown ship {name!r}{hint}; known ships: {', '.join(SHIPS)}"


def _parse_towline(value: Any) -> Towline:
    path = "towline"
    obj = _check_object(value, path, tuple(f.name for f in dataclasses.fields(Towline)))
    tension = _positive(_get_number(obj, "tension", path), "towline.tension")
    length = _positive(_get_number(obj, "length", path), "towline.length")
    lo, hi = ATTACHMENT_RANGE
    att = {}
    for key in ("attachment_leading", "attachment_trailing"):
        x = _get_number(obj, key, path, default=0.5)
        if not lo <= x <= hi:
            raise ScenarioError(
                _join(path, key),
                f"must be in [{lo:g}, {hi:g}] ship lengths from amidships (0.5 = the end of the hull), got {x:g}",
            )
        att[key] = x
    return Towline(tension, length, **att)


def _parse_controller(value: Any) -> Controller:
    path = "controller"
    obj = _check_object(value, path, ("time_constant", "gains", "rudder_limit"))
    has_tc, has_gains = "time_constant" in obj, "gains" in obj
    if has_tc and has_gains:
        raise ScenarioError(path, "give either time_constant or gains, not both")
    if not has_tc and not has_gains:
        raise ScenarioError(path, "missing time_constant or gains (give exactly one)")
    tc = gains = None
    if has_tc:
        tc = _positive(_number(obj["time_constant"], "controller.time_constant"), "controller.time_constant")
    else:
        gpath = "controller.gains"
        gobj = _check_object(obj["gains"], gpath, GAIN_NAMES)
        k_psi, k_v, k_r, k_y = (_get_number(gobj, k, gpath) for k in GAIN_NAMES)
        gains = (k_psi, k_v, k_r, k_y)
    limit = _positive(_get_number(obj, "rudder_limit", path, default=0.4), "controller.rudder_limit", " rad")
    return Controller(time_constant=tc, gains=gains, rudder_limit=limit)


def _parse_initial(value: Any) -> dict[str, float]:
    obj = _check_object(value, "initial", STATE_NAMES)
    return {k: _get_number(obj, k, "initial", default=0.0) for k in STATE_NAMES}


#: Defaults of a nondimensional scenario's step size and stop time.
DEFAULT_STEP_SIZE = 0.01
DEFAULT_STOP_TIME = 200.0


def parse_simulation(
    value: Any, default_step: float = DEFAULT_STEP_SIZE, default_stop: float = DEFAULT_STOP_TIME
) -> Simulation:
    """The ``simulation`` block; a missing step size is ``default_step``, a missing stop time
    ``default_stop`` rounded to a whole number of output intervals (at least one)."""
    path = "simulation"
    obj = _check_object(value, path, tuple(f.name for f in dataclasses.fields(Simulation)))
    step = _positive(_get_number(obj, "step_size", path, default=default_step), "simulation.step_size")
    interval = _positive(_get_number(obj, "output_interval", path, default=step), "simulation.output_interval")
    if "stop_time" in obj:
        stop = _get_number(obj, "stop_time", path)
    else:
        stop = max(1, round(default_stop / interval)) * interval
    if stop < 0.0:
        raise ScenarioError("simulation.stop_time", f"must be >= 0, got {stop:g}")
    if not _whole_multiple(interval, step):
        raise ScenarioError(
            "simulation.output_interval",
            f"{interval:g} is not a whole number of steps of {step:g} ({interval / step:.6g} steps)",
        )
    if not _whole_multiple(stop, step):
        raise ScenarioError(
            "simulation.stop_time",
            f"{stop:g} is not a whole number of steps of {step:g} ({stop / step:.6g} steps)",
        )
    if not _whole_multiple(stop, interval):
        raise ScenarioError(
            "simulation.stop_time",
            f"{stop:g} is not a whole number of output intervals of {interval:g} ({stop / interval:.6g} intervals)",
        )
    if stop / step > MAX_STEPS:
        raise ScenarioError(
            "simulation.step_size",
            f"{step:g} gives {stop / step:.3g} steps to t = {stop:g}; at most {MAX_STEPS:.0e}",
        )
    master = obj.get("master", MASTERS[0])
    if not isinstance(master, str):
        raise ScenarioError("simulation.master", f"expected a string, got {_type_name(master)}")
    if master not in MASTERS:
        close = _suggest(master.replace("_", "-").replace(" ", "-"), MASTERS, cutoff=0.5)
        hint = f"did you mean {close!r}? " if close else ""
        raise ScenarioError("simulation.master", f"unknown master {master!r}; {hint}known: {', '.join(MASTERS)}")
    return Simulation(stop_time=stop, step_size=step, output_interval=interval, master=master)


def _check_towline_angle(initial: Mapping[str, float], towline: Towline) -> None:
    s = towline_sin_gamma(
        initial["y1"], initial["psi1"], initial["y2"], initial["psi2"],
        towline.length, towline.attachment_leading, towline.attachment_trailing,
    )  # fmt: skip
    if not abs(s) < 1.0:
        raise ScenarioError(
            "initial",
            f"the towline starts at or past 90 degrees: sin(gamma) = {s:.6g} "
            f"(y2 + xp2 sin psi2 - y1 + xp1 sin psi1 must be shorter than the towline length {towline.length:g})",
        )


# --------------------------------------------------------------------------- parse / dump

_TOP_KEYS = ("name", "description", "ships", "towline", "controller", "initial", "simulation")


def parse_scenario(data: Any, origin: str = "<dict>") -> Scenario:
    """Validate a scenario given as a (JSON-like) dict; raises ScenarioError.

    ``origin`` is where the data came from (a file path or ``"<dict>"``); a
    missing ``name`` defaults to the stem of a file path.
    """
    if isinstance(data, Mapping) and "units" in data:
        from towfmu.scenario.dimensional import TOP_KEYS as si_keys

        obj = _check_object(data, "", si_keys)
    else:
        obj = _check_object(data, "", _TOP_KEYS)

    if "name" in obj:
        name = obj["name"]
        if not isinstance(name, str):
            raise ScenarioError("name", f"expected a string, got {_type_name(name)}")
    elif not origin.startswith("<"):
        name = Path(origin).stem
    else:
        raise ScenarioError("name", "missing")
    if not _NAME_RE.match(name):
        raise ScenarioError(
            "name", f"{name!r} must be letters, digits, '.', '_' or '-' (it names the output directory)"
        )
    description = obj.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError("description", f"expected a string, got {_type_name(description)}")

    if "units" in obj:
        from towfmu.scenario.dimensional import parse_si

        return parse_si(obj, name, description)
    for key in ("ships", "towline", "controller"):
        if key not in obj:
            raise ScenarioError(key, "missing")
    ships = _check_object(obj["ships"], "ships", ("leading", "trailing"))
    for key in ("leading", "trailing"):
        if key not in ships:
            raise ScenarioError(f"ships.{key}", "missing")
    leading = _parse_ship(ships["leading"], "ships.leading", "leading")
    trailing = _parse_ship(ships["trailing"], "ships.trailing", "trailing")
    towline = _parse_towline(obj["towline"])
    controller = _parse_controller(obj["controller"])
    initial = _parse_initial(obj.get("initial", {}))
    simulation = parse_simulation(obj.get("simulation", {}))
    _check_towline_angle(initial, towline)

    partial = Scenario(
        name=name, description=description, leading=leading, trailing=trailing, towline=towline,
        controller=controller, initial=initial, simulation=simulation, source={},
    )  # fmt: skip
    return dataclasses.replace(partial, source=scenario_to_dict(partial))


def _ship_to_source(ship: ShipData) -> str | dict[str, Any]:
    if SHIPS.get(ship.name) == ship:
        return ship.name
    out: dict[str, Any] = {"name": ship.name}
    out.update(ship.coefficients())
    return out


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """The normalised JSON-able form of a scenario (every default written out; an SI
    scenario's in SI, its ships by length and prime coefficients on the reference length)."""
    if scenario.units == "SI":
        from towfmu.scenario.dimensional import si_source

        return si_source(scenario)
    c = scenario.controller
    controller: dict[str, Any] = (
        {"time_constant": c.time_constant}
        if c.gains is None
        else {"gains": dict(zip(GAIN_NAMES, c.gains, strict=True))}
    )
    controller["rudder_limit"] = c.rudder_limit
    return {
        "name": scenario.name,
        "description": scenario.description,
        "ships": {
            "leading": _ship_to_source(scenario.leading),
            "trailing": _ship_to_source(scenario.trailing),
        },
        "towline": dataclasses.asdict(scenario.towline),
        "controller": controller,
        "initial": {k: float(scenario.initial[k]) for k in STATE_NAMES},
        "simulation": dataclasses.asdict(scenario.simulation),
    }


def nondimensional_twin(scenario: Scenario) -> Scenario:
    """The same tow in the thesis' nondimensional form: the model underneath an SI scenario (ships,
    towline, controller and initial state as they are; the simulation block divided by L/U) as a
    scenario of its own, for an analysis that runs the FMUs in the model's units. A nondimensional
    scenario is its own twin."""
    if not scenario.is_si:
        return scenario
    t = scenario.scale.time
    sim = scenario.simulation
    nd = dataclasses.replace(
        scenario, scale=NONDIMENSIONAL, units=None, ship_lengths=(1.0, 1.0), notes=(),
        simulation=dataclasses.replace(sim, step_size=sim.step_size / t, stop_time=sim.stop_time / t,
                                       output_interval=sim.output_interval / t),
    )  # fmt: skip
    return parse_scenario(scenario_to_dict(nd), origin=f"<{scenario.name}, nondimensional>")


def check_gains(scenario: Scenario) -> tuple[float, float, float, float]:
    """Resolve the controller gains now, turning a failure into a ScenarioError.

    Pole placement fails, e.g., for a leading ship whose rudder cannot steer it
    (Ydelta = Ndelta = 0).
    """
    where = "controller.gains" if scenario.controller.gains is not None else "controller.time_constant"
    try:
        gains = scenario.controller.resolved_gains(scenario.leading)
    except ScenarioError:
        raise
    except Exception as exc:  # noqa: BLE001 - any failure of pole placement is a bad scenario
        reason = getattr(exc, "reason", None) if getattr(exc, "field", None) == "ship" else None
        if reason:  # e.g. a rudder that cannot steer the ship
            raise ScenarioError("ships.leading", f"pole placement failed: {reason}") from None
        raise ScenarioError(where, f"pole placement failed: {exc}") from None
    if not all(math.isfinite(k) for k in gains):
        raise ScenarioError(where, f"pole placement gave non-finite gains {gains}")
    return gains

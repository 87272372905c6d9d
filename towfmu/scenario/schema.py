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

**A chain of N ships** (a tandem tow; the pair is the chain of 2)::

    {"name": "chain3",
     "ships": ["SLICE", "Kaimalino", {"base": "Kaimalino", "Nv": -0.004}],
     "towlines": [{"tension": 0.01, "length": 1.2},
                  {"tension": 0.005, "length": 1.0, "attachment_leading": 0.4}],
     "controller": {"time_constant": 1.0},
     "initial": {"y1": 0.01, "psi3": 0.002}}

- ``ships``: a list of N >= 2 entries, the leading ship first, each as a pair's ship entry (a
  name, coefficients, ``base`` + overrides); the first carries the rudder. Errors name
  ``ships[k]`` (0-based, as in the list).
- ``towlines`` (instead of ``towline``): N - 1 objects as ``towline``; line j (0-based
  ``towlines[j]``) joins ``ships[j]`` (ahead; ``attachment_leading`` aft of its amidships) and
  ``ships[j + 1]`` (astern; ``attachment_trailing`` forward of its amidships), with its own tension.
- ``initial``: any of :func:`towfmu.names.chain_state_names` ``y1 .. yN, psi1 .., v1 .., r1 ..``
  (1 = the leading ship; missing = 0); every line must start short of 90 degrees.
- The pair form (``ships`` an object, ``towline``) is exactly the 2-list: the same Scenario,
  equal in every field; the normalised ``source`` of a 2-chain is written in the pair form.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from towfmu.errors import ScenarioError
from towfmu.names import GAIN_NAMES, STATE_NAMES, chain_state_names, name_problem
from towfmu.physics.ships import (
    SHIPS,
    ShipData,
)
from towfmu.physics.units import NONDIMENSIONAL, Scale, Units
from towfmu.scenario.bundled import resolve_scenario_path
from towfmu.scenario.dimensional import TOP_KEYS as SI_TOP_KEYS
from towfmu.scenario.dimensional import parse_si, si_source
from towfmu.scenario.sanity import ScenarioWarning
from towfmu.scenario.sections import (
    ATTACHMENT_RANGE,
    MASTERS,
    MAX_STEPS,
    Controller,
    Simulation,
    Towline,
    _get_number,
    _positive,
    chain_lists,
    check_towline_angles,
    parse_ship,
    parse_simulation,
)
from towfmu.scenario.validation import check_object as _check_object
from towfmu.scenario.validation import join as _join
from towfmu.scenario.validation import number as _number
from towfmu.scenario.validation import parse_int as _parse_int
from towfmu.scenario.validation import type_name as _type_name

__all__ = [
    "ATTACHMENT_RANGE",
    "GAIN_NAMES",
    "MASTERS",
    "MAX_STEPS",
    "STATE_NAMES",
    "ChainNotSupported",
    "Controller",
    "Scenario",
    "Simulation",
    "Towline",
    "chain_lists",
    "check_gains",
    "load_scenario",
    "loads_scenario_json",
    "parse_scenario",
    "parse_simulation",
    "read_scenario_json",
    "scenario_to_dict",
]


# --------------------------------------------------------------------------- dataclasses


class ChainNotSupported(ScenarioError):
    """A chain of more than two ships given to an analysis that handles only a pair (for now): one
    line ``error: ships: a chain of N ships: <what> supports a pair (2 ships) only for now``, exit 2
    (raised by :meth:`Scenario.require_pair`)."""


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: a chain of N >= 2 ships (the thesis' pair is N = 2).

    The data model:

    - ``ships``: N :class:`~towfmu.physics.ships.ShipData`, the leading ship (``ships[0]``, with
      the rudder and the autopilot) first; nondimensional on the reference length (ship 0's).
    - ``towlines``: N - 1 :class:`Towline`; ``towlines[j]`` joins ``ships[j]`` (ahead, its
      ``attachment_leading`` aft of amidships) and ``ships[j + 1]`` (astern, its
      ``attachment_trailing`` forward of amidships), each with its own constant tension.
    - ``initial``: all of :func:`towfmu.names.chain_state_names` (y1 .. yN, psi1 .., v1 .., r1 ..,
      1 = the leading ship), nondimensional; for N = 2 exactly :data:`STATE_NAMES`.
    - ``controller``: the leading ship's full-state autopilot; ``simulation`` in seconds; ``scale``
      (L, U, rho) converts (:mod:`towfmu.physics.units`): the thesis' scenarios have the unit scale.
    - ``units``: None (the nondimensional form) or "SI"; ``ship_lengths``: the N lengths [m] (1.0
      each in a nondimensional scenario); ``warnings``: sanity warnings of the reading
      (:class:`towfmu.scenario.sanity.ScenarioWarning`; ``notes``: the same as sentences).
    - ``source``: the normalised scenario (defaults filled in, in the units it was given) as a
      JSON-able dict, which :func:`parse_scenario` accepts back (a 2-chain in the pair form).

    For N = 2 the pair's names still work: :attr:`leading` (``ships[0]``, any N),
    :attr:`trailing` (``ships[1]``) and :attr:`towline` (``towlines[0]``). On a longer chain the
    last two raise :class:`ChainNotSupported` (a ScenarioError: one line, exit 2): pair-only code
    refuses a chain through them, or first by :meth:`require_pair` naming itself.
    """

    name: str
    description: str
    ships: tuple[ShipData, ...]
    towlines: tuple[Towline, ...]
    controller: Controller
    initial: dict[str, float] = field(hash=False)
    simulation: Simulation
    source: dict = field(hash=False, repr=False)
    scale: Scale = NONDIMENSIONAL
    units: str | None = None
    ship_lengths: tuple[float, ...] = (1.0, 1.0)
    warnings: tuple[ScenarioWarning, ...] = field(default=(), hash=False)

    @property
    def n_ships(self) -> int:
        """N, the number of ships (2 for a pair)."""
        return len(self.ships)

    @property
    def is_chain(self) -> bool:
        """True for more than two ships (pair-only analyses refuse it)."""
        return len(self.ships) > 2

    @property
    def state_names(self) -> tuple[str, ...]:
        """The keys of :attr:`initial`: y1 .. yN, psi1 .., v1 .., r1 .. (:data:`STATE_NAMES` for a pair)."""
        return chain_state_names(len(self.ships))

    @property
    def leading(self) -> ShipData:
        """The leading ship, ``ships[0]`` (it carries the rudder)."""
        return self.ships[0]

    @property
    def trailing(self) -> ShipData:
        """The pair's trailing ship, ``ships[1]``; a longer chain raises :class:`ChainNotSupported`."""
        self.require_pair(None)
        return self.ships[1]

    @property
    def towline(self) -> Towline:
        """The pair's towline, ``towlines[0]``; a longer chain raises :class:`ChainNotSupported`."""
        self.require_pair(None)
        return self.towlines[0]

    def require_pair(self, what: str | None) -> None:
        """Raise :class:`ChainNotSupported` naming ``what`` (e.g. "towfmu margins") unless N = 2; None:
        "this analysis" (the command line names the command instead, :func:`towfmu.cli.common.run_command`)."""
        if len(self.ships) != 2:
            exc = ChainNotSupported(
                "ships", f"a chain of {len(self.ships)} ships: {what or 'this analysis'} supports a pair (2 ships) "
                "only for now"
            )  # fmt: skip
            exc.n_ships, exc.unnamed = len(self.ships), what is None
            raise exc

    @property
    def notes(self) -> tuple[str, ...]:
        """The warnings as sentences ``"<field>: <message>"`` (:attr:`warnings` holds them structured)."""
        return tuple(str(w) for w in self.warnings)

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

        Besides the dataclass fields (``towlines=(Towline(...), ...)``, ``ships=...``) a few
        shortcuts are accepted: ``stop_time``, ``step_size``, ``output_interval``,
        ``master`` (into ``simulation``), ``leading=ShipData`` (``ships[0]``), for a pair
        ``trailing=ShipData`` and ``towline=Towline``, ``tension``, ``length`` (into
        ``towline``; a chain refuses these four) and ``initial`` as a partial dict (merged).
        """
        if "source" in changes:
            raise TypeError("source is derived from the other fields; it cannot be replaced")
        sim_keys = {f.name for f in dataclasses.fields(Simulation)}
        line_keys = {"tension", "length", "attachment_leading", "attachment_trailing"}
        sim = {k: changes.pop(k) for k in list(changes) if k in sim_keys}
        line = {k: changes.pop(k) for k in list(changes) if k in line_keys}
        ships = list(changes.pop("ships", self.ships))
        towlines = list(changes.pop("towlines", self.towlines))
        if "leading" in changes:
            ships[0] = changes.pop("leading")
        if "trailing" in changes or "towline" in changes or line:
            self.require_pair("changing the trailing ship or the towline (give ships or towlines)")
        if "trailing" in changes:
            ships[1] = changes.pop("trailing")
        if "towline" in changes:
            towlines[0] = changes.pop("towline")
        if line:
            towlines[0] = dataclasses.replace(towlines[0], **line)
        if "initial" in changes:
            changes["initial"] = {**self.initial, **changes["initial"]}
        new = dataclasses.replace(self, ships=tuple(ships), towlines=tuple(towlines), **changes)
        if sim:
            new = dataclasses.replace(new, simulation=dataclasses.replace(new.simulation, **sim))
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


# --------------------------------------------------------------------------- sections (nondimensional)


def _parse_towline(value: Any, path: str = "towline") -> Towline:
    obj = _check_object(value, path, tuple(f.name for f in dataclasses.fields(Towline)))
    tension = _positive(_get_number(obj, "tension", path), _join(path, "tension"))
    length = _positive(_get_number(obj, "length", path), _join(path, "length"))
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


def _parse_initial(value: Any, n_ships: int = 2) -> dict[str, float]:
    names = chain_state_names(n_ships)
    obj = _check_object(value, "initial", names)
    return {k: _get_number(obj, k, "initial", default=0.0) for k in names}


# --------------------------------------------------------------------------- parse / dump

_TOP_KEYS = ("name", "description", "ships", "towline", "towlines", "controller", "initial", "simulation")


def parse_scenario(data: Any, origin: str = "<dict>") -> Scenario:
    """Validate a scenario given as a (JSON-like) dict; raises ScenarioError.

    ``origin`` is where the data came from (a file path or ``"<dict>"``); a
    missing ``name`` defaults to the stem of a file path.
    """
    if isinstance(data, Mapping) and "units" in data:
        obj = _check_object(data, "", SI_TOP_KEYS)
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
    problem = name_problem(name)
    if problem is not None:
        raise ScenarioError("name", problem)
    description = obj.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError("description", f"expected a string, got {_type_name(description)}")

    if "units" in obj:
        return Scenario(**parse_si(obj, name, description))
    ship_entries, line_entries = chain_lists(obj)
    if "controller" not in obj:
        raise ScenarioError("controller", "missing")
    ships = tuple(parse_ship(v, path, "leading" if k == 0 else "trailing") for k, (path, v) in enumerate(ship_entries))
    towlines = tuple(_parse_towline(v, path) for path, v in line_entries)
    controller = _parse_controller(obj["controller"])
    initial = _parse_initial(obj.get("initial", {}), len(ships))
    simulation = parse_simulation(obj.get("simulation", {}))
    check_towline_angles(initial, towlines)

    partial = Scenario(
        name=name, description=description, ships=ships, towlines=towlines,
        controller=controller, initial=initial, simulation=simulation, source={},
        ship_lengths=(1.0,) * len(ships),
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
        return si_source(scenario)
    c = scenario.controller
    controller: dict[str, Any] = (
        {"time_constant": c.time_constant}
        if c.gains is None
        else {"gains": dict(zip(GAIN_NAMES, c.gains, strict=True))}
    )
    controller["rudder_limit"] = c.rudder_limit
    out: dict[str, Any] = {"name": scenario.name, "description": scenario.description}
    if scenario.n_ships == 2:  # the pair form
        out["ships"] = {"leading": _ship_to_source(scenario.ships[0]), "trailing": _ship_to_source(scenario.ships[1])}
        out["towline"] = dataclasses.asdict(scenario.towlines[0])
    else:
        out["ships"] = [_ship_to_source(ship) for ship in scenario.ships]
        out["towlines"] = [dataclasses.asdict(line) for line in scenario.towlines]
    out["controller"] = controller
    out["initial"] = {k: float(scenario.initial[k]) for k in scenario.state_names}
    out["simulation"] = dataclasses.asdict(scenario.simulation)
    return out


def nondimensional_twin(scenario: Scenario) -> Scenario:
    """The same tow in the model's units: for an SI scenario, the SI scenario at the unit scale
    (L = 1 m, U = 1 m/s, rho/2 = 1 kg/m^3, where every factor is exactly 1), its ships, towline,
    controller and initial state the model's, the towed ship ``L2 / L`` long (its attachment keeps
    its range), the simulation block divided by L/U: an analysis that runs the FMUs on it works in
    the model's units. A nondimensional scenario is its own twin."""
    if not scenario.is_si:
        return scenario
    t = scenario.scale.time
    sim = scenario.simulation
    L1 = scenario.ship_lengths[0]
    unit = dataclasses.replace(
        scenario, scale=Scale(1.0, 1.0, 2.0), ship_lengths=tuple(L / L1 for L in scenario.ship_lengths), warnings=(),
        simulation=dataclasses.replace(sim, step_size=sim.step_size / t, stop_time=sim.stop_time / t,
                                       output_interval=sim.output_interval / t),
    )  # fmt: skip
    d = si_source(unit)
    d.pop("speed_knots", None)
    d.update(speed=1.0, water_density=2.0, name=scenario.name)
    return parse_scenario(d, origin=f"<{scenario.name}, in the model's units>")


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

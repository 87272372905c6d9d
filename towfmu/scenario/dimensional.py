"""Dimensional (SI) scenarios: ``"units": "SI"``, read into the nondimensional model underneath.

::

    {"units": "SI", "speed": 3.0, "water_density": 1025,
     "ships": {"leading":  {"name": "tug", "particulars": {"length": 60, "beam": 12, "draught": 3.5,
                                                           "block_coefficient": 0.6, "gyration_radius": 15},
                            "rudder": {"Ydelta": 0.004, "Ndelta": -0.002}},
               "trailing": {"length": 45, "coefficients": {"m": 0.012, "Iz": 0.0007, ...}}},
     "towline": {"tension": 20000, "length": 80, "attachment_leading": 30, "attachment_trailing": 22},
     "controller": {"time_constant": 20},
     "initial": {"y1": 1.0},
     "simulation": {"stop_time": 900, "step_size": 0.2}}

- ``speed`` [m/s] or ``speed_knots``; ``water_density`` [kg/m^3], default 1025.
- A ship: ``particulars`` (``length, beam, draught, block_coefficient`` and ``gyration_radius`` [m],
  default 0.25 length), estimated with Clarke et al. (1983) (:mod:`towfmu.physics.clarke`; a warning
  outside the regressions' range), or ``length`` [m] and prime ``coefficients`` (the thesis' names,
  ``m, Iz, Yv, Yr, Nv, Nr, Yvdot, Yrdot, Nvdot, Nrdot``, optional ``u``; or ``{"base": "SLICE", ...}``)
  nondimensional on ``coefficient_length`` [m] (default: ``length``); optional ``name``.
- The leading ship's ``rudder``: prime ``Ydelta``/``Ndelta`` (on the same length as the coefficients),
  or a turning test ``{"turning_radius": m, "rudder_angle_deg": deg}`` (or ``rudder_angle`` [rad],
  ``ndelta_over_ydelta`` default -0.5; thesis Appendix F).
- ``towline``: ``tension`` [N], ``length`` [m], ``attachment_leading`` (aft of amidships) and
  ``attachment_trailing`` (forward of amidships) [m], default half each ship's length (stern / bow),
  each in [0, that ship's length].
- ``controller``: ``time_constant`` [s] or ``gains`` in SI (``k_psi`` [rad/rad], ``k_v`` [rad per m/s],
  ``k_r`` [rad per rad/s], ``k_y`` [rad/m]); ``rudder_limit`` [rad] or ``rudder_limit_deg``.
- ``initial``: ``y1, y2`` [m], ``psi1, psi2`` [rad] (or ``psi1_deg``...), ``v1, v2`` [m/s],
  ``r1, r2`` [rad/s] (or ``r1_deg_s``...).
- ``simulation``: ``stop_time``, ``step_size``, ``output_interval`` [s], ``master``; the step defaults
  to 0.01 L/U, the stop time to 200 L/U rounded to whole steps.

A chain (``"ships"`` a list, leading first, and ``"towlines"`` a list of N - 1 lines, see
:mod:`towfmu.scenario.schema`) takes the same entries; ``initial`` then takes y1 .. yN (and psiK_deg,
rK_deg_s). Instead of each line's ``tension`` a chain (or a pair) may give each towed ship's calm-water
``resistance`` [N] (every ship but the leading one): line j's tension is then the resistance of
everything astern of it (the sum over ships j + 1 .. N). Either every line has its tension or every
towed ship its resistance. The normalised source keeps the tensions.

The pair is made nondimensional on the leading ship's length L1 with the speed U and density rho
(:class:`towfmu.physics.units.Scale`); the trailing ship's prime coefficients are rescaled exactly
from its own length by powers of L2/L1 (:func:`towfmu.physics.units.rescale_coefficients`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from towfmu.errors import ScenarioError
from towfmu.names import GAIN_NAMES, chain_state_names
from towfmu.physics.clarke import Particulars, clarke_coefficients
from towfmu.physics.resistance import resistance_from_particulars, resistance_from_prime_mass
from towfmu.physics.ships import HULL_COEFFICIENT_NAMES, RUDDER_COEFFICIENT_NAMES, ShipData
from towfmu.physics.units import (
    GAIN_KINDS,
    GAIN_UNITS,
    KNOT,
    SEA_WATER_DENSITY,
    STATE_KINDS,
    STATE_UNITS,
    Scale,
    rescale_coefficients,
)
from towfmu.scenario import sections
from towfmu.scenario.quantities import quantity
from towfmu.scenario.sanity import (
    ScenarioWarning,
    chain_tension_warning,
    clarke_warnings,
    froude_warnings,
    tension_warning,
)
from towfmu.scenario.validation import PLAIN_TEXT, check_object, join, type_name
from towfmu.scenario.validation import number as _plain_number

if TYPE_CHECKING:  # pragma: no cover
    from towfmu.scenario.schema import Scenario

TOP_KEYS = (
    "name", "description", "units", "speed", "speed_knots", "water_density",
    "ships", "towline", "towlines", "controller", "initial", "simulation",
)  # fmt: skip
_SHIP_KEYS = ("name", "particulars", "length", "coefficient_length", "coefficients", "rudder", "resistance")
_PARTICULARS = ("length", "beam", "draught", "block_coefficient", "gyration_radius")
_TURNING_KEYS = ("turning_radius", "rudder_angle", "rudder_angle_deg", "ndelta_over_ydelta")
#: The rudder's particulars (MMG standard method, :mod:`towfmu.control.mmg_rudder`) and their kinds.
_MMG_KEYS = {"area": "area", "span": "length", "aspect_ratio": None, "x_R": "length", "a_H": None,
             "x_H": "length", "inflow_speed_ratio": None}  # fmt: skip
_RUDDER_KEYS = ("Ydelta", "Ndelta", *_TURNING_KEYS, *_MMG_KEYS)
#: Default step and stop time, in units of L/U (the nondimensional scenarios' defaults).
DEFAULT_STEP = 0.01
DEFAULT_STOP = 200.0


def _number(value: Any, path: str) -> float:
    """A field of an SI scenario that takes a plain number (a prime coefficient, a ratio, degrees)."""
    return _plain_number(value, path, PLAIN_TEXT)


def _positive(
    obj: Mapping[str, Any], key: str, path: str, default: float | None = None, kind: str | None = None
) -> float:
    """obj[key] > 0 (or ``default``): a value of ``kind`` (a number in its SI unit or a string with a
    unit, :func:`towfmu.scenario.quantities.quantity`), or a plain number when ``kind`` is None."""
    if key not in obj:
        if default is None:
            raise ScenarioError(join(path, key), "missing")
        return default
    x = _number(obj[key], join(path, key)) if kind is None else quantity(obj[key], kind, join(path, key))
    if not x > 0.0:
        raise ScenarioError(join(path, key), f"must be > 0, got {x:g}")
    return x


def _one_of(obj: Mapping[str, Any], path: str, keys: tuple[str, str]) -> str | None:
    given = [k for k in keys if k in obj]
    if len(given) > 1:
        raise ScenarioError(join(path, given[1]), f"give {keys[0]} or {keys[1]}, not both")
    return given[0] if given else None


def _scale(obj: Mapping[str, Any], length: float) -> Scale:
    which = _one_of(obj, "", ("speed", "speed_knots"))
    if which is None:
        raise ScenarioError("speed", "missing (the towing speed in m/s, or speed_knots)")
    speed = _positive(obj, which, "", kind="speed" if which == "speed" else None)
    if which == "speed_knots":
        speed *= KNOT
    rho = _positive(obj, "water_density", "", SEA_WATER_DENSITY, kind="density")
    return Scale(length, speed, rho)


def _ship(value: Any, path: str, role: str, notes: list[ScenarioWarning]) -> tuple[ShipData, float, float, dict]:
    """(ship on its coefficient length, its length [m], that coefficient length [m], normalised source entry)."""
    obj = check_object(value, path, _SHIP_KEYS)
    name = obj.get("name", role)
    if not isinstance(name, str) or not name.strip():
        raise ScenarioError(join(path, "name"), "expected a non-empty string")
    has_p, has_c = "particulars" in obj, "coefficients" in obj
    if has_p == has_c:
        raise ScenarioError(
            path, "give either particulars or length and coefficients" + (", not both" if has_p else "")
        )
    if has_p:
        for key in ("length", "coefficient_length"):
            if key in obj:
                raise ScenarioError(join(path, key), "not with particulars (the length is particulars.length)")
        ppath = join(path, "particulars")
        pobj = check_object(obj["particulars"], ppath, _PARTICULARS)
        vals = {
            k: _positive(pobj, k, ppath, kind=None if k == "block_coefficient" else "length")
            for k in _PARTICULARS
            if k != "gyration_radius"
        }
        vals["gyration_radius"] = _positive(pobj, "gyration_radius", ppath, 0.25 * vals["length"], "length")
        part = Particulars(**vals)
        if part.block_coefficient > 1.0:
            raise ScenarioError(join(ppath, "block_coefficient"), f"must be <= 1, got {part.block_coefficient:g}")
        notes.extend(clarke_warnings(path, part))
        coeffs: dict[str, float] = dict(clarke_coefficients(part))
        length = coefficient_length = part.length
        entry: dict[str, Any] = {"name": name, "particulars": dataclasses.asdict(part)}
    else:
        length = _positive(obj, "length", path, kind="length")
        coefficient_length = _positive(obj, "coefficient_length", path, length, "length")
        cpath = join(path, "coefficients")
        raw = obj["coefficients"]
        if isinstance(raw, Mapping):
            for key, v in raw.items():
                if isinstance(v, str) and key not in ("name", "base"):
                    _number(v, join(cpath, key))  # prime: plain numbers
            for key in RUDDER_COEFFICIENT_NAMES:
                if key in raw:
                    raise ScenarioError(join(cpath, key), f"give the rudder in {join(path, 'rudder')}")
        base_ship = sections.parse_ship(raw, cpath, "trailing")  # the nondimensional reader of coefficients
        coeffs = {k: getattr(base_ship, k) for k in HULL_COEFFICIENT_NAMES}
        entry = {"name": name, "length": length, "coefficient_length": coefficient_length, "coefficients": dict(coeffs)}
    if "resistance" in obj:
        if role == "leading":
            raise ScenarioError(join(path, "resistance"), "the leading ship tows; give the towed ships' resistance")
        entry["resistance"] = _positive(obj, "resistance", path, kind="force")
    rudder: dict[str, float] = {}
    if "rudder" in obj:
        if role != "leading":
            why = (
                "the trailing ship has no rudder" if path == "ships.trailing" else "only the leading ship has a rudder"
            )
            raise ScenarioError(join(path, "rudder"), f"{why} in the model")
        rudder, entry["rudder"] = _rudder(obj["rudder"], join(path, "rudder"), coeffs, coefficient_length, length)
    elif role == "leading":
        raise ScenarioError(join(path, "rudder"), "missing (the leading ship carries the rudder)")
    ship = ShipData(**coeffs, **rudder, name=name)
    return ship, length, coefficient_length, entry


def _rudder(
    value: Any, path: str, coeffs: Mapping[str, float], coefficient_length: float, length: float
) -> tuple[dict, dict]:
    """The leading ship's rudder: Ydelta/Ndelta, a turning test, or the rudder's particulars."""
    obj = check_object(value, path, _RUDDER_KEYS)
    ways = [
        (w, [k for k in keys if k in obj])
        for w, keys in (("Ydelta and Ndelta", RUDDER_COEFFICIENT_NAMES), ("a turning test", _TURNING_KEYS),
                        ("the rudder's particulars", tuple(_MMG_KEYS)))
        if any(k in obj for k in keys)
    ]  # fmt: skip
    if len(ways) > 1:
        raise ScenarioError(join(path, ways[1][1][0]), f"give {ways[0][0]}, or {ways[1][0]}, not both")
    if any(k in obj for k in _MMG_KEYS):
        return _rudder_from_particulars(obj, path, coefficient_length, length)
    if "Ydelta" in obj or "Ndelta" in obj:
        out = {k: _number(obj[k], join(path, k)) if k in obj else None for k in RUDDER_COEFFICIENT_NAMES}
        for k, v in out.items():
            if v is None:
                raise ScenarioError(join(path, k), "missing (Ydelta and Ndelta go together)")
        return dict(out), dict(out)
    radius = _positive(obj, "turning_radius", path, kind="length")
    which = _one_of(obj, path, ("rudder_angle", "rudder_angle_deg"))
    if which is None:
        raise ScenarioError(join(path, "rudder_angle_deg"), "missing (the rudder angle of the turning test)")
    angle = _positive(obj, which, path, kind="angle" if which == "rudder_angle" else None)
    if which == "rudder_angle_deg":
        angle = math.radians(angle)
    ratio = _number(obj.get("ndelta_over_ydelta", -0.5), join(path, "ndelta_over_ydelta"))
    from towfmu.control.rudder import rudder_coefficients_from_turning  # Appendix F, one place

    try:
        yd, nd = rudder_coefficients_from_turning(coeffs, radius / coefficient_length, angle, ratio)
    except ValueError as exc:
        field = getattr(exc, "field", "turning_radius")
        raise ScenarioError(join(path, field), getattr(exc, "reason", str(exc))) from None
    entry = {"turning_radius": radius, "rudder_angle": angle, "ndelta_over_ydelta": ratio}
    return {"Ydelta": yd, "Ndelta": nd}, entry


def _rudder_from_particulars(
    obj: Mapping[str, Any], path: str, coefficient_length: float, length: float
) -> tuple[dict, dict]:
    """Ydelta, Ndelta on ``coefficient_length`` from area, span or aspect ratio, x_R, a_H, x_H [m]."""
    from towfmu.control.mmg_rudder import RudderParticulars, rudder_coefficients_from_particulars

    if "area" not in obj:
        raise ScenarioError(join(path, "area"), "missing (the rudder's area, m2)")
    _one_of(obj, path, ("span", "aspect_ratio"))
    if "span" not in obj and "aspect_ratio" not in obj:
        raise ScenarioError(join(path, "aspect_ratio"), "missing (the rudder's aspect ratio, or its span in m)")
    vals: dict[str, float] = {}
    for key, kind in _MMG_KEYS.items():
        if key in obj:
            if key in ("area", "span", "aspect_ratio", "inflow_speed_ratio"):
                vals[key] = _positive(obj, key, path, kind=kind)
            else:
                vals[key] = (
                    _number(obj[key], join(path, key)) if kind is None else quantity(obj[key], kind, join(path, key))
                )
    for key in ("x_R", "x_H"):
        if key in vals and not -length <= vals[key] <= length:
            raise ScenarioError(join(path, key), f"must be within the ship's length of amidships "
                                f"([-{length:g}, {length:g}] m, aft negative), got {vals[key]:g}")  # fmt: skip
    try:
        rudder = RudderParticulars.with_defaults(length, **vals)
        yd, nd = rudder_coefficients_from_particulars(rudder, coefficient_length)
    except ValueError as exc:
        raise ScenarioError(join(path, getattr(exc, "field", "area")), getattr(exc, "reason", str(exc))) from None
    entry = dataclasses.asdict(rudder)
    return {"Ydelta": yd, "Ndelta": nd}, entry


def _angle_or_deg(obj: Mapping[str, Any], key: str, path: str, deg_key: str, kind: str) -> float:
    which = _one_of(obj, path, (key, deg_key))
    if which is None:
        return 0.0
    x = _number(obj[which], join(path, which)) if which == deg_key else quantity(obj[which], kind, join(path, which))
    return math.radians(x) if which == deg_key else x


def parse_si(obj: Mapping[str, Any], name: str, description: str) -> dict[str, Any]:
    """The fields (keyword arguments) of the :class:`~towfmu.scenario.schema.Scenario` of an SI
    scenario object (already checked for top-level keys)."""
    units = obj.get("units")
    if units != "SI":
        raise ScenarioError("units", f'must be "SI" (or absent for the thesis\' nondimensional form), got {units!r}')
    ship_entries, line_entries = sections.chain_lists(obj)  # the pair form or the chain form
    if "controller" not in obj:
        raise ScenarioError("controller", "missing")
    n = len(ship_entries)
    notes: list[ScenarioWarning] = []
    read = [_ship(v, path, "leading" if k == 0 else "trailing", notes) for k, (path, v) in enumerate(ship_entries)]
    lengths = tuple(r[1] for r in read)
    scale = _scale(obj, lengths[0])
    # The chain on the leading ship's length: exact powers of the length ratios.
    ships_nd = []
    for k, ((path, _), (ship, _own, c, _entry)) in enumerate(zip(ship_entries, read, strict=True)):
        nd = ShipData(**rescale_coefficients(ship.coefficients(), c, lengths[0]), name=ship.name)
        role = "leading" if k == 0 else "trailing"
        try:
            sections.parse_ship(nd.coefficients() | {"name": nd.name}, path, role)
        except ScenarioError as exc:
            raise ScenarioError(path, exc.reason) from None
        ships_nd.append(nd)
    entries = [r[3] for r in read]

    resistances = [e.pop("resistance", None) for e in entries]
    by_resistance = any(r is not None for r in resistances)
    towlines = []
    line_sources = []
    tensions = []
    for j, (tpath, tval) in enumerate(line_entries):
        tobj = check_object(tval, tpath, ("tension", "length", "attachment_leading", "attachment_trailing"))
        if by_resistance:
            if "tension" in tobj:
                raise ScenarioError(join(tpath, "tension"), "give each line's tension or each towed ship's "
                                    "resistance, not both")  # fmt: skip
            missing = [ship_entries[k][0] for k in range(1, n) if resistances[k] is None]
            if missing:
                raise ScenarioError(join(missing[0], "resistance"), "missing (every towed ship's resistance, "
                                    "or every line's tension)")  # fmt: skip
            tension = sum(resistances[k] for k in range(j + 1, n))  # everything astern of line j
        else:
            tension = _positive(tobj, "tension", tpath, kind="force")
        length = _positive(tobj, "length", tpath, kind="length")
        attach = {}
        for key, own in (("attachment_leading", lengths[j]), ("attachment_trailing", lengths[j + 1])):
            x = quantity(tobj[key], "length", join(tpath, key)) if key in tobj else 0.5 * own
            if not 0.0 <= x <= own:
                raise ScenarioError(
                    join(tpath, key), f"must be in [0, {own:g}] m from amidships (the ship's length), got {x:g}"
                )
            attach[key] = x
        towlines.append(
            sections.Towline(
                scale.from_si(tension, "N"),
                scale.from_si(length, "m"),
                scale.from_si(attach["attachment_leading"], "m"),
                scale.from_si(attach["attachment_trailing"], "m"),
            )
        )
        tensions.append(tension)
        line_sources.append({"tension": tension, "length": length, **attach})

    cpath = "controller"
    cobj = check_object(obj["controller"], cpath, ("time_constant", "gains", "rudder_limit", "rudder_limit_deg"))
    if ("time_constant" in cobj) == ("gains" in cobj):
        raise ScenarioError(cpath, "give exactly one of time_constant and gains")
    which = _one_of(cobj, cpath, ("rudder_limit", "rudder_limit_deg"))
    limit = 0.4 if which is None else _positive(cobj, which, cpath, kind="angle" if which == "rudder_limit" else None)
    if which == "rudder_limit_deg":
        limit = math.radians(limit)
    ctl_entry: dict[str, Any] = {"rudder_limit": limit}
    if "time_constant" in cobj:
        tc = _positive(cobj, "time_constant", cpath, kind="time")
        controller = sections.Controller(scale.from_si(tc, "s"), None, limit)
        ctl_entry["time_constant"] = tc
    else:
        gpath = join(cpath, "gains")
        gobj = check_object(cobj["gains"], gpath, GAIN_NAMES)
        si = {}
        for k in GAIN_NAMES:
            if k not in gobj:
                raise ScenarioError(join(gpath, k), "missing")
            si[k] = quantity(gobj[k], GAIN_KINDS[k], join(gpath, k))
        k_nd = tuple(scale.from_si(si[k], GAIN_UNITS[k]) for k in GAIN_NAMES)
        controller = sections.Controller(None, k_nd, limit)  # type: ignore[arg-type]
        ctl_entry["gains"] = si

    ipath = "initial"
    names = chain_state_names(n)
    nums = [str(k) for k in range(1, n + 1)]
    keys = [*names, *(f"psi{i}_deg" for i in nums), *(f"r{i}_deg_s" for i in nums)]
    iobj = check_object(obj.get("initial", {}), ipath, keys)
    initial_si: dict[str, float] = {}
    for s in names:
        if s.startswith("psi"):
            initial_si[s] = _angle_or_deg(iobj, s, ipath, f"{s}_deg", "angle")
        elif s.startswith("r"):
            initial_si[s] = _angle_or_deg(iobj, s, ipath, f"{s}_deg_s", "yaw_rate")
        else:
            kind = STATE_KINDS[s.rstrip("0123456789")]
            initial_si[s] = quantity(iobj[s], kind, join(ipath, s)) if s in iobj else 0.0
    initial = {s: scale.from_si(v, STATE_UNITS[s.rstrip("0123456789")]) for s, v in initial_si.items()}

    simulation = _simulation(obj.get("simulation", {}), scale)
    sections.check_towline_angles(initial, tuple(towlines))
    source = {
        "name": name,
        "description": description,
        "units": "SI",
        "speed": scale.speed,
        "water_density": scale.density,
    }
    if n == 2:  # a 2-chain is written in the pair form
        source["ships"] = {"leading": entries[0], "trailing": entries[1]}
        source["towline"] = line_sources[0]
    else:
        source["ships"] = entries
        source["towlines"] = line_sources
    source |= {"controller": ctl_entry, "initial": initial_si, "simulation": dataclasses.asdict(simulation)}
    return dict(
        name=name, description=description, ships=tuple(ships_nd), towlines=tuple(towlines),
        controller=controller, initial=initial, simulation=simulation, source=source,
        scale=scale, units="SI", ship_lengths=lengths,
        warnings=tuple(notes + _sanity(obj, scale, tensions, ship_entries, read, by_resistance)),
    )  # fmt: skip


def _sanity(
    obj: Mapping[str, Any], scale: Scale, tensions: list[float], ship_entries: list, read: list, by_resistance: bool
) -> list[ScenarioWarning]:
    """The Froude numbers of every ship and each line's tension against the estimated resistance of
    everything astern of it (:mod:`towfmu.scenario.sanity`; none when the tensions come from given
    resistances); read: per ship (ship, length, coefficient length, entry)."""
    speed_field = "speed_knots" if "speed_knots" in obj else "speed"
    pair = ship_entries[0][0] == "ships.leading"
    roles = ("leading", "trailing") if pair else tuple(f"ship {k + 1}" for k in range(len(read)))
    ships = {role: (r[3]["name"], r[1]) for role, r in zip(roles, read, strict=True)}
    out = froude_warnings(speed_field, scale.speed, ships)
    if by_resistance:
        return out
    U, rho = scale.speed, scale.density
    estimates = []
    for ship, own, c, entry in read:
        p = entry.get("particulars")
        if p is not None:
            est = resistance_from_particulars(U, rho, p["length"], p["beam"], p["draught"], p["block_coefficient"])
        else:
            m_own = rescale_coefficients({"m": ship.m}, c, own)["m"]
            est = resistance_from_prime_mass(U, rho, own, m_own)
        estimates.append(est)
    if pair:
        return out + tension_warning(tensions[0], U, read[1][3]["name"], estimates[1])
    for j, tension in enumerate(tensions):
        astern = [r[3]["name"] for r in read[j + 1 :]]
        out += chain_tension_warning(tension, U, f"towlines[{j}].tension", astern, estimates[j + 1 :])
    return out


def _simulation(value: Any, scale: Scale):
    """The simulation block [s] with the defaults of :data:`DEFAULT_STEP` and :data:`DEFAULT_STOP` (in L/U)."""
    times = ("stop_time", "step_size", "output_interval")
    if isinstance(value, Mapping) and any(isinstance(value.get(k), str) for k in times):
        check_object(value, "simulation", (*times, "master"))  # unknown and repeated keys first
        value = {k: quantity(v, "time", join("simulation", k)) if k in times else v for k, v in value.items()}
    return sections.parse_simulation(value, default_step=scale.to_si(DEFAULT_STEP, "s"),
                                   default_stop=scale.to_si(DEFAULT_STOP, "s"))  # fmt: skip


def si_source(scenario: Scenario) -> dict[str, Any]:
    """The SI scenario dict of an SI Scenario's current (nondimensional) fields, for re-validation after
    changes: both ships by ``length`` and prime ``coefficients`` on the reference length."""
    sc = scenario.scale
    out = {k: v for k, v in scenario.source.items()
           if k not in ("ships", "towline", "towlines", "controller", "initial")}  # fmt: skip
    ships = []
    for k, (ship, own) in enumerate(zip(scenario.ships, scenario.ship_lengths, strict=True)):
        c = ship.coefficients()
        entry: dict[str, Any] = {"name": ship.name, "length": own, "coefficient_length": sc.length}
        entry["coefficients"] = {key: c[key] for key in HULL_COEFFICIENT_NAMES}
        if k == 0:
            entry["rudder"] = {"Ydelta": c["Ydelta"], "Ndelta": c["Ndelta"]}
        ships.append(entry)
    lines = [
        {
            "tension": sc.to_si(tow.tension, "N"),
            "length": sc.to_si(tow.length, "m"),
            "attachment_leading": sc.to_si(tow.attachment_leading, "m"),
            "attachment_trailing": sc.to_si(tow.attachment_trailing, "m"),
        }
        for tow in scenario.towlines
    ]
    if len(ships) == 2:
        out["ships"] = {"leading": ships[0], "trailing": ships[1]}
        out["towline"] = lines[0]
    else:
        out["ships"] = ships
        out["towlines"] = lines
    c = scenario.controller
    ctl: dict[str, Any] = {"rudder_limit": c.rudder_limit}
    if c.gains is None:
        ctl["time_constant"] = sc.to_si(c.time_constant, "s")
    else:
        ctl["gains"] = {
            k: sc.to_si(g, GAIN_UNITS[k]) for k, g in zip(("k_psi", "k_v", "k_r", "k_y"), c.gains, strict=True)
        }
    out["controller"] = ctl
    out["initial"] = {s: sc.to_si(v, STATE_UNITS[s.rstrip("0123456789")]) for s, v in scenario.initial.items()}
    out["simulation"] = dataclasses.asdict(scenario.simulation)
    return out


__all__ = ["DEFAULT_STEP", "DEFAULT_STOP", "TOP_KEYS", "parse_si", "si_source", "type_name"]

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
from towfmu.names import GAIN_NAMES, STATE_NAMES
from towfmu.physics.clarke import Particulars, clarke_coefficients, range_warnings
from towfmu.physics.ships import HULL_COEFFICIENT_NAMES, RUDDER_COEFFICIENT_NAMES, ShipData
from towfmu.physics.units import GAIN_UNITS, KNOT, SEA_WATER_DENSITY, STATE_UNITS, Scale, rescale_coefficients
from towfmu.scenario import sections
from towfmu.scenario.validation import check_object, join, number, type_name

if TYPE_CHECKING:  # pragma: no cover
    from towfmu.scenario.schema import Scenario

TOP_KEYS = (
    "name", "description", "units", "speed", "speed_knots", "water_density",
    "ships", "towline", "controller", "initial", "simulation",
)  # fmt: skip
_SHIP_KEYS = ("name", "particulars", "length", "coefficient_length", "coefficients", "rudder")
_PARTICULARS = ("length", "beam", "draught", "block_coefficient", "gyration_radius")
_RUDDER_KEYS = ("Ydelta", "Ndelta", "turning_radius", "rudder_angle", "rudder_angle_deg", "ndelta_over_ydelta")
#: Default step and stop time, in units of L/U (the nondimensional scenarios' defaults).
DEFAULT_STEP = 0.01
DEFAULT_STOP = 200.0


def _positive(obj: Mapping[str, Any], key: str, path: str, default: float | None = None) -> float:
    if key not in obj:
        if default is None:
            raise ScenarioError(join(path, key), "missing")
        return default
    x = number(obj[key], join(path, key))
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
    speed = _positive(obj, which, "")
    if which == "speed_knots":
        speed *= KNOT
    rho = _positive(obj, "water_density", "", SEA_WATER_DENSITY)
    return Scale(length, speed, rho)


def _ship(value: Any, path: str, role: str, notes: list[str]) -> tuple[ShipData, float, float, dict]:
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
        vals = {k: _positive(pobj, k, ppath) for k in _PARTICULARS if k != "gyration_radius"}
        vals["gyration_radius"] = _positive(pobj, "gyration_radius", ppath, 0.25 * vals["length"])
        part = Particulars(**vals)
        if part.block_coefficient > 1.0:
            raise ScenarioError(join(ppath, "block_coefficient"), f"must be <= 1, got {part.block_coefficient:g}")
        notes.extend(f"{path}: {w}" for w in range_warnings(part))
        coeffs: dict[str, float] = dict(clarke_coefficients(part))
        length = coefficient_length = part.length
        entry: dict[str, Any] = {"name": name, "particulars": dataclasses.asdict(part)}
    else:
        length = _positive(obj, "length", path)
        coefficient_length = _positive(obj, "coefficient_length", path, length)
        cpath = join(path, "coefficients")
        raw = obj["coefficients"]
        if isinstance(raw, Mapping):
            for key in RUDDER_COEFFICIENT_NAMES:
                if key in raw:
                    raise ScenarioError(join(cpath, key), f"give the rudder in {join(path, 'rudder')}")
        base_ship = sections.parse_ship(raw, cpath, "trailing")  # the nondimensional reader of coefficients
        coeffs = {k: getattr(base_ship, k) for k in HULL_COEFFICIENT_NAMES}
        entry = {"name": name, "length": length, "coefficient_length": coefficient_length, "coefficients": dict(coeffs)}
    rudder: dict[str, float] = {}
    if "rudder" in obj:
        if role != "leading":
            raise ScenarioError(join(path, "rudder"), "the trailing ship has no rudder in the model")
        rudder, entry["rudder"] = _rudder(obj["rudder"], join(path, "rudder"), coeffs, coefficient_length)
    elif role == "leading":
        raise ScenarioError(join(path, "rudder"), "missing (the leading ship carries the rudder)")
    ship = ShipData(**coeffs, **rudder, name=name)
    return ship, length, coefficient_length, entry


def _rudder(value: Any, path: str, coeffs: Mapping[str, float], coefficient_length: float) -> tuple[dict, dict]:
    obj = check_object(value, path, _RUDDER_KEYS)
    if "Ydelta" in obj or "Ndelta" in obj:
        for key in ("turning_radius", "rudder_angle", "rudder_angle_deg", "ndelta_over_ydelta"):
            if key in obj:
                raise ScenarioError(join(path, key), "give Ydelta and Ndelta, or a turning test, not both")
        out = {k: number(obj[k], join(path, k)) if k in obj else None for k in RUDDER_COEFFICIENT_NAMES}
        for k, v in out.items():
            if v is None:
                raise ScenarioError(join(path, k), "missing (Ydelta and Ndelta go together)")
        return dict(out), dict(out)
    radius = _positive(obj, "turning_radius", path)
    which = _one_of(obj, path, ("rudder_angle", "rudder_angle_deg"))
    if which is None:
        raise ScenarioError(join(path, "rudder_angle_deg"), "missing (the rudder angle of the turning test)")
    angle = _positive(obj, which, path)
    if which == "rudder_angle_deg":
        angle = math.radians(angle)
    ratio = number(obj.get("ndelta_over_ydelta", -0.5), join(path, "ndelta_over_ydelta"))
    from towfmu.control.rudder import rudder_coefficients_from_turning  # Appendix F, one place

    try:
        yd, nd = rudder_coefficients_from_turning(coeffs, radius / coefficient_length, angle, ratio)
    except ValueError as exc:
        field = getattr(exc, "field", "turning_radius")
        raise ScenarioError(join(path, field), getattr(exc, "reason", str(exc))) from None
    entry = {"turning_radius": radius, "rudder_angle": angle, "ndelta_over_ydelta": ratio}
    return {"Ydelta": yd, "Ndelta": nd}, entry


def _angle_or_deg(obj: Mapping[str, Any], key: str, path: str, deg_key: str) -> float:
    which = _one_of(obj, path, (key, deg_key))
    if which is None:
        return 0.0
    x = number(obj[which], join(path, which))
    return math.radians(x) if which == deg_key else x


def parse_si(obj: Mapping[str, Any], name: str, description: str) -> dict[str, Any]:
    """The fields (keyword arguments) of the :class:`~towfmu.scenario.schema.Scenario` of an SI
    scenario object (already checked for top-level keys)."""
    units = obj.get("units")
    if units != "SI":
        raise ScenarioError("units", f'must be "SI" (or absent for the thesis\' nondimensional form), got {units!r}')
    for key in ("ships", "towline", "controller"):
        if key not in obj:
            raise ScenarioError(key, "missing")
    ships = check_object(obj["ships"], "ships", ("leading", "trailing"))
    for key in ("leading", "trailing"):
        if key not in ships:
            raise ScenarioError(f"ships.{key}", "missing")
    notes: list[str] = []
    lead, L1, c1, lead_entry = _ship(ships["leading"], "ships.leading", "leading", notes)
    trail, L2, c2, trail_entry = _ship(ships["trailing"], "ships.trailing", "trailing", notes)
    scale = _scale(obj, L1)
    # The pair on the leading ship's length: exact powers of the length ratio.
    lead_nd = ShipData(**rescale_coefficients(lead.coefficients(), c1, L1), name=lead.name)
    trail_nd = ShipData(**rescale_coefficients(trail.coefficients(), c2, L1), name=trail.name)
    for role, ship in (("leading", lead_nd), ("trailing", trail_nd)):
        try:
            sections.parse_ship(ship.coefficients() | {"name": ship.name}, f"ships.{role}", role)
        except ScenarioError as exc:
            raise ScenarioError(f"ships.{role}", exc.reason) from None

    tpath = "towline"
    tobj = check_object(obj["towline"], tpath, ("tension", "length", "attachment_leading", "attachment_trailing"))
    tension = _positive(tobj, "tension", tpath)
    length = _positive(tobj, "length", tpath)
    attach = {}
    for key, own in (("attachment_leading", L1), ("attachment_trailing", L2)):
        x = number(tobj[key], join(tpath, key)) if key in tobj else 0.5 * own
        if not 0.0 <= x <= own:
            raise ScenarioError(
                join(tpath, key), f"must be in [0, {own:g}] m from amidships (the ship's length), got {x:g}"
            )
        attach[key] = x
    towline = sections.Towline(
        scale.from_si(tension, "N"),
        scale.from_si(length, "m"),
        scale.from_si(attach["attachment_leading"], "m"),
        scale.from_si(attach["attachment_trailing"], "m"),
    )

    cpath = "controller"
    cobj = check_object(obj["controller"], cpath, ("time_constant", "gains", "rudder_limit", "rudder_limit_deg"))
    if ("time_constant" in cobj) == ("gains" in cobj):
        raise ScenarioError(cpath, "give exactly one of time_constant and gains")
    which = _one_of(cobj, cpath, ("rudder_limit", "rudder_limit_deg"))
    limit = 0.4 if which is None else _positive(cobj, which, cpath)
    if which == "rudder_limit_deg":
        limit = math.radians(limit)
    ctl_entry: dict[str, Any] = {"rudder_limit": limit}
    if "time_constant" in cobj:
        tc = _positive(cobj, "time_constant", cpath)
        controller = sections.Controller(scale.from_si(tc, "s"), None, limit)
        ctl_entry["time_constant"] = tc
    else:
        gpath = join(cpath, "gains")
        gobj = check_object(cobj["gains"], gpath, GAIN_NAMES)
        si = {}
        for k in GAIN_NAMES:
            if k not in gobj:
                raise ScenarioError(join(gpath, k), "missing")
            si[k] = number(gobj[k], join(gpath, k))
        k_nd = tuple(scale.from_si(si[k], GAIN_UNITS[k]) for k in GAIN_NAMES)
        controller = sections.Controller(None, k_nd, limit)  # type: ignore[arg-type]
        ctl_entry["gains"] = si

    ipath = "initial"
    keys = [*STATE_NAMES, *(f"psi{i}_deg" for i in "12"), *(f"r{i}_deg_s" for i in "12")]
    iobj = check_object(obj.get("initial", {}), ipath, keys)
    initial_si: dict[str, float] = {}
    for s in STATE_NAMES:
        if s.startswith("psi"):
            initial_si[s] = _angle_or_deg(iobj, s, ipath, f"{s}_deg")
        elif s.startswith("r"):
            x = _angle_or_deg(iobj, s, ipath, f"{s}_deg_s")
            initial_si[s] = x
        else:
            initial_si[s] = number(iobj[s], join(ipath, s)) if s in iobj else 0.0
    initial = {s: scale.from_si(v, STATE_UNITS[s[:-1]]) for s, v in initial_si.items()}

    simulation = _simulation(obj.get("simulation", {}), scale)
    sections.check_towline_angle(initial, towline)
    source = {
        "name": name,
        "description": description,
        "units": "SI",
        "speed": scale.speed,
        "water_density": scale.density,
        "ships": {"leading": lead_entry, "trailing": trail_entry},
        "towline": {"tension": tension, "length": length, **attach},
        "controller": ctl_entry,
        "initial": initial_si,
        "simulation": dataclasses.asdict(simulation),
    }
    return dict(
        name=name, description=description, leading=lead_nd, trailing=trail_nd, towline=towline,
        controller=controller, initial=initial, simulation=simulation, source=source,
        scale=scale, units="SI", ship_lengths=(L1, L2), notes=tuple(notes),
    )  # fmt: skip


def _simulation(value: Any, scale: Scale):
    """The simulation block [s] with the defaults of :data:`DEFAULT_STEP` and :data:`DEFAULT_STOP` (in L/U)."""
    return sections.parse_simulation(value, default_step=scale.to_si(DEFAULT_STEP, "s"),
                                   default_stop=scale.to_si(DEFAULT_STOP, "s"))  # fmt: skip


def si_source(scenario: Scenario) -> dict[str, Any]:
    """The SI scenario dict of an SI Scenario's current (nondimensional) fields, for re-validation after
    changes: both ships by ``length`` and prime ``coefficients`` on the reference length."""
    sc = scenario.scale
    L1, L2 = scenario.ship_lengths
    out = {k: v for k, v in scenario.source.items() if k not in ("ships", "towline", "controller", "initial")}
    ships = {}
    for role, ship, own in (("leading", scenario.leading, L1), ("trailing", scenario.trailing, L2)):
        c = ship.coefficients()
        entry: dict[str, Any] = {"name": ship.name, "length": own, "coefficient_length": sc.length}
        entry["coefficients"] = {k: c[k] for k in HULL_COEFFICIENT_NAMES}
        if role == "leading":
            entry["rudder"] = {"Ydelta": c["Ydelta"], "Ndelta": c["Ndelta"]}
        ships[role] = entry
    out["ships"] = ships
    tow = scenario.towline
    out["towline"] = {
        "tension": sc.to_si(tow.tension, "N"),
        "length": sc.to_si(tow.length, "m"),
        "attachment_leading": sc.to_si(tow.attachment_leading, "m"),
        "attachment_trailing": sc.to_si(tow.attachment_trailing, "m"),
    }
    c = scenario.controller
    ctl: dict[str, Any] = {"rudder_limit": c.rudder_limit}
    if c.gains is None:
        ctl["time_constant"] = sc.to_si(c.time_constant, "s")
    else:
        ctl["gains"] = {
            k: sc.to_si(g, GAIN_UNITS[k]) for k, g in zip(("k_psi", "k_v", "k_r", "k_y"), c.gains, strict=True)
        }
    out["controller"] = ctl
    out["initial"] = {s: sc.to_si(v, STATE_UNITS[s[:-1]]) for s, v in scenario.initial.items()}
    out["simulation"] = dataclasses.asdict(scenario.simulation)
    return out


__all__ = ["DEFAULT_STEP", "DEFAULT_STOP", "TOP_KEYS", "parse_si", "si_source", "type_name"]

"""The coupled system as data: FMU instances, their parameters, the connections.

This is the one place where the towing pair's topology is written down
(:func:`towing_pair`), and a chain's (:func:`towing_chain`: N hulls, N - 1 towlines, one
controller; for N = 2 exactly the pair); the master, the SSP writer and the extractor read it.
A :class:`SystemDescription` knows nothing of fmpy: it is plain data, like
libcosim's system structure.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Dict, Mapping, Optional, Sequence, Tuple

from towfmu.names import GAIN_NAMES, chain_state_names, chain_towline_angle_names
from towfmu.physics.descriptions import HULL_COEFFICIENTS
from towfmu.physics.units import GAIN_UNITS, NONDIMENSIONAL, STATE_UNITS, Scale

if TYPE_CHECKING:  # pragma: no cover
    from towfmu.scenario import Scenario

#: The signals a run records, in the thesis' naming: name -> (instance, variable).
PAIR_SIGNALS: Dict[str, Tuple[str, str]] = {
    "y1": ("leading", "y"),
    "y2": ("trailing", "y"),
    "psi1": ("leading", "psi"),
    "psi2": ("trailing", "psi"),
    "v1": ("leading", "v"),
    "v2": ("trailing", "v"),
    "r1": ("leading", "r"),
    "r2": ("trailing", "r"),
    "delta": ("controller", "delta"),
    "gamma": ("towline", "gamma"),
}

#: The instances of the towing pair and the FMU (model identifier) of each.
PAIR_INSTANCES: Dict[str, str] = {
    "leading": "LeadingHull",
    "trailing": "TrailingHull",
    "towline": "Towline",
    "controller": "Controller",
}


@dataclass(frozen=True)
class Component:
    """One FMU instance: fmu is the model identifier in fmu_catalog.FMUS (the FMU file's stem);
    guid, if given, the GUID its FMU must have."""

    fmu: str
    parameters: Mapping[str, float] = field(default_factory=dict)
    guid: Optional[str] = None


#: The causalities a variable may have for each use a system makes of it.
SOURCE_CAUSALITIES = ("output",)
TARGET_CAUSALITIES = ("input",)
PARAMETER_CAUSALITIES = ("parameter", "input")
#: Slot.variables' entry for a variable the system uses in ways no causality allows.
CONFLICT = "conflicting uses:"


@dataclass(frozen=True)
class Slot:
    """What an instance's FMU must be: its model identifier (``fmu``), its GUID if the system
    fixes one, and the Real variables the system uses with the causalities each may have
    (() for any: a recorded signal or a guard, which are only read)."""

    instance: str
    fmu: str
    guid: Optional[str]
    variables: Mapping[str, Tuple[str, ...]]


@dataclass(frozen=True)
class Connection:
    """source (instance, output variable) -> target (instance, input variable)."""

    source: Tuple[str, str]
    target: Tuple[str, str]


@dataclass(frozen=True)
class Guard:
    """Stop the run when |instance.variable| >= limit (checked at every exchange)."""

    instance: str
    variable: str
    limit: float
    message: str


@dataclass(frozen=True)
class SystemDescription:
    """Instances, connections, recorded signals and guards of a co-simulation."""

    components: Mapping[str, Component]
    connections: Sequence[Connection]
    signals: Mapping[str, Tuple[str, str]] = field(default_factory=dict)
    guards: Sequence[Guard] = ()
    name: str = "system"

    def with_parameters(self, changes: Mapping[str, Mapping[str, float]]) -> SystemDescription:
        """A copy with some instances' parameters changed: {instance: {name: value}}."""
        comps = dict(self.components)
        for inst, params in changes.items():
            comps[inst] = replace(comps[inst], parameters={**comps[inst].parameters, **params})
        return replace(self, components=comps)

    def slot(self, instance: str) -> Slot:
        """The Slot of an instance: its connections' ends (outputs feed inputs), the parameters it
        is given, the signals and guards read from it."""
        uses: Dict[str, set] = {}

        def need(variable: str, allowed: Tuple[str, ...]) -> None:
            uses.setdefault(variable, set()).add(allowed)

        for c in self.connections:
            if c.source[0] == instance:
                need(c.source[1], SOURCE_CAUSALITIES)
            if c.target[0] == instance:
                need(c.target[1], TARGET_CAUSALITIES)
        comp = self.components[instance]
        for name in comp.parameters:
            need(name, PARAMETER_CAUSALITIES)
        for inst, var in [*self.signals.values(), *((g.instance, g.variable) for g in self.guards)]:
            if inst == instance:
                need(var, ())
        variables = {}
        for var, sets in uses.items():
            allowed = [a for a in sets if a]
            common = set(allowed[0]).intersection(*allowed[1:]) if allowed else set()
            variables[var] = tuple(sorted(common)) if allowed else ()
            if allowed and not common:  # contradictory uses (an input fed and read as an output): none fits
                variables[var] = (f"{CONFLICT} {' and '.join(sorted(set().union(*allowed)))}",)
        return Slot(instance, comp.fmu, comp.guid, variables)

    def validate(self) -> None:
        """Raise ValueError if a connection names an unknown instance or feeds one input twice."""
        seen = set()
        for c in self.connections:
            for inst, _ in (c.source, c.target):
                if inst not in self.components:
                    raise ValueError(f"connection {c.source} -> {c.target}: unknown instance {inst!r}")
            if c.target in seen:
                raise ValueError(f"input {c.target} is connected twice")
            seen.add(c.target)


def _connect(pairs: Sequence[Tuple[str, str]]) -> Tuple[Connection, ...]:
    out = []
    for src, dst in pairs:
        s_inst, s_var = src.split(".")
        d_inst, d_var = dst.split(".")
        out.append(Connection((s_inst, s_var), (d_inst, d_var)))
    return tuple(out)


#: The connections of the towing pair.
PAIR_CONNECTIONS = _connect(
    [
        ("leading.y", "towline.y1"),
        ("leading.psi", "towline.psi1"),
        ("trailing.y", "towline.y2"),
        ("trailing.psi", "towline.psi2"),
        ("leading.psi", "controller.psi1"),
        ("leading.v", "controller.v1"),
        ("leading.r", "controller.r1"),
        ("leading.y", "controller.y1"),
        ("towline.gamma", "leading.gamma"),
        ("towline.tension", "leading.tension"),
        ("towline.gamma", "trailing.gamma"),
        ("towline.tension", "trailing.tension"),
        ("controller.delta", "leading.delta"),
    ]
)


#: The hulls' longest internal RK4 substep, in nondimensional time (the FMUs' default at L = U = 1).
MAX_SUBSTEP = 0.01


def _hull_parameters(
    ship, attachment: float, initial: Mapping[str, float], index: str, scale: Scale
) -> Dict[str, float]:
    """A hull FMU's parameters [SI] from prime coefficients and nondimensional geometry and states."""
    params = {"L": float(scale.length), "U": float(scale.speed), "rho": float(scale.density)}
    params.update({name: float(getattr(ship, name)) for name in HULL_COEFFICIENTS})
    if index == "1":
        params["Ydelta"], params["Ndelta"] = float(ship.Ydelta), float(ship.Ndelta)
    params["attachment"] = scale.to_si(float(attachment), "m")
    params["max_substep"] = scale.to_si(MAX_SUBSTEP, "s")
    for state in ("v", "r", "psi", "y"):
        params[f"{state}_start"] = scale.to_si(float(initial.get(f"{state}{index}", 0.0)), STATE_UNITS[state])
    return params


def towing_pair(scenario: Scenario, gains: Optional[Sequence[float]] = None) -> SystemDescription:
    """The four-FMU system of a scenario, every parameter in SI (the scenario's scale; the
    thesis' nondimensional scenarios have L = 1 m, U = 1 m/s, rho = 2 kg/m^3, so the numbers
    are those of the nondimensional model). gains (k_psi, k_v, k_r, k_y), nondimensional,
    default to the scenario's."""
    tow = scenario.towline
    scale = getattr(scenario, "scale", NONDIMENSIONAL)
    k = tuple(gains) if gains is not None else tuple(scenario.controller.resolved_gains(scenario.leading))
    k = tuple(scale.to_si(float(x), GAIN_UNITS[n]) for x, n in zip(k, ("k_psi", "k_v", "k_r", "k_y"), strict=True))
    comps = {
        "leading": Component(
            "LeadingHull", _hull_parameters(scenario.leading, tow.attachment_leading, scenario.initial, "1", scale)
        ),
        "trailing": Component(
            "TrailingHull", _hull_parameters(scenario.trailing, tow.attachment_trailing, scenario.initial, "2", scale)
        ),
        "towline": Component(
            "Towline",
            {
                "length": scale.to_si(tow.length, "m"),
                "xp1": scale.to_si(tow.attachment_leading, "m"),
                "xp2": scale.to_si(tow.attachment_trailing, "m"),
                "tension_parameter": scale.to_si(tow.tension, "N"),
            },
        ),
        "controller": Component(
            "Controller",
            {
                "k_psi": k[0],
                "k_v": k[1],
                "k_r": k[2],
                "k_y": k[3],
                "rudder_limit": scenario.controller.rudder_limit,
            },
        ),
    }
    guard = Guard("towline", "sin_gamma", 1.0, "towline angle past 90 degrees (|sin gamma| >= 1)")
    return SystemDescription(comps, PAIR_CONNECTIONS, dict(PAIR_SIGNALS), (guard,), name=scenario.name)


def chain_instances(n_ships: int) -> Dict[str, str]:
    """A chain's instances and the FMU (model identifier) of each: ``hull1`` (LeadingHull),
    ``hull2`` .. ``hull{N-1}`` (MiddleHull), ``hull{N}`` (TrailingHull), ``towline1`` ..
    ``towline{N-1}`` (Towline), ``controller``; for N = 2 the pair's :data:`PAIR_INSTANCES`."""
    if n_ships == 2:
        return dict(PAIR_INSTANCES)
    out = {f"hull{k}": "LeadingHull" if k == 1 else "TrailingHull" if k == n_ships else "MiddleHull"
           for k in range(1, n_ships + 1)}  # fmt: skip
    out.update({f"towline{j}": "Towline" for j in range(1, n_ships)})
    out["controller"] = "Controller"
    return out


def chain_connections(n_ships: int) -> Tuple[Connection, ...]:
    """A chain's connections: line j joins hull j (its ``gamma``/``tension`` inputs, or
    ``gamma_astern``/``tension_astern`` on a middle hull) and hull j + 1 (``gamma``/``tension``);
    the controller reads hull1. For N = 2 the pair's :data:`PAIR_CONNECTIONS`."""
    if n_ships == 2:
        return PAIR_CONNECTIONS
    pairs = []
    for j in range(1, n_ships):
        pairs += [(f"hull{j}.y", f"towline{j}.y1"), (f"hull{j}.psi", f"towline{j}.psi1"),
                  (f"hull{j + 1}.y", f"towline{j}.y2"), (f"hull{j + 1}.psi", f"towline{j}.psi2")]  # fmt: skip
    pairs += [("hull1.psi", "controller.psi1"), ("hull1.v", "controller.v1"), ("hull1.r", "controller.r1"),
              ("hull1.y", "controller.y1")]  # fmt: skip
    for j in range(1, n_ships):
        astern = "" if j == 1 else "_astern"  # hull j tows line j
        pairs += [(f"towline{j}.gamma", f"hull{j}.gamma{astern}"), (f"towline{j}.tension", f"hull{j}.tension{astern}"),
                  (f"towline{j}.gamma", f"hull{j + 1}.gamma"), (f"towline{j}.tension", f"hull{j + 1}.tension")]  # fmt: skip
    pairs.append(("controller.delta", "hull1.delta"))
    return _connect(pairs)


def chain_signals(n_ships: int) -> Dict[str, Tuple[str, str]]:
    """The signals a chain's run records (:func:`towfmu.names.chain_signal_names`): name ->
    (instance, variable); for N = 2 the pair's :data:`PAIR_SIGNALS`."""
    if n_ships == 2:
        return dict(PAIR_SIGNALS)
    out = {name: (f"hull{name.lstrip('yprsiv')}", name.rstrip("0123456789")) for name in chain_state_names(n_ships)}
    out["delta"] = ("controller", "delta")
    for j, name in enumerate(chain_towline_angle_names(n_ships), start=1):
        out[name] = (f"towline{j}", "gamma")
    return out


def towing_chain(scenario: Scenario, gains: Optional[Sequence[float]] = None) -> SystemDescription:
    """The system of a scenario with any number N >= 2 of ships (:func:`chain_instances`,
    :func:`chain_connections`, :func:`chain_signals`), every parameter in SI as in
    :func:`towing_pair`, which it is for N = 2 (the same instances, parameters and order)."""
    n = scenario.n_ships
    if n == 2:
        return towing_pair(scenario, gains)
    scale = scenario.scale
    lines = scenario.towlines
    k = tuple(gains) if gains is not None else tuple(scenario.controller.resolved_gains(scenario.leading))
    k = tuple(scale.to_si(float(x), GAIN_UNITS[g]) for x, g in zip(k, GAIN_NAMES, strict=True))
    comps: Dict[str, Component] = {}
    for i, (ship, fmu) in enumerate(zip(scenario.ships, [f for f in chain_instances(n).values()][:n], strict=True)):
        ahead = lines[i].attachment_leading if i == 0 else lines[i - 1].attachment_trailing
        params = _hull_parameters(ship, ahead, scenario.initial, str(i + 1), scale)
        if fmu == "MiddleHull":
            params["attachment_astern"] = scale.to_si(lines[i].attachment_leading, "m")
        comps[f"hull{i + 1}"] = Component(fmu, params)
    for j, tow in enumerate(lines, start=1):
        comps[f"towline{j}"] = Component("Towline", _towline_parameters(tow, scale))
    comps["controller"] = Component("Controller", _controller_parameters(k, scenario.controller.rudder_limit))
    guards = tuple(
        Guard(f"towline{j}", "sin_gamma", 1.0, f"towline {j} angle past 90 degrees (|sin gamma{j}| >= 1)")
        for j in range(1, n)
    )
    return SystemDescription(comps, chain_connections(n), chain_signals(n), guards, name=scenario.name)


def _towline_parameters(tow, scale: Scale) -> Dict[str, float]:
    return {
        "length": scale.to_si(tow.length, "m"),
        "xp1": scale.to_si(tow.attachment_leading, "m"),
        "xp2": scale.to_si(tow.attachment_trailing, "m"),
        "tension_parameter": scale.to_si(tow.tension, "N"),
    }


def _controller_parameters(k: Sequence[float], rudder_limit: float) -> Dict[str, float]:
    return {"k_psi": k[0], "k_v": k[1], "k_r": k[2], "k_y": k[3], "rudder_limit": rudder_limit}


def pair_scenario_source(system: SystemDescription, stop_time: float, step_size: float) -> Dict[str, object]:
    """The scenario (as a JSON-like dict for towfmu.scenario.parse_scenario) whose
    towing_pair() is `system`: the inverse of towing_pair, for a system read from
    an SSP package. Raises ValueError if the system is not the towing pair or its
    parameters disagree (the attachments are given to both a hull and the towline)."""
    names = PAIR_INSTANCES
    for inst, fmu in names.items():
        if inst not in system.components or system.components[inst].fmu != fmu:
            raise ValueError(f"not the towing pair: no instance {inst!r} of {fmu}")
    p = {inst: dict(system.components[inst].parameters) for inst in names}

    def ship(inst: str, rudder: bool) -> Dict[str, float]:
        keys = list(HULL_COEFFICIENTS) + (["Ydelta", "Ndelta"] if rudder else [])
        missing = [k for k in keys if k not in p[inst]]
        if missing:
            raise ValueError(f"{inst}: parameters {missing} are not set")
        return {k: p[inst][k] for k in keys}

    tow, ctl = p["towline"], p["controller"]
    for hull, key in (("leading", "xp1"), ("trailing", "xp2")):
        if hull_value := p[hull].get("attachment"):
            if key in tow and tow[key] != hull_value:
                raise ValueError(f"{hull}.attachment = {hull_value} but towline.{key} = {tow[key]}")
    scales = {
        inst: Scale(float(p[inst].get("L", 1.0)), float(p[inst].get("U", 1.0)), float(p[inst].get("rho", 2.0)))
        for inst in ("leading", "trailing")
    }
    if scales["leading"] != scales["trailing"]:
        raise ValueError(f"the hulls' scales differ: {scales['leading']} and {scales['trailing']}")
    scale = scales["leading"]
    initial = {
        f"{state}{index}": p[inst][f"{state}_start"]
        for inst, index in (("leading", "1"), ("trailing", "2"))
        for state in ("v", "r", "psi", "y")
        if f"{state}_start" in p[inst]
    }
    towline = {
        "tension": tow["tension_parameter"],
        "length": tow["length"],
        "attachment_leading": tow["xp1"],
        "attachment_trailing": tow["xp2"],
    }
    controller = {
        "gains": {k: ctl[k] for k in GAIN_NAMES},
        "rudder_limit": ctl.get("rudder_limit", 0.4),
    }
    simulation = {"stop_time": stop_time, "step_size": step_size, "output_interval": step_size}
    if scale == NONDIMENSIONAL:
        ships: Dict[str, object] = {"leading": ship("leading", True), "trailing": ship("trailing", False)}
        return {"name": system.name, "ships": ships, "towline": towline, "controller": controller,
                "initial": initial, "simulation": simulation}  # fmt: skip
    # An SI system: both hulls' prime coefficients are on the reference length L.
    lead, trail = ship("leading", True), ship("trailing", False)
    rudder = {"Ydelta": lead.pop("Ydelta"), "Ndelta": lead.pop("Ndelta")}
    return {
        "name": system.name,
        "units": "SI",
        "speed": scale.speed,
        "water_density": scale.density,
        "ships": {
            "leading": {"name": "leading", "length": scale.length, "coefficients": lead, "rudder": rudder},
            "trailing": {"name": "trailing", "length": scale.length, "coefficients": trail},
        },
        "towline": towline,
        "controller": controller,
        "initial": initial,
        "simulation": simulation,
    }


def scenario_source(system: SystemDescription, stop_time: float, step_size: float) -> Dict[str, object]:
    """The scenario dict whose :func:`towing_chain` is `system`, a pair's (:func:`pair_scenario_source`)
    or a chain's (instances hull1 .. hullN, towline1 .., controller; the chain form of the scenario).
    Raises ValueError if the system is neither or its parameters disagree."""
    comps = system.components
    if "leading" in comps:
        return pair_scenario_source(system, stop_time, step_size)
    n = 0
    while f"hull{n + 1}" in comps:
        n += 1
    if n < 3:
        raise ValueError(
            "not the towing pair (instances leading, trailing, ...) nor a chain (hull1, hull2, hull3, ...)"
        )
    names = chain_instances(n)
    for inst, fmu in names.items():
        if inst not in comps or comps[inst].fmu != fmu:
            raise ValueError(f"not a chain of {n} ships: no instance {inst!r} of {fmu}")
    p = {inst: dict(comps[inst].parameters) for inst in names}
    scales = {Scale(float(p[h].get("L", 1.0)), float(p[h].get("U", 1.0)), float(p[h].get("rho", 2.0)))
              for h in names if h.startswith("hull")}  # fmt: skip
    if len(scales) != 1:
        raise ValueError(f"the hulls' scales differ: {sorted(map(str, scales))}")
    (scale,) = scales

    def ship(k: int) -> Dict[str, float]:
        inst = f"hull{k}"
        keys = list(HULL_COEFFICIENTS) + (["Ydelta", "Ndelta"] if k == 1 else [])
        missing = [key for key in keys if key not in p[inst]]
        if missing:
            raise ValueError(f"{inst}: parameters {missing} are not set")
        return {key: p[inst][key] for key in keys}

    lines = []
    for j in range(1, n):
        tow = p[f"towline{j}"]
        for inst, key, hull_key in ((f"hull{j}", "xp1", "attachment" if j == 1 else "attachment_astern"),
                                    (f"hull{j + 1}", "xp2", "attachment")):  # fmt: skip
            value = p[inst].get(hull_key)
            if value is not None and key in tow and tow[key] != value:
                raise ValueError(f"{inst}.{hull_key} = {value} but towline{j}.{key} = {tow[key]}")
        lines.append({"tension": tow["tension_parameter"], "length": tow["length"],
                      "attachment_leading": tow["xp1"], "attachment_trailing": tow["xp2"]})  # fmt: skip
    initial = {f"{state}{k}": p[f"hull{k}"][f"{state}_start"] for k in range(1, n + 1)
               for state in ("y", "psi", "v", "r") if f"{state}_start" in p[f"hull{k}"]}  # fmt: skip
    ctl = p["controller"]
    controller = {"gains": {k: ctl[k] for k in GAIN_NAMES}, "rudder_limit": ctl.get("rudder_limit", 0.4)}
    simulation = {"stop_time": stop_time, "step_size": step_size, "output_interval": step_size}
    ships = [ship(k) for k in range(1, n + 1)]
    if scale == NONDIMENSIONAL:
        return {"name": system.name, "ships": ships, "towlines": lines, "controller": controller,
                "initial": initial, "simulation": simulation}  # fmt: skip
    entries: list = []
    for k, coeffs in enumerate(ships, start=1):
        entry: Dict[str, object] = {"name": f"ship {k}", "length": scale.length}
        if k == 1:
            entry["rudder"] = {"Ydelta": coeffs.pop("Ydelta"), "Ndelta": coeffs.pop("Ndelta")}
        entry["coefficients"] = coeffs
        entries.append(entry)
    return {"name": system.name, "units": "SI", "speed": scale.speed, "water_density": scale.density,
            "ships": entries, "towlines": lines, "controller": controller, "initial": initial,
            "simulation": simulation}  # fmt: skip

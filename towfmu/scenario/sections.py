"""The sections of a scenario shared by its two readers: the data classes of the towline, the
controller and the simulation block, and the readers of a ship's coefficients, of the simulation
block and of the towline's starting angle.

The nondimensional reader (:mod:`towfmu.scenario.schema`) and the SI one
(:mod:`towfmu.scenario.dimensional`) both build on this module; ``schema`` imports ``dimensional``
and never the other way round. The names are re-exported by :mod:`towfmu.scenario`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from towfmu.control.gains import pole_placement_gains
from towfmu.errors import ScenarioError
from towfmu.names import MASTER_NAMES
from towfmu.physics.equations import hull_coefficients, towline_sin_gamma
from towfmu.physics.ships import HULL_COEFFICIENT_NAMES, RUDDER_COEFFICIENT_NAMES, SHIPS, ShipData
from towfmu.scenario.validation import check_object as _check_object
from towfmu.scenario.validation import join as _join
from towfmu.scenario.validation import number as _number
from towfmu.scenario.validation import suggest as _suggest
from towfmu.scenario.validation import type_name as _type_name

__all__ = [
    "ATTACHMENT_RANGE",
    "DEFAULT_STEP_SIZE",
    "DEFAULT_STOP_TIME",
    "MASTERS",
    "MAX_STEPS",
    "STEP_TOLERANCE",
    "Controller",
    "Simulation",
    "Towline",
    "chain_lists",
    "check_towline_angle",
    "check_towline_angles",
    "parse_ship",
    "parse_simulation",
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


@dataclass(frozen=True)
class Towline:
    """A towline: constant ``tension`` T, straight ``length`` l [ship lengths],
    attachment points [ship lengths from amidships] aft on the ship ahead of it
    (``attachment_leading``: xp1 of the pair, xa_j of line j of a chain) and forward on
    the ship astern (``attachment_trailing``: xp2, xf_{j+1})."""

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


def parse_ship(value: Any, path: str, role: str) -> ShipData:
    """A ship given by a stock name or an object of prime coefficients (optionally ``base``: a stock
    ship whose coefficients fill the missing ones), checked; the leading ship needs its rudder."""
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


def check_towline_angle(initial: Mapping[str, float], towline: Towline) -> None:
    """ScenarioError("initial") if the towline starts at or past 90 degrees."""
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


def chain_lists(obj: Mapping[str, Any]) -> tuple[list[Any], list[Any]]:
    """The ship entries (leading first) and the towline entries of a scenario object, in the pair
    form (``ships: {leading, trailing}``, ``towline``) or the chain form (``ships: [...]``,
    ``towlines: [...]``, N - 1 lines), checked for shape; with the paths of each entry:
    ``ships.leading`` / ``ships.trailing`` / ``towline`` or ``ships[k]`` / ``towlines[j]``.
    Returns ([(path, entry), ...], [(path, entry), ...])."""
    if "ships" not in obj:
        raise ScenarioError("ships", "missing")
    raw = obj["ships"]
    if isinstance(raw, list):
        if "towline" in obj:
            raise ScenarioError("towline", "a list of ships takes towlines: a list of N - 1 towlines")
        if len(raw) < 2:
            raise ScenarioError("ships", f"a tow needs at least 2 ships, got {len(raw)}")
        if "towlines" not in obj:
            raise ScenarioError("towlines", f"missing (a list of {len(raw) - 1} towlines for {len(raw)} ships)")
        lines = obj["towlines"]
        if not isinstance(lines, list):
            raise ScenarioError("towlines", f"expected a list, got {_type_name(lines)}")
        if len(lines) != len(raw) - 1:
            raise ScenarioError(
                "towlines", f"{len(raw)} ships need {len(raw) - 1} towlines (one between each two), got {len(lines)}"
            )
        return [(f"ships[{k}]", v) for k, v in enumerate(raw)], [(f"towlines[{j}]", v) for j, v in enumerate(lines)]
    if "towlines" in obj:
        raise ScenarioError("towlines", "goes with a list of ships; a pair takes towline")
    ships = _check_object(raw, "ships", ("leading", "trailing"))
    for key in ("leading", "trailing"):
        if key not in ships:
            raise ScenarioError(f"ships.{key}", "missing")
    if "towline" not in obj:
        raise ScenarioError("towline", "missing")
    return [("ships.leading", ships["leading"]), ("ships.trailing", ships["trailing"])], [("towline", obj["towline"])]


def check_towline_angles(initial: Mapping[str, float], towlines: tuple[Towline, ...]) -> None:
    """ScenarioError("initial") if a chain's towline starts at or past 90 degrees; ``initial`` holds
    y1 .. yN, psi1 .. psiN (line j joins ship j and ship j + 1). A pair: :func:`check_towline_angle`."""
    if len(towlines) == 1:
        check_towline_angle(initial, towlines[0])
        return
    for j, line in enumerate(towlines, start=1):
        s = towline_sin_gamma(
            initial[f"y{j}"], initial[f"psi{j}"], initial[f"y{j + 1}"], initial[f"psi{j + 1}"],
            line.length, line.attachment_leading, line.attachment_trailing,
        )  # fmt: skip
        if not abs(s) < 1.0:
            raise ScenarioError(
                "initial",
                f"towline {j} (ship {j} to ship {j + 1}) starts at or past 90 degrees: sin(gamma{j}) = {s:.6g} "
                f"(y{j + 1} + xf sin psi{j + 1} - y{j} + xa sin psi{j} must be shorter than its length {line.length:g})",
            )

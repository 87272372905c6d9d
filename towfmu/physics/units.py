"""The one place where SI units meet the thesis' nondimensional model.

The FMUs speak SI (metres, seconds, radians, newtons); the equations, the
extractor, the closed form and every analysis work on the nondimensional
model underneath, in the SNAME prime system of one reference length L, the
towing speed U and the water density rho:

=============================  ====================  ===========================
quantity                       SI unit               SI value = prime value x
=============================  ====================  ===========================
length, offset y, attachment   m                     L
time                           s                     L / U
sway velocity v, dy/dt         m/s                   U
yaw rate r, dpsi/dt            rad/s                 U / L
dv/dt                          m/s2                  U^2 / L
dr/dt                          rad/s2                U^2 / L^2
force (towline tension)        N                     rho/2 U^2 L^2
moment                         N.m                   rho/2 U^2 L^3
gain on v (rad per m/s)        rad.s/m                  1 / U
gain on r (rad per rad/s)      s                     L / U
gain on y (rad per m)          rad/m                 1 / L
eigenvalue, rate               1/s                   U / L
=============================  ====================  ===========================

The thesis' nondimensional scenarios are the special case L = 1 m, U = 1 m/s,
rho = 2 kg/m^3 (rho/2 = 1): every factor above is then exactly 1.0, so
converting changes no bit.

A hull's prime coefficients (SNAME) are nondimensional on a length; written on
the ship's own length L2 and wanted on the reference length L1 they are
rescaled exactly by (L2/L1)^k with the power k of :data:`LENGTH_POWERS`
(a coefficient c' = c / (rho/2 U^a L^k)).

Standard library only: this module is bundled into the FMUs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Mapping

#: Knot in m/s (exact, 1852 m per hour).
KNOT = 1852.0 / 3600.0
#: Sea water density used when a scenario gives none [kg/m^3].
SEA_WATER_DENSITY = 1025.0

#: Power k of the length in each prime coefficient's scale rho/2 U^a L^k (SNAME prime system).
LENGTH_POWERS: Dict[str, int] = {
    "m": 3,
    "Iz": 5,
    "Yv": 2,
    "Yr": 3,
    "Nv": 3,
    "Nr": 4,
    "Yvdot": 3,
    "Yrdot": 4,
    "Nvdot": 4,
    "Nrdot": 5,
    "u": 0,
    "Ydelta": 2,
    "Ndelta": 3,
}

#: SI units the FMUs use, mapped to (exponent of L, exponent of U, exponent of rho/2) of their scale.
_SCALE_EXPONENTS: Dict[str, tuple] = {
    "1": (0, 0, 0),
    "rad": (0, 0, 0),
    "1/rad": (0, 0, 0),
    "m": (1, 0, 0),
    "s": (1, -1, 0),
    "m/s": (0, 1, 0),
    "rad/s": (-1, 1, 0),
    "m/s2": (-1, 2, 0),
    "rad/s2": (-2, 2, 0),
    "N": (2, 2, 1),
    "N.m": (3, 2, 1),
    "rad.s/m": (0, -1, 0),
    "rad/m": (-1, 0, 0),
    "1/s": (-1, 1, 0),
    "kg": (3, 0, 1),
    "kg.m2": (5, 0, 1),
    "m2": (2, 0, 0),
    "kg/m3": (0, 0, 1),
}

#: SI unit of each hull state and of its time derivative.
STATE_UNITS = {"v": "m/s", "r": "rad/s", "psi": "rad", "y": "m"}
RATE_UNITS = {"v": "m/s2", "r": "rad/s2", "psi": "rad/s", "y": "m/s"}
#: SI unit of each state of the pair, by its thesis name (y1, psi2, ...), and of delta and gamma.
SIGNAL_UNITS = {
    **{f"{s}{i}": u for s, u in STATE_UNITS.items() for i in ("1", "2")},
    "delta": "rad",
    "gamma": "rad",
}
#: SI unit of each controller gain.
GAIN_UNITS = {"k_psi": "1", "k_v": "rad.s/m", "k_r": "s", "k_y": "rad/m"}


@dataclass(frozen=True)
class Scale:
    """The scale of the prime system: reference length L [m], speed U [m/s], density rho [kg/m^3].

    ``Scale()`` is the thesis' nondimensional case (L = 1, U = 1, rho/2 = 1): every factor is 1.0.
    """

    length: float = 1.0
    speed: float = 1.0
    density: float = 2.0

    def __post_init__(self) -> None:
        for name in ("length", "speed", "density"):
            x = getattr(self, name)
            if not (isinstance(x, (int, float)) and x > 0.0 and x < float("inf")):
                raise ValueError(f"{name} must be a finite number > 0, got {x!r}")

    @property
    def is_unit(self) -> bool:
        """True for the thesis' nondimensional case (every factor exactly 1)."""
        return self.length == 1.0 and self.speed == 1.0 and 0.5 * self.density == 1.0

    @property
    def time(self) -> float:
        """L/U [s]: the time unit of the nondimensional model."""
        return self.length / self.speed

    def factor(self, unit: str) -> float:
        """SI value per prime value of a quantity in the SI ``unit`` (a key of the table above)."""
        try:
            kl, ku, kr = _SCALE_EXPONENTS[unit]
        except KeyError:
            raise KeyError(f"no prime scale for unit {unit!r}; known: {', '.join(_SCALE_EXPONENTS)}") from None
        f = 1.0
        for base, k in ((self.length, kl), (self.speed, ku), (0.5 * self.density, kr)):
            if k > 0:
                for _ in range(k):
                    f *= base
            elif k < 0:
                for _ in range(-k):
                    f /= base
        return f

    def to_si(self, value: float, unit: str) -> float:
        """The SI value [unit] of a prime value."""
        return value * self.factor(unit)

    def from_si(self, value: float, unit: str) -> float:
        """The prime value of an SI value [unit]."""
        return value / self.factor(unit)


#: The thesis' nondimensional case.
NONDIMENSIONAL = Scale()


@dataclass(frozen=True)
class Kind:
    """What a quantity is: its SI unit (a key of the scale table) and the label of its
    nondimensional unit (in the thesis' form, lengths in L, times in L/U, ...)."""

    name: str
    si_unit: str
    nondimensional_unit: str
    description: str


def _kinds(*rows: tuple) -> Dict[str, Kind]:
    return {r[0]: Kind(*r) for r in rows}


#: Every kind of quantity an analysis takes or returns: the one table the boundaries convert with
#: (reading scenarios, specs and command-line values; writing text, JSON, CSV, plots and reports).
#: Analyses work on nondimensional numbers only; a boundary asks :class:`Units` for the factor.
KINDS: Dict[str, Kind] = _kinds(
    ("dimensionless", "1", "-", "a pure number (a ratio, a prime coefficient, k_psi)"),
    ("angle", "rad", "rad", "an angle (heading, rudder, towline angle)"),
    ("length", "m", "L", "a length, offset or attachment point"),
    ("time", "s", "L/U", "a time, period or time constant"),
    ("speed", "m/s", "U", "a speed or sway velocity"),
    ("yaw_rate", "rad/s", "U/L", "a yaw rate"),
    ("rate", "1/s", "U/L", "an eigenvalue, degree of stability or angular frequency"),
    ("acceleration", "m/s2", "U^2/L", "a sway acceleration"),
    ("angular_acceleration", "rad/s2", "U^2/L^2", "a yaw acceleration"),
    ("force", "N", "rho/2 U^2 L^2", "a force (the towline tension)"),
    ("moment", "N.m", "rho/2 U^2 L^3", "a moment"),
    ("mass", "kg", "rho/2 L^3", "a mass"),
    ("inertia", "kg.m2", "rho/2 L^5", "a moment of inertia"),
    ("gain_v", "rad.s/m", "1/U", "the autopilot's gain on sway velocity k_v"),
    ("gain_r", "s", "L/U", "the autopilot's gain on yaw rate k_r"),
    ("gain_y", "rad/m", "1/L", "the autopilot's gain on the offset k_y"),
    ("area", "m2", "L^2", "an area (a rudder's area)"),
    ("density", "kg/m3", "rho/2", "a density (the water's)"),
)

#: Kind of each controller gain, each state (by its hull name) and each study parameter.
GAIN_KINDS: Dict[str, str] = {"k_psi": "dimensionless", "k_v": "gain_v", "k_r": "gain_r", "k_y": "gain_y"}
STATE_KINDS: Dict[str, str] = {"v": "speed", "r": "yaw_rate", "psi": "angle", "y": "length"}
PARAMETER_KINDS: Dict[str, str] = {
    "tension": "force",
    "length": "length",
    "tc": "time",
    "xp1": "length",
    "xp2": "length",
    "speed": "speed",
}
#: Kind of each signal of a run (the pair's states by their thesis names, the rudder and towline angles).
SIGNAL_KINDS: Dict[str, str] = {
    **{f"{s}{i}": k for s, k in STATE_KINDS.items() for i in ("1", "2")},
    "delta": "angle",
    "gamma": "angle",
}
#: A chain's too (issue 20): every ship's states y3, psi3, ... and every line's angle gamma1, gamma2, ...
SIGNAL_KINDS.update({f"{s}{i}": k for i in range(3, 100) for s, k in STATE_KINDS.items()})
SIGNAL_KINDS.update({f"gamma{j}": "angle" for j in range(1, 100)})
#: The kind of a prime ship coefficient as a study parameter: prime, on the ship's own length (SI)
#: or on the reference length (nondimensional); see :meth:`Units.parameter_factor`.
COEFFICIENT_KIND = "coefficient"
for _k in KINDS.values():
    assert _k.si_unit in _SCALE_EXPONENTS, _k


#: Kind of each field of a chain's towline addressed as ``towlines[j].<field>``.
LINE_FIELD_KINDS: Dict[str, str] = {
    "tension": "force",
    "length": "length",
    "attachment_leading": "length",
    "attachment_trailing": "length",
}


def indexed_name(name: str):
    """``("towlines", j, field)`` for ``towlines[j].<field>``, ``("ships", k, coefficient)`` for
    ``ships[k].<coefficient>`` (0-based), None for any other name (the pair's names)."""
    for prefix in ("towlines[", "ships["):
        if name.startswith(prefix) and "]." in name:
            index, rest = name[len(prefix) :].split("].", 1)
            if index.isdigit():
                return prefix[:-1], int(index), rest
    return None


def ship_index(ship) -> int:
    """The 0-based index of a ship given as ``"leading"`` (0), ``"trailing"`` (1), ``"ships[k]"`` or k."""
    if isinstance(ship, int):
        return ship
    if ship == "leading":
        return 0
    if ship == "trailing":
        return 1
    if ship.startswith("ships[") and ship.endswith("]") and ship[6:-1].isdigit():
        return int(ship[6:-1])
    raise KeyError(f"unknown ship {ship!r}")


def parameter_kind(name: str) -> str:
    """The kind of a study parameter (``tension``, ``tc``, ``speed``, ``leading.Yv``, ``gain.k_v``,
    ``towlines[1].length``, ``ships[2].Nv``, ...): a key of :data:`KINDS`, or
    :data:`COEFFICIENT_KIND` for a ship coefficient."""
    if name in PARAMETER_KINDS:
        return PARAMETER_KINDS[name]
    if name.startswith("gain."):
        return GAIN_KINDS[name[5:]]
    if name.startswith(("leading.", "trailing.")):
        return COEFFICIENT_KIND
    parsed = indexed_name(name)
    if parsed is not None:
        group, _, rest = parsed
        if group == "ships":
            return COEFFICIENT_KIND
        if rest in LINE_FIELD_KINDS:
            return LINE_FIELD_KINDS[rest]
    raise KeyError(f"no kind for parameter {name!r}")


def speed_power(kind: str) -> int:
    """The power of the speed U in a kind's scale (a time scales as U^-1, a force as U^2, ...)."""
    return _SCALE_EXPONENTS[KINDS[kind].si_unit][1]


@dataclass(frozen=True)
class Units:
    """A scenario's units at the boundary: the scale, whether the user speaks SI, and the ships'
    own lengths [m] (an SI scenario gives each ship's coefficients on its own length).

    Analyses hand out nondimensional numbers; ``to_user`` turns one into the scenario's units
    (SI through the scale, or unchanged for the thesis' nondimensional form), ``from_user`` the
    other way, ``unit`` names the unit a value of that kind is shown in. ``parameter_*`` do the
    same for a study parameter by its name (ship coefficients included).
    """

    scale: Scale = NONDIMENSIONAL
    si: bool = False
    ship_lengths: tuple = (1.0, 1.0)

    def kind(self, kind: str) -> Kind:
        try:
            return KINDS[kind]
        except KeyError:
            raise KeyError(f"unknown kind {kind!r}; known: {', '.join(KINDS)}") from None

    def unit(self, kind: str) -> str:
        """The unit label of a quantity of this kind in the scenario's units."""
        k = self.kind(kind)
        return k.si_unit if self.si else k.nondimensional_unit

    def factor(self, kind: str) -> float:
        """User value per nondimensional value (1.0 for a nondimensional scenario)."""
        return self.scale.factor(self.kind(kind).si_unit) if self.si else 1.0

    def to_user(self, value: float, kind: str) -> float:
        return value * self.factor(kind)

    def from_user(self, value: float, kind: str) -> float:
        return value / self.factor(kind)

    def own_length(self, ship) -> float:
        """A ship's own length in the model's length unit (1 for the reference ship); ``ship`` is
        ``"leading"``, ``"trailing"`` (ships[1]), ``"ships[k]"`` or the index k (0-based)."""
        own = self.ship_lengths[ship_index(ship)]
        return own / self.scale.length

    def parameter_factor(self, name: str) -> float:
        """User value per model value of the study parameter ``name``: a ship coefficient of an SI
        scenario is prime on its ship's own length, (L/L_own)^k times the model's (on L)."""
        kind = parameter_kind(name)
        if kind != COEFFICIENT_KIND:
            return self.factor(kind)
        if not self.si:
            return 1.0
        ship, coefficient = name.rsplit(".", 1)
        return (1.0 / self.own_length(ship)) ** LENGTH_POWERS[coefficient]

    def parameter_unit(self, name: str) -> str:
        """The unit label of a study parameter (``-`` or ``1`` for a prime coefficient)."""
        kind = parameter_kind(name)
        if kind == COEFFICIENT_KIND:
            ship = name.rsplit(".", 1)[0]
            own = f"{ship}'s" if ship.startswith("ships[") else f"the {ship} ship's"
            return f"prime on {own} length" if self.si else "-"
        return self.unit(kind)


#: The thesis' nondimensional units.
NONDIMENSIONAL_UNITS = Units()


def rescale_coefficients(coefficients: Mapping[str, float], from_length: float, to_length: float) -> Dict[str, float]:
    """Prime coefficients on ``from_length`` rewritten on ``to_length`` [m], exactly:
    c'(to) = c'(from) (from/to)^k, k from :data:`LENGTH_POWERS`. Unknown names raise KeyError."""
    if from_length == to_length:
        return dict(coefficients)
    ratio = from_length / to_length
    out = {}
    for name, value in coefficients.items():
        out[name] = value * ratio ** LENGTH_POWERS[name]
    return out

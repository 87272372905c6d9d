"""Ship data: the hydrodynamic coefficients of a hull, and the thesis' two ships.

All coefficients are nondimensional (thesis Appendix H). ``Ydelta`` and
``Ndelta`` are the rudder force and moment per radian of rudder; they are
``None`` for a ship without a rudder.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Dict, Optional

#: Names of the coefficients every hull has, in a fixed order.
HULL_COEFFICIENT_NAMES = (
    "m",
    "Iz",
    "Yv",
    "Yr",
    "Nv",
    "Nr",
    "Yvdot",
    "Yrdot",
    "Nvdot",
    "Nrdot",
    "u",
)
#: Names of the rudder coefficients.
RUDDER_COEFFICIENT_NAMES = ("Ydelta", "Ndelta")


@dataclass(frozen=True)
class ShipData:
    """Nondimensional coefficients of one hull.

    m: mass; Iz: yaw moment of inertia; Yv, Yr, Nv, Nr: sway force and yaw
    moment derivatives with respect to sway velocity v and yaw rate r;
    Yvdot, Yrdot, Nvdot, Nrdot: added-mass derivatives; u: forward speed
    (1 at the towing speed); Ydelta, Ndelta: rudder derivatives (per radian),
    ``None`` for a hull without rudder.
    """

    m: float
    Iz: float
    Yv: float
    Yr: float
    Nv: float
    Nr: float
    Yvdot: float
    Yrdot: float
    Nvdot: float
    Nrdot: float
    u: float = 1.0
    Ydelta: Optional[float] = None
    Ndelta: Optional[float] = None
    name: str = "custom"

    @property
    def has_rudder(self) -> bool:
        return self.Ydelta is not None and self.Ndelta is not None

    def coefficients(self) -> Dict[str, float]:
        """The numeric coefficients as a dict (rudder ones only if present)."""
        out = {k: v for k, v in asdict(self).items() if k != "name"}
        if not self.has_rudder:
            out.pop("Ydelta")
            out.pop("Ndelta")
        return out

    def replace(self, **changes: float) -> ShipData:
        """A copy with some coefficients changed."""
        data = {f.name: getattr(self, f.name) for f in fields(self)}
        data.update(changes)
        return ShipData(**data)


#: SLICE, the leading (towing) ship, with the rudder of Appendix F.
SLICE = ShipData(
    m=0.018078,
    Iz=0.0007,
    Yv=-0.07893,
    Yr=-0.004044,
    Nv=-0.016428,
    Nr=-0.010332,
    Yvdot=-0.051328,
    Yrdot=0.005617,
    Nvdot=-0.001945,
    Nrdot=-0.00564,
    u=1.0,
    Ydelta=0.0103,
    Ndelta=-0.0051,
    name="SLICE",
)

#: Kaimalino, the trailing (towed) ship.
KAIMALINO = ShipData(
    m=0.018,
    Iz=0.00069412,
    Yv=-0.1183,
    Yr=-0.0042,
    Nv=-0.0187,
    Nr=-0.0176,
    Yvdot=-0.0184,
    Yrdot=-0.0011,
    Nvdot=-0.0008489,
    Nrdot=-0.0090,
    u=1.0,
    name="Kaimalino",
)

#: Named ships, by the names scenarios use.
SHIPS: Dict[str, ShipData] = {"SLICE": SLICE, "Kaimalino": KAIMALINO}


def ship_by_name(name: str) -> ShipData:
    """The named ship; raises KeyError naming the known ships."""
    try:
        return SHIPS[name]
    except KeyError:
        raise KeyError(f"unknown ship {name!r}; known ships: {', '.join(SHIPS)}") from None

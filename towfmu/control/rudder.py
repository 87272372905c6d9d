"""Rudder coefficients from an assumed turning test (thesis Appendix F).

The linear steady turn (v' = r' = 0) of a hull with rudder angle delta [rad]:

    0 = Yv v + (Yr - m u) r + Ydelta delta
    0 = Nv v + Nr r      + Ndelta delta

gives r = K delta with K = (Nv Ydelta - Yv Ndelta) / (Yv Nr - Nv (Yr - m u)), and the turning
radius R = u / r = u / (K delta) [ship lengths] (Appendix F writes R = 1/(K del), u = 1). With
Ndelta = ratio * Ydelta, solving for Ydelta:

    Ydelta = u (Yv Nr - Nv (Yr - m u)) / (R delta (Nv - ratio Yv))

Sign convention (Appendix F's ``del=-0.262`` for "15 degrees"): ``turning_radius`` and
``rudder_angle`` are magnitudes (> 0); the turn with yaw rate r = +u/R is made with the rudder
deflection delta = -rudder_angle. For SLICE, R = 3 and 15 degrees give Ydelta = 0.0103,
Ndelta = -0.0051 (ratio -0.5), the values of Appendices G-M.

Command line::

    python -m towfmu rudder --ship SLICE --radius 3 --rudder-angle-deg 15 [--ratio -0.5]
    python -m towfmu rudder --coefficients '{"m": 0.018, "Yv": -0.08, ...}' --radius 3 ...

``--coefficients`` (a JSON object) overrides the named ship's coefficients or, without
``--ship``, gives them all (m, Yv, Yr, Nv, Nr; u defaults to 1). Bad input prints one line
``error: <field>: <reason>`` on stderr and exits with status 2.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Union

from towfmu.errors import ParameterError
from towfmu.physics.ships import ShipData

__all__ = [
    "TURNING_COEFFICIENT_NAMES",
    "steady_turn_gain",
    "turning_radius",
    "rudder_coefficients_from_turning",
]

#: The coefficients the steady turn needs (u is optional, 1 by default).
TURNING_COEFFICIENT_NAMES = ("m", "Yv", "Yr", "Nv", "Nr")


def _coefficients(ship: Union[ShipData, Mapping]) -> dict[str, float]:
    if isinstance(ship, ShipData):
        raw = ship.coefficients()
    elif isinstance(ship, Mapping):
        raw = dict(ship)
    else:
        raise ParameterError("ship", f"expected ShipData or a mapping, got {type(ship).__name__}")
    out: dict[str, float] = {}
    for name in TURNING_COEFFICIENT_NAMES + ("u",):
        value = raw.get(name, 1.0 if name == "u" else None)
        if value is None:
            raise ParameterError(name, "missing")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ParameterError(name, f"must be a finite number, got {value!r}")
        out[name] = float(value)
    if out["u"] <= 0.0:
        raise ParameterError("u", "the forward speed must be > 0")
    return out


def _steady_turn_determinant(c: Mapping[str, float]) -> float:
    det = c["Yv"] * c["Nr"] - c["Nv"] * (c["Yr"] - c["m"] * c["u"])
    if det == 0.0:
        raise ParameterError("ship", "Yv*Nr - Nv*(Yr - m*u) = 0: the hull has no linear steady turn")
    return det


def steady_turn_gain(ship: Union[ShipData, Mapping], ydelta: float, ndelta: float) -> float:
    """K = r/delta of the linear steady turn [per nondimensional time per radian]."""
    c = _coefficients(ship)
    return (c["Nv"] * ydelta - c["Yv"] * ndelta) / _steady_turn_determinant(c)


def turning_radius(ship: Union[ShipData, Mapping], ydelta: float, ndelta: float, delta: float) -> float:
    """R = u / (K delta) [ship lengths], signed like the yaw rate; delta signed [rad]."""
    c = _coefficients(ship)
    return c["u"] / (steady_turn_gain(ship, ydelta, ndelta) * delta)


def rudder_coefficients_from_turning(
    ship: Union[ShipData, Mapping],
    turning_radius: float,
    rudder_angle: float,
    ndelta_over_ydelta: float = -0.5,
) -> tuple[float, float]:
    """(Ydelta, Ndelta) [per radian] that give a steady turn of radius R at the rudder angle.

    ship: the hull (ShipData or a mapping with m, Yv, Yr, Nv, Nr and optionally u);
    turning_radius: R > 0 [ship lengths]; rudder_angle: > 0 [rad], applied as delta =
    -rudder_angle (Appendix F's convention); ndelta_over_ydelta: Ndelta/Ydelta (Appendix F: -0.5).
    Raises :class:`ParameterError` (a ValueError) naming the offending input, and (field
    ``turning_radius``) for a directionally unstable hull (Yv Nr - Nv (Yr - m u) < 0), whose linear
    steady turn would need a reversed rudder (Ydelta < 0 or Ndelta > 0): its steady turn is no test of
    the rudder (the linear hull turns by itself; the rudder only holds the turn against it).
    """
    c = _coefficients(ship)
    for field, value in (("turning_radius", turning_radius), ("rudder_angle", rudder_angle)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ParameterError(field, f"must be a finite number, got {value!r}")
        if value <= 0.0:
            raise ParameterError(field, "must be > 0 (a magnitude; Appendix F's sign convention is applied)")
    if rudder_angle >= math.pi / 2:
        raise ParameterError("rudder_angle", "must be below 90 degrees (pi/2 rad)")
    ratio = ndelta_over_ydelta
    if isinstance(ratio, bool) or not isinstance(ratio, (int, float)) or not math.isfinite(ratio):
        raise ParameterError("ndelta_over_ydelta", f"must be a finite number, got {ratio!r}")
    lever = c["Nv"] - ratio * c["Yv"]  # Nv + 0.5 Yv in Appendix F
    if lever == 0.0:
        raise ParameterError("ndelta_over_ydelta", "makes Nv - ratio*Yv zero: the rudder cannot turn the ship")
    delta = -rudder_angle
    det = _steady_turn_determinant(c)
    ydelta = c["u"] * det / (turning_radius * delta * lever)
    ndelta = ratio * ydelta
    if det < 0.0 and (ydelta < 0.0 or ndelta > 0.0):
        raise ParameterError(
            "turning_radius",
            f"the hull is directionally unstable (Yv Nr - Nv (Yr - m u) = {det:.4g} < 0): its linear steady turn "
            f"needs a reversed rudder (Ydelta = {ydelta:.4g}, Ndelta = {ndelta:+.4g}), so a turning test cannot "
            "give the rudder; give Ydelta and Ndelta or the rudder's particulars",
        )
    return ydelta, ndelta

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

    python -m towfmu.rudder --ship SLICE --radius 3 --rudder-angle-deg 15 [--ratio -0.5]
    python -m towfmu.rudder --coefficients '{"m": 0.018, "Yv": -0.08, ...}' --radius 3 ...

``--coefficients`` (a JSON object) overrides the named ship's coefficients or, without
``--ship``, gives them all (m, Yv, Yr, Nv, Nr; u defaults to 1). Bad input prints one line
``error: <field>: <reason>`` on stderr and exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Mapping
from typing import Optional, Sequence, Union

from towfmu.linear.closed_form import ParameterError
from towfmu.physics.ships import SHIPS, ShipData

__all__ = [
    "TURNING_COEFFICIENT_NAMES",
    "steady_turn_gain",
    "turning_radius",
    "rudder_coefficients_from_turning",
    "main",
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
    Raises :class:`ParameterError` (a ValueError) naming the offending input.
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
    ydelta = c["u"] * _steady_turn_determinant(c) / (turning_radius * delta * lever)
    return ydelta, ratio * ydelta


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        print(f"error: arguments: {message}", file=sys.stderr)
        raise SystemExit(2)


def _number(text: Optional[str], field: str) -> float:
    if text is None:
        raise ParameterError(field, "missing")
    try:
        value = float(text)
    except ValueError:
        raise ParameterError(field, f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise ParameterError(field, f"not finite: {text!r}")
    return value


def _ship_from_args(name: Optional[str], coefficients: Optional[str]) -> tuple[str, dict]:
    data: dict = {}
    label = "custom"
    if name is not None:
        if name not in SHIPS:
            raise ParameterError("ship", f"unknown ship {name!r}; known ships: {', '.join(SHIPS)}")
        data = SHIPS[name].coefficients()
        label = name
    if coefficients is not None:
        try:
            extra = json.loads(coefficients)
        except json.JSONDecodeError as exc:
            raise ParameterError("coefficients", f"invalid JSON: {exc.msg}") from None
        if not isinstance(extra, dict):
            raise ParameterError("coefficients", "must be a JSON object name -> number")
        known = set(ShipData.__dataclass_fields__) - {"name"}
        for key, value in extra.items():
            if key not in known:
                raise ParameterError(f"coefficients.{key}", "unknown coefficient")
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ParameterError(f"coefficients.{key}", f"must be a finite number, got {value!r}")
        data.update(extra)
    if name is None and coefficients is None:
        raise ParameterError("ship", "give --ship NAME or --coefficients JSON")
    for key in TURNING_COEFFICIENT_NAMES:
        if key not in data:
            raise ParameterError(f"coefficients.{key}", "missing")
    return label, data


def main(argv: Optional[Sequence[str]] = None) -> int:
    """The command line; returns the exit status (0, or 2 for bad input)."""
    parser = _Parser(
        prog="python -m towfmu.rudder",
        description="Ydelta, Ndelta from a steady turn of radius R at a rudder angle (thesis Appendix F).",
    )
    parser.add_argument("--ship", help=f"a named ship: {', '.join(SHIPS)}")
    parser.add_argument("--coefficients", metavar="JSON", help="coefficients as a JSON object (override --ship)")
    parser.add_argument("--radius", metavar="R", help="turning radius [ship lengths], > 0")
    parser.add_argument("--rudder-angle-deg", metavar="DEG", help="rudder angle [degrees], in (0, 90)")
    parser.add_argument("--ratio", metavar="NDEL/YDEL", default="-0.5", help="Ndelta/Ydelta (default -0.5)")
    args = parser.parse_args(argv)
    try:
        label, data = _ship_from_args(args.ship, args.coefficients)
        radius = _number(args.radius, "radius")
        angle_deg = _number(args.rudder_angle_deg, "rudder_angle_deg")
        ratio = _number(args.ratio, "ratio")
        if not 0.0 < angle_deg < 90.0:
            raise ParameterError("rudder_angle_deg", "must be in (0, 90) degrees")
        try:
            ydelta, ndelta = rudder_coefficients_from_turning(data, radius, math.radians(angle_deg), ratio)
        except ParameterError as exc:
            rename = {
                "turning_radius": "radius",
                "ndelta_over_ydelta": "ratio",
                "rudder_angle": "rudder_angle_deg",
            }
            raise ParameterError(rename.get(exc.field, exc.field), exc.reason) from None
    except ParameterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"ship: {label}; R = {radius:g} ship lengths; rudder {angle_deg:g} deg; Ndelta/Ydelta = {ratio:g}")
    print(f"Ydelta = {ydelta:.6g}")
    print(f"Ndelta = {ndelta:.6g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

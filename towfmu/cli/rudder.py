"""``towfmu rudder``: the leading ship's Ydelta, Ndelta from an assumed turning test (thesis Appendix F)
or from the rudder's particulars (:mod:`towfmu.control.mmg_rudder`).

The turning radius is in ship lengths with ``--radius R`` (the thesis' nondimensional form), in metres
with ``--radius-m R`` or ``--radius "180 m"`` together with the ship's ``--length`` [m] (the unit of a
scenario's ``turning_radius``). The coefficients are prime on the ship's length either way.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from typing import Optional

from towfmu.cli.common import CommandParser, run_command
from towfmu.control.mmg_rudder import (
    DEFAULTS,
    RudderParticulars,
    fujii_normal_force_slope,
    rudder_coefficients_from_particulars,
)
from towfmu.control.rudder import TURNING_COEFFICIENT_NAMES, rudder_coefficients_from_turning
from towfmu.errors import ParameterError, ScenarioError
from towfmu.physics.ships import SHIPS, ShipData
from towfmu.scenario.quantities import is_quantity_text, quantity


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


def _value(text: Optional[str], field: str, kind: str) -> Optional[float]:
    """A command-line value: a plain number (in the kind's SI unit) or a quantity such as "180 m"."""
    if text is None:
        return None
    try:
        return _number(text, field)
    except ParameterError:
        if not is_quantity_text(text):
            raise
    try:
        return quantity(text, kind, field)
    except ScenarioError as exc:
        raise ParameterError(field, exc.reason) from None


def main(argv: Optional[Sequence[str]] = None) -> int:
    """The command line; returns the exit status (0, or 2 for bad input)."""
    parser = CommandParser(
        prog="towfmu rudder",
        description="Prime Ydelta, Ndelta of the leading ship: from a steady turn of radius R at a rudder angle "
        "(thesis Appendix F), or from the rudder's particulars (MMG standard method, Yasukawa and Yoshimura 2015).",
        examples=[
            "towfmu rudder --ship SLICE --radius 3 --rudder-angle-deg 15",
            'towfmu rudder --coefficients "$(towfmu ship clarke --length 160.93 --beam 23.17 --draught 7.47 '
            '--block-coefficient 0.6 --json)" --length 160.93 --radius-m 600 --rudder-angle-deg 15',
            "towfmu rudder --length 32 --area 4.8 --span 2.4",
        ],
    )
    parser.add_argument("--ship", help=f"a named ship: {', '.join(SHIPS)}")
    parser.add_argument("--coefficients", metavar="JSON", help="coefficients as a JSON object (override --ship)")
    parser.add_argument(
        "--radius",
        metavar="R",
        help="turning radius in ship lengths, > 0 (or with a unit, e.g. '180 m', with --length)",
    )
    parser.add_argument("--radius-m", metavar="R", help="turning radius [m], > 0 (with --length)")
    parser.add_argument("--rudder-angle-deg", metavar="DEG", help="rudder angle [degrees], in (0, 90)")
    parser.add_argument("--ratio", metavar="NDEL/YDEL", default="-0.5", help="Ndelta/Ydelta (default -0.5)")
    parser.add_argument(
        "--length", metavar="L", help="the ship's length [m], the one its coefficients are written on (SI use)"
    )
    mmg = parser.add_argument_group("the rudder's particulars (MMG standard method; with --length)")
    mmg.add_argument("--area", metavar="A_R", help="rudder area [m2]")
    mmg.add_argument("--span", metavar="H_R", help="rudder span [m] (aspect ratio = span^2 / area)")
    mmg.add_argument("--aspect-ratio", metavar="LAMBDA", help="rudder aspect ratio [-] (instead of --span)")
    d = DEFAULTS
    mmg.add_argument(
        "--x-r", metavar="X_R", help=f"rudder position [m] from amidships, aft negative (default {d['x_R_over_L']:g} L)"
    )
    mmg.add_argument("--a-h", metavar="A_H", help=f"rudder-to-hull force increase a_H [-] (default {d['a_H']:g})")
    mmg.add_argument("--x-h", metavar="X_H", help=f"where a_H acts [m] from amidships (default {d['x_H_over_L']:g} L)")
    mmg.add_argument("--inflow-speed-ratio", metavar="UR/U", help="rudder inflow speed / ship speed (default 1)")
    return run_command(parser, argv, _run)


_MMG_OPTIONS = ("area", "span", "aspect_ratio", "x_r", "a_h", "x_h", "inflow_speed_ratio")


def _run(args: argparse.Namespace) -> int:
    length = _value(args.length, "length", "length")
    if length is not None and not length > 0.0:
        raise ParameterError("length", "must be > 0 (metres)")
    if any(getattr(args, k) is not None for k in _MMG_OPTIONS):
        return _run_particulars(args, length)
    label, data = _ship_from_args(args.ship, args.coefficients)
    radius, unit = _radius(args, length)
    angle_deg = _number(args.rudder_angle_deg, "rudder_angle_deg")
    ratio = _number(args.ratio, "ratio")
    if not 0.0 < angle_deg < 90.0:
        raise ParameterError("rudder_angle_deg", "must be in (0, 90) degrees")
    field = "radius_m" if args.radius_m is not None else "radius"
    try:
        ydelta, ndelta = rudder_coefficients_from_turning(data, radius, math.radians(angle_deg), ratio)
    except ParameterError as exc:
        rename = {
            "turning_radius": field,
            "ndelta_over_ydelta": "ratio",
            "rudder_angle": "rudder_angle_deg",
        }
        raise ParameterError(rename.get(exc.field, exc.field), exc.reason) from None
    shown = (
        f"{radius * length:g} m ({radius:g} ship lengths of {length:g} m)"
        if unit == "m"
        else f"{radius:g} ship lengths"
    )
    print(f"ship: {label}; R = {shown}; rudder {angle_deg:g} deg; Ndelta/Ydelta = {ratio:g}")
    print(f"Ydelta = {ydelta:.6g}")
    print(f"Ndelta = {ndelta:.6g}")
    return 0


def _radius(args: argparse.Namespace, length: Optional[float]) -> tuple[float, str]:
    """The turning radius in ship lengths, and the unit it was given in ("L" or "m")."""
    if args.radius is not None and args.radius_m is not None:
        raise ParameterError("radius_m", "give --radius (ship lengths) or --radius-m (metres), not both")
    if args.radius_m is not None or (args.radius is not None and is_quantity_text(args.radius)):
        field = "radius_m" if args.radius_m is not None else "radius"
        metres = _value(args.radius_m if args.radius_m is not None else args.radius, field, "length")
        if length is None:
            raise ParameterError("length", "missing: a radius in metres needs the ship's length (--length, m)")
        return metres / length, "m"  # type: ignore[operator]
    return _number(args.radius, "radius"), "L"


def _run_particulars(args: argparse.Namespace, length: Optional[float]) -> int:
    for opt in ("ship", "coefficients", "radius", "radius_m", "rudder_angle_deg"):
        if getattr(args, opt) is not None:
            raise ParameterError(opt, "not with the rudder's particulars (--area ...): they give Ydelta, Ndelta alone")
    if length is None:
        raise ParameterError("length", "missing (the ship's length [m]; Ydelta, Ndelta are prime on it)")
    if args.area is None:
        raise ParameterError("area", "missing (the rudder's area, m2)")
    kinds = {"area": "area", "span": "length", "x_r": "length", "x_h": "length"}
    vals = {k: _value(getattr(args, k), k, kinds.get(k, "dimensionless")) for k in _MMG_OPTIONS}
    names = {"x_r": "x_R", "a_h": "a_H", "x_h": "x_H"}
    given = {names.get(k, k): v for k, v in vals.items() if v is not None}
    for k in ("area", "span", "aspect_ratio"):
        if k in given and not given[k] > 0.0:
            raise ParameterError(k, f"must be > 0, got {given[k]:g}")
    rudder = RudderParticulars.with_defaults(length, **given)
    ydelta, ndelta = rudder_coefficients_from_particulars(rudder, length)
    print(
        f"MMG rudder: A_R = {rudder.area:g} m2, aspect ratio {rudder.aspect_ratio:.4g} "
        f"(f_alpha = {fujii_normal_force_slope(rudder.aspect_ratio):.4g}), x_R = {rudder.x_R:g} m, "
        f"a_H = {rudder.a_H:g}, x_H = {rudder.x_H:g} m, U_R/U = {rudder.inflow_speed_ratio:g}; "
        f"prime on L = {length:g} m"
    )
    print(f"Ydelta = {ydelta:.6g}")
    print(f"Ndelta = {ndelta:.6g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""``towfmu ship``: a ship's prime coefficients from its main particulars.

    towfmu ship clarke --length 60 --beam 12 --draught 3.5 --block-coefficient 0.6 \\
                       --gyration-radius 15 [--json]

``clarke``: the Clarke, Gedling and Hine (1983) regressions (:mod:`towfmu.physics.clarke`):
m, Iz, Yv, Yr, Nv, Nr, Yvdot, Yrdot, Nvdot, Nrdot, prime (SNAME), on the ship's own length, the
derivatives hydrodynamic (no m u term), ready for a scenario's ``"coefficients"``. ``--json``
prints one JSON object with exactly those keys; otherwise a table. A hull form outside the
regressions' range gives a warning on stderr (the numbers are still printed).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from towfmu.cli.common import EXIT_OK, CommandParser, run_command
from towfmu.errors import FieldError, ScenarioError
from towfmu.physics.clarke import CLARKE_COEFFICIENTS, Particulars, clarke_coefficients, range_warnings
from towfmu.scenario.quantities import is_quantity_text, quantity

__all__ = ["build_parser", "main"]

PROG = "towfmu ship"
_OPTIONS = (
    ("length", "L", "length between perpendiculars L [m] (a number, or with a unit: '105 ft')"),
    ("beam", "B", "beam B [m]"),
    ("draught", "T", "draught T [m]"),
    ("block-coefficient", "CB", "block coefficient Cb [-]"),
    ("gyration-radius", "K", "radius of gyration in yaw k [m] (default 0.25 L)"),
)


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``towfmu ship``."""
    p = CommandParser(
        PROG,
        "A ship's hydrodynamic coefficients from its main particulars.",
        examples=[
            "towfmu ship clarke --length 60 --beam 12 --draught 3.5 --block-coefficient 0.6 --gyration-radius 15",
            "python -m towfmu ship clarke --length 160.93 --beam 23.17 --draught 7.47 --block-coefficient 0.6 --json",
        ],
    )
    sub = p.add_subparsers(dest="method", metavar="METHOD", required=True)
    c = sub.add_parser(
        "clarke",
        help="Clarke, Gedling and Hine (1983) regressions (prime, on the ship's own length)",
        description="Prime coefficients m, Iz, Yv, Yr, Nv, Nr, Yvdot, Yrdot, Nvdot, Nrdot from Clarke et al. "
        "(1983), as in Fossen's MSS clarke83; m' = 2 Cb B T / L^2, Iz' = m' (k/L)^2.",
    )
    c.error = p.error  # type: ignore[method-assign]  # one-line usage errors for the subcommand too
    for name, metavar, text in _OPTIONS:
        c.add_argument(f"--{name}", metavar=metavar, required=name != "gyration-radius", help=text)
    c.add_argument("--json", action="store_true", help="print one JSON object (m, Iz, Yv, ..., Nrdot)")
    return p


def _value(text: str | None, name: str) -> float | None:
    """An option's value: a plain number (metres, or Cb) or a length such as "160.93 m"."""
    if text is None:
        return None
    field = f"--{name}"
    try:
        return float(text)
    except ValueError:
        if name == "block-coefficient" or not is_quantity_text(text):
            raise FieldError(field, f"not a number: {text!r}") from None
    try:
        return quantity(text, "length", field)
    except ScenarioError as exc:
        raise FieldError(field, exc.reason) from None


def _clarke(args: argparse.Namespace) -> int:
    for name, _, _ in _OPTIONS:
        dest = name.replace("-", "_")
        setattr(args, dest, _value(getattr(args, dest), name))
    k = args.gyration_radius if args.gyration_radius is not None else 0.25 * args.length
    part = Particulars(args.length, args.beam, args.draught, args.block_coefficient, k)
    try:
        coeffs = clarke_coefficients(part)
    except ValueError as exc:
        name, _, reason = str(exc).partition(": ")
        raise FieldError(f"--{name.replace('_', '-')}", reason) from None
    for w in range_warnings(part):
        print(f"warning: {w}", file=sys.stderr)
    if args.json:
        print(json.dumps({n: coeffs[n] for n in CLARKE_COEFFICIENTS}))
        return EXIT_OK
    r = part.ratios()
    print(
        f"Clarke et al. (1983), L = {part.length:g} m, B = {part.beam:g} m, T = {part.draught:g} m, "
        f"Cb = {part.block_coefficient:g}, k = {part.gyration_radius:g} m "
        f"(L/B = {r['L/B']:.3g}, B/T = {r['B/T']:.3g})"
    )
    print("prime coefficients on the ship's own length (derivatives hydrodynamic, no m u term):")
    for n in CLARKE_COEFFICIENTS:
        print(f"  {n:<6} {coeffs[n]: .6e}")
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``towfmu ship`` with ``argv`` (default sys.argv[1:]); returns the exit code."""
    return run_command(build_parser(), argv, _clarke)


if __name__ == "__main__":
    sys.exit(main())

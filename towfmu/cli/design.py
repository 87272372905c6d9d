"""Command line: design the leading ship's autopilot gains for the tow over an envelope (issue 13).

    towfmu design SPEC.json [--out DIR] [--grid N] [--starts N] [--no-plot] [--quiet]
    python -m towfmu design ...   (the same)

SPEC.json: see :mod:`towfmu.studies.design_spec`. Writes DIR/design.json (its ``controller`` block
goes into a scenario as it is), DIR/margin_map.csv, DIR/margin_map.png, DIR/rudder.png.

Exit status (:mod:`towfmu.cli.common`): 0 done; 1 could not write the output; 2 bad input (one line
``error: <field>: <reason>``); 130/143 interrupted.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Optional

from towfmu.cli.common import EXIT_OK, CommandParser, claim_output, positive_int, run_command

__all__ = ["build_parser", "main", "run"]

PROG = "towfmu design"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``towfmu design``."""
    p = CommandParser(
        PROG,
        description="Find the leading ship's four feedback gains (k_psi, k_v, k_r, k_y) that minimise the worst "
        "degree of stability of the towing pair over an envelope of tension, length, attachment points, speed and "
        "coefficient uncertainty, within a rudder-effort limit (the peak rudder angle of the leading ship alone).",
        examples=[
            "towfmu design scenarios/design/unstable_tc12.json --out results/design/unstable",
            "towfmu design scenarios/design/figure14_tc10.json --grid 20",
        ],
    )
    p.add_argument("spec", metavar="SPEC", help="design spec JSON file (see docs/autopilot-design.md)")
    p.add_argument("--out", metavar="DIR", type=Path, default=None,
                   help="output directory (default: results/design/<name>/); created if missing")  # fmt: skip
    p.add_argument("--grid", metavar="N", type=positive_int, default=None,
                   help="points per range, overriding the spec's grid")  # fmt: skip
    p.add_argument("--starts", metavar="N", type=positive_int, default=None,
                   help="optimiser starts, overriding the spec's")  # fmt: skip
    p.add_argument("--no-plot", action="store_true", help="do not write the PNGs")
    p.add_argument("--quiet", action="store_true", help="no summary")
    return p


def summary(result) -> str:  # noqa: ANN001 - a DesignResult
    """Three lines: the design, pole placement, the best single pole placement (in the base's units)."""
    from towfmu.presentation.studies import design_text
    from towfmu.studies.design_output import design_json

    return design_text(design_json(result), result.seconds)


def run(args: argparse.Namespace) -> int:
    """Body of the command: load, design, write, print the summary; returns the exit code."""
    from towfmu.scenario import read_scenario_json
    from towfmu.studies.design import design_autopilot
    from towfmu.studies.design_output import write_design
    from towfmu.studies.design_spec import parse_design_spec

    path = Path(args.spec)
    data = read_scenario_json(path)
    if isinstance(data, dict):
        for opt, key in (("grid", "grid"), ("starts", "starts")):
            value = getattr(args, opt)
            if value is not None:
                data = {**data, key: value}
    spec = parse_design_spec(data, origin=str(path), base_dir=path.parent)
    out = claim_output(args.out if args.out is not None else Path("results") / "design" / spec.name)
    result = design_autopilot(spec)
    files = write_design(result, out, plot=not args.no_plot)
    if not args.quiet:
        print(summary(result))
        for f in files:
            print(f"wrote {f}")
    return EXIT_OK


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``towfmu design`` / ``python -m towfmu design``."""
    return run_command(build_parser(), argv, run)


if __name__ == "__main__":
    raise SystemExit(main())

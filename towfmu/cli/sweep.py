"""``towfmu sweep SPEC.json``: the degree of stability against one parameter."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Optional

import numpy as np

from towfmu.cli.study_options import StudyArgumentParser, add_execution_options, executor_from_args, output_dir, run_cli
from towfmu.errors import Interrupted
from towfmu.studies.results_io import describe_sweep, write_sweep
from towfmu.studies.spec import load_spec
from towfmu.studies.sweep import SweepResult, run_sweep

PROG = "towfmu sweep"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m towfmu sweep``."""
    p = StudyArgumentParser(
        prog=PROG,
        description=(
            "Degree of stability (largest real part of the 8x8's eigenvalues; positive is unstable) against one "
            "parameter (l, T, TC, xp1, xp2 or a ship coefficient) for one or more values of the others, from a sweep "
            "spec. Writes DIR/sweep.csv, DIR/sweep.json and DIR/sweep.png. Exit status: 0 done, 1 could not run, "
            "2 invalid input."
        ),
        examples=[
            "towfmu sweep scenarios/studies/appendix_i.json --out results/appendix_i",
            "towfmu sweep appendix_i --method cosim --workers 2",
        ],
    )
    p.add_argument(
        "spec",
        metavar="SPEC",
        help="sweep spec JSON (e.g. scenarios/studies/appendix_i.json) or a bundled spec by name (appendix_i)",
    )
    add_execution_options(p)
    return p


def _run(args: argparse.Namespace) -> tuple[str, list[Path]]:
    spec = load_spec(args.spec, kind="sweep")
    out = output_dir(args, spec.name)
    with executor_from_args(args) as ex:
        try:
            result = run_sweep(spec, method=args.method, executor=ex, fmu_dir=args.fmu_dir, extraction=args.extraction)  # type: ignore[arg-type]
        except Interrupted as exc:  # the partial table, then the interrupt
            if isinstance(exc.partial, SweepResult):
                write_sweep(exc.partial, out, plot=False)
                done = int(np.count_nonzero(~np.isnan(exc.partial.degree)))
                exc.summary = f"{done} of {exc.partial.degree.size} points kept in {out / 'sweep.csv'}"
            raise
    return describe_sweep(result), write_sweep(result, out, plot=not args.no_plot)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``python -m towfmu sweep``; returns the exit status."""
    return run_cli(build_parser(), argv, _run)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""What the study commands (sweep, region, limit-cycle) share: where and how the tasks run,
where the results go, and one runner that reports the summary and the files written."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Optional

from towfmu.cli.common import CommandParser, positive_int, run_study
from towfmu.errors import ClusterError, MissingDependencyError
from towfmu.studies.parameters import EXTRACTIONS, METHODS

#: The study commands' parser: CommandParser (one-line usage errors, examples and exit codes).
StudyArgumentParser = CommandParser


def add_execution_options(p: argparse.ArgumentParser) -> None:
    """--out, --method, --workers, --dask, --fmu-dir, --no-plot, --quiet."""
    p.add_argument("--out", metavar="DIR", type=Path, default=None,
                   help="output directory (default: results/studies/<name>/); created if missing")  # fmt: skip
    p.add_argument("--method", choices=METHODS, default=None,
                   help="analytic: the closed-form 8x8, batched (default); cosim: the FMU extractor at each point")  # fmt: skip
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", metavar="N", type=positive_int, default=None,
                       help="local worker processes (default: the number of CPUs; 1: in this process)")  # fmt: skip
    where.add_argument("--dask", metavar="ADDRESS", default=None,
                       help="run the tasks on the dask.distributed scheduler at ADDRESS (tcp://host:8786)")  # fmt: skip
    p.add_argument("--fmu-dir", metavar="DIR", default=None, help="directory of the built FMUs (method cosim)")
    p.add_argument("--extraction", choices=EXTRACTIONS, default=None,
                   help="method cosim: the extractor's derivatives (default, ~10 ms a point) or step-map "
                   "(the co-simulation step map, as towfmu.run; ~5x slower)")  # fmt: skip
    p.add_argument("--no-plot", action="store_true", help="do not write the PNG")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")


def output_dir(args: argparse.Namespace, name: str) -> Path:
    """--out, or results/studies/<name>/, locked for this command (one writer per folder)."""
    from towfmu.cli.common import claim_output

    return claim_output(args.out if args.out is not None else Path("results") / "studies" / name)


def executor_from_args(args: argparse.Namespace) -> Any:
    """The executor of --workers / --dask (a context manager)."""
    from towfmu.studies.executors import make_executor

    if args.dask is not None:
        try:
            return make_executor(dask=args.dask, progress=not args.quiet)
        except MissingDependencyError:
            raise
        except (OSError, TimeoutError, ValueError) as exc:
            raise ClusterError(f"--dask: cannot connect to {args.dask} ({exc})") from None
    return make_executor(workers=args.workers, progress=not args.quiet)


def run_cli(parser: argparse.ArgumentParser, argv: Optional[Sequence[str]],
            run: Callable[[argparse.Namespace], tuple[str, list[Path]]]) -> int:  # fmt: skip
    """Parse, run, report through :func:`towfmu.cli.common.run_study`: ``error: <field>: <reason>``
    on stderr with exit 2 for bad input, 1 for a failure to run, 130 / 143 for SIGINT / SIGTERM
    (one line ``interrupted: ...``, the partial table kept); else the summary and the files
    written on stdout (unless --quiet), exit 0."""
    return run_study(parser, argv, run)

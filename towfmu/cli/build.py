"""``towfmu build``: build the four FMUs, then the bundled scenarios' SSP packages and pair FMUs.

    towfmu build [--out DIR] [--force] [--no-loader] [NAME ...]   (in a checkout also: python build_fmus.py)

The FMUs go to ``--out DIR``, else ``$TOWFMU_FMU_DIR``, else the repository's ``fmus/`` when towfmu
runs from a checkout, else the user's cache folder (``~/.cache/towfmu/fmus/<version>`` on Linux):
see :func:`towfmu.fmu.catalog.default_fmu_dir`, which is also where ``towfmu run`` looks for them.
FMUs whose sources did not change are skipped. Then each bundled scenario
(:func:`towfmu.scenario.bundled.bundled_scenarios`) is written as an SSP package ``<scenario>.ssp``
beside the FMUs (:mod:`towfmu.ssp`), unless the file already holds exactly that package, and as one
FMU ``<scenario>_pair.fmu`` (:mod:`towfmu.ssp.pair_fmu`: towfmu's container runtime, compiled with the
FMUs' C compiler), unless that is newer than its inputs.

On Linux each FMU's binary is towfmu's loader (:mod:`towfmu.fmu.loader`), so that hosts that are not
Python load it with no environment variables; without a C compiler or a shared libpython (or with
``--no-loader``) the FMUs keep PythonFMU's binary as it is, and the build says what they need.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from towfmu.cli.common import EXIT_OK, EXIT_STOPPED, CommandParser, print_error, run_command
from towfmu.errors import FieldError, TowfmuError
from towfmu.fmu.catalog import FMUS, default_fmu_dir

__all__ = ["build_parser", "main"]


def build_parser(prog: str = "towfmu build") -> CommandParser:
    """The argument parser of ``towfmu build`` (``prog``: the name its messages use)."""
    p = CommandParser(
        prog=prog,
        description=(
            "Build the four FMUs (TrailingHull, LeadingHull, Towline, Controller) with pythonfmu, skipping\n"
            "those whose sources did not change, then write the bundled scenarios' SSP packages\n"
            "(<scenario>.ssp) and pair FMUs (<scenario>_pair.fmu) beside them.\n"
            "The FMUs go to --out DIR, else $TOWFMU_FMU_DIR, else the repository's fmus/ in a checkout,\n"
            "else the user's cache folder; towfmu run looks there too."
        ),
        examples=[
            f"{prog}",
            f"{prog} --out /tmp/towfmu-fmus     (then: towfmu run unstable --fmu-dir /tmp/towfmu-fmus)",
            f"{prog} --force Towline",
        ],
    )
    p.add_argument("names", nargs="*", metavar="NAME", help=f"FMUs to build (default all: {', '.join(FMUS)})")
    p.add_argument("--out", metavar="DIR", type=Path, default=None, help=f"output folder (default {default_fmu_dir()})")
    p.add_argument("--force", action="store_true", help="rebuild even if the sources did not change")
    p.add_argument(
        "--no-loader", action="store_true", help="keep PythonFMU's Linux binary (non-Python hosts then need LD_PRELOAD)"
    )
    return p


def build(args: argparse.Namespace) -> int:
    """Build what ``args`` (of :func:`build_parser`) asks for, printing one line per file; the exit code.

    Raises FieldError (exit 2) for an unknown FMU name and BuildError (exit 1) when an FMU cannot be built.
    """
    from towfmu.fmu.build import build_all

    unknown = [n for n in args.names if n not in FMUS]
    if unknown:
        raise FieldError("names", f"unknown FMU {unknown[0]!r}; known: {', '.join(FMUS)}")
    t0 = time.perf_counter()
    out_dir = Path(args.out if args.out is not None else default_fmu_dir())
    outcomes = build_all(out_dir, args.names or tuple(FMUS), force=args.force, loader=not args.no_loader)
    for o in outcomes:
        print(f"{'built  ' if o.built else 'skipped'} {o.identifier:<13} {o.path}{'' if o.built else '  (up to date)'}")
    for reason in sorted({o.loader for o in outcomes if o.built and o.loader}):
        print(
            f"note: the FMUs keep PythonFMU's Linux binary: {reason}. Python hosts load them as they are; "
            "other hosts need LD_PRELOAD=<libpython3.X.so> PYTHONHOME=<its prefix> (docs/interoperability.md)"
        )
    packages, status = _write_packages(out_dir)
    pairs = _write_pairs(out_dir) if status == EXIT_OK else []
    print(
        f"{sum(o.built for o in outcomes)} built, {sum(not o.built for o in outcomes)} up to date, "
        f"{sum(p.written for p in packages)} .ssp written, {sum(not p.written for p in packages)} unchanged, "
        f"{sum(w for _, w in pairs)} pair FMUs written, in {time.perf_counter() - t0:.1f} s"
    )
    return status


def _write_pairs(fmu_dir: Path) -> list:
    """Write <fmu_dir>/<scenario>_pair.fmu for the bundled scenarios (towfmu's container; a C compiler needed)."""
    from towfmu.scenario.bundled import bundled_scenarios
    from towfmu.ssp.pair_fmu import write_scenario_pair_fmus

    if any(not (fmu_dir / f"{name}.fmu").exists() for name in FMUS):
        return []
    try:
        files = list(bundled_scenarios().values())  # pairs and chains: the container holds any system
        pairs = write_scenario_pair_fmus(files, fmu_dir, fmu_dir)
    except TowfmuError as exc:
        print(f"warning: no pair FMUs written: {exc}", file=sys.stderr)
        return []
    for path, written in pairs:
        print(
            f"{'wrote  ' if written else 'skipped'} {path.name:<13} {path}{'' if written else '  (newer than its inputs)'}"
        )
    return pairs


def _write_packages(fmu_dir: Path) -> tuple[list, int]:
    """Write <fmu_dir>/<scenario>.ssp for the bundled scenarios; (outcomes, exit status)."""
    from towfmu.scenario.bundled import bundled_scenarios
    from towfmu.ssp import write_scenario_packages

    missing = [name for name in FMUS if not (fmu_dir / f"{name}.fmu").exists()]
    if missing:
        print(f"note: no .ssp packages written: {', '.join(missing)} not built in {fmu_dir}")
        return [], EXIT_OK
    try:
        packages = write_scenario_packages(list(bundled_scenarios().values()), fmu_dir, fmu_dir)
    except TowfmuError as exc:
        print_error(f"writing the scenarios' .ssp packages: {exc}")
        return [], EXIT_STOPPED
    for p in packages:
        print(
            f"{'wrote  ' if p.written else 'skipped'} {p.path.name:<13} {p.path}{'' if p.written else '  (unchanged)'}"
        )
    return packages, EXIT_OK


def main(argv: Sequence[str] | None = None, prog: str = "towfmu build") -> int:
    """``towfmu build`` with ``argv`` (default sys.argv[1:]); returns the exit code (0 built, 1 a build
    failed, 2 bad input)."""
    return run_command(build_parser(prog), argv, build)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

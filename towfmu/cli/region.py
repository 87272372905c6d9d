"""``towfmu region SPEC.json`` or ``--tension ... --length ... --tc-range ...``: stability regions."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Optional

import numpy as np

from towfmu.cli.study_options import StudyArgumentParser, add_execution_options
from towfmu.errors import Interrupted, ScenarioError
from towfmu.studies.region import NOT_COMPUTED, RegionResult, find_region
from towfmu.studies.results_io import describe_region, write_region
from towfmu.studies.spec import (
    ROOTS,
    SOLVERS,
    RegionSpec,
    load_spec,
    parse_axis_text,
    parse_spec,
)

PROG = "towfmu region"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m towfmu region``."""
    p = StudyArgumentParser(
        prog=PROG,
        description=(
            "Stability region: every crossing of the degree of stability (largest real part of the 8x8's "
            "eigenvalues) in the y parameter, for each x (and family) value of a region spec, or, without a "
            "spec, the critical TC against the towline length for a family of tensions (the thesis' Figure 14). "
            "Writes DIR/region.csv (one row per crossing), DIR/map.csv, DIR/region.json and DIR/region.png. "
            "Exit status: 0 done, 1 could not run, 2 invalid input."
        ),
        examples=[
            "towfmu region scenarios/studies/appendix_l.json",
            "towfmu region --tension 0.005 0.0075 0.01 --length 0.1:2.0:0.01 --tc-range 0.1:2.0 --out results/fig14",
        ],
    )
    p.add_argument(
        "spec",
        metavar="SPEC",
        nargs="?",
        help="region spec JSON (e.g. scenarios/studies/appendix_l.json) or a bundled spec by name (appendix_l)",
    )
    g = p.add_argument_group("scripted region (no SPEC): critical TC against l for a family of tensions")
    g.add_argument("--tension", metavar="T", nargs="+",
                   help="tensions: numbers and/or start:stop:step ranges (N for an SI --base)")  # fmt: skip
    g.add_argument("--length", metavar="RANGE",
                   help="towline lengths: start:stop:step or a,b,c [ship lengths; m for an SI --base]")  # fmt: skip
    g.add_argument("--tc-range", metavar="A:B[:STEP]", default=None,
                   help="the scanned TC grid (s for an SI --base; default 0.1:2.0:0.01 L/U, the thesis' Appendix L)")  # fmt: skip
    g.add_argument("--xp1", type=float, default=None,
                   help="leading-ship attachment aft of amidships (default 0.5 L; m for an SI --base)")  # fmt: skip
    g.add_argument("--xp2", type=float, default=None,
                   help="trailing-ship attachment forward of amidships (0.5 L; m for an SI --base)")  # fmt: skip
    g.add_argument(
        "--base", metavar="SCENARIO", default=None, help="base scenario file (default: SLICE tows Kaimalino)"
    )
    g.add_argument("--name", default="region", help="name of the study (default: region)")
    p.add_argument("--root", choices=ROOTS, default=None,
                   help="exact (bracket + root finder, default) or grid (the thesis' linear interpolation)")  # fmt: skip
    p.add_argument("--solver", choices=SOLVERS, default=None, help="how 'exact' refines the brackets (default auto)")
    p.add_argument("--no-classical", action="store_true", help="do not evaluate the classical criteria")
    add_execution_options(p)
    return p


def _scripted_spec(args: argparse.Namespace) -> RegionSpec:
    tensions: list[float] = []
    for tok in args.tension or []:
        tensions.extend(float(v) for v in parse_axis_text(tok, "--tension"))
    if not tensions:
        raise ScenarioError("--tension", "missing (give a SPEC, or --tension and --length)")
    if args.length is None:
        raise ScenarioError("--length", "missing (give a SPEC, or --tension and --length)")
    lengths = parse_axis_text(args.length, "--length")
    tc_text = args.tc_range or "0.1:2.0:0.01"
    if ":" not in tc_text:
        raise ScenarioError("--tc-range", f"expected A:B or A:B:STEP, got {tc_text!r}")
    tc = parse_axis_text(tc_text, "--tc-range", default_step=0.01)
    if args.tc_range is None and args.base is not None:  # the default grid is in L/U: in the base's units
        tc = tc * _base_units(args.base).factor("time")
    data: dict[str, Any] = {
        "study": "region",
        "name": args.name,
        "x": {"parameter": "length", "values": [float(v) for v in np.unique(lengths)]},
        "y": {"parameter": "tc", "values": [float(v) for v in np.unique(tc)]},
        "family": {"tension": tensions},
    }
    fixed = {k: getattr(args, k) for k in ("xp1", "xp2") if getattr(args, k) is not None}
    if fixed:
        data["fixed"] = fixed
    if args.base is not None:
        data["base"] = str(Path(args.base).resolve())
    try:
        return parse_spec(data, origin="<command line>", kind="region")  # type: ignore[return-value]
    except ScenarioError as exc:  # name the option, not the spec field
        opt = {"x": "--length", "y": "--tc-range", "family.tension": "--tension", "fixed.xp1": "--xp1",
               "fixed.xp2": "--xp2", "base": "--base", "name": "--name"}  # fmt: skip
        head = exc.field.split("[")[0]
        for key, flag in opt.items():
            if head == key or head.startswith(key + "."):
                raise ScenarioError(flag, exc.reason) from None
        raise


def _base_units(path: str) -> Any:
    """The units of the --base scenario (its errors are reported where the spec is read)."""
    from towfmu.physics.units import NONDIMENSIONAL_UNITS
    from towfmu.scenario import load_scenario

    try:
        return load_scenario(path).user_units
    except ScenarioError:
        return NONDIMENSIONAL_UNITS


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``python -m towfmu region``; returns the exit status."""
    from towfmu.cli.study_options import run_cli

    return run_cli(build_parser(), argv, _run)


def _run(args: argparse.Namespace) -> tuple[str, list[Path]]:
    if args.spec is not None:
        extra = [f for f in ("tension", "length", "tc_range", "xp1", "xp2", "base") if getattr(args, f) is not None]
        if extra:
            raise ScenarioError(
                f"--{extra[0].replace('_', '-')}", "give either a SPEC or the scripted options, not both"
            )
        spec = load_spec(args.spec, kind="region")
    else:
        spec = _scripted_spec(args)
    if args.no_classical:
        import dataclasses

        spec = dataclasses.replace(spec, classical=False)
    method = args.method or spec.method
    return _execute(spec, method, args)


def _execute(spec: RegionSpec, method: str, args: argparse.Namespace) -> tuple[str, list[Path]]:
    from towfmu.cli.study_options import executor_from_args, output_dir

    out = output_dir(args, spec.name)
    with executor_from_args(args) as ex:
        try:
            result = find_region(spec, method=method, root=args.root, solver=args.solver, executor=ex,
                                 fmu_dir=args.fmu_dir, extraction=args.extraction)  # fmt: skip
        except Interrupted as exc:  # the partial table, then the interrupt
            if isinstance(exc.partial, RegionResult):
                write_region(exc.partial, out, plot=False)
                done = int(np.count_nonzero(exc.partial.status != NOT_COMPUTED))
                exc.summary = f"{done} of {exc.partial.status.size} points kept in {out / 'region.csv'}"
            raise
    files = write_region(result, out, plot=not args.no_plot)
    return describe_region(result), files


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

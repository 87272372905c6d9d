"""``towfmu uncertainty SCENARIO --spread 20%``: what uncertain hydrodynamic coefficients do to the verdict.

Samples the ships' coefficients (:mod:`towfmu.studies.uncertainty`), computes every sample's degree
of stability with the batched closed form, and writes DIR/uncertainty.json (probability of
instability with its 95 % interval, the histogram of the degree of stability, the critical TC's
distribution, Sobol indices), the PNG figures, with ``--region`` the probability map over (l, TC)
or (T, TC), and with ``--report`` DIR/report.html.
"""

from __future__ import annotations

import argparse
import json
import sys
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import Optional

from towfmu.cli.common import EXIT_OK, CommandParser, claim_output, run_command, whole_number
from towfmu.errors import ClusterError, ScenarioError
from towfmu.outdir import write_bytes, write_text

__all__ = ["build_parser", "main"]

PROG = "towfmu uncertainty"
#: Sample counts and seeds: whole numbers >= 0 (seed 0 is a seed).
_non_negative_int = whole_number(0)


def build_parser() -> CommandParser:
    """The argument parser of ``towfmu uncertainty``."""
    from towfmu.studies.uncertainty import DEFAULT_SOBOL_N, DEFAULT_SPREAD, DISTRIBUTIONS, GAIN_MODES

    p = CommandParser(
        PROG,
        textwrap.fill(
            "Probability that a tow is unstable when its hydrodynamic coefficients are uncertain: samples the "
            "coefficients (relative spreads, normal or uniform, or a covariance in a spec file), computes each "
            "sample's degree of stability with the batched closed-form 8x8, and writes DIR/uncertainty.json, "
            "the figures and optionally a probability map and report.html.",
            width=88,
        ),
        extras=[("SALib", "sobol")],  # the Sobol indices (--sobol 0 skips them)
        examples=[
            "towfmu uncertainty scenarios/stable.json --spread 20%",
            "towfmu uncertainty scenarios/stable.json --spec my_spreads.json --region length --report",
            "towfmu uncertainty scenarios/stable.json --samples 100000 --dask tcp://scheduler:8786",
        ],
    )
    p.add_argument("scenario", metavar="SCENARIO", help="scenario JSON file")
    p.add_argument("--spread", default=None,
                   help=f"relative spread of every coefficient, e.g. 20%% or 0.2 (normal: the standard deviation; "
                   f"uniform: the half-width), or 'clarke' (each coefficient's Clarke-regression scatter); default "
                   f"{100 * DEFAULT_SPREAD:g}%% (see docs/uncertainty.md)")  # fmt: skip
    p.add_argument("--spec", metavar="FILE", default=None,
                   help="JSON spec: per-coefficient spreads or a relative covariance (see docs/uncertainty.md)")  # fmt: skip
    p.add_argument("--distribution", choices=DISTRIBUTIONS, default=None, help="normal (default) or uniform")
    p.add_argument("--samples", type=_non_negative_int, default=None, help="number of samples (default 100000)")
    p.add_argument("--seed", type=_non_negative_int, default=None, help="random seed (default 20261215)")
    p.add_argument("--gains", choices=GAIN_MODES, default=None,
                   help="retune (default): the autopilot is placed on each sample's coefficients; nominal: the "
                   "gains designed on the scenario's coefficients")  # fmt: skip
    p.add_argument("--tc-samples", type=_non_negative_int, default=2000,
                   help="samples whose critical TC is found (default 2000; 0: skip)")  # fmt: skip
    p.add_argument("--sobol", metavar="N", type=_non_negative_int, default=DEFAULT_SOBOL_N,
                   help=f"Sobol base sample count, a power of 2 (default {DEFAULT_SOBOL_N}; 0: skip)")  # fmt: skip
    p.add_argument("--region", choices=("length", "tension"), default=None,
                   help="also the probability of instability over (length, TC) or (tension, TC)")  # fmt: skip
    p.add_argument("--region-samples", type=_non_negative_int, default=1000,
                   help="samples at each region point (default 1000)")  # fmt: skip
    p.add_argument("--out", metavar="DIR", type=Path, default=None,
                   help="output directory (default results/uncertainty/<scenario name>/)")  # fmt: skip
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", metavar="N", type=whole_number(1), default=None,
                       help="local worker processes (default: the number of CPUs; 1: in this process)")  # fmt: skip
    where.add_argument("--dask", metavar="ADDRESS", default=None,
                       help="run on the dask.distributed scheduler at ADDRESS (the same results, bit for bit)")  # fmt: skip
    p.add_argument("--report", action="store_true", help="also write DIR/report.html")
    p.add_argument("--no-plot", action="store_true", help="do not write the PNG figures")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    return p


def _write_figures(result, out: Path) -> list[Path]:
    import base64

    from towfmu.report import figures

    made = {
        "degree_histogram.png": figures.degree_histogram(result),
        "critical_tc.png": figures.tc_histogram(result),
        "sobol_degree.png": figures.sobol_figure(result.sobol["degree"] if result.sobol else None),
        "sobol_unstable.png": figures.sobol_figure(
            result.sobol["unstable"] if result.sobol else None, "the instability indicator 1[D > 0]"
        ),
        "region_probability.png": None if result.region is None else figures.probability_region_figure(result.region),
    }
    written = []
    for name, uri in made.items():
        if uri:
            path = out / name
            write_bytes(path, base64.b64decode(uri.split(",", 1)[1]))
            written.append(path)
    return written


def _body(args: argparse.Namespace) -> int:
    from towfmu.scenario import load_scenario
    from towfmu.studies.uncertainty import check_nominal, load_uncertainty_spec, parse_spread, run_uncertainty

    scenario = load_scenario(args.scenario)
    overrides = {"samples": args.samples, "seed": args.seed, "distribution": args.distribution, "gains": args.gains}
    if args.spread is not None:
        overrides["spread"] = "clarke" if args.spread.strip().lower() == "clarke" else parse_spread(args.spread)
    spec = load_uncertainty_spec(args.spec if args.spec is not None else {}, **overrides)
    if args.sobol and args.sobol & (args.sobol - 1):
        raise ScenarioError("--sobol", f"must be a power of 2, got {args.sobol}")
    check_nominal(scenario, spec)  # a nominal scenario that cannot be evaluated: exit 2 before any work
    out: Path = claim_output(args.out if args.out is not None else Path("results") / "uncertainty" / scenario.name)
    from towfmu.studies.executors import make_executor

    try:
        executor = make_executor(workers=args.workers, dask=args.dask, progress=not args.quiet)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ClusterError(f"--dask: cannot connect to {args.dask} ({exc})") from None
    out.mkdir(parents=True, exist_ok=True)
    path = out / "uncertainty.json"

    def keep(partial) -> None:  # every stage's results on disk as soon as they exist
        write_text(path, json.dumps(partial.to_json_dict(), indent=2) + "\n")

    with executor as ex:
        result = run_uncertainty(scenario, spec, ex, tc_samples=args.tc_samples, sobol_n=args.sobol or None,
                                 region=args.region, region_samples=args.region_samples, on_stage=keep)  # fmt: skip
    written = [path]
    if not args.no_plot:
        written += _write_figures(result, out)
    if args.report:
        from towfmu.report.html import write_report

        written.append(write_report(out / "report.html", scenario, uncertainty=result))
    if not args.quiet:
        print(result.describe())
        for f in written:
            print(f"wrote {f}")
    return EXIT_OK


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``towfmu uncertainty``; returns the exit code."""
    return run_command(build_parser(), argv, _body)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""Write a scenario as an SSP 1.0 package (.ssp) for other FMI/SSP tools.

    python -m towfmu export-ssp SCENARIO [--out FILE.ssp] [--fmu-dir DIR]

SCENARIO is a scenario JSON file (e.g. scenarios/unstable.json). The package
holds the four FMUs (from --fmu-dir, default the built fmus/), their
connections, the scenario's parameters (resources/<instance>.ssv, parameter
set "default"), its stop time and step size; see towfmu.ssp. Default output:
<scenario name>.ssp in the current folder.

Run it, e.g., in ecos: ``ecos simulate --path unstable.ssp --stepSize 0.01
--stopTime 200 --parameterSet default`` (see README.md, "Using the FMUs and the SSP package in other tools"), or in
libcosim through libcosimpy: ``CosimExecution.from_ssp_file("unstable.ssp", step_size=10_000_000)``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Optional, Sequence

from towfmu.cli.common import EXIT_OK, CommandParser, run_command
from towfmu.errors import ScenarioError, TowfmuError
from towfmu.fmu.catalog import default_fmu_dir


def build_parser() -> CommandParser:
    """The argument parser of ``towfmu export-ssp``."""
    parser = CommandParser(
        prog="towfmu export-ssp",
        description=__doc__,
        examples=["python -m towfmu export-ssp scenarios/unstable.json --out unstable.ssp"],
    )
    parser.add_argument("scenario", metavar="SCENARIO", help="scenario JSON file (e.g. scenarios/unstable.json)")
    parser.add_argument("--out", type=Path, default=None, help="the .ssp to write (default: ./<scenario name>.ssp)")
    parser.add_argument(
        "--fmu-dir", type=Path, default=None, help=f"folder of the built FMUs (default {default_fmu_dir()})"
    )
    return parser


def _export(args: argparse.Namespace) -> int:
    from towfmu.scenario import load_scenario
    from towfmu.ssp import PARAMETER_SET, read_ssp_experiment, scenario_ssp_bytes

    scenario = load_scenario(args.scenario)  # ScenarioError: one line, exit 2
    out = args.out or Path(f"{scenario.name}.ssp")
    if out.suffix != ".ssp":
        raise ScenarioError("--out", f"{out} does not end in .ssp")
    if args.fmu_dir is not None and not args.fmu_dir.is_dir():
        raise ScenarioError("--fmu-dir", f"no such directory: {args.fmu_dir}")
    data = scenario_ssp_bytes(scenario, args.fmu_dir)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(data)
    except OSError as exc:
        raise TowfmuError(f"cannot write {out}: {exc.strerror or exc}") from None
    exp = read_ssp_experiment(out)
    unit = " s" if scenario.is_si else ""  # the FMUs' time: seconds, or L/U for the thesis' form
    print(
        f"wrote {out} ({len(data) / 1e6:.1f} MB): scenario {scenario.name}, {scenario.n_ships * 2} FMUs, parameter set "
        f"{PARAMETER_SET!r}, stop time {exp.get('stopTime', 0):g}{unit}, step size {exp.get('stepSize', 0):g}{unit}"
    )
    return EXIT_OK


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run ``towfmu export-ssp`` with ``argv``; exit 0 written, 1 cannot write / FMUs missing,
    2 invalid scenario or option."""
    return run_command(build_parser(), argv, _export)


if __name__ == "__main__":
    sys.exit(main())

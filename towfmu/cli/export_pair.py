"""Write a scenario, a pair or a chain of N ships, as one FMU: its FMUs in towfmu's own container.

    towfmu export-tow SCENARIO [--out FILE.fmu] [--step-size H] [--fmu-dir DIR]

(``towfmu export-pair`` is the same command, its name from when every tow was a pair.)
SCENARIO is a scenario JSON file or a bundled name (e.g. scenarios/unstable.json, chain3). The
FMU (an FMI 2.0 co-simulation FMU without inputs) embeds the tow's FMUs (from --fmu-dir, default
the built fmus/: for a pair the four FMUs, for a chain N hulls, N - 1 towlines and the
controller) with the scenario's parameters and connections, steps them inside with H (default:
the scenario's step size) and has the recorded signals as outputs (a pair: y1, y2, psi1, psi2,
v1, v2, r1, r2, delta, gamma; a chain: y1..yN, psi.., v.., r.., delta, gamma1..) and each
towline's sin_gamma; it steps like towfmu's master Jacobi(initial_propagation=True) (see
towfmu.ssp.pair_fmu). Default output: <scenario name>_pair.fmu for a pair, <scenario
name>_tow.fmu for a chain, in the current folder.

The container runtime is compiled with the FMUs' compiler (zig for glibc 2.17 with towfmu's
extra ``build``, else this machine's cc).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Optional, Sequence

from towfmu.cli.common import EXIT_BAD_INPUT, EXIT_OK, CommandParser, print_error, run_command
from towfmu.fmu.catalog import default_fmu_dir
from towfmu.ssp.pair_fmu import tow_fmu_suffix


def export_pair(args: argparse.Namespace) -> int:
    """The command's body, on parsed arguments (scenario, out, step_size, fmu_dir)."""
    from towfmu.scenario import load_scenario
    from towfmu.ssp.pair_fmu import pair_outputs, write_pair_fmu
    from towfmu.system import towing_chain

    scenario = load_scenario(args.scenario)  # a ScenarioError is one line, exit 2
    out = args.out or Path(f"{scenario.name}{tow_fmu_suffix(scenario.n_ships)}")
    if out.suffix != ".fmu":
        print_error(f"--out: {out} does not end in .fmu")
        return EXIT_BAD_INPUT
    step = args.step_size if args.step_size is not None else scenario.simulation.step_size
    if not step > 0:
        print_error(f"--step-size: must be > 0, not {step}")
        return EXIT_BAD_INPUT
    system = towing_chain(scenario)  # the pair's four-FMU system for N = 2
    write_pair_fmu(system, step, out, args.fmu_dir, scenario.simulation.stop_time)  # a PairFmuError: one line, exit 1
    print(
        f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB): scenario {scenario.name}, {len(system.components)} FMUs "
        f"in one, internal step "
        f"{step:g}{' s' if scenario.is_si else ''}, outputs {', '.join(pair_outputs(system))}"
    )
    return EXIT_OK


def parser() -> CommandParser:
    p = CommandParser(
        "towfmu export-tow",
        __doc__,
        examples=[
            "towfmu export-tow scenarios/unstable.json --out /tmp/unstable_pair.fmu",
            "towfmu export-tow chain3 --out /tmp/chain3_tow.fmu",
            "fmpy simulate /tmp/unstable_pair.fmu --stop-time 200 --output-interval 0.01",
        ],
    )
    p.add_argument("scenario", metavar="SCENARIO", help="scenario JSON file (e.g. scenarios/unstable.json)")
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="the .fmu to write (default: ./<scenario>_pair.fmu, a chain ./<scenario>_tow.fmu)",
    )
    p.add_argument(
        "--step-size",
        type=float,
        default=None,
        help="internal step, in the scenario's time unit (s for an SI scenario, L/U for the thesis' "
        "form; default: the scenario's step size)",
    )
    p.add_argument("--fmu-dir", type=Path, default=None, help=f"folder of the built FMUs (default {default_fmu_dir()})")
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    return run_command(parser(), argv, export_pair)

"""Command line: run one scenario through the co-simulation master and write the results.

    python -m towfmu.run scenarios/stable.json [--out DIR] [--master NAME] [--step-size H]
                         [--stop-time T] [--no-plots] [--quiet] [--fmu-dir DIR]
                         [--linearize cosim|analytic|both | --no-linearize]

Before simulating it linearises the coupled system at straight-line towing,
prints the eigenvalue table, the coupled and the classical verdicts, and
writes DIR/linear.json; a stop time of 0 only linearises.

Exit status: 0 the run completed; 1 it stopped early (an FMU failed, the towline
passed 90 degrees, ...) or could not run (FMUs missing, cannot write the output),
with one line on stderr saying which FMU, which call, when and why; 2 bad input
(the scenario or an option is invalid), reported as one line
``error: <field>: <reason>`` on stderr before anything runs; 130 / 143 SIGINT /
SIGTERM: the run stops at the next macro step and says ``interrupted at t = ...``.
Whatever way it ends, DIR holds scenario.json, linear.json and timeseries.csv (written
row by row as the run goes, flushed at least every second) and the plots up to the
time reached.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import towfmu.interrupts as interrupts
from towfmu.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_OK,
    EXIT_SIGINT,
    EXIT_STOPPED,
    CommandParser,
    claim_output,
    print_error,
    run_command,
)
from towfmu.errors import FieldError, FmuMissingError, Interrupted, ScenarioError, TowfmuError
from towfmu.fmu.catalog import build_command, default_fmu_dir
from towfmu.interrupts import DEFAULT_STEP_TIMEOUT
from towfmu.names import KEEP_ROWS
from towfmu.scenario import (
    MASTERS,
    Scenario,
    bundled_scenarios,
    check_gains,
    load_scenario,
    parse_scenario,
    read_scenario_json,
    resolve_scenario_path,
)

__all__ = ["EXIT_FAILED", "EXIT_OK", "EXIT_USAGE", "build_parser", "load_with_overrides", "main"]

#: Kept for callers of the old names: EXIT_STOPPED, EXIT_BAD_INPUT, EXIT_SIGINT of towfmu.cli.common.
EXIT_FAILED = EXIT_STOPPED
EXIT_USAGE = EXIT_BAD_INPUT
EXIT_INTERRUPTED = EXIT_SIGINT
#: Output rows a run keeps in memory for the plots and the summary (the CSV has every row):
#: beyond that the buffer is thinned evenly (towfmu.master.observers.TimeSeriesRecorder).
MAX_ROWS_IN_MEMORY = KEEP_ROWS
#: The choices of --linearize (towfmu.linear.stability.LINEARIZE_CHOICES, not imported here:
#: the parser must come up before numpy is loaded).
LINEARIZE_CHOICES = ("cosim", "analytic", "both")

PROG = "python -m towfmu.run"

#: Command-line options that override a scenario entry: option dest -> (scenario section, key, flag).
OVERRIDES: dict[str, tuple[str, str, str]] = {
    "master": ("simulation", "master", "--master"),
    "step_size": ("simulation", "step_size", "--step-size"),
    "stop_time": ("simulation", "stop_time", "--stop-time"),
}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (later features add their options here)."""
    p = CommandParser(
        prog=PROG,
        description=(
            "Co-simulate two ships in close-proximity towing as four FMUs (the scenario's ships), or a tandem tow "
            "of N ships as 2N FMUs, "
            "then write DIR/timeseries.csv (row by row as the run goes), the thesis' plots (PNG) and "
            "DIR/scenario.json, and print a summary. A run that stops (exit 1) or is interrupted "
            "(130, 143) keeps every result up to the time it reached."
        ),
        examples=[
            "python -m towfmu.run scenarios/stable.json --stop-time 50 --out results/short",
            "towfmu run scenarios/unstable.json --no-plots",
        ],
    )
    p.add_argument(
        "scenario", metavar="SCENARIO",
        help="scenario JSON file (e.g. scenarios/stable.json), the name of a bundled scenario "
        f"({', '.join(bundled_scenarios())}), or an SSP package of the towing pair or a chain (e.g. fmus/unstable.ssp, "
        "written by towfmu build or towfmu export-ssp), which then runs its own system description and FMUs",
    )  # fmt: skip
    p.add_argument(
        "--out", metavar="DIR", type=Path, default=None,
        help="output directory (default: results/<scenario name>/); created if missing, files overwritten",
    )  # fmt: skip
    p.add_argument(
        "--master", metavar="NAME", default=None,
        help=f"co-simulation master algorithm, overriding simulation.master: {', '.join(MASTERS)}",
    )  # fmt: skip
    p.add_argument(
        "--step-size", metavar="H", type=float, default=None,
        help="communication step size (nondimensional time; seconds for an SI scenario), overriding "
        "simulation.step_size; "
        "the output interval and stop time must stay whole numbers of steps",
    )  # fmt: skip
    p.add_argument(
        "--stop-time", metavar="T", type=float, default=None,
        help="stop time (nondimensional time; seconds for an SI scenario), overriding simulation.stop_time; "
        "0 only validates",
    )  # fmt: skip
    p.add_argument("--no-plots", action="store_true", help="do not write the PNG plots")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no list of files written")
    p.add_argument(
        "--fmu-dir", metavar="DIR", type=Path, default=None,
        help="directory holding the built FMUs (default: $TOWFMU_FMU_DIR, else the checkout's fmus/, else the "
        f"user's cache folder; here {default_fmu_dir()}); build them with towfmu build (an installed copy) "
        "or python build_fmus.py (a checkout)",
    )  # fmt: skip
    p.add_argument(
        "--linearize", metavar="HOW", choices=LINEARIZE_CHOICES, default="both",
        help="how to get the 8x8 Jacobian at straight-line towing for the stability verdict: 'cosim' (perturb "
        "the coupled FMUs), 'analytic' (the thesis' closed form) or 'both' (default; prints their largest "
        "difference); written to DIR/linear.json",
    )  # fmt: skip
    p.add_argument("--no-linearize", action="store_true", help="skip the linearisation and stability verdict")
    p.add_argument(
        "--step-timeout", metavar="SECONDS", type=_step_timeout, default=DEFAULT_STEP_TIMEOUT,
        help=f"the longest one macro step may take (default {DEFAULT_STEP_TIMEOUT:g} s; 0: no limit): a longer step "
        "stops the run as an FMU failure (exit 1), naming the FMU and the time, the rows so far kept",
    )  # fmt: skip
    p.add_argument(
        "--report", action="store_true",
        help="also write DIR/report.html: one self-contained page (scenario, verdict and margins in words, "
        "eigenvalues, sensitivity ranking, time series, stability region), opens with no network",
    )  # fmt: skip
    return p


def _step_timeout(text: str) -> float:
    """--step-timeout: seconds >= 0 (0: no watchdog)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not (value >= 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds >= 0, got {text}")
    return value


def load_with_overrides(path: str | Path, args: argparse.Namespace) -> Scenario:
    """Load the scenario file with the command-line overrides applied, then validate it.

    Raises ScenarioError; an error in an overridden entry names the option too.
    """
    given = {dest: getattr(args, dest, None) for dest in OVERRIDES}
    given = {k: v for k, v in given.items() if v is not None}
    path = resolve_scenario_path(path)  # a bare name: the bundled scenario
    if Path(path).suffix == ".ssp":
        scenario = _scenario_from_ssp(Path(path), args)
    elif not given:
        return load_scenario(path)
    else:
        scenario = read_scenario_json(path)
    if isinstance(scenario, dict):
        for dest, value in given.items():
            section, key, _ = OVERRIDES[dest]
            block = scenario.setdefault(section, {})
            if isinstance(block, dict):
                block[key] = value
    try:
        return parse_scenario(scenario, origin=str(path))
    except ScenarioError as exc:
        flags = [flag for dest, (sec, key, flag) in OVERRIDES.items() if dest in given and exc.field == f"{sec}.{key}"]
        if flags:
            raise ScenarioError(f"{exc.field} ({flags[0]})", exc.reason) from None
        raise


def _scenario_from_ssp(path: Path, args: argparse.Namespace) -> dict:
    """The scenario dict of an SSP package of the towing pair; the package's own
    system (its SSD: components, connections, parameters) is kept in args.system
    and is what runs."""
    from towfmu.ssp import SspError, read_ssp, read_ssp_experiment
    from towfmu.system import scenario_source

    if not path.exists():
        raise ScenarioError(str(path), "no such file")
    try:
        system, fmu_dir = read_ssp(path)
        experiment = read_ssp_experiment(path)
        step = float(experiment.get("stepSize", 0.01))
        stop = float(experiment.get("stopTime", 200.0)) - float(experiment.get("startTime", 0.0))
        source = scenario_source(system, stop, step)
    except (SspError, ValueError, KeyError) as exc:
        raise ScenarioError(str(path), f"not an SSP package of the towing pair or a chain: {exc}") from None
    every = max(1, round(0.1 / step))  # record about every 0.1 time units
    source["simulation"]["output_interval"] = every * step
    source["description"] = f"SSP package {path.name}"
    args.system, args.ssp_fmu_dir = system, fmu_dir
    return source


def _load_master() -> Callable[..., Any]:
    """The co-simulation entry point (imported late: it loads fmpy and may be absent)."""
    from towfmu.engines.master import simulate_scenario

    return simulate_scenario


def _before_simulation(scenario: Scenario, args: argparse.Namespace, out_dir: Path) -> int | None:
    """Linearise and print the stability verdict (writes DIR/linear.json); an int ends the run.

    A signal during the linearisation raises Interrupted (at its next macro step). Keeps the
    report in ``args.stability`` (None with --no-linearize)."""
    args.stability = None
    if args.no_linearize:
        return None
    from towfmu.linear.stability import stability_report, write_linear_json

    try:
        from towfmu.nonlinear.margins import attach_margins

        if scenario.is_chain:  # the chain's verdict, margins and sensitivities
            from towfmu.linear.chain_stability import chain_stability_report

            report = chain_stability_report(scenario, args.linearize, **_system_options(args))
        else:
            report = stability_report(scenario, args.linearize, **_system_options(args))
        attach_margins(report, scenario)
    except FmuMissingError as exc:
        hint = "" if "build" in str(exc) else f" (run {build_command()} to build the FMUs)"
        print_error(f"{exc}{hint}")
        return EXIT_STOPPED
    except (TowfmuError, RuntimeError, ValueError, ArithmeticError) as exc:
        if isinstance(exc, (FieldError, Interrupted)):
            raise
        print_error(f"linearisation failed: {exc} (nothing simulated; wrote {out_dir / 'scenario.json'})")
        return EXIT_STOPPED
    args.clarke = _clarke_probability(scenario)  # a chain's too: every ship from Clarke sampled
    extra = {"clarke_scatter": args.clarke.to_json_dict()} if args.clarke is not None else None
    _write(lambda: write_linear_json(report, out_dir / "linear.json", extra), out_dir)
    print(report.format())
    if args.clarke is not None:
        from towfmu.report.trust import clarke_sentence

        print(clarke_sentence(args.clarke))
    args.stability = report
    return None


def _clarke_probability(scenario: Scenario) -> Any:
    """P(unstable) under Clarke's scatter when a ship comes from Clarke (None otherwise, or if it
    cannot be computed: the reason on stderr, the run goes on)."""
    from towfmu.studies.clarke_trust import clarke_probability

    try:
        return clarke_probability(scenario)
    except (TowfmuError, ValueError, ArithmeticError) as exc:
        print_error(f"no probability under Clarke's scatter: {exc}")
        return None


def _system_options(args: argparse.Namespace) -> dict[str, Any]:
    """fmu_dir (and, for an SSP package, its own system) for the master and the extractor."""
    system = getattr(args, "system", None)
    if system is None:
        return {"fmu_dir": args.fmu_dir}
    return {"fmu_dir": args.ssp_fmu_dir, "system": system}


def _mode_period(scenario: Scenario, args: argparse.Namespace) -> float | None:
    """The least-damped mode's period (closed form) in the run's time unit (s for an SI scenario, as
    the run's clock), for the envelope verdict."""
    report = getattr(args, "stability", None)
    period = None
    if report is not None and report.margins is not None:
        period = report.margins.mode.period
    elif scenario.is_chain:
        try:
            if report is not None:
                period = report.analysis.critical_mode.period
            else:
                from towfmu.linear.chain_eigen import chain_eigen_analysis
                from towfmu.linear.chain_stability import chain_analytic_jacobian

                period = chain_eigen_analysis(chain_analytic_jacobian(scenario)).critical_mode.period
        except (TowfmuError, ValueError):
            return None
    else:
        try:
            from towfmu.linear.stability import analytic_jacobian
            from towfmu.nonlinear.margins import least_damped_mode

            period = least_damped_mode(analytic_jacobian(scenario)).period
        except (TowfmuError, ValueError):
            return None
    return None if period is None else scenario.user_units.to_user(period, "time")


def _write_report(scenario: Scenario, args: argparse.Namespace, out_dir: Path, result: Any = None,
                  run_text: str = "") -> Path | None:  # fmt: skip
    """DIR/report.html (None, with the reason on stderr, if it cannot be written)."""
    try:
        from towfmu.report.html import write_report

        return write_report(out_dir / "report.html", scenario, stability=getattr(args, "stability", None),
                            result=result, run_text=run_text, clarke=getattr(args, "clarke", None))  # fmt: skip
    except ImportError as exc:
        print_error(f"--report needs Jinja2 (pip install towfmu[report]): {exc}")
    except OSError as exc:
        print_error(f"cannot write the report to {out_dir}: {exc}")
    return None


def _write(make: Callable[[], Any], out_dir: Path) -> Any:
    """Run a writer; an OSError becomes a SimulationError-like stop naming the folder."""
    try:
        return make()
    except OSError as exc:
        raise OutputError(f"cannot write the results to {out_dir}: {exc.strerror or exc}") from None


class OutputError(TowfmuError):
    """A result file cannot be written (exit 1)."""


def _write_scenario_json(scenario: Scenario, out_dir: Path) -> Path:
    from towfmu.outdir import write_text

    out_dir.mkdir(parents=True, exist_ok=True)
    return write_text(out_dir / "scenario.json", json.dumps(scenario.source, indent=2) + "\n")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line with ``argv`` (default: sys.argv[1:]); returns the exit status."""
    return run_command(build_parser(), argv, _run)


def _run(args: argparse.Namespace) -> int:
    """The body of the command; the errors it raises become one line and an exit code."""
    interrupts.check("reading the scenario")
    # 1. Validate everything before anything runs.
    scenario = load_with_overrides(args.scenario, args)
    if args.fmu_dir is not None and not args.fmu_dir.is_dir():
        raise ScenarioError("--fmu-dir", f"no such directory: {args.fmu_dir}")
    try:
        gains = check_gains(scenario)
    except ImportError as exc:
        raise OutputError(f"cannot compute the controller gains (towfmu.control.gains unavailable: {exc})") from None
    # one writer per folder: another towfmu command writing there is refused here (exit 2)
    out_dir: Path = claim_output(args.out if args.out is not None else Path("results") / scenario.name)
    for note in scenario.notes:
        print(f"warning: {note}", file=sys.stderr)
    scenario_json = _write(lambda: _write_scenario_json(scenario, out_dir), out_dir)
    interrupts.check("before the linearisation")

    status = _before_simulation(scenario, args, out_dir)
    if status is not None:
        return status

    if scenario.simulation.n_steps == 0:
        print(f"scenario {scenario.name} is valid; stop time 0: nothing to simulate (wrote {scenario_json})")
        if args.report and _write_report(scenario, args, out_dir) is None:
            return EXIT_STOPPED
        return EXIT_OK

    # 2. Simulate, the rows going to DIR/timeseries.csv as they are made.
    interrupts.check("before the run")
    try:
        simulate = _load_master()
    except ImportError as exc:
        raise OutputError(f"the co-simulation master (towfmu.engines.master) is not available: {exc}") from None
    from towfmu.cli.progress import ProgressBar
    from towfmu.output.stream import CsvStream

    sim = scenario.simulation
    csv_path = out_dir / "timeseries.csv"
    from towfmu.names import chain_signal_names

    names = chain_signal_names(scenario.n_ships)  # the pair's SIGNAL_NAMES for N = 2
    stream = CsvStream(csv_path, every=sim.output_every, si=scenario.is_si, names=names)  # opened at the first row
    try:
        with ProgressBar(sim.stop_time, enabled=not args.quiet, desc=scenario.name) as bar:
            result = simulate(
                scenario, progress=bar, algorithm=sim.master, observers=[stream], max_rows=MAX_ROWS_IN_MEMORY,
                step_timeout=args.step_timeout or None, **_system_options(args),
            )  # fmt: skip
    except FmuMissingError as exc:
        hint = "" if "build" in str(exc) else f" (run {build_command()} to build the FMUs)"
        raise FmuMissingError(f"{exc}{hint}") from None
    except OSError as exc:
        raise OutputError(f"cannot write the results to {out_dir}: {exc.strerror or exc}") from None
    finally:
        _write(stream.close, out_dir)  # its last rows may not fit either (a full disk): name the folder
    if stream.rows_written == 0 and len(result.time):  # a master that does not call observers
        from towfmu.output.results import write_timeseries_csv

        _write(lambda: write_timeseries_csv(result, csv_path, si=scenario.is_si, names=names), out_dir)
    interrupted = getattr(result, "interrupted", None)
    if interrupted is not None:
        interrupts.acknowledge()  # acknowledged: the partial results are written next

    # 3. Plots and summary for whatever the run reached.
    from towfmu.output.results import format_summary, summarize, write_plots

    written = [scenario_json, *[p for p in [out_dir / "linear.json"] if not args.no_linearize and p.exists()], csv_path]
    if scenario.is_chain:
        return _chain_end(scenario, args, out_dir, result, written, interrupted)
    if not args.no_plots:
        between = None if interrupted is not None else (lambda: interrupts.check("plotting", result.stop_time_reached))
        names = (scenario.leading.name, scenario.trailing.name)
        written += _write(
            lambda: write_plots(result, out_dir, title=scenario.name, si=scenario.is_si, ship_names=names,
                                between=between),
            out_dir,
        )  # fmt: skip

    summary = summarize(result, scenario, gains, mode_period=_mode_period(scenario, args))
    return _finish(scenario, args, out_dir, result, written, interrupted, format_summary(summary))


def _finish(scenario: Scenario, args: argparse.Namespace, out_dir: Path, result: Any, written: list,
            interrupted: Any, summary_text: str) -> int:  # fmt: skip
    """The end of a run, a pair's or a chain's: the summary, the report, what was written, the exit status."""
    print(summary_text)
    if args.report:
        path = _write_report(scenario, args, out_dir, result, summary_text)
        if path is None:
            return EXIT_STOPPED
        written.append(path)
    if not args.quiet:
        print(f"wrote        {', '.join(str(p) for p in written)}")
    if interrupted is not None:
        raise Interrupted(interrupted, result.stop_time_reached, f"the run; results up to then in {out_dir}")
    if not result.completed:
        print(
            f"stopped early at t = {result.stop_time_reached:g}: {result.message}; results up to then in {out_dir}",
            file=sys.stderr,
        )
        return EXIT_STOPPED
    return EXIT_OK


def _chain_end(scenario: Scenario, args: argparse.Namespace, out_dir: Path, result: Any, written: list,
               interrupted: Any) -> int:  # fmt: skip
    """Plots, summary and exit status of a chain's run (the pair's in :func:`_run`)."""
    from towfmu.output.chain_results import format_chain_summary, write_chain_plots

    if not args.no_plots:
        between = None if interrupted is not None else (lambda: interrupts.check("plotting", result.stop_time_reached))
        written += _write(lambda: write_chain_plots(result, out_dir, scenario, between=between), out_dir)
    summary_text = format_chain_summary(result, scenario, mode_period=_mode_period(scenario, args))
    return _finish(scenario, args, out_dir, result, written, interrupted, summary_text)


if __name__ == "__main__":
    sys.exit(main())

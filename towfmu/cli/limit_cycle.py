"""``python -m towfmu limit-cycle SCENARIO [--tc A:B:N] ...``: how the towing pair (or chain) loses stability.

Without ``--tc``: co-simulate the scenario (its own TC, T, l, xp and initial state) long enough to
classify its motion (decays, limit cycle, grows, diverges; :func:`towfmu.nonlinear.limit_cycle`)
and print the verdict with the linear and normal-form predictions.

With ``--tc A:B:N`` (N values from A to B, or a list ``a,b,c``): the Hopf diagram at the
scenario's T, l, xp and rudder limit (:func:`towfmu.nonlinear.hopf_diagram`): the motion from a
small and a large initial offset y1(0) (``--starts``, default 0.01 and 0.5 l) at each TC, written
to ``DIR/hopf.csv`` and ``DIR/hopf.png`` (``--out DIR``, default ``results/limit_cycle/<name>/``);
``--edges TC,...`` adds the basin edge (the largest y1(0) that returns, by bisection with the
monolithic reference, and the unstable cycle the motion lingers on there) at those TC
(``DIR/hopf_edges.csv``).

``--tension``, ``--length``, ``--xp1``, ``--xp2`` and ``--rudder-limit`` override the scenario's
(the name becomes e.g. ``unstable_l4_xp1-0_xp2-0.25``); the first four are a pair's (one line) and
refuse a chain. A chain (N ships) takes the rest, ``--tc`` too: its Hopf points from the chain's
closed form, the normal form on its monolithic equations, hopf.csv with every ship's and line's
amplitudes (``--starts``: the leader's offset; the default large start is half the first line).

Every value is in the scenario's units (for an SI scenario: ``--tension`` in N, ``--length``,
``--xp1``, ``--xp2``, ``--starts`` in m, ``--tc``, ``--edges``, ``--stop-time``, ``--step-size`` in
s), and so is everything printed and written; the runs themselves are made on the scenario's
nondimensional twin (:func:`towfmu.scenario.schema.nondimensional_twin`), the model's units.

Bad input is one line ``error: <field>: <reason>`` on stderr and exit status 2; a failure to run
(FMUs not built, ...) exit status 1.

Examples::

    python -m towfmu limit-cycle scenarios/unstable.json
    python -m towfmu limit-cycle scenarios/unstable.json --tc 1.0:1.2:9 --workers 2
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from towfmu.cli.common import claim_output
from towfmu.cli.study_options import StudyArgumentParser, run_cli
from towfmu.errors import Interrupted, ScenarioError
from towfmu.nonlinear import (
    HopfDiagram,
    hopf_diagram,
    limit_cycle,
    plot_hopf,
    write_edges_csv,
    write_hopf_csv,
)
from towfmu.nonlinear.cycle import DEFAULT_STEP
from towfmu.nonlinear.motion import DEFAULT_TOLERANCE
from towfmu.outdir import write_text
from towfmu.presentation.nonlinear import limit_cycle_json
from towfmu.scenario import Controller, Scenario, load_scenario
from towfmu.scenario.schema import nondimensional_twin

__all__ = ["main", "parse_tc"]

PROG = "towfmu limit-cycle"
#: Largest number of TC values of one diagram.
MAX_TC_VALUES = 200
#: Default cap of a run [time units].
DEFAULT_MAX_TIME = 2000.0


def parse_tc(text: str, field: str = "--tc") -> list[float]:
    """``A:B:N`` (N values from A to B inclusive) or ``a,b,c``; every value > 0."""
    t = text.strip()
    if ":" in t:
        parts = t.split(":")
        if len(parts) != 3:
            raise ScenarioError(field, f"expected A:B:N (N values from A to B) or a,b,c, got {text!r}")
        a, b = (_positive(p, field) for p in parts[:2])
        try:
            n = int(parts[2])
        except ValueError:
            raise ScenarioError(field, f"N must be a whole number, got {parts[2]!r}") from None
        if n < 1 or n > MAX_TC_VALUES:
            raise ScenarioError(field, f"N must be from 1 to {MAX_TC_VALUES}, got {n}")
        if n == 1:
            if a != b:
                raise ScenarioError(field, f"one value (N = 1) needs A = B, got {a:g}:{b:g}")
            return [a]
        if not b > a:
            raise ScenarioError(field, f"B must be > A, got {a:g}:{b:g}")
        return [float(x) for x in np.linspace(a, b, n)]
    vals = [_positive(p, field) for p in t.split(",") if p.strip()]
    if not vals:
        raise ScenarioError(field, "empty")
    if len(vals) > MAX_TC_VALUES:
        raise ScenarioError(field, f"at most {MAX_TC_VALUES} values, got {len(vals)}")
    if any(b <= a for a, b in zip(vals, vals[1:], strict=False)):
        raise ScenarioError(field, f"values must be strictly increasing, got {text!r}")
    return vals


def _positive(text: str, field: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise ScenarioError(field, f"not a number: {text!r}") from None
    if not math.isfinite(x) or x <= 0.0:
        raise ScenarioError(field, f"must be a finite number > 0, got {text.strip()!r}")
    return x


def _count(text: str, field: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise ScenarioError(field, f"expected a whole number, got {text!r}") from None
    if n < 1:
        raise ScenarioError(field, f"must be >= 1, got {n}")
    return n


def _list(text: str, field: str) -> list[float]:
    vals = [_positive(p, field) for p in text.split(",") if p.strip()]
    if not vals:
        raise ScenarioError(field, "empty")
    return vals


def build_parser() -> argparse.ArgumentParser:
    p = StudyArgumentParser(
        prog=PROG,
        description="Nonlinear analysis of the loss of stability: limit cycle, divergence, Hopf diagram in TC.",
        examples=[
            "towfmu limit-cycle scenarios/unstable.json",
            "towfmu limit-cycle scenarios/unstable.json --tc 1.0:1.2:9 --edges 1.07,1.08",
            "towfmu limit-cycle scenarios/unstable.json --engine reference --stop-time 2000",
        ],
    )
    p.add_argument("scenario", metavar="SCENARIO", help="scenario JSON file")
    for opt, what in (("tension", "T"), ("length", "l"), ("xp1", "xp1"), ("xp2", "xp2"), ("rudder-limit", "rad")):
        p.add_argument(f"--{opt}", metavar=what.upper() if opt != "rudder-limit" else "R", default=None,
                       help=f"override the scenario's {opt.replace('-', ' ')}")  # fmt: skip
    p.add_argument("--tc", metavar="A:B:N", default=None,
                   help="Hopf diagram: N values of TC from A to B (or a,b,c) at the scenario's T, l, xp")  # fmt: skip
    p.add_argument("--stop-time", metavar="T", default=None,
                   help=f"longest run, in the scenario's time unit (s for SI; default {DEFAULT_MAX_TIME:g} L/U); a run is extended up to T while "
                   "its envelope still changes")  # fmt: skip
    p.add_argument("--step-size", metavar="H", default=None,
                   help=f"communication step, in the scenario's time unit (s for SI; default {DEFAULT_STEP:g} L/U)")  # fmt: skip
    p.add_argument("--starts", metavar="A,B", default=None,
                   help="--tc: initial offsets y1(0) [ship lengths, m for SI] (default 0.01 L and 0.5 l, a chain's first line)")  # fmt: skip
    p.add_argument("--edges", metavar="TC,...", default=None,
                   help="--tc: also find the basin edge (largest y1(0) that returns) at these TC "
                   "(bisection with the monolithic reference, ~10-45 s each)")  # fmt: skip
    p.add_argument("--engine", choices=("cosim", "reference"), default="cosim",
                   help="cosim: the FMUs, second-order master (default); "
                   "reference: the monolithic solve_ivp")  # fmt: skip
    p.add_argument("--tolerance", metavar="TOL", default=None,
                   help="relative envelope change per period counted as flat "
                   f"(default {DEFAULT_TOLERANCE:g})")  # fmt: skip
    p.add_argument("--signal", default=None,
                   help="the signal whose envelope is fitted (default the last ship's offset: y2 for a pair, yN for a chain)")  # fmt: skip
    p.add_argument("--workers", metavar="N", default=None,
                   help="--tc: local worker processes (default: the number of CPUs; 1: in this process)")  # fmt: skip
    p.add_argument("--out", metavar="DIR", type=Path, default=None,
                   help="output directory (default results/limit_cycle/<name>/ for --tc; without --tc: "
                   "write motion.json only if given)")  # fmt: skip
    p.add_argument("--fmu-dir", metavar="DIR", default=None, help="directory of the built FMUs")
    p.add_argument("--no-plot", action="store_true", help="do not write the PNG")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    return p


def _overrides(scenario: Scenario, args: argparse.Namespace) -> Scenario:
    """The scenario with --tension, --length, --xp1, --xp2, --rudder-limit applied (re-validated);
    the values in the scenario's units."""
    units = scenario.user_units
    changes: dict = {}
    tags = []
    for opt, key, tag, kind in (("tension", "tension", "T", "force"), ("length", "length", "l", "length"),
                                ("xp1", "attachment_leading", "xp1-", "length"),
                                ("xp2", "attachment_trailing", "xp2-", "length")):  # fmt: skip
        text = getattr(args, opt)
        if text is not None:
            value = _number(text, f"--{opt}")
            changes[key] = units.from_user(value, kind)
            tags.append(f"{tag}{value:g}")
    if args.rudder_limit is not None:
        c = scenario.controller
        lim = _positive(args.rudder_limit, "--rudder-limit")
        changes["controller"] = Controller(time_constant=c.time_constant, gains=c.gains, rudder_limit=lim)
        tags.append(f"rudder{lim:g}")
    if not changes:
        return scenario
    return scenario.with_changes(name="_".join([scenario.name, *tags]), **changes)


def _number(text: str, field: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise ScenarioError(field, f"not a number: {text!r}") from None
    if not math.isfinite(x):
        raise ScenarioError(field, f"must be finite, got {text!r}")
    return x


def _run(args: argparse.Namespace) -> tuple[str, list[Path]]:
    loaded = load_scenario(args.scenario)
    if any(getattr(args, o) is not None for o in ("tension", "length", "xp1", "xp2")):
        loaded.require_pair("towfmu limit-cycle --tension/--length/--xp1/--xp2")  # a pair's one line
    given = _overrides(loaded, args)
    units = given.user_units
    ft, fl = units.factor("time"), units.factor("length")
    scenario = nondimensional_twin(given)  # the runs in the model's units; the boundary converts
    signal = args.signal if args.signal is not None else f"y{scenario.n_ships}"  # the last ship's offset
    if signal not in scenario.state_names:
        raise ScenarioError("--signal", f"unknown signal {signal!r}; one of {', '.join(scenario.state_names)}")
    options: dict = {"engine": args.engine, "signal": signal}
    if args.fmu_dir is not None:
        options["fmu_dir"] = args.fmu_dir
    max_time = _positive(args.stop_time, "--stop-time") / ft if args.stop_time is not None else DEFAULT_MAX_TIME
    step = _positive(args.step_size, "--step-size") / ft if args.step_size is not None else DEFAULT_STEP
    if step >= max_time:
        raise ScenarioError("--step-size", f"must be smaller than the stop time {max_time * ft:g}, got {step * ft:g}")
    if max_time / step > 1e7:
        raise ScenarioError("--step-size", f"{max_time / step:.3g} steps to t = {max_time * ft:g}: too many")
    options.update(max_time=max_time, step_size=step)
    if args.tolerance is not None:
        tol = _positive(args.tolerance, "--tolerance")
        if tol >= 1.0:
            raise ScenarioError("--tolerance", f"must be < 1 (a relative change per period), got {tol:g}")
        options["tolerance"] = tol
    workers = _count(args.workers, "--workers") if args.workers is not None else None
    if args.tc is None:
        for opt in ("starts", "edges"):
            if getattr(args, opt) is not None:
                raise ScenarioError(f"--{opt}", "only with --tc")
        folder = claim_output(args.out) if args.out is not None else None  # one writer per folder, before the work
        r = limit_cycle(scenario, **options)
        files = []
        if folder is not None:
            out = folder / "motion.json"
            write_text(out, json.dumps(limit_cycle_json(r, units), indent=2) + "\n")
            files.append(out)
        return r.describe(units), files
    tcs = [x / ft for x in parse_tc(args.tc)]
    starts = [x / fl for x in _list(args.starts, "--starts")] if args.starts is not None else None
    if starts is not None:
        for a in starts:
            if a >= scenario.towlines[0].length:
                raise ScenarioError("--starts", f"y1(0) = {a * fl:g} puts the towline past 90 degrees "
                                    f"(l = {scenario.towlines[0].length * fl:g})")  # fmt: skip
    edges = [x / ft for x in _list(args.edges, "--edges")] if args.edges is not None else None
    from towfmu.studies.executors import make_executor

    out_dir = claim_output(args.out if args.out is not None else Path("results") / "limit_cycle" / scenario.name)
    with make_executor(workers=workers, progress=not args.quiet) as ex:
        try:
            d = hopf_diagram(scenario, tcs, initial_amplitudes=starts, executor=ex, edges=edges,
                             edge_options={"signal": signal}, **options)  # fmt: skip
        except Interrupted as exc:  # the runs done as a partial table, then the interrupt
            if isinstance(exc.partial, HopfDiagram):
                write_hopf_csv(exc.partial, out_dir / "hopf.csv", units)
                if exc.partial.edges:
                    write_edges_csv(exc.partial, out_dir / "hopf_edges.csv", units)
                total = len(tcs) * (len(starts) if starts is not None else 2)
                exc.summary = f"{len(exc.partial.rows)} of {total} runs kept in {out_dir / 'hopf.csv'}"
            raise
    files = [write_hopf_csv(d, out_dir / "hopf.csv", units)]
    if d.edges:
        files.append(write_edges_csv(d, out_dir / "hopf_edges.csv", units))
    if not args.no_plot:
        files.append(plot_hopf(d, out_dir / "hopf.png", units))
    return d.summary(units), files


def main(argv: Optional[Sequence[str]] = None) -> int:
    """The command line; returns the exit status."""
    return run_cli(build_parser(), argv, _run)


if __name__ == "__main__":
    sys.exit(main())

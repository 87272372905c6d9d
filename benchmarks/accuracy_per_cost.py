"""Accuracy per cost: the wall time each engine and coupling needs to reach 1e-3 max error on unstable.json.

The error is the max over y1, y2, psi1, psi2 of max |co - ref| / max |ref| over 200 time units,
against the monolithic solve_ivp reference (towfmu.engines.reference, DOP853, rtol 1e-11), at
every recorded sample (every 0.1). Each variant starts at step 0.1 and halves the step until the
error is below 1e-3; when the next halving would take longer than --budget seconds (default 60),
it stops and extrapolates: the observed order p from the last two steps gives the step needed,
h (1e-3 / err)^(1/p), and the time scales as 1/h (marked "extrapolated").

Variants: towfmu's master (compiled loop where a C compiler exists) with Gauss-Seidel, Jacobi
(initial propagation, as libcosim), second-order and predictor-corrector; libcosim (libcosimpy, fixed step, Jacobi);
ecos (ecospy, fixed step, Jacobi). libcosimpy 0.0.6 also exposes libcosim's ECCO algorithm
(CosimAlgorithm.create_ecco_algorithm), but ECCO controls its step from the energy residual over
declared power bonds (effort/flow port pairs, e.g. force in, velocity out); the towing pair's
connections are positions and angles in, towline force out, with no power bond to declare, so
ECCO would have no error estimate here and is not included.

Once each variant's step is found, the runs at that step are timed again in interleaved rounds
(--repeats, the median reported). The engines load their FMUs per run: their figure is their
run time (from the first to the last step), like the master's.

    python benchmarks/accuracy_per_cost.py [--repeats 3] [--budget 60] [--json results/accuracy_per_cost.json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import tempfile
from pathlib import Path
from typing import Callable, Dict, List, Optional

import numpy as np

from towfmu.engines.common import engine_unavailable_reason, run_engine
from towfmu.engines.reference import solve_reference
from towfmu.fmu.build import build_all
from towfmu.master import Execution, hotloop
from towfmu.master.algorithms import GaussSeidel, Jacobi, PredictorCorrector, SecondOrder
from towfmu.scenario import load_scenario
from towfmu.ssp import scenario_ssp_bytes
from towfmu.system import towing_pair

ROOT = Path(__file__).resolve().parents[1]
STOP = 200.0
TARGET = 1e-3
H0 = 0.1
SIGNALS = ("y1", "y2", "psi1", "psi2")


def rel_error(result, reference) -> float:
    return max(float(np.max(np.abs(result[s] - reference[s])) / np.max(np.abs(reference[s]))) for s in SIGNALS)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--budget", type=float, default=60.0, help="longest single run before extrapolating [s]")
    parser.add_argument("--variants", nargs="*", default=None)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    build_all()
    scenario = load_scenario(ROOT / "scenarios" / "unstable.json")
    tmp = Path(tempfile.mkdtemp(prefix="towfmu_apc_"))
    ssp = tmp / "unstable.ssp"
    ssp.write_bytes(scenario_ssp_bytes(scenario))
    ex = Execution(towing_pair(scenario))
    references: Dict[float, object] = {}

    def master(algorithm_factory) -> Callable[[float], tuple]:
        def run(h: float):
            ex.initialize()
            r = ex.run(STOP, h, algorithm_factory(), output_every=int(round(0.1 / h)))
            return r, r.wall_time

        return run

    def engine(name: str) -> Callable[[float], tuple]:
        def run(h: float):
            r = run_engine(name, ssp, STOP, h, int(round(0.1 / h)))
            return r, r.wall_time

        return run

    variants: Dict[str, Optional[Callable[[float], tuple]]] = {
        "towfmu gauss-seidel": master(GaussSeidel),
        "towfmu jacobi": master(lambda: Jacobi(initial_propagation=True)),
        "towfmu second-order": master(SecondOrder),
        "towfmu predictor-corrector": master(PredictorCorrector),
        "libcosim (jacobi)": None if engine_unavailable_reason("libcosim") else engine("libcosim"),
        "ecos (jacobi)": None if engine_unavailable_reason("ecos") else engine("ecos"),
    }
    if args.variants:
        variants = {k: v for k, v in variants.items() if any(s in k for s in args.variants)}
    loop = "compiled loop" if hotloop.library() is not None else f"Python loop ({hotloop.unavailable_reason()})"
    print(
        f"{scenario.name}: {STOP:g} time units, error target {TARGET:g} (max over {', '.join(SIGNALS)} of "
        f"|co - ref| / max |ref|); towfmu master: {loop}; {os.cpu_count()} CPUs shared with other jobs "
        f"(load average {os.getloadavg()[0]:.1f})"
    )

    def error_of(result) -> float:
        if not result.completed:
            return math.inf
        key = float(result.time[-1]), len(result.time)
        if key not in references:
            references[key] = solve_reference(scenario, t_eval=result.time)
        return rel_error(result, references[key])

    found: Dict[str, dict] = {}
    try:
        for name, run in variants.items():
            if run is None:
                found[name] = {"error": engine_unavailable_reason(name.split()[0])}
                print(f"  {name:<22} unavailable: {found[name]['error']}")
                continue
            h, history = H0, []
            while True:
                result, wall = run(h)
                err = error_of(result)
                history.append({"step": h, "wall_time": wall, "max_error": err})
                if err < TARGET:
                    found[name] = {"step": h, "extrapolated": False, "history": history}
                    break
                if 2.2 * wall > args.budget and math.isfinite(err) and len(history) >= 2:
                    prev = history[-2]
                    p = math.log(prev["max_error"] / err) / math.log(prev["step"] / h) if math.isfinite(
                        prev["max_error"]) else 1.0  # fmt: skip
                    p = max(p, 0.5)
                    h_needed = h * (TARGET / err) ** (1.0 / p)
                    found[name] = {"step": h_needed, "extrapolated": True, "order": p, "history": history,
                                   "time": wall * h / h_needed}  # fmt: skip
                    break
                h /= 2
            steps = "  ".join(f"h={e['step']:g}: {e['max_error']:.2e} ({e['wall_time']:.2f} s)" for e in history)
            print(f"  {name:<22} {steps}")
        # time the runs at the steps found, in interleaved rounds
        timed: Dict[str, List[float]] = {}
        for _ in range(args.repeats):
            for name, f in found.items():
                if "error" in f or f["extrapolated"]:
                    continue
                _result, wall = variants[name](f["step"])
                timed.setdefault(name, []).append(wall)
    finally:
        ex.close()
    print(f"\nwall time to reach max error < {TARGET:g} (median of {args.repeats} interleaved runs at that step):")
    table = {}
    for name, f in found.items():
        if "error" in f:
            table[name] = f
            continue
        if f["extrapolated"]:
            t = f["time"]
            note = (f"extrapolated: step {f['step']:.2e} needed (order {f['order']:.2f} from the last two), "
                    f"~{STOP / f['step']:.3g} steps")  # fmt: skip
        else:
            t = statistics.median(timed[name])
            note = (
                f"step {f['step']:g} ({int(round(STOP / f['step']))} steps), error {f['history'][-1]['max_error']:.2e}"
            )
        table[name] = {**f, "time": t}
        print(f"  {name:<22} {t:9.2f} s   {note}")
    so = table.get("towfmu second-order", {})
    if "time" in so:
        print(f"  (issue 14 target: second-order < 1e-3 in <= 0.3 s: {'ok' if so['time'] <= 0.3 else 'MISSED'})")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"benchmark": "accuracy_per_cost", "scenario": scenario.name,
                                         "target": TARGET, "cpus": os.cpu_count(), "loop": loop,
                                         "variants": table}, indent=1, default=float))  # fmt: skip


if __name__ == "__main__":
    main()

"""Speed of a chain's co-simulation and of its linearisation by the co-simulation extractor.

1. The master's run time for an 8-ship chain (16 FMUs: 8 hulls, 7 towlines, the controller)
   against the pair's (4 FMUs) for the same steps, measured side by side: one Execution of each
   stays loaded, the runs alternate (pair, chain, pair, ...) and the medians are compared; the
   target is chain / pair <= 4.8 (linear in N: 16 FMUs against 4, the middle hulls' two lines).
   The process's CPU time is given too: on a shared machine it varies less than the wall time.
2. The co-simulation extractor (towfmu.linear.extract.Linearizer, step map with Richardson
   extrapolation) for a 10-ship chain: the 40 x 40 Jacobian, loading the 20 FMUs included, against
   the target < 10 s, and its largest difference from the closed form (towfmu.linear.chain).

    python benchmarks/chain_speed.py [--steps K] [--repeats R] [--master NAME] [--json PATH]

Prints the figures; ``--json`` writes them for benchmarks/benchmarks_data.py.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from towfmu.linear.chain_stability import chain_analytic_jacobian  # noqa: E402
from towfmu.linear.extract import Linearizer  # noqa: E402
from towfmu.master import Execution  # noqa: E402
from towfmu.master.algorithms import make_algorithm  # noqa: E402
from towfmu.scenario import load_scenario, parse_scenario  # noqa: E402
from towfmu.system import towing_chain  # noqa: E402

RATIO_TARGET = 4.8
EXTRACT_TARGET_S = 10.0


def chain(n: int):
    """SLICE leading n - 1 Kaimalino hulls, the tension of each line the sum of the hulls astern."""
    lines = [{"tension": 0.005 * (n - j), "length": 1.5, "attachment_leading": 0.3} for j in range(1, n)]
    return parse_scenario({"name": f"chain{n}", "ships": ["SLICE"] + ["Kaimalino"] * (n - 1), "towlines": lines,
                           "controller": {"time_constant": 1.0}, "initial": {"y1": 0.01}})  # fmt: skip


def run_times(steps: int, repeats: int, master: str) -> dict:
    pair, eight = load_scenario("unstable"), chain(8)
    h = 0.01
    times: dict[str, list[float]] = {"pair": [], "chain8": []}
    cpu: dict[str, list[float]] = {"pair": [], "chain8": []}
    with Execution(towing_chain(pair)) as ex2, Execution(towing_chain(eight)) as ex8:
        for _ in range(repeats):
            for key, ex in (("pair", ex2), ("chain8", ex8)):
                ex.initialize()
                t0, c0 = time.perf_counter(), time.process_time()
                result = ex.run(steps * h, h, make_algorithm(master), 100)
                times[key].append(time.perf_counter() - t0)
                cpu[key].append(time.process_time() - c0)
                assert result.completed, result.message
                loop = result.extras.get("loop")
    med = {k: statistics.median(v) for k, v in times.items()}
    med_cpu = {k: statistics.median(v) for k, v in cpu.items()}
    return {"steps": steps, "repeats": repeats, "master": master, "loop": loop, "median_s": med,
            "all_s": times, "ratio": med["chain8"] / med["pair"], "median_cpu_s": med_cpu,
            "cpu_ratio": med_cpu["chain8"] / med_cpu["pair"]}  # fmt: skip


def extract_time(n: int) -> dict:
    sc = chain(n)
    t0 = time.perf_counter()
    with Linearizer(towing_chain(sc)) as lin:
        t1 = time.perf_counter()
        model = lin.linearize()
    t2 = time.perf_counter()
    A = chain_analytic_jacobian(sc)
    return {"ships": n, "shape": list(model.jacobian.shape), "load_s": t1 - t0, "linearize_s": t2 - t1,
            "total_s": t2 - t0, "relative_difference": float(np.max(np.abs(model.jacobian - A)) / np.max(np.abs(A)))}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--master", default="second-order")
    ap.add_argument("--ships", type=int, default=10, help="ships of the extractor's chain")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    print(f"machine: {os.cpu_count()} CPUs; {args.master}, {args.steps} steps of 0.01, {args.repeats} repeats")
    run = run_times(args.steps, args.repeats, args.master)
    med = run["median_s"]
    print(f"pair (4 FMUs):      median {med['pair']:.3f} s ({med['pair'] / args.steps * 1e6:.0f} us/step)")
    print(f"8-chain (16 FMUs):  median {med['chain8']:.3f} s ({med['chain8'] / args.steps * 1e6:.0f} us/step)")
    verdict = "met" if run["ratio"] <= RATIO_TARGET else "missed"
    print(f"8-chain / pair:     {run['ratio']:.2f} (target <= {RATIO_TARGET:g}: {verdict}; loop {run['loop']}); "
          f"CPU time {run['cpu_ratio']:.2f}")  # fmt: skip
    ext = extract_time(args.ships)
    ok = "met" if ext["total_s"] < EXTRACT_TARGET_S else "missed"
    print(f"extractor, {args.ships} ships ({ext['shape'][0]} x {ext['shape'][1]}): {ext['total_s']:.2f} s "
          f"(load {ext['load_s']:.2f} s, linearise {ext['linearize_s']:.2f} s; target < {EXTRACT_TARGET_S:g} s: {ok}); "
          f"vs closed form {ext['relative_difference']:.1e} (relative)")  # fmt: skip
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        data = {"run": run, "extract": ext, "load_average": os.getloadavg()[0]}
        args.json.write_text(json.dumps(data, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

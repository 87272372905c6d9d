"""The probability of instability under Clarke's scatter (towfmu run beside the verdict): 10,000
samples of the Clarke ships' derivatives through the batched closed form, in this process; target
well under a second. Prints the median of --repeat runs, the probability and its samples.

    python benchmarks/clarke_probability_speed.py [--scenario scenarios/mariner_tow.json] [--repeat 5]
"""

from __future__ import annotations

import argparse
import statistics
import time

from towfmu.scenario import load_scenario
from towfmu.studies.clarke_trust import CLARKE_SAMPLES, clarke_probability

TARGET_S = 1.0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="scenarios/mariner_tow.json")
    p.add_argument("--samples", type=int, default=CLARKE_SAMPLES)
    p.add_argument("--repeat", type=int, default=5)
    a = p.parse_args()
    sc = load_scenario(a.scenario)
    clarke_probability(sc, a.samples)  # warm (imports, caches)
    times = []
    for _ in range(a.repeat):
        t0 = time.perf_counter()
        cp = clarke_probability(sc, a.samples)
        times.append(time.perf_counter() - t0)
    if cp is None:
        raise SystemExit(f"{a.scenario}: no ship from Clarke (give a ship by its particulars)")
    t = statistics.median(times)
    print(f"{a.scenario}: {a.samples} samples in {t:.3f} s (median of {a.repeat}; target < {TARGET_S:g} s): "
          f"P(unstable) = {cp.probability:.4g}, {cp.unstable} of {cp.valid} valid, seed {cp.seed}")  # fmt: skip


if __name__ == "__main__":
    main()

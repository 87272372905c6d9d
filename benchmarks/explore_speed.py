"""Speed of the explorer's server side (towfmu explore): a control change and a stability map.

For each scenario (unstable.json, nondimensional; tug_barge.json, SI) it times, median of R repeats:

* a control change to the updated verdict and eigenvalues: ``Explorer.set_values`` (the scenario
  re-read with the new value) + ``Explorer.verdict`` (the closed form's 8x8 and its eigenvalues) +
  ``Explorer.path`` (the least-damped mode's path along the control, 80 points), what the page redraws
  at once (target < 50 ms);
* a 40 x 40 stability map of TC against the towline length with the classical criteria (the page
  redraws it next; target < 300 ms);
* the margins (``compute_margins`` without the normal form, redrawn once the controls rest; no target).

    python benchmarks/explore_speed.py [--repeats R] [--json results/explore_speed.json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from towfmu.api import load_scenario  # noqa: E402
from towfmu.explore.state import Explorer  # noqa: E402

TARGET_CHANGE_MS, TARGET_MAP_MS = 50.0, 300.0


def _median_ms(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t) * 1e3)
    return statistics.median(times)


def measure(name: str, repeats: int) -> dict:
    """The medians [ms] of one scenario."""
    ex = Explorer(load_scenario(name))
    tc0 = ex.values["tc"]
    k = [0]

    def change() -> None:
        k[0] += 1
        ex.set_values({"tc": tc0 * (1.0 + 0.01 * (k[0] % 7))})
        ex.verdict()
        ex.path("tc")

    return {
        "change_ms": _median_ms(change, repeats),
        "map_ms": _median_ms(lambda: ex.stability_map("tc", "length", 40), repeats),
        "margins_ms": _median_ms(ex.margins, max(3, repeats // 4)),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=21)
    parser.add_argument("--json", type=Path, default=None, help="write the figures to this JSON file")
    args = parser.parse_args()
    out = {"scenarios": {}, "targets": {"change_ms": TARGET_CHANGE_MS, "map_ms": TARGET_MAP_MS}}
    ok = True
    for name in ("unstable", "tug_barge"):
        r = measure(name, args.repeats)
        out["scenarios"][name] = r
        ok &= r["change_ms"] < TARGET_CHANGE_MS and r["map_ms"] < TARGET_MAP_MS
        print(f"{name:10s} control change -> verdict + eigenvalues + path: median {r['change_ms']:6.2f} ms "
              f"(target < {TARGET_CHANGE_MS:g}); 40 x 40 map: {r['map_ms']:6.1f} ms (target < {TARGET_MAP_MS:g}); "
              f"margins: {r['margins_ms']:6.1f} ms")  # fmt: skip
    out["load_average"] = os.getloadavg()[0]
    print("targets met" if ok else "targets MISSED")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

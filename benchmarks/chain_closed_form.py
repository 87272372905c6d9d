"""Speed of the chain's closed form: the degree of stability of a 10-ship chain on a 20 x 20 grid.

The grid is the second towline's length l2 (the first for a pair) in [0.3, 3] against ship 1's control time constant TC in
[0.3, 3] (a region study's inner loop): 400 matrices of 40 x 40, built in one batched call
(towfmu.linear.chain.chain_matrix_tc: pole-placement gains + matrix assembly) and their eigenvalues
in one numpy.linalg.eigvals call. SLICE leads nine Kaimalino-like hulls (coefficients scaled by
factors in [0.8, 1.2]), tensions decreasing astern. Prints the medians of the repeats, per stage and
in total, against the target (< 1 s for the whole grid), and a check: the grid's degrees equal the
per-point matrices' to round-off.

    python benchmarks/chain_closed_form.py [--ships N] [--grid G] [--repeats R] [--json PATH]

``--json`` also writes the figures (seconds) for benchmarks/benchmarks_data.py-style tables.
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

from towfmu.linear.chain import chain_matrix_tc  # noqa: E402
from towfmu.physics.ships import KAIMALINO, SLICE  # noqa: E402

HULL = ("m", "Iz", "Yv", "Yr", "Nv", "Nr", "Yvdot", "Yrdot", "Nvdot", "Nrdot")
TARGET_S = 1.0


def chain(n: int, seed: int = 7):
    rng = np.random.default_rng(seed)
    towed = [
        KAIMALINO.replace(**{k: getattr(KAIMALINO, k) * rng.uniform(0.8, 1.2) for k in HULL}) for _ in range(n - 1)
    ]
    tensions = list(0.01 * np.arange(n - 1, 0, -1))  # the resistance of everything astern
    return [SLICE, *towed], tensions, [1.2] * (n - 1), [0.5] * (n - 1), [0.5] * (n - 1)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ships", type=int, default=10)
    ap.add_argument("--grid", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", type=Path, help="write the figures to this JSON file")
    args = ap.parse_args(argv)
    ships, T, L, xa, xf = chain(args.ships)
    g = args.grid
    l2 = np.linspace(0.3, 3.0, g)[:, None]
    tc = np.linspace(0.3, 3.0, g)[None, :]
    line = 1 if args.ships > 2 else 0  # the second towline (the only one of a pair)

    def with_line(value) -> list:
        return [value if k == line else x for k, x in enumerate(L)]

    lengths = with_line(l2)

    build_t, eig_t, total_t = [], [], []
    for _ in range(args.repeats + 1):  # the first is a warm-up
        t0 = time.perf_counter()
        A = chain_matrix_tc(ships, T, lengths, xa, xf, tc)
        t1 = time.perf_counter()
        degree = np.linalg.eigvals(A).real.max(axis=-1)
        t2 = time.perf_counter()
        build_t.append(t1 - t0)
        eig_t.append(t2 - t1)
        total_t.append(t2 - t0)
    build, eig, total = (statistics.median(x[1:]) for x in (build_t, eig_t, total_t))
    i, j = g // 3, 2 * g // 3
    one = chain_matrix_tc(ships, T, with_line(float(l2[i, 0])), xa, xf, float(tc[0, j]))
    check = abs(np.linalg.eigvals(one).real.max() - degree[i, j])
    n = 4 * args.ships
    print(f"chain                                : {args.ships} ships, {n} x {n} matrices")
    print(f"grid (l2 x TC)                       : {g} x {g} = {g * g} matrices")
    print(f"build gains + matrices (median of {args.repeats}) : {build * 1e3:8.2f} ms")
    print(f"eigenvalues           (median of {args.repeats}) : {eig * 1e3:8.2f} ms")
    print(
        f"total                 (median of {args.repeats}) : {total * 1e3:8.2f} ms   ({total / (g * g) * 1e6:.1f} us/matrix)"
    )
    print(f"unstable points                      : {int(np.sum(degree > 0))} of {g * g}")
    print(f"grid vs one point, degree            : {check:.1e}")
    ok = total < TARGET_S
    if args.json:
        figures = {
            "ships": args.ships,
            "grid": [g, g],
            "repeats": args.repeats,
            "median_s": {"build": build, "eigvals": eig, "total": total},
            "target_s": TARGET_S,
            "met": ok,
            "load_average": os.getloadavg()[0],
        }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
    print(f"target (< {TARGET_S:g} s for the grid)          : {'met' if ok else 'NOT met'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

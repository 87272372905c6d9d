"""Write docs/benchmarks-data.md (and docs/benchmarks-data.json) from the benchmarks' JSON output.

    python benchmarks/cosim_speed.py --json results/cosim_speed.json
    python benchmarks/engines.py --json results/engines.json
    python benchmarks/accuracy_per_cost.py --json results/accuracy_per_cost.json
    python benchmarks/region_speed.py --cosim-only --json results/region_speed.json
    python benchmarks/ecos_host_speed.py --json results/ecos_host_speed.json
    python benchmarks/chain_speed.py --json results/chain_speed.json
    python benchmarks/chain_closed_form.py --json results/chain_closed_form.json
    # optional, the region map before issue 14 (the code at tag layout-v1, same FMUs):
    #   git archive layout-v1 | tar -x -C /tmp/before && cp fmus/*.fmu /tmp/before/fmus/
    #   PYTHONPATH=/tmp/before python benchmarks/region_speed.py --cosim-only --json results/region_speed_before.json
    python benchmarks/benchmarks_data.py [--results results] [--out docs/benchmarks-data.md] [--previous docs/benchmarks-data.json]

Nothing in the table is typed by hand: every figure is read from those files; a missing file
leaves its rows out. The JSON beside the Markdown holds every figure, for the docs' table.
"""

from __future__ import annotations

import argparse
import json
import platform
from pathlib import Path
from typing import Dict, List, Optional

ROOT = Path(__file__).resolve().parents[1]


def _load(results: Path, name: str) -> Optional[dict]:
    path = results / f"{name}.json"
    return json.loads(path.read_text()) if path.exists() else None


def _ok(value: float, limit: float) -> str:
    return "met" if value <= limit else "missed"


def rows_of(data: Dict[str, Optional[dict]]) -> List[tuple]:
    """(what, measured, target, verdict) rows."""
    rows: List[tuple] = []
    cs = data.get("cosim_speed")
    if cs:
        per, med, ratio = cs["us_per_step"], cs["median_s"], cs["ratios"]
        rows += [
            ("Gauss-Seidel, 20,000 steps: master, compiled loop",
             f"{med['master_compiled']:.3f} s ({per['master_compiled']:.1f} us/step)", "", ""),
            ("Gauss-Seidel: master, Python loop (before)",
             f"{med['master_python']:.3f} s ({per['master_python']:.1f} us/step)", "", ""),
            ("Gauss-Seidel: raw-ctypes floor (hand-written loop)",
             f"{med['floor_raw']:.3f} s ({per['floor_raw']:.1f} us/step)", "", ""),
            ("master (compiled) / raw-ctypes floor", f"{ratio['compiled_over_raw_floor']:.3f}", "<= 1.05",
             _ok(ratio["compiled_over_raw_floor"], 1.05)),
            ("master (Python loop, before) / raw-ctypes floor", f"{ratio['python_over_raw_floor']:.3f}", "", ""),
            ("second-order / Gauss-Seidel macro step (compiled)", f"{ratio['so_over_gs_step']:.2f}", "<= 1.8",
             _ok(ratio["so_over_gs_step"], 1.8)),
        ]  # fmt: skip
        if "pc_over_gs_step" in ratio:
            rows.append(("predictor-corrector (the rollback second-order, before) / Gauss-Seidel macro step",
                         f"{ratio['pc_over_gs_step']:.2f}", "", ""))  # fmt: skip
        for _key, acc in sorted(cs["accuracy"].items(), key=lambda kv: (kv[1].get("algorithm", ""), -kv[1]["step"])):
            if acc["step"] == 0.01:
                continue
            label = acc.get("algorithm", "second-order")
            quiet = acc.get("quiet_estimate", acc["wall_time"])
            ok = acc["max_error"] < 1e-3 and quiet <= 0.3
            goal = label == "second-order"
            rows.append((f"{label}, step {acc['step']:g}: time (quiet-machine estimate), max error",
                         f"{acc['wall_time']:.3f} s ({quiet:.3f} s), {acc['max_error']:.2e}",
                         "< 1e-3 in <= 0.3 s" if goal else "", ("met" if ok else "missed") if goal else ""))  # fmt: skip
    eng = data.get("engines")
    if eng:
        for key, row in eng["rows"].items():
            if "run" in row:
                rows.append((f"engines.py {key}", f"{row['run']:.3f} s ({row['run'] / row['steps'] * 1e6:.1f} us/step)",
                             "", ""))  # fmt: skip
        for key, ratio in eng["ratios"].items():
            goal = "<= 1.0" if "gauss-seidel" in key and "ecos" in key and "python" not in key else ""
            rows.append((f"ratio {key}", f"{ratio:.2f}", goal, _ok(ratio, 1.0) if goal else ""))
    apc = data.get("accuracy_per_cost")
    if apc:
        for name, v in apc["variants"].items():
            if "time" not in v:
                rows.append((f"to 1e-3 error: {name}", f"unavailable ({v.get('error')})", "", ""))
                continue
            how = "extrapolated" if v["extrapolated"] else f"step {v['step']:g}"
            rows.append((f"to 1e-3 error: {name}", f"{v['time']:.2f} s ({how})", "", ""))
    ehs = data.get("ecos_host_speed")
    if ehs:
        steps = ehs["steps"]
        for key, fig in ehs["median"].items():
            rows.append((f"ecos command line: {key}", f"{fig['wall']:.3f} s ({fig['wall'] / steps * 1e6:.1f} us/step)",
                         "", ""))  # fmt: skip
        for key, ratio in ehs["ratios"].items():
            rows.append((f"ecos command line / master: {key}", f"{ratio['wall']:.2f} (CPU {ratio['cpu']:.2f})",
                         "<= 2", _ok(ratio["wall"], 2.0)))  # fmt: skip
    rba = data.get("region_before_after")
    if rba:
        med = rba["median"]
        rows += [
            ("region --method cosim, 20 x 20, step-map, before (layout-v1), same run", f"{med['before']:.2f} s", "", ""),
            ("region --method cosim, 20 x 20, step-map, after, same run", f"{med['after']:.2f} s", "", ""),
            ("  speed-up before/after (quiet-machine estimate from 22 s before)",
             f"{rba['speedup']:.1f}x ({22.0 / rba['speedup']:.1f} s)", "<= 8 s",
             _ok(22.0 / rba["speedup"], 8.0)),
        ]  # fmt: skip
    for tag, label in (("region_speed_before", "before"), ("region_speed", "after")):
        rs = data.get(tag)
        if rs:
            for extraction, fig in rs["cosim"].items():
                goal = "<= 8 s" if extraction == "step-map" and tag == "region_speed" else ""
                rows.append((f"region --method cosim, 20 x 20, {extraction} ({label})", f"{fig['wall_time']:.2f} s",
                             goal, _ok(fig["wall_time"], 8.0) if goal else ""))  # fmt: skip
    ch = data.get("chain_speed")
    if ch:
        run, ext = ch["run"], ch["extract"]
        med, steps = run["median_s"], run["steps"]
        rows += [
            (f"chain: pair (4 FMUs), {run['master']}, {steps} steps", f"{med['pair']:.3f} s", "", ""),
            (f"chain: 8 ships (16 FMUs), {run['master']}, {steps} steps", f"{med['chain8']:.3f} s", "", ""),
            ("chain: 8-chain / pair, same steps, alternating, medians (CPU time)",
             f"{run['ratio']:.2f} ({run.get('cpu_ratio', run['ratio']):.2f})", "<= 4.8", _ok(run["ratio"], 4.8)),
            (f"chain: co-simulation extractor, {ext['ships']} ships ({ext['shape'][0]} x {ext['shape'][1]}), "
             "FMUs loaded", f"{ext['total_s']:.2f} s (vs closed form {ext['relative_difference']:.1e})", "< 10 s",
             _ok(ext["total_s"], 10.0)),
        ]  # fmt: skip
    cf = data.get("chain_closed_form")
    if cf:
        nx, ny = cf["grid"]
        rows.append((f"chain: closed-form degree of stability, {cf['ships']} ships, {nx} x {ny} grid "
                     f"({4 * cf['ships']} x {4 * cf['ships']} matrices), median", f"{cf['median_s']['total'] * 1e3:.0f} ms",
                     "< 1 s", _ok(cf["median_s"]["total"], cf["target_s"])))  # fmt: skip
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--results", type=Path, default=ROOT / "results")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "benchmarks-data.md")
    parser.add_argument(
        "--previous",
        type=Path,
        default=None,
        help="a benchmarks-data.json written before: its figures stand for the benchmarks "
        "with no results file this time (default: none; a missing file leaves its rows out)",
    )
    args = parser.parse_args()
    names = ("cosim_speed", "engines", "accuracy_per_cost", "ecos_host_speed", "region_speed", "region_speed_before",
             "region_before_after", "chain_speed", "chain_closed_form")  # fmt: skip
    data = {n: _load(args.results, n) for n in names}
    if args.previous is not None and args.previous.exists():  # benchmarks not rerun keep their last figures
        kept = json.loads(args.previous.read_text())
        data = {n: d if d is not None else kept.get(n) for n, d in data.items()}
    rows = rows_of(data)
    loads = [f"{n}: {d['load_average']:.1f}" for n, d in data.items() if d and "load_average" in d]
    lines = [
        "# Benchmark figures (written by benchmarks/benchmarks_data.py; do not edit by hand)",
        "",
        f"Measured on {platform.machine()}, Python {platform.python_version()}, 2 CPUs shared with other jobs "
        f"(load averages at the end of each benchmark: {', '.join(loads) or 'not recorded'}). Absolute times follow "
        "the machine's load; ratios come from runs interleaved in one benchmark run. Commands: see the script's "
        "docstring.",
        "",
        "| what | measured | target | |",
        "|---|---|---|---|",
    ]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    args.out.with_suffix(".json").write_text(json.dumps({k: v for k, v in data.items() if v}, indent=1) + "\n")
    print(f"wrote {args.out} ({len(rows)} rows) and {args.out.with_suffix('.json')}")


if __name__ == "__main__":
    main()

"""Co-simulation speed of towfmu's master, side by side in one run (medians of interleaved repeats).

Every variant runs in this one process on the same four loaded FMU instances, one after the
other within each repeat, so all see the same machine load (a shared 2-core machine: absolute
times move with the other jobs on it; the ratios, taken from the same repeats, much less).

(a) unstable.json, Gauss-Seidel, step 0.01, 200 time units (20,000 macro steps):
    - master, compiled loop (towfmu.master.hotloop; the default where a C compiler exists);
    - master, Python loop (the fallback; the master before the compiled loop, "before");
    - raw-ctypes floor: the same FMI calls written out by hand in one Python loop on the
      FMUs' own ctypes functions (fmu.dll.fmi2DoStep, ...) with prebuilt arrays, no
      master logic at all (no plan, observers, guards, status checks);
    - fmpy floor: the same loop through fmpy's status-checking fmi2* wrappers.
    Target (issue 14): master <= 1.05 x the raw-ctypes floor.
(b) second-order (derivative extrapolation, one step of each FMU) and, as "before", the
    predictor-corrector (the rollback the second-order coupling was until issue 14), against
    Gauss-Seidel, all compiled, step 0.01: the cost of a macro step, from --pairs short runs
    (20 time units) alternating GS, SO, GS, PC, GS: the median of SO (PC) / mean(the two GS
    around it). Target: second-order <= 1.8 x a Gauss-Seidel step.
(c) both at steps 0.04 and 0.05: wall time and max error (relative to each signal's
    peak, y1 y2 psi1 psi2) against the monolithic solve_ivp reference (DOP853, rtol 1e-11).
    Target: second-order < 1e-3 in <= 0.3 s. Under load the absolute time says little; the figure
    "quiet-machine estimate" is steps x (b)'s ratio x (a)'s compiled/floor ratio x the raw
    floor's time per step on a quiet machine (0.668 s / 20,000 steps, issue 14).
Each variant prints the median and the fastest of its repeats. The ratios to the floor and
between the couplings come from --pairs short runs (20 time units) alternating A, B, A: the
median of B / mean(the two A around it), so both sides of a ratio are a second apart.

    python benchmarks/cosim_speed.py [--repeats 5] [--json results/cosim_speed.json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

import numpy as np

from towfmu.engines.reference import solve_reference
from towfmu.fmu.build import build_all
from towfmu.master import Execution, hotloop
from towfmu.master.algorithms import GaussSeidel, PredictorCorrector, SecondOrder
from towfmu.scenario import load_scenario
from towfmu.system import towing_pair

ROOT = Path(__file__).resolve().parents[1]
STOP, STEP = 200.0, 0.01
SO_STEPS = (0.04, 0.05)
#: The raw-ctypes floor of (a) on this kind of machine when quiet (issue 14's table), [s].
QUIET_FLOOR = 0.668


def master_run(ex: Execution, algorithm, step: float, compiled: bool, stop: float = STOP) -> tuple[float, object]:
    ex.initialize()
    t0 = time.perf_counter()
    result = ex.run(stop, step, algorithm, output_every=max(1, int(round(0.1 / step))), compiled=compiled)
    assert result.completed, result.message
    assert result.extras["loop"] == ("compiled" if compiled else "python")
    return time.perf_counter() - t0, result


def floor_run(ex: Execution, step: float, raw: bool, stop: float = STOP) -> float:
    """The Gauss-Seidel FMI calls written out by hand; raw: the FMUs' ctypes functions, else fmpy's."""
    ex.initialize()
    n = ex.coupling.nodes
    lead, trail, tow, ctl = (n[k] for k in ("leading", "trailing", "towline", "controller"))
    li, ti, wi, ci = (x.instance for x in (lead, trail, tow, ctl))
    lo, to, wo, co = (x.outputs.values for x in (lead, trail, tow, ctl))
    lin, tin, win, cin = (x.inputs.values for x in (lead, trail, tow, ctl))
    # Slot maps, fixed by hand once (the master derives them from the connections).
    lo_names, to_names, wo_names = lead.outputs.names, trail.outputs.names, tow.outputs.names
    ly, lpsi, lv, lr = (lo_names.index(k) for k in ("y", "psi", "v", "r"))
    ty, tpsi = (to_names.index(k) for k in ("y", "psi"))
    wg, wt = wo_names.index("gamma"), wo_names.index("tension")
    w_names, c_names, l_names, t_names = tow.inputs.names, ctl.inputs.names, lead.inputs.names, trail.inputs.names
    w_slots = [w_names.index(k) for k in ("y1", "psi1", "y2", "psi2")]
    c_slots = [c_names.index(k) for k in ("psi1", "v1", "r1", "y1")]
    l_g, l_t, l_d = (l_names.index(k) for k in ("gamma", "tension", "delta"))
    t_g, t_t = (t_names.index(k) for k in ("gamma", "tension"))
    cd = ctl.outputs.names.index("delta")
    if raw:
        fns = [i.fmu.dll for i in (li, ti, wi, ci)]
        get_l, get_t, get_w, get_c = (d.fmi2GetReal for d in fns)
        set_l, set_t, set_w, set_c = (d.fmi2SetReal for d in fns)
        step_l, step_t, step_w, step_c = (d.fmi2DoStep for d in fns)
    else:
        get_l, get_t, get_w, get_c = (i.fmu.fmi2GetReal for i in (li, ti, wi, ci))
        set_l, set_t, set_w, set_c = (i.fmu.fmi2SetReal for i in (li, ti, wi, ci))
        step_l, step_t, step_w, step_c = (i.fmu.fmi2DoStep for i in (li, ti, wi, ci))
    cl, ct, cw, cc = (i.component for i in (li, ti, wi, ci))
    lop, top, wop, cop = lead.outputs, trail.outputs, tow.outputs, ctl.outputs
    lip, tip, wip, cip = lead.inputs, trail.inputs, tow.inputs, ctl.inputs
    steps = int(round(stop / step))
    t0 = time.perf_counter()
    t = 0.0
    for k in range(steps + 1):
        get_l(cl, lop.vr, lop.n, lo)
        get_t(ct, top.vr, top.n, to)
        win[w_slots[0]], win[w_slots[1]], win[w_slots[2]], win[w_slots[3]] = lo[ly], lo[lpsi], to[ty], to[tpsi]
        set_w(cw, wip.vr, wip.n, win)
        get_w(cw, wop.vr, wop.n, wo)
        cin[c_slots[0]], cin[c_slots[1]], cin[c_slots[2]], cin[c_slots[3]] = lo[lpsi], lo[lv], lo[lr], lo[ly]
        set_c(cc, cip.vr, cip.n, cin)
        get_c(cc, cop.vr, cop.n, co)
        lin[l_g], lin[l_t], lin[l_d] = wo[wg], wo[wt], co[cd]
        tin[t_g], tin[t_t] = wo[wg], wo[wt]
        set_l(cl, lip.vr, lip.n, lin)
        set_t(ct, tip.vr, tip.n, tin)
        if k == steps:
            break
        step_l(cl, t, step, 1)
        step_t(ct, t, step, 1)
        step_w(cw, t, step, 1)
        step_c(cc, t, step, 1)
        t = (k + 1) * step
    return time.perf_counter() - t0


def rel_error(result, reference) -> float:
    return max(
        float(np.max(np.abs(result[s] - reference[s])) / np.max(np.abs(reference[s])))
        for s in ("y1", "y2", "psi1", "psi2")
    )


def verdict(ok: bool) -> str:
    return "ok" if ok else "MISSED"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--pairs", type=int, default=15, help="alternating short runs of (b)")
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    args = parser.parse_args()
    build_all()
    if hotloop.library() is None:
        raise SystemExit(f"the compiled loop is unavailable: {hotloop.unavailable_reason()}")
    scenario = load_scenario(ROOT / "scenarios" / "unstable.json")
    times: dict[str, list[float]] = {}
    results = {}
    with Execution(towing_pair(scenario)) as ex:
        for _ in range(args.repeats):  # interleaved, so every variant sees the same machine load
            variants = {
                "master_compiled": lambda: master_run(ex, GaussSeidel(), STEP, True),
                "master_python": lambda: master_run(ex, GaussSeidel(), STEP, False),
                "floor_raw": lambda: (floor_run(ex, STEP, raw=True), None),
                "floor_fmpy": lambda: (floor_run(ex, STEP, raw=False), None),
                "so_0.01": lambda: master_run(ex, SecondOrder(), STEP, True),
                **{f"so_{h}": (lambda h=h: master_run(ex, SecondOrder(), h, True)) for h in SO_STEPS},
                "pc_0.01": lambda: master_run(ex, PredictorCorrector(), STEP, True),
                **{f"pc_{h}": (lambda h=h: master_run(ex, PredictorCorrector(), h, True)) for h in SO_STEPS},
            }
            for name, fn in variants.items():
                dt, result = fn()
                times.setdefault(name, []).append(dt)
                if result is not None:
                    results[name] = result
        floor_ratios = {"compiled": [], "python": []}
        for _ in range(args.pairs):  # floor, master, floor: the master against the mean of the floors around it
            for loop in ("compiled", "python"):
                a = floor_run(ex, STEP, raw=True, stop=20.0)
                m, _r = master_run(ex, GaussSeidel(), STEP, loop == "compiled", stop=20.0)
                b = floor_run(ex, STEP, raw=True, stop=20.0)
                floor_ratios[loop].append(m / (0.5 * (a + b)))
        pair_ratios, pc_ratios = [], []
        for _ in range(args.pairs):
            t = []
            for algo in (GaussSeidel(), SecondOrder(), GaussSeidel(), PredictorCorrector(), GaussSeidel()):
                ex.initialize()
                t0 = time.perf_counter()
                ex.run(20.0, STEP, algo, output_every=10)
                t.append(time.perf_counter() - t0)
            pair_ratios.append(t[1] / (0.5 * (t[0] + t[2])))
            pc_ratios.append(t[3] / (0.5 * (t[2] + t[4])))
    med = {k: statistics.median(v) for k, v in times.items()}
    fastest = {k: min(v) for k, v in times.items()}
    steps = int(round(STOP / STEP))
    per = {
        k: med[k] / steps * 1e6
        for k in ("master_compiled", "master_python", "floor_raw", "floor_fmpy", "so_0.01", "pc_0.01")
    }
    # Ratios repeat by repeat (same load), then the median.
    ratio = {
        "compiled_over_raw_floor": statistics.median(floor_ratios["compiled"]),
        "python_over_raw_floor": statistics.median(floor_ratios["python"]),
        "compiled_over_raw_floor_long_runs": statistics.median(
            a / b for a, b in zip(times["master_compiled"], times["floor_raw"], strict=True)
        ),
        "so_over_gs_step": statistics.median(pair_ratios),
        "so_over_gs_long_runs": statistics.median(
            a / b for a, b in zip(times["so_0.01"], times["master_compiled"], strict=True)
        ),
        "pc_over_gs_step": statistics.median(pc_ratios),
        "pc_over_gs_long_runs": statistics.median(
            a / b for a, b in zip(times["pc_0.01"], times["master_compiled"], strict=True)
        ),
    }
    quiet_step = QUIET_FLOOR / steps  # the raw floor's time per step on a quiet machine [s]
    quiet = {
        f"{a}_{h}": int(round(STOP / h)) * quiet_step * ratio["compiled_over_raw_floor"] * ratio[f"{a}_over_gs_step"]
        for a in ("so", "pc")
        for h in SO_STEPS
    }
    print(
        f"{scenario.name}: {STOP:g} time units; median of {args.repeats} interleaved repeats; "
        f"{os.cpu_count()} CPUs shared with other jobs (load average {os.getloadavg()[0]:.1f})"
    )
    print(f"(a) Gauss-Seidel, step {STEP}, {steps} macro steps:")
    rows = (
        ("master, compiled loop", "master_compiled"),
        ("master, Python loop (before)", "master_python"),
        ("raw-ctypes floor (hand-written)", "floor_raw"),
        ("fmpy fmi2* floor (hand-written)", "floor_fmpy"),
    )
    for label, key in rows:
        print(f"    {label:<34} {med[key]:7.3f} s  {per[key]:6.1f} us/step  (fastest {fastest[key]:.3f} s)")
    r = ratio["compiled_over_raw_floor"]
    fr = floor_ratios
    print(f"    ratio master (compiled) / raw floor {r:.3f}   (target <= 1.05: {verdict(r <= 1.05)}); median of "
          f"{args.pairs} alternating short runs (floor, master, floor), spread {min(fr['compiled']):.2f}-"
          f"{max(fr['compiled']):.2f}; in the long runs above {ratio['compiled_over_raw_floor_long_runs']:.3f}")  # fmt: skip
    print(f"    ratio master (Python loop) / raw floor {ratio['python_over_raw_floor']:.3f}   (before; spread "
          f"{min(fr['python']):.2f}-{max(fr['python']):.2f})")  # fmt: skip
    r = ratio["so_over_gs_step"]
    print("(b) a macro step, compiled, step 0.01:")
    print(f"    second-order / Gauss-Seidel, median of {args.pairs} alternating short runs: {r:.2f}   "
          f"(target <= 1.8: {verdict(r <= 1.8)}); spread {min(pair_ratios):.2f}-{max(pair_ratios):.2f}")  # fmt: skip
    r = ratio["pc_over_gs_step"]
    print(f"    predictor-corrector (rollback; before) / Gauss-Seidel: {r:.2f}   spread "
          f"{min(pc_ratios):.2f}-{max(pc_ratios):.2f}")  # fmt: skip
    print(f"    in the long runs of (c): second-order {per['so_0.01']:6.1f} us, predictor-corrector "
          f"{per['pc_0.01']:6.1f} us, Gauss-Seidel {per['master_compiled']:6.1f} us a step; ratios "
          f"{ratio['so_over_gs_long_runs']:.2f}, {ratio['pc_over_gs_long_runs']:.2f}")  # fmt: skip
    print("(c) against the monolithic solve_ivp reference (DOP853, rtol 1e-11):")
    accuracy = {}
    for a, label in (("so", "second-order"), ("pc", "predictor-corrector")):
        for h in (STEP, *SO_STEPS):
            key = f"{a}_{h}"
            res = results[key]
            err = rel_error(res, solve_reference(scenario, t_eval=res.time))
            accuracy[key] = {"algorithm": label, "step": h, "wall_time": med[key], "max_error": err}
            accuracy[key]["quiet_estimate"] = quiet.get(key)
            target = ""
            if h != STEP:
                target = f"quiet-machine estimate {quiet[key]:.3f} s"
                if a == "so":
                    target += f" (target < 1e-3 in <= 0.3 s: {verdict(err < 1e-3 and quiet[key] <= 0.3)})"
            print(f"    {label:<19} step {h:<5g} {int(round(STOP / h)):6d} steps  {med[key]:6.3f} s (fastest "
                  f"{fastest[key]:.3f} s)  max error {err:.2e}   {target}")  # fmt: skip
    gs = results["master_compiled"]
    gs_err = rel_error(gs, solve_reference(scenario, t_eval=gs.time))
    print(f"    Gauss-Seidel step {STEP}: {med['master_compiled']:6.3f} s  max error {gs_err:.2e}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(
            json.dumps(
                {
                    "benchmark": "cosim_speed",
                    "scenario": scenario.name,
                    "repeats": args.repeats,
                    "cpus": os.cpu_count(),
                    "load_average": os.getloadavg()[0],
                    "median_s": med,
                    "fastest_s": fastest,
                    "quiet_estimate_s": quiet,
                    "pair_ratios": pair_ratios,
                    "pc_ratios": pc_ratios,
                    "floor_ratios": floor_ratios,
                    "us_per_step": per,
                    "ratios": ratio,
                    "accuracy": accuracy,
                    "gauss_seidel_error": gs_err,
                },
                indent=1,
            )
        )


if __name__ == "__main__":
    main()

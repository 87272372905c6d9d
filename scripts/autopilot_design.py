"""The numbers of docs/autopilot-design.md (issue 13): three designs and their checks, written to a JSON file.

    python scripts/autopilot_design.py [--out results/autopilot_design] [--quick]

1. unstable.json's tow, effort limit = pole placement at TC = 1.2: the design, confirmed by a
   co-simulation of the four FMUs (``towfmu run`` on unstable.json with the designed
   ``controller.gains``: the motion decays at the predicted rate) and by the extractor's Jacobian.
2. Figure 14's envelope (T 0.005..0.01, l 0.2..2.0, 10 x 10), limit pole placement at TC = 1.0:
   the design's worst margin against pole placement at the limit and the best single TC.
3. +-20 % coefficient uncertainty (200 design samples), limit TC = 1.2: probability of
   instability on fresh samples, design against pole placement (and against design 1).
4. Checks: an independent evaluation (the studies' AnalyticModel on a scenario with the designed
   gains) on the grid (to 1e-9) and on a 4x finer grid (worst no more than 1e-4 worse); the gains
   through ``towfmu region`` unchanged.

Needs the FMUs (``python build_fmus.py``). Writes OUT/results.json, OUT/<design>/ (each design's
output) and copies the margin maps to docs/figures/autopilot_design/ unless --quick.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from towfmu.scenario import parse_scenario, read_scenario_json  # noqa: E402
from towfmu.studies.design import PlantSet, design_autopilot, plant_inputs, probability_of_instability  # noqa: E402
from towfmu.studies.design_output import write_design  # noqa: E402
from towfmu.studies.design_spec import load_design_spec, parse_design_spec  # noqa: E402
from towfmu.studies.parameters import AnalyticModel  # noqa: E402

SPECS = ROOT / "scenarios" / "design"
FRESH_SAMPLES = 20_000
FRESH_SEED = 20261215


def _with_gains(scenario_file: Path, controller: dict, **changes: object) -> dict:
    data = json.loads(json.dumps(read_scenario_json(scenario_file)))
    data["controller"] = {**controller, "rudder_limit": data["controller"].get("rudder_limit", 0.4)}
    data.update(changes)
    return data


def _decay(csv_path: Path, A: np.ndarray) -> dict:
    """Growth of the run: a least-squares rate of log max|state| over windows of 10 time units (t >= 20),
    for the co-simulation and for the closed form's linear response exp(A t) x0 from the same start;
    and the largest difference between the two, relative to the run's peak."""
    import scipy.linalg

    from towfmu.linear.closed_form import STATE_ORDER

    data = np.genfromtxt(csv_path, delimiter=",", names=True)
    t = data["time"]
    cosim = np.vstack([data[n] for n in STATE_ORDER]).T  # (time, 8) in the closed form's order
    x0 = cosim[0]
    linear = np.einsum("tij,j->ti", scipy.linalg.expm(A[None] * t[:, None, None]), x0)

    def rate(x: np.ndarray) -> tuple[float, float, float]:
        size = np.abs(x).max(axis=1)
        edges = np.arange(0.0, t[-1] + 1e-9, 10.0)
        mids = 0.5 * (edges[:-1] + edges[1:])
        peaks = np.array([size[(t >= a) & (t < b)].max() for a, b in zip(edges[:-1], edges[1:], strict=True)])
        keep = mids >= 20.0  # past the transient
        return float(np.polyfit(mids[keep], np.log(peaks[keep]), 1)[0]), float(peaks[0]), float(peaks[-1])

    r_c, first, last = rate(cosim)
    r_l, _, _ = rate(linear)
    return {"first_window_peak": first, "last_window_peak": last, "fitted_rate": r_c, "linear_fitted_rate": r_l,
            "max_difference_from_linear_relative": float(np.abs(cosim - linear).max() / np.abs(cosim).max())}  # fmt: skip


def result1(out: Path) -> dict:
    from towfmu.cli.run import main as run_main
    from towfmu.linear.closed_form import coupled_matrix
    from towfmu.linear.extract import linearize_scenario

    spec = load_design_spec(SPECS / "unstable_tc12.json")
    r = design_autopilot(spec)
    write_design(r, out / "unstable_tc12")
    runs = {}
    for label, controller in (("design", r.controller()), ("pole_placement", {"time_constant": 1.2})):
        scen = _with_gains(ROOT / "scenarios" / "unstable.json", controller, name=f"design_{label}")
        path = out / f"scenario_{label}.json"
        path.write_text(json.dumps(scen, indent=2), encoding="utf-8")
        code = run_main([str(path), "--out", str(out / f"run_{label}"), "--no-plots", "--quiet"])
        sc = parse_scenario(scen, origin="<design>")
        A = coupled_matrix(
            sc.leading, sc.trailing, 0.005, 1.2, 0.5, 0.5, np.array(sc.controller.resolved_gains(sc.leading))
        )
        lin = json.loads((out / f"run_{label}" / "linear.json").read_text(encoding="utf-8"))
        runs[label] = {"exit": code, "run_linear_json_degree": lin["degree_of_stability"], "run_verdict": lin["verdict"],
                       **_decay(out / f"run_{label}" / "timeseries.csv", A)}  # fmt: skip
    tradeoff = []
    for decay in (0.1, 0.2, 0.5):  # the same design with the leading ship's own loop decaying faster
        s = parse_design_spec({**spec.source, "leading_decay": decay}, origin=spec.origin, base_dir=SPECS)
        rd = design_autopilot(s)
        tradeoff.append({"leading_decay": decay, "worst": rd.worst_degree_of_stability,
                         "leading_ship_abscissa": rd.effort.abscissa, "gains": rd.controller()["gains"]})  # fmt: skip
    scen = parse_scenario(_with_gains(ROOT / "scenarios" / "unstable.json", r.controller()), origin="<design>")
    jac = linearize_scenario(scen, ROOT / "fmus", method="derivatives")
    return {
        "gains": r.controller()["gains"],
        "worst_degree_of_stability": r.worst_degree_of_stability,
        "eigenvalues": [
            [float(z.real), float(z.imag)]
            for z in np.sort_complex(
                np.linalg.eigvals(coupled_matrix(spec.base.leading, spec.base.trailing, 0.005, 1.2, 0.5, 0.5, r.gains))
            )
        ],  # fmt: skip
        "effort": r.effort.peak,
        "effort_limit": r.effort_limit,
        "effort_initial_condition": r.effort.worst_initial_condition,
        "leading_ship_abscissa": r.effort.abscissa,
        "pole_placement_degree": r.pole_placement.worst_degree_of_stability,
        "best_pole_placement": {
            "time_constant": r.best_pole_placement.time_constant,
            "degree": r.best_pole_placement.worst_degree_of_stability,
        },  # fmt: skip
        "extractor_degree": float(jac.degree_of_stability),
        "extractor_minus_closed_form": float(jac.degree_of_stability) - r.worst_degree_of_stability,
        "cosim": runs,
        "leading_decay_tradeoff": tradeoff,
        "seconds": r.seconds,
    }


def result2(out: Path, grid: int) -> tuple[dict, object]:
    spec = load_design_spec(SPECS / "figure14_tc10.json")
    if grid != spec.grid:
        spec = parse_design_spec({**spec.source, "grid": grid}, origin=spec.origin, base_dir=SPECS)
    r = design_autopilot(spec)
    write_design(r, out / "figure14_tc10")
    plants = PlantSet(plant_inputs(spec))
    from towfmu.control.effort import pole_placement_effort

    tcs = np.linspace(0.05, 1.0, 96)
    worst_any = plants.pole_placement_degrees(spec.base.leading, tcs).max(axis=1)
    stable = np.nonzero(worst_any < 0.0)[0]
    j = int(stable[-1]) if stable.size else 0  # the slowest scanned TC stable over the whole envelope

    return {
        "grid": spec.grid,
        "gains": r.controller()["gains"],
        "worst_degree_of_stability": r.worst_degree_of_stability,
        "worst_at": r.worst_at,
        "stable_everywhere": r.stable_everywhere,
        "effort": r.effort.peak,
        "effort_limit": r.effort_limit,
        "pole_placement": {
            "time_constant": r.pole_placement.time_constant,
            "worst": r.pole_placement.worst_degree_of_stability,
            "worst_at": r.pole_placement.worst_at,
            "unstable_fraction": float(np.mean(r.pole_placement.degrees > 0)),
        },  # fmt: skip
        "best_pole_placement_within_limit": {
            "time_constant": r.best_pole_placement.time_constant,
            "worst": r.best_pole_placement.worst_degree_of_stability,
        },  # fmt: skip
        "slowest_pole_placement_stable_everywhere": {
            "time_constant": float(tcs[j]),
            "worst": float(worst_any[j]),
            "scan_step": 0.01,
            "effort": pole_placement_effort(spec.base.leading, tcs[j]).peak,
        },  # fmt: skip
        "seconds": r.seconds,
    }, r


def result3(out: Path, samples: int, fresh: int, nominal_gains: dict) -> dict:
    spec = load_design_spec(SPECS / "robust_unstable.json")
    if samples != spec.uncertainty.samples:
        src = json.loads(json.dumps(spec.source))
        src["envelope"]["uncertainty"]["samples"] = samples
        spec = parse_design_spec(src, origin=spec.origin, base_dir=SPECS)
    r = design_autopilot(spec)
    write_design(r, out / "robust_unstable")
    nominal = np.array([nominal_gains[k] for k in ("k_psi", "k_v", "k_r", "k_y")])
    prob = {
        "robust_design": probability_of_instability(spec, r.gains, fresh, FRESH_SEED),
        "nominal_design": probability_of_instability(spec, nominal, fresh, FRESH_SEED),
        "pole_placement": probability_of_instability(spec, r.pole_placement.gains, fresh, FRESH_SEED),
    }
    if r.best_pole_placement is not None:
        prob["best_pole_placement"] = probability_of_instability(spec, r.best_pole_placement.gains, fresh, FRESH_SEED)
    return {
        "design_samples": spec.uncertainty.samples,
        "fresh_samples": fresh,
        "gains": r.controller()["gains"],
        "worst_over_design_samples": r.worst_degree_of_stability,
        "nominal_degree": float(r.degrees[..., 0].max()),
        "pole_placement_worst_over_design_samples": r.pole_placement.worst_degree_of_stability,
        "best_pole_placement_time_constant": None
        if r.best_pole_placement is None
        else r.best_pole_placement.time_constant,
        "effort": r.effort.peak,
        "effort_limit": r.effort_limit,
        "probability_of_instability": prob,
        "seconds": r.seconds,
    }


def run_region(controller: dict, lengths: np.ndarray, tensions: np.ndarray, out: Path) -> dict:
    """``towfmu region`` (python -m towfmu region) over (length, tension) with the designed controller
    block pasted into the base as it is; returns its verdicts and its degree map."""
    from towfmu.cli.region import main as region_main

    spec = {
        "study": "region", "name": "design_check",
        "base": {"ships": {"leading": "SLICE", "trailing": "Kaimalino"},
                 "towline": {"attachment_leading": 0.5, "attachment_trailing": 0.5}, "controller": controller},
        "x": {"parameter": "length", "values": [float(v) for v in lengths]},
        "y": {"parameter": "tension", "values": [float(v) for v in tensions]},
        "classical": False,
    }  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    path = out / "region_spec.json"
    path.write_text(json.dumps(spec, indent=2), encoding="utf-8")
    code = region_main([str(path), "--out", str(out), "--workers", "1", "--quiet", "--no-plot"])
    rows = np.genfromtxt(out / "map.csv", delimiter=",", names=True)
    summary = json.loads((out / "region.json").read_text(encoding="utf-8"))
    return {"exit": code, "map": rows, "summary": summary}


def result4(out: Path, r2) -> dict:  # noqa: ANN001 - the DesignResult of result 2
    spec = r2.spec
    src = json.loads(json.dumps(spec.base.source))
    src["controller"] = r2.controller()
    model = AnalyticModel(parse_scenario(src, origin="<design check>"))
    T, L = spec.axes["tension"], spec.axes["length"]
    on_grid = model.degree({"tension": T[:, None], "length": L[None, :]})
    grid_diff = float(np.abs(on_grid - r2.degrees[:, :, 0, 0, 0, 0]).max())
    k = 4
    Tf = np.linspace(T[0], T[-1], k * (T.size - 1) + 1)
    Lf = np.linspace(L[0], L[-1], k * (L.size - 1) + 1)
    fine = model.degree({"tension": Tf[:, None], "length": Lf[None, :]})
    region = run_region(r2.controller(), L, T, out / "region_check")
    rows = region.pop("map")
    il = np.searchsorted(L, rows["length"])
    it = np.searchsorted(T, rows["tension"])
    region_diff = float(np.abs(rows["degree_of_stability"] - r2.degrees[it, il, 0, 0, 0, 0]).max())
    return {
        "region_exit": region["exit"],
        "region_max_difference_from_design_map": region_diff,
        "region_crossings": region["summary"]["crossings"],
        "region_status_counts": region["summary"]["status_counts"],
        "grid_points_max_difference": grid_diff,
        "finer_grid": [int(Tf.size), int(Lf.size)],
        "finer_worst": float(fine.max()),
        "finer_worst_minus_design_worst": float(fine.max()) - r2.worst_degree_of_stability,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=ROOT / "results" / "autopilot_design")
    p.add_argument("--quick", action="store_true", help="smaller grids and sample counts (a test's run)")
    args = p.parse_args(argv)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    res: dict = {}
    res["1_unstable_tc12"] = result1(out)
    res["2_figure14_tc10"], r2 = result2(out, 5 if args.quick else 10)
    res["3_robust"] = result3(out, 20 if args.quick else 200, 2000 if args.quick else FRESH_SAMPLES,
                              res["1_unstable_tc12"]["gains"])  # fmt: skip
    res["4_checks"] = result4(out, r2)
    res["seconds"] = time.perf_counter() - t0
    (out / "results.json").write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
    print(json.dumps(res, indent=2))
    if not args.quick:
        figs = ROOT / "docs" / "figures" / "autopilot_design"
        figs.mkdir(parents=True, exist_ok=True)
        for name in ("unstable_tc12", "figure14_tc10", "robust_unstable"):
            for png in ("margin_map.png", "rudder.png"):
                shutil.copy(out / name / png, figs / f"{name}_{png}")
        shutil.copy(out / "results.json", figs / "results.json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""One FMU on its own, as a user of another tool would drive it: the TrailingHull under a prescribed towline.

    python examples/single_fmu_simulate.py [--fmu fmus/TrailingHull.fmu] [--stop-time 40]
                                           [--gamma 0.05] [--swing-time 2] [--plot trailing_hull.png]

The towed ship (Kaimalino, the FMU's default coefficients) runs on the track
with the towline straight ahead; at t = swing-time the towline swings to the
angle gamma (rad) to the x axis and stays there, pulling with the tension
T = 0.005. fmpy.simulate_fmu drives the FMU with that input signal (a table of
gamma and tension against time; fmpy applies the value after a discontinuity
from its time on) and a communication step of 0.01. The ship turns until its
heading is psi = -gamma, where the towline pulls along its axis and the yaw
moment vanishes, and then drifts across the track at u sin(psi) = -u sin(gamma).

The same hull equations, written out below from the coefficients in the FMU's
modelDescription.xml (nothing from towfmu is imported), are integrated with
scipy's solve_ivp to a tight tolerance; the FMU's fixed-step RK4 agrees to
about 1e-10.

All quantities are nondimensional: lengths in ship lengths L, time in L/U,
angles in radians.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Dict, Optional, Sequence

import numpy as np
from fmpy import read_model_description, simulate_fmu
from scipy.integrate import solve_ivp

DEFAULT_FMU = Path(__file__).resolve().parent.parent / "fmus" / "TrailingHull.fmu"
TENSION = 0.005  # towline tension T (the trailing ship's resistance), nondimensional
STEP = 0.01  # communication step [L/U]
OUTPUTS = ("v", "r", "psi", "y")
COEFFICIENTS = ("m", "Iz", "Yv", "Yr", "Nv", "Nr", "Yvdot", "Yrdot", "Nvdot", "Nrdot", "u", "attachment")


def fmu_coefficients(fmu: Path) -> Dict[str, float]:
    """The hull's coefficients: the start values of its parameters in modelDescription.xml."""
    md = read_model_description(str(fmu))
    starts = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    return {name: starts[name] for name in COEFFICIENTS}


def towline_input(stop_time: float, gamma: float, swing_time: float) -> np.ndarray:
    """The input signal: towline angle gamma [rad] (0, then `gamma` from swing_time on) and tension T."""
    if swing_time <= 0.0:
        rows = [(0.0, gamma, TENSION), (stop_time, gamma, TENSION)]
    else:
        rows = [
            (0.0, 0.0, TENSION),
            (swing_time, 0.0, TENSION),
            (swing_time, gamma, TENSION),
            (stop_time, gamma, TENSION),
        ]
    return np.array(rows, dtype=[("time", np.float64), ("gamma", np.float64), ("tension", np.float64)])


def run_fmu(fmu: Path, stop_time: float, gamma: float, swing_time: float) -> np.ndarray:
    """fmpy.simulate_fmu of the FMU with the towline input; a structured array (time, v, r, psi, y)."""
    return simulate_fmu(
        str(fmu),
        start_time=0.0,
        stop_time=stop_time,
        output_interval=STEP,
        fmi_type="CoSimulation",
        input=towline_input(stop_time, gamma, swing_time),
        output=list(OUTPUTS),
    )


def hull_rates(t: float, x: Sequence[float], c: Dict[str, float], gamma: float, tension: float) -> list:
    """The trailing hull's equations (thesis eqs. 2, 3, 8, 9), x = (v, r, psi, y):

        (m - Yvdot) v' - Yrdot r'  = Yv v + (Yr - m u) r + Y
        -Nvdot v' + (Iz - Nrdot) r' = Nv v + Nr r + N
        psi' = r,   y' = u sin(psi) + v cos(psi)

    with the towline load at the bow attachment x_a: Y = -T sin(psi + gamma), N = -x_a T sin(psi + gamma)."""
    v, r, psi, _y = x
    s = math.sin(psi + gamma)
    Y, N = -tension * s, -c["attachment"] * tension * s
    mass = np.array([[c["m"] - c["Yvdot"], -c["Yrdot"]], [-c["Nvdot"], c["Iz"] - c["Nrdot"]]])
    force = np.array([c["Yv"] * v + (c["Yr"] - c["m"] * c["u"]) * r + Y, c["Nv"] * v + c["Nr"] * r + N])
    v_dot, r_dot = np.linalg.solve(mass, force)
    return [v_dot, r_dot, r, c["u"] * math.sin(psi) + v * math.cos(psi)]


def reference(times: np.ndarray, c: Dict[str, float], gamma: float, swing_time: float) -> np.ndarray:
    """solve_ivp of the same equations at `times`: (n, 4) array of v, r, psi, y."""
    out = np.zeros((len(times), 4))
    x0 = [0.0, 0.0, 0.0, 0.0]
    for t0, t1, g in ((0.0, swing_time, 0.0), (swing_time, times[-1], gamma)):
        sel = (times >= t0) & (times <= t1)
        if t1 <= t0 or not sel.any():
            continue
        sol = solve_ivp(
            hull_rates, (t0, t1), x0, method="DOP853", t_eval=times[sel], args=(c, g, TENSION), rtol=1e-12, atol=1e-15
        )
        out[sel] = sol.y.T
        x0 = sol.y[:, -1]
    return out


def settling_time(times: np.ndarray, psi: np.ndarray, target: float, swing_time: float, band: float = 0.05) -> float:
    """Time after the swing until psi stays within band * |target| of target (nan if never)."""
    outside = np.abs(psi - target) > band * abs(target)
    if not outside.any():
        return 0.0
    last = np.nonzero(outside)[0][-1]
    return float("nan") if last + 1 >= len(times) else float(times[last + 1] - swing_time)


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "--fmu", type=Path, default=DEFAULT_FMU, help="the TrailingHull FMU (build it: python build_fmus.py)"
    )
    p.add_argument("--stop-time", type=float, default=40.0, help="[L/U] (default 40)")
    p.add_argument("--gamma", type=float, default=0.05, help="towline angle after the swing [rad] (default 0.05)")
    p.add_argument("--swing-time", type=float, default=2.0, help="when the towline swings [L/U] (default 2)")
    p.add_argument("--plot", type=Path, default=None, help="save a plot of psi and y to this file")
    args = p.parse_args(argv)
    if not args.fmu.exists():
        print(f"error: {args.fmu} not found; build the FMUs first: python build_fmus.py", file=sys.stderr)
        return 1

    res = run_fmu(args.fmu, args.stop_time, args.gamma, args.swing_time)
    c = fmu_coefficients(args.fmu)
    ref = reference(res["time"], c, args.gamma, args.swing_time)
    err = {name: float(np.max(np.abs(res[name] - ref[:, i]))) for i, name in enumerate(OUTPUTS)}

    print(
        f"TrailingHull alone: towline at gamma = {args.gamma:g} rad from t = {args.swing_time:g}, "
        f"tension {TENSION:g}; fmpy.simulate_fmu, step {STEP:g}"
    )
    print(f"{'t':>6} {'psi [rad]':>12} {'r [rad]':>12} {'v':>12} {'y [L]':>12}")
    for t in sorted({0.0, args.swing_time, *np.linspace(args.swing_time, args.stop_time, 6)[1:]}):
        k = int(np.argmin(np.abs(res["time"] - t)))
        print(
            f"{res['time'][k]:6.2f} {res['psi'][k]:12.6f} {res['r'][k]:12.6f} {res['v'][k]:12.6f} {res['y'][k]:12.6f}"
        )
    ts = settling_time(res["time"], res["psi"], -args.gamma, args.swing_time)
    settled = "not within this run" if math.isnan(ts) else f"within 5 % {ts:.2f} L/U after the swing"
    print(
        f"heading settles at psi = -gamma = {-args.gamma:g} rad ({settled}); the ship "
        f"then drifts across the track at u sin(psi) -> -u sin(gamma) = {-c['u'] * math.sin(args.gamma):.5f} L per L/U "
        f"(at the end: {(res['y'][-1] - res['y'][-2]) / STEP:.5f})"
    )
    print("largest difference FMU - solve_ivp: " + ", ".join(f"{k} {v:.2e}" for k, v in err.items()))

    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
        a1.plot(res["time"], res["psi"], label="FMU (fmpy)")
        a1.plot(res["time"], ref[:, 2], "--", label="solve_ivp")
        a1.axhline(-args.gamma, color="grey", lw=0.8)
        a1.set_ylabel("heading psi [rad]")
        a1.legend()
        a2.plot(res["time"], res["y"], label="FMU (fmpy)")
        a2.plot(res["time"], ref[:, 3], "--", label="solve_ivp")
        a2.set_ylabel("lateral offset y [L]")
        a2.set_xlabel("time [L/U]")
        fig.suptitle(f"TrailingHull under a towline swung to {args.gamma:g} rad")
        fig.tight_layout()
        fig.savefig(args.plot, dpi=120)
        print(f"plot: {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

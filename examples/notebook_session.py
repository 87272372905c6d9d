"""A notebook-style session with towfmu's Python API (issue 23): each result's repr, a DataFrame,
the python-control round trip and an HTML summary table.

Run:  python examples/notebook_session.py [OUT_DIR]
(writes OUT_DIR/results.html, the results' ``_repr_html_`` tables as a notebook shows them; needs
the FMUs built, ``towfmu build``, and the extras ``pandas`` and ``control``). Prints what a
notebook's cells would show. ``tests/test_notebook_session_example.py`` runs it.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import towfmu
from towfmu.linear.state_space import feedback_row


def main(out_dir: Path) -> dict[str, float]:
    # A run of the thesis' unstable tow, its table, mapping access
    run = towfmu.simulate("unstable", stop_time=50)
    print(repr(run))
    print(run.to_pandas().head())
    print("run['y1'][-1] =", float(run["y1"][-1]), run.units["y1"])

    # The same tow in SI: the units follow the scenario
    si = towfmu.simulate("mariner_tow", stop_time=60)
    print(repr(si))
    print({k: si.units[k] for k in ("time", "y1", "r1", "delta")})

    # The coupled pair with the rudder as input, closed in python-control with the scenario's gains
    import control

    sc = towfmu.load_scenario("unstable")
    open_loop = towfmu.linearize(sc, loop="open")  # the co-simulation: the FMUs perturbed
    closed = towfmu.linearize(sc)
    print(repr(open_loop))
    sys_open = open_loop.to_control()
    print(sys_open.state_labels, sys_open.input_labels)
    loop = control.feedback(sys_open, feedback_row(sc))
    cosim_error = float(np.max(np.abs(np.sort_complex(loop.poles()) - np.sort_complex(closed.eigenvalues))))
    form_open = towfmu.linearize(sc, method="analytic", loop="open")
    form_closed = towfmu.linearize(sc, method="analytic")
    loop_form = control.feedback(form_open.to_control(), feedback_row(sc))
    form_error = float(
        np.max(np.abs(np.sort_complex(np.linalg.eigvals(loop_form.A)) - np.sort_complex(form_closed.eigenvalues)))
    )
    print(f"python-control round trip: largest eigenvalue difference {form_error:.1e} (closed form), "
          f"{cosim_error:.1e} (co-simulation)")  # fmt: skip

    # The studies
    report = towfmu.stability_report(sc, method="analytic", margins=False)
    sweep = towfmu.sweep("appendix_i")
    region = towfmu.stability_region("appendix_l", workers=1)
    hopf = towfmu.hopf_points(sc)
    unc = towfmu.uncertainty("stable", spread=0.2, samples=2000, tc_samples=0, seed=1)
    cycle = towfmu.limit_cycle("unstable", engine="reference", max_time=400)
    design = towfmu.design_autopilot({"base": "unstable", "effort": {"pole_placement_time_constant": 1.2},
                                      "starts": 1, "candidates": 8})  # fmt: skip
    print(design.to_pandas())
    results = {"SimulationResult": run, "SimulationResult (SI)": si, "LinearModel (open loop)": open_loop,
               "StabilityReport": report, "SweepResult": sweep, "RegionResult": region, "HopfPoints": hopf,
               "UncertaintyResult": unc, "LimitCycleResult": cycle, "DesignResult": design}  # fmt: skip
    for r in results.values():
        print(repr(r))
    print(sweep.to_pandas().head())
    print(region.to_pandas().head())

    out_dir.mkdir(parents=True, exist_ok=True)
    cells = "".join(f"<div style='margin:8px;display:inline-block;vertical-align:top'>{r._repr_html_()}</div>"
                    for r in results.values())  # fmt: skip
    html = ("<html><body style='font-family:sans-serif;font-size:13px'>"
            "<h3>towfmu results in a notebook (their _repr_html_)</h3>" + cells + "</body></html>")  # fmt: skip
    (out_dir / "results.html").write_text(html, encoding="utf-8")
    longest = max(len(repr(r)) for r in results.values())
    print(f"longest repr: {longest} characters; wrote {out_dir / 'results.html'}")
    return {"form_error": form_error, "cosim_error": cosim_error, "longest_repr": float(longest)}


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results") / "notebook_session")

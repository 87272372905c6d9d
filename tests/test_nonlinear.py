"""The nonlinear analysis: the envelope classifier, the normal form, limit cycles against the
monolithic reference, the thesis' subcritical Hopf, and the command line."""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import number_after

from towfmu.cli.limit_cycle import main, parse_tc
from towfmu.engines.reference import solve_reference
from towfmu.master.execution import SimulationResult
from towfmu.nonlinear import (
    basin_edge,
    classify_motion,
    envelope,
    first_lyapunov,
    hopf_diagram,
    hopf_points,
    limit_cycle,
    linear_prediction,
    plot_hopf,
    with_time_constant,
    write_hopf_csv,
)
from towfmu.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
UNSTABLE = ROOT / "scenarios" / "unstable.json"
#: A supercritical Hopf point: l = 4, xp1 = 0 (amidships), xp2 = 0.25, T = 0.005; TC_crit ~ 3.532.
SUPER = {"length": 4.0, "attachment_leading": 0.0, "attachment_trailing": 0.25}


def _result(t: np.ndarray, y2: np.ndarray, completed: bool = True, delta: np.ndarray | None = None) -> SimulationResult:
    zero = np.zeros_like(t)
    sig = {n: zero for n in ("y1", "psi1", "psi2", "v1", "v2", "r1", "r2", "gamma")}
    sig["y2"] = y2
    sig["delta"] = zero if delta is None else delta
    return SimulationResult(t, sig, completed, "completed" if completed else "towline angle past 90 degrees",
                            float(t[-1]), 0.0, "synthetic", float(t[1] - t[0]))  # fmt: skip


@pytest.fixture(scope="module")
def unstable():
    return load_scenario(UNSTABLE)


@pytest.fixture(scope="module")
def supercritical(unstable):
    return unstable.with_changes(**SUPER)


# --------------------------------------------------------------------------- the classifier


def test_envelope_of_a_sinusoid_with_ripple():
    t = np.arange(0.0, 200.0, 0.05)
    x = 0.3 * np.sin(2 * np.pi * t / 10.0) + 1e-4 * np.sin(2 * np.pi * t / 0.37)  # a fast ripple
    tA, A, tP, P = envelope(t, x)
    assert np.allclose(A[2:-2], 0.3, rtol=1e-3)
    assert np.allclose(P[2:-2], 10.0, rtol=1e-3)


def test_classify_synthetic_motions():
    t = np.arange(0.0, 1500.0, 0.1)
    w = 2 * np.pi / 20.0
    decay = classify_motion(_result(t, 0.1 * np.exp(-0.01 * t) * np.cos(w * t)))
    assert decay.verdict == "decays" and decay.settled
    assert decay.growth_rate == pytest.approx(-0.01, rel=1e-2)
    grow = classify_motion(_result(t, 1e-4 * np.exp(0.004 * t) * np.cos(w * t)))
    assert grow.verdict == "grows" and not grow.settled
    # an envelope converging to 0.25 (rate 0.02): a limit cycle, amplitude and period found
    cyc = classify_motion(_result(t, 0.25 * (1 - 0.8 * np.exp(-0.02 * t)) * np.cos(w * t)))
    assert cyc.verdict == "limit cycle" and cyc.settled
    assert cyc.amplitude["y2"] == pytest.approx(0.25, rel=1e-4)
    assert cyc.period == pytest.approx(20.0, rel=1e-5)
    stopped = classify_motion(_result(t[:3000], np.cos(w * t[:3000]), completed=False))
    assert stopped.verdict == "diverges" and stopped.divergence_time == pytest.approx(t[2999])


def test_a_slow_decay_is_not_called_a_cycle():
    """Near the Hopf point the envelope changes by less than the tolerance per period: without
    the linear rate that is undecided, with it (matching) an exponential decay."""
    t = np.arange(0.0, 1500.0, 0.1)
    x = 0.01 * np.exp(-2e-5 * t) * np.cos(2 * np.pi * t / 20.0)
    v = classify_motion(_result(t, x))
    assert v.verdict == "undecided" and not v.settled
    v = classify_motion(_result(t, x), linear_rate=-2e-5)
    assert v.verdict == "decays"


def test_saturation_reported():
    t = np.arange(0.0, 800.0, 0.1)
    w = 2 * np.pi / 20.0
    delta = np.clip(0.6 * np.sin(w * t), -0.4, 0.4)
    v = classify_motion(_result(t, 0.2 * np.cos(w * t), delta=delta), rudder_limit=0.4)
    assert v.verdict == "limit cycle" and v.saturated and v.ever_saturated
    assert 0.3 < v.saturated_fraction < 0.6
    assert v.amplitude["delta"] == pytest.approx(0.4)


# --------------------------------------------------------------------------- the normal form


def test_thesis_hopf_point_is_subcritical(unstable):
    (hp,) = hopf_points(unstable, (0.5, 2.0), n=40)
    assert hp.tc == pytest.approx(1.0835, abs=1e-4) and hp.direction == 1
    assert hp.period == pytest.approx(2 * math.pi / 0.31541, rel=1e-4)
    assert hp.kind == "subcritical" and hp.l1 > 0.0
    assert hp.cycle(complex(0.01, 0.3)) is None  # above TC_crit: no (unstable) cycle
    amp, _ = hp.cycle(linear_prediction(with_time_constant(unstable, 1.07)).eigenvalue)
    assert 0.45 < amp["y2"] < 0.6


def test_normal_form_is_odd_and_step_independent(unstable):
    sc = with_time_constant(unstable, 1.0835091662666636)
    lam1, c1a, _, l1a = first_lyapunov(sc, h=4e-3)
    lam2, c1b, _, l1b = first_lyapunov(sc, h=1e-3)
    assert abs(lam1.real) < 1e-9
    assert l1a == pytest.approx(l1b, rel=1e-4) and c1a.imag == pytest.approx(c1b.imag, rel=1e-3)


# --------------------------------------------------------------------------- simulations


def test_supercritical_cycle_cosim_against_reference(supercritical, fmu_dir, generated_block):
    """A stable cycle (no saturation, towline up to ~64 degrees) found by the co-simulation at step
    0.04 matches the monolithic reference within 1% in amplitude and 0.1% in period, and the
    normal form within a few %."""
    sc = with_time_constant(supercritical, 3.7).with_changes(initial={"y1": 2.0})
    co = limit_cycle(sc, initial_time=300.0, max_time=800.0, fmu_dir=fmu_dir)
    ref = limit_cycle(sc, initial_time=300.0, max_time=800.0, engine="reference", hopf=co.hopf)
    for r in (co, ref):
        assert r.verdict.verdict == "limit cycle" and r.verdict.stability == "stable", r.describe()
        assert not r.verdict.saturated
    a, b = co.verdict, ref.verdict
    for k in ("y1", "y2", "psi1", "delta", "gamma"):
        assert a.amplitude[k] == pytest.approx(b.amplitude[k], rel=1e-2), k
    assert a.period == pytest.approx(b.period, rel=1e-3)
    assert b.amplitude["y2"] == pytest.approx(0.5252, rel=2e-3)
    assert co.hopf is not None and co.hopf.kind == "supercritical"
    nf_amp, nf_period = co.normal_form
    assert nf_amp["y2"] == pytest.approx(b.amplitude["y2"], rel=0.1)
    assert nf_period == pytest.approx(b.period, rel=0.01)
    # docs/validation.md's table (from y1(0) = 0.1, a longer run): the same cycle
    row = [r for r in generated_block("supercritical_cycles").splitlines() if r.strip().startswith("| 3.7 |")][0]
    assert float(row.split("|")[3]) == pytest.approx(b.amplitude["y2"], abs=2e-3)


def test_saturated_cycle_cosim_against_reference(unstable, fmu_dir, generated_block):
    """T = 0.02, l = 1.2, TC = 8 (just above a supercritical Hopf point of a fast mode, TC_crit ~
    7.78, period ~3.4): the normal form would need a rudder angle of ~1.3 rad; the rudder saturates
    and bounds the cycle. Co-simulation (step 0.04) and reference agree within 0.5%."""
    sc = with_time_constant(unstable.with_changes(tension=0.02), 8.0).with_changes(initial={"y1": 0.05})
    kw = {"signal": "psi1", "max_time": 600.0, "hopf": False}
    co = limit_cycle(sc, fmu_dir=fmu_dir, **kw)
    ref = limit_cycle(sc, engine="reference", **kw)
    for r in (co, ref):
        assert r.verdict.verdict == "limit cycle", r.describe()
        assert r.verdict.saturated and 0.1 < r.verdict.saturated_fraction < 0.25
        assert r.verdict.amplitude["delta"] == pytest.approx(0.4)
    a, b = co.verdict, ref.verdict
    # The adaptive extension may stop the two runs a segment apart (here 600 and 512), and y1 still
    # converges slowly there (its last-period swing is 0.0504 at t = 512, 0.0526 at 600, in both):
    # the swings are compared over the same last period of the co-simulation's run.
    t = co.result.time
    reference = solve_reference(sc, t_eval=t)
    last = t > t[-1] - a.period
    for k in ("y1", "psi1", "psi2", "gamma"):
        ours, theirs = 0.5 * np.ptp(co.result[k][last]), 0.5 * np.ptp(reference[k][last])
        assert ours == pytest.approx(theirs, rel=5e-3), k
        assert a.amplitude[k] == pytest.approx(ours, rel=1e-2), k  # the verdict's is that swing
    assert a.period == pytest.approx(b.period, rel=2e-3)
    assert b.period == pytest.approx(ref.linear.period, rel=0.01)
    doc = generated_block("saturated_cycle")  # docs/validation.md: this co-simulation
    assert number_after(doc, "psi1 amplitude") == pytest.approx(a.amplitude["psi1"], abs=1e-3)
    assert number_after(doc, "saturates for") == pytest.approx(100 * a.saturated_fraction, abs=1.0)


def test_thesis_unstable_case_diverges_with_saturated_rudder(unstable, fmu_dir, generated_block):
    r = limit_cycle(unstable, max_time=400.0, fmu_dir=fmu_dir)
    v = r.verdict
    assert v.verdict == "diverges" and v.settled
    assert 330.0 < v.divergence_time < 350.0
    assert v.ever_saturated and v.saturated
    assert v.period == pytest.approx(r.linear.period, rel=0.01)
    assert r.hopf is not None and r.hopf.kind == "subcritical" and r.normal_form is None
    doc = generated_block("thesis_runs")  # docs/validation.md: this run
    assert number_after(doc, "towline passes 90° at t =") == pytest.approx(v.divergence_time, abs=0.1)
    assert number_after(doc, "first reaches its limit at t =") == pytest.approx(v.first_saturation, abs=0.1)


def test_hysteresis_below_the_critical_tc(unstable):
    """Subcritical: at TC = 1.075 < TC_crit the small start decays, the large one diverges."""
    sc = with_time_constant(unstable, 1.075)
    small = limit_cycle(sc.with_changes(initial={"y1": 0.01}), engine="reference", hopf=False)
    large = limit_cycle(sc.with_changes(initial={"y1": 0.6}), engine="reference", hopf=False)
    assert small.verdict.verdict == "decays"
    assert large.verdict.verdict == "diverges"


def test_stability_check_tells_a_saddle_cycle(unstable, generated_block):
    """Started on the basin edge below the subcritical Hopf point (TC = 1.07), the motion lingers
    on the unstable cycle (A(y2) ~ 0.52, the normal form's 0.53); the check's perturbations grow
    at the Floquet exponent ~ 2 |Re lambda| ~ 0.0034."""
    from towfmu.nonlinear.cycle import _check_cycle, _run_reference

    sc = with_time_constant(unstable, 1.07).with_changes(initial={"y1": 0.5408})
    res = _run_reference(sc, 500.0, 0.04)
    v = classify_motion(res, rudder_limit=0.4)
    assert v.amplitude["y2"] == pytest.approx(0.515, abs=0.01)
    row = [r for r in generated_block("thesis_basin_edges").splitlines() if r.startswith("| 1.07 |")][0]
    assert float(row.split("|")[3]) == pytest.approx(v.amplitude["y2"], abs=0.01)  # docs/validation.md's edge
    checked = _check_cycle(sc, res, v, "reference", 0.04, "second-order", None, 8)
    assert checked.stability == "unstable" and checked.verdict == "undecided"
    exponent = math.log(checked.perturbation_ratio) / checked.check_time
    assert exponent == pytest.approx(2 * abs(linear_prediction(sc).degree), rel=0.2)


def test_basin_edge_far_from_the_hopf_point(generated_block):
    sc = load_scenario(ROOT / "scenarios" / "appendix_h.json")
    e = basin_edge(with_time_constant(sc, 0.5), lo=0.05, hi=0.15, rel_tol=5e-3, max_time=400.0)
    assert e.found and 0.1 < e.inside < e.outside < 0.105
    # docs/validation.md's edge at TC = 0.5 (bisection to 2e-3 with 3000-unit runs): the same edge
    doc = generated_block("appendix_h_results")
    edge = float(re.search(r"([0-9.]+)(?:–[0-9.]+)? \(TC = 0\.5\)", doc).group(1))
    assert e.inside - 2e-3 < edge < e.outside + 2e-3


def test_hopf_diagram_csv_and_png(unstable, tmp_path):
    d = hopf_diagram(unstable, [1.05, 1.2], (0.01, 0.6), engine="reference", max_time=600.0)
    assert [r.verdict.verdict for r in d.rows] == ["decays", "decays", "diverges", "diverges"]
    assert d.point().kind == "subcritical"
    rows = list(csv.DictReader(write_hopf_csv(d, tmp_path / "h.csv").open()))
    assert len(rows) == 4 and rows[2]["verdict"] == "diverges" and rows[2]["rudder_saturates"] == "True"
    assert plot_hopf(d, tmp_path / "h.png").stat().st_size > 10_000
    assert "subcritical" in d.summary()


# --------------------------------------------------------------------------- command line


def test_parse_tc():
    assert parse_tc("1:2:3") == [1.0, 1.5, 2.0]
    assert parse_tc("1.1,1.2") == [1.1, 1.2]


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["--tc", "1:2"], "--tc"),
        (["--tc", "2:1:3"], "--tc"),
        (["--tc", "1:2:x"], "--tc"),
        (["--tc", "0,1"], "--tc"),
        (["--stop-time", "-5"], "--stop-time"),
        (["--step-size", "abc"], "--step-size"),
        (["--workers", "0", "--tc", "1,2"], "--workers"),
        (["--starts", "0.1"], "--starts"),
    ],
)
def test_cli_bad_input(args, field, capsys):
    assert main([str(UNSTABLE), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {field}: "), err


def test_cli_bad_scenario(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text(UNSTABLE.read_text().replace('"length": 1.2', '"length": -1'))
    assert main([str(bad)]) == 2
    assert capsys.readouterr().err.strip() == "error: towline.length: must be > 0, got -1"


def test_cli_classify_and_diagram(tmp_path, capsys):
    assert main([str(UNSTABLE), "--stop-time", "400", "--engine", "reference", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "diverges" in out and "subcritical" in out and (tmp_path / "motion.json").exists()
    assert main([str(UNSTABLE), "--tc", "1.2", "--length", "-1"]) == 2
    assert capsys.readouterr().err.strip() == "error: towline.length: must be > 0, got -1"
    code = main([str(UNSTABLE), "--tc", "1.1,1.2", "--starts", "0.6", "--engine", "reference", "--stop-time", "600",
                 "--workers", "1", "--out", str(tmp_path), "--quiet"])  # fmt: skip
    assert code == 0 and (tmp_path / "hopf.csv").exists() and (tmp_path / "hopf.png").exists()


def test_critical_time_constant_of_an_si_scenario_is_in_model_units():
    """The crossing finder takes an SI base's TC in seconds: the Hopf search must convert, or it finds
    spurious crossings of an ill-conditioned model at tiny TC (seen on the Mariner tow)."""
    from scipy.optimize import brentq

    from towfmu.nonlinear import critical_time_constant

    sc = load_scenario(ROOT / "scenarios" / "mariner_tow.json")
    found = critical_time_constant(sc)
    assert len(found) == 1 and found[0][1] == 1
    root = brentq(lambda tc: linear_prediction(with_time_constant(sc, tc)).degree, 0.3, 2.0, xtol=1e-13)
    assert abs(found[0][0] - root) < 1e-9


def test_interrupted_hopf_diagram_keeps_the_runs_done(tmp_path, monkeypatch, capsys):
    """SIGINT during a Hopf diagram: exit 130, one line saying how many runs were kept, and hopf.csv
    holding exactly those."""
    import os
    import signal

    import towfmu.nonlinear.diagram as diagram_module
    from towfmu.cli.limit_cycle import main as limit_cycle_main

    real = diagram_module._diagram_task
    calls = []

    def task_then_signal(*args):
        calls.append(1)
        out = real(*args)
        if len(calls) == 2:
            os.kill(os.getpid(), signal.SIGINT)  # the handler only sets the flag; checked between runs
        return out

    monkeypatch.setattr(diagram_module, "_diagram_task", task_then_signal)
    out = tmp_path / "lc"
    code = limit_cycle_main([str(ROOT / "scenarios" / "unstable.json"), "--tc", "1.0:1.2:3", "--starts", "0.01",
                             "--engine", "reference", "--stop-time", "100", "--workers", "1", "--out", str(out),
                             "--no-plot", "--quiet"])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 130
    assert len(err) == 1 and err[0].startswith("interrupted: 2 of 3 runs kept"), err
    rows = (out / "hopf.csv").read_text().splitlines()
    assert len(rows) == 1 + 2

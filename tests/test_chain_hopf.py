"""The Hopf normal form and the Hopf diagram (``towfmu limit-cycle --tc``) of a chain (issue 20)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from towfmu.engines.reference import chain_ode
from towfmu.nonlinear.normal_form import first_lyapunov, hopf_points, linear_prediction, with_time_constant
from towfmu.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "towfmu" / "data" / "scenarios"


@pytest.fixture(scope="module")
def chain3():
    sc = load_scenario(SCENARIOS / "chain3.json")
    (point,) = hopf_points(sc)
    return sc, point


def _amplitude(sol, t_end: float, period: float, index: int) -> float:
    y = sol.sol(np.linspace(t_end - period, t_end, 2000))[index]
    return float(y.max() - y.min()) / 2.0


def test_chain3_hopf_point_is_subcritical_at_the_closed_forms_tc(chain3) -> None:
    sc, p = chain3
    assert p.tc == pytest.approx(1.26914, abs=1e-4) and p.direction == 1  # stable below, unstable above
    assert linear_prediction(with_time_constant(sc, p.tc)).degree == pytest.approx(0.0, abs=1e-10)
    assert p.kind == "subcritical" and p.l1 == pytest.approx(0.05635, rel=1e-3)
    assert p.period == pytest.approx(16.40, abs=5e-3)  # docs/user-guide.md
    lam, c1, q, l1 = first_lyapunov(with_time_constant(sc, p.tc), h=1e-3)  # another difference step
    assert q.shape == (12,) and l1 == pytest.approx(p.l1, rel=1e-4)
    assert set(p.mode) == {"y1", "y2", "y3", "psi1", "psi2", "psi3", "delta", "gamma1", "gamma2"}


def test_chain3_amplitude_grows_as_the_normal_form_says_at_tc_crit(chain3) -> None:
    """At TC_crit (Re lambda = 0) the centre manifold's r' = Re(c1) r^3: a start 2 Re(r0 q) grows
    to r0 / sqrt(1 - 2 Re(c1) r0^2 t); the simulated y3 amplitude against it, the error O(r0^2)."""
    sc, p = chain3
    s = with_time_constant(sc, p.tc)
    lam, c1, q, _ = first_lyapunov(s)
    ode, period = chain_ode(s), 2.0 * math.pi / lam.imag
    errors = []
    for r0 in (0.1, 0.2):
        t_end = 0.3 / (2.0 * c1.real * r0**2)  # r grows by 1 / sqrt(0.7)
        sol = solve_ivp(ode, (0.0, t_end), 2.0 * (r0 * q).real, method="DOP853", rtol=1e-10, atol=1e-12,
                        dense_output=True)  # fmt: skip
        predicted = r0 / math.sqrt(1.0 - 2.0 * c1.real * r0**2 * t_end) * p.mode["y3"]
        got = _amplitude(sol, t_end, period, 11)  # y3: the last of the chain state order
        assert got > 1.15 * r0 * p.mode["y3"]  # it grew (subcritical at the critical point)
        errors.append(abs(got / predicted - 1.0))
    assert errors[0] < 6e-3 and errors[1] < 2e-2 and errors[1] > 2.0 * errors[0]  # measured 0.40 %, 1.0 %


def test_chain3_unstable_cycle_separates_decay_from_divergence_on_the_stable_side(chain3) -> None:
    """Subcritical: on the stable side (TC < TC_crit) the normal form's cycle |z| = r* is unstable:
    a start at 0.7 r* decays, one at 1.4 r* diverges (a towline past 90 degrees)."""
    sc, p = chain3
    r_star = 0.3
    target = -p.c1.real * r_star**2  # Re lambda where the cycle is r*
    tc = brentq(lambda t: linear_prediction(with_time_constant(sc, t)).degree - target, 0.7 * p.tc, p.tc)
    s = with_time_constant(sc, tc)
    lam, _, q, _ = first_lyapunov(s)
    amp, _ = p.cycle(lam)
    assert amp["y3"] == pytest.approx(r_star * p.mode["y3"], rel=1e-2)
    ode = chain_ode(s)

    def past_90(t, x):
        return 1.0 - max(abs(v) for v in ode.sin_gammas(x))

    past_90.terminal = True
    ends = {}
    for fac in (0.7, 1.4):
        x0 = 2.0 * (fac * r_star * q).real
        sol = solve_ivp(ode, (0.0, 1000.0), x0, rtol=1e-8, atol=1e-10, events=past_90, dense_output=True)
        ends[fac] = (sol.status, _amplitude(sol, sol.t[-1], 2.0 * math.pi / lam.imag, 11) / abs(x0[11]))
    assert ends[0.7][0] == 0 and ends[0.7][1] < 0.5  # decays
    assert ends[1.4][0] == 1  # diverges


def test_margins_of_a_chain_name_the_nearest_hopf_point(chain3) -> None:
    from towfmu.nonlinear.margins import compute_margins

    sc, p = chain3
    m = compute_margins(sc)
    assert m.hopf is not None and m.hopf.kind == "subcritical" and m.hopf.tc == pytest.approx(p.tc, rel=1e-9)
    assert not any("normal form" in n for n in m.notes)


def test_limit_cycle_tc_on_an_si_chain_writes_the_branch_in_seconds_and_metres(tmp_path, capsys) -> None:
    """The tandem tow made stable (line 2 at 50 kN, barge B's bridle 45 m forward: docs/tandem-tows.md)
    has a Hopf point at TC ~ 22.4 s; the diagram at 20 and 25 s, in the scenario's units."""
    from towfmu.cli.main import main

    d = json.loads((SCENARIOS / "tandem_tow.json").read_text())
    d["ships"][2]["resistance"] = 50000
    d["towlines"][1]["attachment_trailing"] = 45
    path = tmp_path / "tandem.json"
    path.write_text(json.dumps(d))
    sc = load_scenario(path)
    (point,) = [q for q in hopf_points(sc, (0.5, 20.0)) if q.kind == "subcritical"]
    t = sc.scale.time
    assert point.tc * t == pytest.approx(22.4, abs=0.05) and point.l1 == pytest.approx(1.8e-5, rel=0.03)
    assert point.period * t == pytest.approx(1068, abs=0.5)  # docs/tandem-tows.md
    out = tmp_path / "out"
    argv = ["limit-cycle", str(path), "--tc", "20,25", "--engine", "reference", "--starts", "0.5",
            "--stop-time", "300", "--workers", "1", "--out", str(out), "--no-plot"]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert f"TC_crit = {point.tc * t:.6g} s" in text and "3 ships, first line: T = 90000 N" in text
    rows = list(csv.DictReader((out / "hopf.csv").open()))
    assert [float(r["tc"]) for r in rows] == pytest.approx([20.0, 25.0], rel=1e-12)
    assert [float(r["y1_start"]) for r in rows] == [0.5, 0.5]  # m
    assert {"A_y3", "A_psi3", "A_gamma2", "peak_y3", "normal_form_A_y3"} <= set(rows[0])
    # the branch: the unstable cycle on the stable side (20 s), none on the other (25 s), in metres
    p_nd = point
    lam = linear_prediction(with_time_constant(sc, 20.0 / t)).eigenvalue
    amp, _ = p_nd.cycle(lam)
    # (l1 ~ 2e-5: nearly degenerate, so the cycle is large and sensitive: the diagram's own twin to 1e-4)
    assert float(rows[0]["normal_form_A_y3"]) == pytest.approx(amp["y3"] * sc.user_units.factor("length"), rel=1e-4)
    assert rows[1]["normal_form_A_y3"] == ""
    assert float(rows[0]["degree"]) == pytest.approx(lam.real / t, rel=1e-9)  # 1/s

"""Trust in a verdict resting on Clarke estimates: the probability of instability under Clarke's own
scatter (against a one-sample-at-a-time loop over the same samples), its place in run, linear.json
and the report, the Mariner example's two verdicts in the docs, and the KVLCC2 conversion behind
CLARKE_SCATTER."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import place_poles

from towfmu.control.gains import plant_matrices, poles_for_time_constant
from towfmu.linear.closed_form import coupled_matrix
from towfmu.physics.clarke import _MARINER_M, CLARKE_SCATTER, KVLCC2, MARINER, PUBLISHED, clarke_coefficients
from towfmu.scenario import load_scenario, parse_scenario
from towfmu.studies.clarke_trust import CLARKE_SAMPLES, clarke_probability, clarke_spec
from towfmu.studies.parameters import AnalyticModel
from towfmu.studies.uncertainty import draw_samples

REPO = Path(__file__).resolve().parents[1]
MARINER_TOW = REPO / "scenarios" / "mariner_tow.json"


@pytest.fixture(scope="module")
def mariner():
    return load_scenario(MARINER_TOW)


def _published_mariner_tow():
    """scenarios/mariner_tow.json with both hulls' published Mariner derivatives instead of Clarke's."""
    src = json.loads(MARINER_TOW.read_text())
    coefficients = {"m": _MARINER_M, "Iz": 39.2e-5, **MARINER.derivatives}
    for role in ("leading", "trailing"):
        entry = src["ships"][role]
        entry.pop("particulars")
        entry.update(length=MARINER.particulars.length, coefficients=coefficients)
    return parse_scenario(src)


def _one_by_one(sc, spec) -> np.ndarray:
    """Each sample alone: scipy's place_poles on the sample's leading ship, numpy's eigvals."""
    X = draw_samples(sc, spec)
    poles = poles_for_time_constant(sc.controller.time_constant)
    tow = sc.towline
    out = np.empty(len(X))
    for i, x in enumerate(X):
        lead, trail = dict(sc.leading.coefficients()), dict(sc.trailing.coefficients())
        for name, v in dict(zip(spec.parameters, x, strict=True)).items():  # model units, as drawn
            role, coef = name.split(".")
            (lead if role == "leading" else trail)[coef] = float(v)
        A, B = plant_matrices(lead)
        K = place_poles(A, B[:, None], poles).gain_matrix[0]
        M = coupled_matrix(lead, trail, tow.tension, tow.length, tow.attachment_leading, tow.attachment_trailing, K)
        out[i] = np.linalg.eigvals(M).real.max()
    return out


def test_probability_equals_a_loop_over_the_same_samples(mariner) -> None:
    cp = clarke_probability(mariner, samples=400, seed=5)
    direct = _one_by_one(mariner, clarke_spec(mariner, 400, 5))
    assert cp.valid == 400 and cp.unstable == int(np.sum(direct > 0.0))
    assert cp.probability == cp.unstable / 400 and 0.0 < cp.probability < 1.0
    assert cp.wilson[0] <= cp.probability <= cp.wilson[1]


def test_probability_is_seeded_and_reports_its_scatter(mariner) -> None:
    a, b = clarke_probability(mariner), clarke_probability(mariner)
    assert a.samples == CLARKE_SAMPLES and (a.probability, a.unstable, a.seed) == (b.probability, b.unstable, b.seed)
    assert clarke_probability(mariner, seed=a.seed + 1).unstable != a.unstable
    assert a.ships == ("leading", "trailing") and a.nominal_unstable
    assert a.scatter["trailing.Yv"] == CLARKE_SCATTER["Yv"]["rms"]
    assert a.scatter["leading.Nvdot"] == 0.5  # capped as --spread clarke
    assert "leading.Ydelta" not in a.scatter  # the rudder is not Clarke's


def test_no_probability_without_a_clarke_ship() -> None:
    assert clarke_probability(load_scenario(REPO / "scenarios" / "unstable.json")) is None
    assert clarke_probability(_published_mariner_tow()) is None


def test_run_prints_it_and_linear_json_holds_it(tmp_path: Path, capsys) -> None:
    from towfmu.cli.run import main

    assert main([str(MARINER_TOW), "--stop-time", "0", "--linearize", "analytic", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    data = json.loads((tmp_path / "linear.json").read_text())["clarke_scatter"]
    cp = clarke_probability(load_scenario(MARINER_TOW))
    assert data["probability_of_instability"] == cp.probability and data["seed"] == cp.seed
    assert data["samples"] == CLARKE_SAMPLES and data["relative_standard_deviation"] == cp.scatter
    assert f"P(unstable) = {cp.probability:.3g}" in out and "lies inside Clarke's error" in out


def test_report_carries_it(mariner) -> None:
    pytest.importorskip("jinja2")
    from towfmu.report.html import render_report

    html = render_report(mariner)
    assert 'id="clarke-scatter"' in html and "P(unstable)" in html
    assert 'id="clarke-scatter"' not in render_report(load_scenario(REPO / "scenarios" / "unstable.json"))


def test_mariner_verdict_lies_inside_clarkes_error_as_the_docs_say(mariner) -> None:
    """docs/real-units.md quotes the two verdicts and the probability; they are computed here."""
    per_second = mariner.user_units.factor("rate")  # the models work per L/U
    published = float(AnalyticModel(_published_mariner_tow()).degree({})) * per_second
    clarke = float(AnalyticModel(mariner).degree({})) * per_second
    assert published < 0.0 < clarke
    cp = clarke_probability(mariner)
    doc = (REPO / "docs" / "real-units.md").read_text()
    for text in (f"{published:+.2e} 1/s", f"{clarke:+.2e} 1/s", f"P(unstable) = {cp.probability:.2f}",
                 f"{cp.samples} samples, seed {cp.seed}"):  # fmt: skip
        assert text in doc, text


def test_kvlcc2_yr_is_the_mmg_yr_less_the_surge_added_mass() -> None:
    """Yasukawa and Yoshimura (2015): (m + m_y) v' + (m + m_x) u r = Y_H + ..., Y'_R = 0.083, m'_x = 0.022
    on rho/2 L d; the thesis writes only m u r apart, so Yr = (Y'_R - m'_x) d/L."""
    assert KVLCC2.derivatives["Yr"] == pytest.approx((0.083 - 0.022) * 20.8 / 320.0, rel=1e-12)
    diffs = [(clarke_coefficients(s.particulars)["Yr"] - s.derivatives["Yr"]) / abs(s.derivatives["Yr"])
             for s in PUBLISHED]  # fmt: skip
    assert CLARKE_SCATTER["Yr"]["rms"] == pytest.approx(math.sqrt(np.mean(np.square(diffs))), rel=1e-12)

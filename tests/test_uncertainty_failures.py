"""Uncertainty that survives its samples: samples that cannot be evaluated (an autopilot the pole
placement cannot design, a singular added-mass matrix) are counted, reported and left out; only a
bad nominal scenario is an input error (exit 2)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from towfmu.control.gains import pole_placement_gains
from towfmu.errors import ParameterError, ScenarioError
from towfmu.linear.closed_form import coupled_matrix
from towfmu.scenario import parse_scenario
from towfmu.scenario.schema import scenario_to_dict
from towfmu.studies.parameters import apply_to_scenario, closed_form_inputs
from towfmu.studies.uncertainty import (
    FAILURE_REASONS,
    draw_samples,
    failure_codes,
    load_uncertainty_spec,
    run_uncertainty,
)

#: The issue's tug and barge (D = +6.05e-3 1/s, unstable); at a 20 % spread about 2 % of its samples
#: leave the tug uncontrollable from its rudder.
TUG_BARGE = {
    "units": "SI", "name": "tug_barge", "speed_knots": 6,
    "ships": {"leading": {"name": "tug", "particulars": {"length": 32, "beam": 10, "draught": 4.5,
                                                         "block_coefficient": 0.55, "gyration_radius": 8},
                          "rudder": {"Ydelta": 0.02, "Ndelta": -0.01}},
              "trailing": {"name": "barge", "particulars": {"length": 90, "beam": 24, "draught": 4,
                                                            "block_coefficient": 0.85, "gyration_radius": 22}}},
    "towline": {"tension": 120000, "length": 150, "attachment_leading": 4, "attachment_trailing": 45},
    "controller": {"time_constant": 10},
}  # fmt: skip


@pytest.fixture(scope="module")
def tug():
    return parse_scenario(json.loads(json.dumps(TUG_BARGE)), origin="tug_barge")


def _one_by_one(sc, spec):
    """Each sample alone: the gains by pole placement (ParameterError: the sample fails), then eigvals."""
    X = draw_samples(sc, spec)
    out, failed = np.full(len(X), np.nan), np.zeros(len(X), bool)
    for i, x in enumerate(X):
        values = dict(zip(spec.parameters, x, strict=True))
        try:
            inputs = closed_form_inputs(sc, values)
        except ParameterError:
            failed[i] = True
            continue
        out[i] = np.linalg.eigvals(coupled_matrix(**inputs)).real.max()
    return out, failed


def test_failed_samples_are_counted_and_left_out(tug) -> None:
    spec = load_uncertainty_spec({}, spread=0.2, samples=1500, seed=7)
    res = run_uncertainty(tug, spec, tc_samples=0, sobol_n=None)
    direct, failed = _one_by_one(tug, spec)
    assert failed.sum() > 0  # the case the issue reports: the study used to abort here
    assert np.array_equal(res.failures != 0, failed)
    assert res.failed == failed.sum() and res.valid == spec.samples - failed.sum()
    assert set(res.failure_reasons()) == {FAILURE_REASONS[2]}
    assert np.all(np.isnan(res.degree[failed]))
    np.testing.assert_allclose(res.degree[~failed], direct[~failed], rtol=1e-9, atol=1e-12)
    assert res.unstable == int(np.sum(direct[~failed] > 0))
    assert res.probability == res.unstable / res.valid
    data = res.to_json_dict()
    assert data["samples"] == 1500 and data["valid_samples"] == res.valid
    assert data["failed_samples"]["count"] == res.failed
    assert data["failed_samples"]["reasons"] == {FAILURE_REASONS[2]: res.failed}
    assert f"over the {res.valid} valid samples" in data["failed_samples"]["note"]
    assert f"left out of the statistics: {res.failed} of 1500 samples" in res.describe()


def test_singular_added_mass_is_a_reason_of_its_own(tug) -> None:
    lead = tug.leading
    values = {"leading.Yvdot": np.array([lead.Yvdot, lead.m - (lead.Nvdot * lead.Yrdot) / (lead.Iz - lead.Nrdot)])}
    codes = failure_codes(tug, values)
    assert codes.tolist() == [0, 1]
    with pytest.raises(ScenarioError, match="added-mass matrix is singular"):  # as a nominal scenario: refused
        apply_to_scenario(tug, {"leading.Yvdot": float(values["leading.Yvdot"][1])})
    with pytest.raises(ParameterError):  # the whole batch used to abort with the first failed sample
        pole_placement_gains({**tug.leading.coefficients(), "Yvdot": values["leading.Yvdot"]}, 1.0)


def test_failed_samples_are_left_out_of_the_critical_tc_and_the_region(tug) -> None:
    spec = load_uncertainty_spec({}, spread=0.2, samples=400, seed=7)
    res = run_uncertainty(tug, spec, tc_samples=400, sobol_n=None, region="length", region_samples=400,
                          region_grid=(2, 2))  # fmt: skip
    assert res.failed > 0
    assert np.all(np.isnan(res.tc_crit[res.failures != 0]))
    assert res.region.samples == res.valid
    crit = res.to_json_dict()["critical_tc"]
    assert crit["failed_samples"] == res.failed


def test_sobol_drops_whole_saltelli_blocks_with_a_failure(tug) -> None:
    pytest.importorskip("SALib")
    spec = load_uncertainty_spec({}, spread=0.2, samples=10, seed=7)
    res = run_uncertainty(tug, spec, tc_samples=0, sobol_n=64)
    dropped = res.sobol["degree"]["blocks_dropped"]
    assert 0 < dropped < 64 and res.sobol["unstable"]["blocks_dropped"] == dropped
    assert all(np.isfinite(res.sobol["degree"]["ST"]))
    assert any(f"{dropped} of 64 Saltelli blocks" in n for n in res.notes)


def test_cli_survives_failed_samples_and_a_bad_nominal_exits_2(tug, tmp_path: Path, capsys) -> None:
    from towfmu.cli.uncertainty import main

    path = tmp_path / "tug_barge.json"
    path.write_text(json.dumps(TUG_BARGE))
    args = ["--spread", "20%", "--samples", "1000", "--sobol", "0", "--tc-samples", "0", "--workers", "1",
            "--no-plot", "--quiet"]  # fmt: skip
    assert main([str(path), *args, "--out", str(tmp_path / "a")]) == 0
    data = json.loads((tmp_path / "a" / "uncertainty.json").read_text())
    assert data["failed_samples"]["count"] > 0
    assert data["probability_of_instability"] == data["unstable"] / data["valid_samples"]
    # a failed sample made the nominal scenario: the input's fault, one line, exit 2
    spec = load_uncertainty_spec({}, spread=0.2, samples=1000)
    X = draw_samples(tug, spec)
    bad = int(np.nonzero(failure_codes(tug, {n: X[:, j] for j, n in enumerate(spec.parameters)}))[0][0])
    nominal = apply_to_scenario(tug, dict(zip(spec.parameters, X[bad], strict=True)))
    bad_path = tmp_path / "bad.json"
    bad_path.write_text(json.dumps(scenario_to_dict(nominal)))
    capsys.readouterr()
    assert main([str(bad_path), *args, "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "uncontrollable from the rudder" in err and err.count("\n") == 1
    assert not (tmp_path / "b").exists()  # refused before any work


def test_nominal_gains_evaluate_every_sample(tug) -> None:
    """gains "nominal": the autopilot designed on the scenario's coefficients flies every sample, so a
    sample uncontrollable from its rudder still has a closed loop (none is left out)."""
    spec = load_uncertainty_spec({}, spread=0.2, samples=300, seed=7, gains="nominal")
    res = run_uncertainty(tug, spec, tc_samples=0, sobol_n=None)
    assert res.failed == 0 and res.valid == 300
    K = pole_placement_gains(tug.leading, tug.controller.time_constant)
    X = draw_samples(tug, spec)
    retuned = failure_codes(tug, {n: X[:, j] for j, n in enumerate(spec.parameters)})
    assert np.any(retuned == 2)  # some of these samples could not be retuned
    for i in np.nonzero(retuned == 2)[0][:3]:
        values = dict(zip(spec.parameters, X[i], strict=True))
        lead, trail = dict(tug.leading.coefficients()), dict(tug.trailing.coefficients())
        for name, v in values.items():  # model units, as drawn
            role, coef = name.split(".")
            (lead if role == "leading" else trail)[coef] = float(v)
        tow = tug.towline
        M = coupled_matrix(lead, trail, tow.tension, tow.length, tow.attachment_leading, tow.attachment_trailing, K)
        assert res.degree[i] == pytest.approx(np.linalg.eigvals(M).real.max(), rel=1e-9)


def test_the_report_says_what_was_left_out(tug) -> None:
    pytest.importorskip("jinja2")
    from towfmu.report.html import render_report

    spec = load_uncertainty_spec({}, spread=0.2, samples=500, seed=7)
    res = run_uncertainty(tug, spec, tc_samples=0, sobol_n=None)
    html = render_report(tug, uncertainty=res)
    assert res.failed > 0 and f"of {res.valid} valid samples" in html
    assert f"Left out of the statistics: {res.failed} of 500 samples" in html

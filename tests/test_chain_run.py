"""``towfmu run`` on a chain (issue 20): the extractor against the closed form, the verdict, the files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from towfmu.cli.run import main
from towfmu.linear.chain_stability import chain_analytic_jacobian
from towfmu.linear.extract import Linearizer
from towfmu.names import chain_signal_names, chain_state_order
from towfmu.scenario import load_scenario, parse_scenario
from towfmu.system import towing_chain


def test_extractor_matches_the_closed_form_for_three_unequal_ships(fmu_dir) -> None:
    sc = parse_scenario({
        "name": "c3", "ships": ["SLICE", {"base": "Kaimalino", "Nv": -0.004}, {"base": "Kaimalino", "m": 0.02}],
        "towlines": [{"tension": 0.02, "length": 1.5, "attachment_leading": 0.3},
                     {"tension": 0.01, "length": 1.2, "attachment_leading": 0.35, "attachment_trailing": 0.45}],
        "controller": {"time_constant": 1.0},
    })  # fmt: skip
    with Linearizer(towing_chain(sc), fmu_dir) as lin:
        model = lin.linearize()
    A = chain_analytic_jacobian(sc)
    assert model.state_order == chain_state_order(3) and model.jacobian.shape == (12, 12)
    assert np.max(np.abs(model.jacobian - A)) < 1e-8 * np.max(np.abs(A))


def test_run_prints_the_chains_verdict(fmu_dir, tmp_path, capsys) -> None:
    out = tmp_path / "c3"
    assert main(["chain3", "--stop-time", "20", "--out", str(out), "--no-plots", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "linearised the chain of 3 ships" in text and "=> coupled verdict: stable" in text
    assert "ship 2 (between its line ahead and its line astern" in text and "ship 3 (behind its line" in text
    assert "least-damped mode: ship 3 moves most" in text and "pair only for now" not in text
    assert "shortening the second towline below 1.088 L" in text  # the chain's margins (chain-studies)
    linear = json.loads((out / "linear.json").read_text())
    assert "towlines[1].length" in linear["margins"]["parameters"] and linear["sensitivities"]["ranked"]
    assert linear["n_ships"] == 3 and linear["verdict"] == "stable" and linear["max_abs_difference"] < 1e-8
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header == ["time", *chain_signal_names(3)]
    assert json.loads((out / "scenario.json").read_text()) == load_scenario("chain3").source | {
        "simulation": {**load_scenario("chain3").source["simulation"], "stop_time": 20.0}
    }


def test_run_report_of_a_chain(tmp_path, capsys) -> None:
    assert main(["chain3", "--report", "--out", str(tmp_path / "r"), "--stop-time", "0"]) == 0
    html = (tmp_path / "r" / "report.html").read_text()
    assert "ships[2] (towed)" in html and "towlines[1].length" in html and "ship that moves most" in html


@pytest.mark.parametrize("method", ["analytic", "cosim"])
def test_run_linearises_a_chain_either_way(fmu_dir, tmp_path, capsys, method: str) -> None:
    assert main(["chain3", "--stop-time", "0", "--linearize", method, "--out", str(tmp_path / method)]) == 0
    assert "coupled verdict: stable" in capsys.readouterr().out


@pytest.mark.parametrize("command", ["limit-cycle"])  # a pair's one-line override (--tc takes a chain)
def test_pair_only_commands_refuse_a_chain_naming_themselves(tmp_path, capsys, command: str) -> None:
    from towfmu.cli.main import main as towfmu

    out = tmp_path / "x"
    assert towfmu([command, "chain3", "--tc", "1:2:3", "--length", "2", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"error: ships: a chain of 3 ships: towfmu {command} --tension/--length/--xp1/--xp2 supports a pair "
        "(2 ships) only for now"
    )
    assert not out.exists()


def test_api_on_a_chain(fmu_dir) -> None:
    """towfmu.simulate (master and reference), linearize and stability_report take a chain."""
    import towfmu

    master = towfmu.simulate("chain3", fmu_dir=fmu_dir, stop_time=10)
    reference = towfmu.simulate("chain3", engine="reference", stop_time=10)
    assert tuple(master.signals) == chain_signal_names(3) and set(reference.signals) == set(master.signals)
    assert max(np.max(np.abs(master.signals[n] - reference.signals[n])) for n in master.signals) < 1e-5
    analytic = towfmu.linearize("chain3", method="analytic")
    cosim = towfmu.linearize("chain3", fmu_dir=fmu_dir)
    assert analytic.state_order == cosim.state_order == chain_state_order(3)
    assert np.max(np.abs(analytic.jacobian - cosim.jacobian)) < 1e-8
    assert "coupled verdict: stable" in towfmu.stability_report("chain3", "analytic").format()

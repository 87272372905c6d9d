"""Studies and answers for chains (issue 20 item 5): parameters per line and ship, margins,
sensitivities, sweeps and regions of a chain, checked against the chain's closed form called
directly and by metamorphic relations: a 2-chain written as a list answers as the pair, a 3-chain
written in SI answers as its nondimensional twin after conversion (the test's own SNAME table)."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from towfmu.errors import ScenarioError
from towfmu.linear.chain import chain_matrix_tc
from towfmu.nonlinear.margins import compute_margins
from towfmu.scenario import load_scenario, parse_scenario
from towfmu.studies.parameters import AnalyticModel, apply_to_scenario, parameter, scenario_parameters
from towfmu.studies.sensitivity import finite_difference, sensitivities

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "towfmu" / "data" / "scenarios"
RHO, KNOT = 1025.0, 1852.0 / 3600.0


def _degree(sc) -> float:
    """The chain's degree of stability by the closed form called directly (not the registry)."""
    lines = sc.towlines
    A = chain_matrix_tc(sc.ships, [t.tension for t in lines], [t.length for t in lines],
                        [t.attachment_leading for t in lines], [t.attachment_trailing for t in lines],
                        sc.controller.time_constant)  # fmt: skip
    return float(np.linalg.eigvals(A).real.max())


def test_names_per_line_and_ship() -> None:
    assert parameter("towlines[0].length").name == "length"
    assert parameter("towlines[0].xa").name == "xp1"
    assert parameter("towlines[0].attachment_trailing").name == "xp2"
    assert parameter("ships[1].Nv").name == "trailing.Nv"
    assert parameter("ships[0].Ydel").name == "leading.Ydelta"
    assert parameter("towlines[1].l").name == "towlines[1].length"
    assert parameter("ships[2].Nvd").name == "ships[2].Nvdot"
    for bad in ("ships[2].Ydelta", "towlines[1].colour", "ships[x].Nv"):
        with pytest.raises(ScenarioError):
            parameter(bad)
    sc = load_scenario(SCENARIOS / "chain3.json")
    with pytest.raises(ScenarioError, match="3 ships"):
        AnalyticModel(sc).degree({"ships[3].Nv": -0.01})
    with pytest.raises(ScenarioError, match="2 towlines"):
        AnalyticModel(sc).degree({"towlines[2].length": 1.0})
    assert scenario_parameters(sc)[:3] == ["tc", "towlines[0].tension", "towlines[0].length"]


def test_chain_model_is_the_closed_form_called_directly() -> None:
    sc = load_scenario(SCENARIOS / "chain3.json")
    grid = np.array([0.8, 1.5, 3.0])
    got = AnalyticModel(sc).degree({"towlines[1].length": grid, "ships[2].Nv": -0.02})
    for g, length in zip(got, grid, strict=True):
        changed = apply_to_scenario(sc, {"towlines[1].length": length, "ships[2].Nv": -0.02})
        assert changed.towlines[1].length == length and changed.ships[2].Nv == -0.02
        assert g == pytest.approx(_degree(changed), abs=1e-13)


def test_a_two_chain_as_a_list_answers_as_the_pair() -> None:
    pair = load_scenario(SCENARIOS / "unstable.json")
    obj = json.loads(json.dumps(pair.source))
    obj["ships"] = [obj["ships"]["leading"], obj["ships"]["trailing"]]
    obj["towlines"] = [obj.pop("towline")]
    listed = parse_scenario(obj)
    m1, m2 = compute_margins(pair), compute_margins(listed)
    assert m1.format() == m2.format() and m1.to_json_dict() == m2.to_json_dict()
    assert sensitivities(pair).to_json_dict() == sensitivities(listed).to_json_dict()
    grid = np.linspace(0.5, 2.0, 7)
    model = AnalyticModel(listed)
    assert np.array_equal(model.degree({"towlines[0].length": grid}), AnalyticModel(pair).degree({"length": grid}))
    assert np.array_equal(model.degree({"ships[1].Nv": grid / 100}), model.degree({"trailing.Nv": grid / 100}))


def test_chain_margins_are_roots_of_the_closed_form() -> None:
    sc = load_scenario(SCENARIOS / "chain3.json")
    m = compute_margins(sc)
    assert set(m.margins) >= {"towlines[1].length", "towlines[1].attachment_trailing", "tc"}
    assert m.mode.ship == "ship 3"  # the last ship moves most in the least-damped mode
    found = 0
    for name, g in m.margins.items():
        for c in (g.below, g.above):
            if c is None:
                continue
            found += 1
            assert abs(_degree(apply_to_scenario(sc, {name: c.value}))) < 1e-9
            h = 1e-4 * abs(c.value)
            lo, hi = (_degree(apply_to_scenario(sc, {name: c.value + d})) for d in (-h, h))
            assert lo * hi < 0.0  # the degree changes sign there
    assert found >= 5
    s = m.sentence
    assert "shortening the second towline below 1.088 L" in s
    assert "moving the third ship's towing point aft past 0.1581 L" in s


def test_chain_sensitivities_match_a_difference_of_the_degree() -> None:
    sc = load_scenario(SCENARIOS / "chain3.json")
    sens = sensitivities(sc)
    rows = sens.by_name()
    assert {"ships[2].Nv", "towlines[1].length", "speed", "gain.k_psi"} <= set(rows)
    for name in ("ships[2].Nv", "towlines[1].length", "towlines[0].tension", "tc", "ships[0].Ndelta"):
        assert rows[name].derivative == pytest.approx(finite_difference(sc, name), rel=1e-5, abs=1e-9)
    # and one against the closed form called directly
    h = 1e-4
    d = (_degree(apply_to_scenario(sc, {"towlines[1].length": 1.5 + h})) -
         _degree(apply_to_scenario(sc, {"towlines[1].length": 1.5 - h}))) / (2 * h)  # fmt: skip
    assert rows["towlines[1].length"].derivative == pytest.approx(d, rel=1e-5)


def _nondimensional_twin(sc):
    """The SI chain written in the thesis' form: coefficients on ship 0's length, lines in L."""
    obj = {
        "name": "twin",
        "ships": [dict(s.coefficients(), name=s.name) for s in sc.ships],
        "towlines": [dataclasses.asdict(t) for t in sc.towlines],
        "controller": {"time_constant": sc.controller.time_constant, "rudder_limit": sc.controller.rudder_limit},
    }
    return parse_scenario(obj)


def test_a_chain_in_si_answers_as_its_nondimensional_twin() -> None:
    si = load_scenario(SCENARIOS / "tandem_tow.json")
    nd = _nondimensional_twin(si)
    L, U, q = 32.0, 6.0 * KNOT, 0.5 * RHO
    factor = {"force": q * U**2 * L**2, "length": L, "time": L / U, "rate": U / L}  # the test's own table
    kind = {"tension": "force", "length": "length", "attachment_leading": "length", "attachment_trailing": "length"}
    m_si, m_nd = compute_margins(si).to_json_dict(), compute_margins(nd).to_json_dict()
    assert m_si["degree_of_stability"] == pytest.approx(m_nd["degree_of_stability"] * factor["rate"], rel=1e-9)
    assert m_si["verdict"] == m_nd["verdict"] == "unstable"
    assert m_si["least_damped_mode"]["ship"] == "ship 3"
    for name, g in m_nd["parameters"].items():
        f = factor["time"] if name == "tc" else factor[kind[name.split(".")[-1]]]
        for side in ("below", "above"):
            if g[side] is None:
                assert m_si["parameters"][name][side] is None
            else:
                assert m_si["parameters"][name][side]["value"] == pytest.approx(g[side]["value"] * f, rel=1e-9)
    # the second line's tension: the one change alone that makes the tandem tow stable
    t = m_si["parameters"]["towlines[1].tension"]["above"]["value"]
    assert t == pytest.approx(95364.0, rel=1e-4)
    assert "raising the second towline's tension past 95360 N" in m_si["sentence"]
    s_si, s_nd = sensitivities(si).by_name(), sensitivities(nd).by_name()
    assert set(s_si) == set(s_nd)
    for name, row in s_nd.items():
        assert s_si[name].derivative == pytest.approx(row.derivative, rel=1e-9, abs=1e-15)  # both in model units
        assert s_si[name].elasticity == pytest.approx(row.elasticity, rel=1e-9, abs=1e-12)
    # ships[2]'s coefficients are prime on its own 45 m in SI: (L/L_own)^k of the model's
    js = sensitivities(si).to_json_dict()["ranked"]
    nv = next(r for r in js if r["parameter"] == "ships[2].Nv")
    assert nv["value"] == pytest.approx(si.ships[2].Nv * (32.0 / 45.0) ** 3, rel=1e-12)
    assert math.isfinite(nv["d_degree_d_parameter"])


def test_sweep_and_region_of_a_chain_spec(tmp_path) -> None:
    from towfmu.cli.main import main

    base = str(SCENARIOS / "tandem_tow.json")
    sweep = {"study": "sweep", "name": "s", "base": base, "method": "analytic",
             "vary": {"parameter": "towlines[1].tension", "start": 30000, "stop": 120000, "step": 30000},
             "series": {"towlines[1].attachment_trailing": [22.5, 45]}}  # fmt: skip
    region = {"study": "region", "name": "r", "base": base, "method": "analytic", "root": "exact",
              "x": {"parameter": "towlines[1].attachment_trailing", "start": 0, "stop": 45, "step": 15},
              "y": {"parameter": "towlines[1].tension", "start": 20000, "stop": 120000, "step": 20000}}  # fmt: skip
    for cmd, spec in (("sweep", sweep), ("region", region)):
        path = tmp_path / f"{cmd}.json"
        path.write_text(json.dumps(spec))
        assert main([cmd, str(path), "--out", str(tmp_path / cmd), "--no-plot", "--quiet"]) == 0
    doc = json.loads((tmp_path / "sweep" / "sweep.json").read_text())
    assert "towlines[1].tension" in json.dumps(doc)


def test_limit_cycle_of_a_chain_by_the_reference_and_the_master(tmp_path, fmu_dir) -> None:
    from towfmu.cli.main import main

    out = tmp_path / "c3"
    assert main(["limit-cycle", "chain3", "--engine", "reference", "--out", str(out)]) == 0
    doc = json.loads((out / "motion.json").read_text())
    assert doc["verdict"]["verdict"] == "decays" and doc["verdict"]["signal"] == "y3"
    assert doc["verdict"]["growth_rate"] == pytest.approx(_degree(load_scenario("chain3")), rel=1e-3)
    stops = {}
    for engine in ("reference", "cosim"):  # the tandem tow: barge B swings out, line 2 passes 90 degrees
        out = tmp_path / engine
        argv = ["limit-cycle", str(SCENARIOS / "tandem_tow.json"), "--engine", engine, "--out", str(out)]
        assert main([*argv, "--fmu-dir", str(fmu_dir)] if engine == "cosim" else argv) == 0
        v = json.loads((out / "motion.json").read_text())["verdict"]
        assert v["verdict"] == "diverges"
        stops[engine] = v["divergence_time"]
    assert stops["cosim"] == pytest.approx(stops["reference"], abs=0.2)  # [s]


def test_pair_only_commands_refuse_a_chain_in_one_line(tmp_path, capsys) -> None:
    from towfmu.cli.main import main

    chain = str(SCENARIOS / "tandem_tow.json")
    for argv, what in ((["limit-cycle", chain, "--tension", "50000"], "towfmu limit-cycle --tension"),):
        assert main([*argv, "--out", str(tmp_path / argv[0])]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error: ships: a chain of 3 ships") and what in err[0]


def test_uncertainty_of_a_chain_samples_every_ships_coefficients() -> None:
    from towfmu.studies.uncertainty import SampleModel, UncertaintySpec, run_uncertainty

    sc = load_scenario(SCENARIOS / "chain3.json")
    res = run_uncertainty(sc, UncertaintySpec(samples=300, seed=3), tc_samples=0, sobol_n=None, region=None)
    names = res.spec.parameters
    assert len(names) == 10 + 8 + 8 and "ships[2].Nv" in names and "ships[0].Ndelta" in names
    assert res.nominal_degree == pytest.approx(_degree(sc), abs=1e-13)
    # one sample against the closed form called directly
    values = {"ships[2].Nv": np.array([-0.03]), "ships[1].Yv": np.array([-0.2])}
    got = SampleModel(sc).degree(values)[0]
    assert got == pytest.approx(_degree(apply_to_scenario(sc, {k: v[0] for k, v in values.items()})), abs=1e-13)


def test_design_of_a_chain_uses_the_chains_plants() -> None:
    from towfmu.studies.design import PlantSet, plant_inputs
    from towfmu.studies.design_spec import parse_design_spec

    spec = parse_design_spec({"base": str(SCENARIOS / "chain3.json"), "envelope": {"tension": [0.015, 0.03]},
                              "effort": {"pole_placement_time_constant": 1.0}})  # fmt: skip
    plants = PlantSet(plant_inputs(spec))
    tensions = spec.axes["tension"]
    assert plants.size == len(tensions) >= 2 and plants.A0.shape[-1] == 12
    gains = np.array([1.0, 2.0, 3.0, 0.5])
    for i, t in enumerate(tensions):
        lines = [dataclasses.replace(spec.base.towlines[0], tension=t), spec.base.towlines[1]]
        sc = spec.base.with_changes(towlines=tuple(lines))
        from towfmu.linear.chain_stability import chain_analytic_jacobian

        assert np.allclose(plants.matrices(gains)[i], chain_analytic_jacobian(sc, gains), atol=1e-14)


def test_design_cannot_stabilise_the_tandem_tow_from_the_tug() -> None:
    """docs/tandem-tows.md: the tug's gains over its line's envelope leave the tail unstable."""
    from towfmu.studies.design import design_autopilot
    from towfmu.studies.design_spec import parse_design_spec

    spec = parse_design_spec({"base": str(SCENARIOS / "tandem_tow.json"), "grid": 2, "starts": 2,
                              "envelope": {"tension": [60000, 80000], "length": [120, 180]},
                              "effort": {"pole_placement_time_constant": 10}})  # fmt: skip
    r = design_autopilot(spec)
    assert r.degrees.shape[:2] == (2, 2) and not r.stable_everywhere
    assert r.worst_degree_of_stability > 0.1  # per L/U: the tail's mode the rudder cannot reach


def test_a_slack_last_line_leaves_the_pair_and_a_free_hull() -> None:
    """Metamorphic: with no tension on its last line a 3-chain's spectrum is the pair's (ships 0, 1,
    line 0) together with the free last hull's (its 4x4, towline-free), whatever that line's length."""
    from towfmu.control.gains import pole_placement_gains
    from towfmu.linear.chain import chain_matrix, chain_open_loop
    from towfmu.linear.closed_form import coupled_matrix

    sc = load_scenario(SCENARIOS / "chain3.json")
    s0, s1, s2 = sc.ships
    t0 = sc.towlines[0]
    k = pole_placement_gains(s0, sc.controller.time_constant)
    pair = coupled_matrix(dict(s0.coefficients(), name="leading"), dict(s1.coefficients(), name="trailing"),
                          t0.tension, t0.length, t0.attachment_leading, t0.attachment_trailing, k)  # fmt: skip
    free = chain_open_loop([s0, s2], [0.0], [1.0], [0.0], [0.0])[0][4:, 4:]  # the last hull, no line
    want = np.sort_complex(np.concatenate([np.linalg.eigvals(pair), np.linalg.eigvals(free)]))
    for length in (1.5, 1e3):
        A = chain_matrix(sc.ships, [t0.tension, 0.0], [t0.length, length], [t0.attachment_leading, 0.3],
                         [t0.attachment_trailing, 0.5], k)  # fmt: skip
        got = np.sort_complex(np.linalg.eigvals(A))
        assert np.allclose(got, want, atol=1e-6)  # the free hull's double zero: to ~sqrt(eps)


def test_clarke_scatter_over_a_chain() -> None:
    from towfmu.studies.clarke_trust import clarke_probability

    sc = load_scenario(SCENARIOS / "tandem_tow.json")
    cp = clarke_probability(sc, samples=500)
    assert cp.ships == ("ships[0]", "ships[1]", "ships[2]") and "ships[2].Nv" in cp.scatter
    assert cp.nominal_unstable and cp.probability > 0.9


def test_cosim_model_of_a_chain_matches_the_closed_form(fmu_dir) -> None:
    from towfmu.studies.parameters import CosimModel

    sc = load_scenario(SCENARIOS / "chain3.json")
    values = {"towlines[1].length": np.array([1.0, 2.0]), "ships[2].Nv": np.array([-0.02, -0.015])}
    cosim = CosimModel(sc, str(fmu_dir)).matrices(values)
    analytic = AnalyticModel(sc).matrices(values)
    assert cosim.shape == analytic.shape == (2, 12, 12)
    assert np.max(np.abs(cosim - analytic)) < 1e-8 * np.max(np.abs(analytic))


def test_a_spec_may_write_its_chain_base_inline() -> None:
    from towfmu.studies.spec import parse_spec

    base = json.loads((SCENARIOS / "chain3.json").read_text())
    spec = parse_spec({"study": "sweep", "name": "s", "base": base, "fixed": {"towlines[1].length": 2.0},
                       "vary": {"parameter": "tc", "values": [0.8, 1.0]}})  # fmt: skip
    assert spec.base.n_ships == 3 and spec.base.towlines[1].length == 2.0

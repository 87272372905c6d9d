"""Co-simulating a chain (issue 20): N hull FMUs, N - 1 towlines, one controller, against the
monolithic solve_ivp reference (towfmu.engines.chain_reference); the 2-chain is the pair bit for bit."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from towfmu.engines.chain_reference import ChainOde, chain_initial_state, solve_chain_reference
from towfmu.engines.master import simulate_scenario
from towfmu.master import Execution, GaussSeidel, Jacobi, PredictorCorrector, SecondOrder, hotloop
from towfmu.names import chain_signal_names
from towfmu.physics.ships import HULL_COEFFICIENT_NAMES
from towfmu.scenario import check_gains, load_scenario, parse_scenario
from towfmu.system import chain_instances, towing_chain, towing_pair

#: Five unequal ships: the towed hulls differ in mass and sway/yaw derivatives, lines in length,
#: tension and attachments; ship 3 starts with a heading.
CHAIN5 = {
    "name": "chain5",
    "ships": ["SLICE", "Kaimalino", {"base": "Kaimalino", "Nv": -0.004, "m": 0.02}, {"base": "Kaimalino", "Yv": -0.03},
              "Kaimalino"],
    "towlines": [
        {"tension": 0.04, "length": 1.5, "attachment_leading": 0.3},
        {"tension": 0.03, "length": 1.3, "attachment_leading": 0.3, "attachment_trailing": 0.6},
        {"tension": 0.02, "length": 1.5, "attachment_leading": 0.35},
        {"tension": 0.01, "length": 1.2, "attachment_leading": 0.3, "attachment_trailing": 0.45},
    ],
    "controller": {"time_constant": 1.0},
    "initial": {"y1": 0.01, "psi3": 0.005},
    "simulation": {"stop_time": 40, "step_size": 0.01, "output_interval": 0.1},
}  # fmt: skip


def _reference(sc, times):
    lines = sc.towlines
    ode = ChainOde(
        sc.ships, [t.tension for t in lines], [t.length for t in lines], [t.attachment_leading for t in lines],
        [t.attachment_trailing for t in lines], check_gains(sc), sc.controller.rudder_limit,
    )  # fmt: skip
    return solve_chain_reference(ode, chain_initial_state(sc.n_ships, sc.initial), times)


def _worst_relative_error(sc, result) -> float:
    """max over signals of max |cosim - reference| / peak |reference|."""
    ref = _reference(sc, result.time)
    assert ref.completed and result.completed
    return max(
        float(np.max(np.abs(result.signals[n] - ref.signals[n])) / np.max(np.abs(ref.signals[n])))
        for n in ref.signals
        if np.max(np.abs(ref.signals[n])) > 0
    )


@pytest.fixture(scope="module")
def chain3():
    return load_scenario("chain3").with_changes(stop_time=40, initial={"psi3": 0.005})


def test_system_is_data(chain3) -> None:
    system = towing_chain(chain3)
    assert tuple(system.signals) == chain_signal_names(3)
    assert {n: c.fmu for n, c in system.components.items()} == chain_instances(3)
    assert [c.fmu for c in system.components.values()].count("MiddleHull") == 1
    system.validate()
    pair = load_scenario("unstable")
    assert towing_chain(pair) == towing_pair(pair)


@pytest.mark.parametrize("n", [3, 5])
def test_cosimulation_matches_the_monolithic_reference(fmu_dir, chain3, n: int) -> None:
    sc = chain3 if n == 3 else parse_scenario(CHAIN5)
    result = simulate_scenario(sc, fmu_dir=fmu_dir)
    assert tuple(result.signals) == chain_signal_names(n)
    assert _worst_relative_error(sc, result) < 1e-3


@pytest.mark.parametrize(
    ("algorithm", "tolerance"),
    [(GaussSeidel, 2e-2), (lambda: Jacobi(initial_propagation=True), 2e-2), (PredictorCorrector, 1e-3)],
)
def test_every_master_runs_a_chain(fmu_dir, chain3, algorithm, tolerance: float) -> None:
    sc = chain3.with_changes(stop_time=20)
    with Execution(towing_chain(sc), fmu_dir) as ex:
        ex.initialize()
        result = ex.run(20, 0.01, algorithm(), 10)
    assert _worst_relative_error(sc, result) < tolerance


@pytest.mark.skipif(hotloop.library() is None, reason="no compiled loop")
@pytest.mark.parametrize("algorithm", [SecondOrder, GaussSeidel, PredictorCorrector])
def test_compiled_loop_bit_for_bit_on_a_chain(fmu_dir, chain3, algorithm) -> None:
    out = {}
    with Execution(towing_chain(chain3), fmu_dir) as ex:
        for compiled in (False, True):
            ex.initialize()
            out[compiled] = ex.run(5, 0.01, algorithm(), 10, compiled=compiled)
            assert out[compiled].extras["loop"] == ("compiled" if compiled else "python")
    for name in out[False].signals:
        np.testing.assert_array_equal(out[False].signals[name], out[True].signals[name], err_msg=name)


def test_two_list_runs_as_the_pair_bit_for_bit(fmu_dir, scenarios_dir) -> None:
    data = json.loads((scenarios_dir / "unstable.json").read_text())
    as_list = copy.deepcopy(data)
    as_list["ships"] = [data["ships"]["leading"], data["ships"]["trailing"]]
    as_list["towlines"] = [as_list.pop("towline")]
    pair, chain = (parse_scenario(d).with_changes(stop_time=20) for d in (data, as_list))
    a, b = simulate_scenario(pair, fmu_dir=fmu_dir), simulate_scenario(chain, fmu_dir=fmu_dir)
    assert a.signals.keys() == b.signals.keys()
    for name in a.signals:
        np.testing.assert_array_equal(a.signals[name], b.signals[name], err_msg=name)


@pytest.fixture(scope="module")
def chain3_ssp(fmu_dir, tmp_path_factory, chain3):
    from towfmu.ssp import write_ssp

    path = tmp_path_factory.mktemp("ssp") / "chain3.ssp"
    write_ssp(towing_chain(chain3), path, fmu_dir, 0.0, 20.0, 0.01)
    return path


def test_ssp_round_trip_of_a_chain(chain3_ssp, chain3) -> None:
    from towfmu.ssp import read_ssp
    from towfmu.system import scenario_source

    system, _fmus = read_ssp(chain3_ssp)
    assert system == towing_chain(chain3)
    back = parse_scenario(scenario_source(system, 20.0, 0.01))
    hull = [[getattr(s, k) for k in HULL_COEFFICIENT_NAMES] for s in chain3.ships]
    assert [[getattr(s, k) for k in HULL_COEFFICIENT_NAMES] for s in back.ships] == hull
    assert back.towlines == chain3.towlines and back.leading.Ydelta == chain3.leading.Ydelta
    assert back.initial == chain3.initial and back.n_ships == 3


@pytest.mark.parametrize("engine", ["libcosim", "ecos"])
def test_independent_engines_run_a_chain(chain3_ssp, engine: str) -> None:
    from towfmu.engines import alignment, engine_unavailable_reason, max_differences, reference_algorithm, run_engine
    from towfmu.master import simulate
    from towfmu.ssp import read_ssp

    reason = engine_unavailable_reason(engine)
    if reason:
        pytest.skip(reason)
    result = run_engine(engine, chain3_ssp, 10.0, 0.01, 1)
    system, fmus = read_ssp(chain3_ssp)
    ours = simulate(system, 10.0, 0.01, reference_algorithm(engine), 1, fmu_dir=fmus)
    assert result.completed and tuple(result.signals) == chain_signal_names(3)
    assert max(max_differences(ours, result, alignment(engine, chain3_ssp)).values()) < 1e-12

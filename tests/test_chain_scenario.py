"""The chain scenario format (issue 20): a list of ships and N - 1 towlines; the pair form is the 2-list."""

from __future__ import annotations

import copy
import dataclasses
import json
from pathlib import Path

import pytest

from towfmu.errors import ScenarioError
from towfmu.names import STATE_NAMES, chain_signal_names, chain_state_names
from towfmu.scenario import ChainNotSupported, load_scenario, parse_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _as_list(data: dict) -> dict:
    out = copy.deepcopy(data)
    out["ships"] = [data["ships"]["leading"], data["ships"]["trailing"]]
    out["towlines"] = [out.pop("towline")]
    return out


@pytest.mark.parametrize("name", ["stable", "unstable", "appendix_h", "mariner_tow"])
def test_two_list_is_the_pair(name: str) -> None:
    path = SCENARIOS / f"{name}.json"
    data = json.loads(path.read_text())
    pair = parse_scenario(data, origin=str(path))
    chain = parse_scenario(_as_list(data), origin=str(path))
    assert chain == pair and chain.source == pair.source and chain.warnings == pair.warnings
    assert pair.n_ships == 2 and pair.ships == (pair.leading, pair.trailing) and pair.towlines == (pair.towline,)
    assert tuple(pair.initial) == STATE_NAMES == pair.state_names


def test_names() -> None:
    assert chain_state_names(2) == STATE_NAMES
    assert chain_state_names(3)[:3] == ("y1", "y2", "y3") and chain_state_names(3)[-1] == "r3"
    assert chain_signal_names(3)[-3:] == ("delta", "gamma1", "gamma2")


def test_chain3_reads_and_round_trips() -> None:
    sc = load_scenario("chain3")
    assert sc.n_ships == 3 and len(sc.towlines) == 2 and sc.is_chain
    assert sc.towlines[0].tension == 2 * sc.towlines[1].tension
    assert tuple(sc.initial) == chain_state_names(3) and sc.initial["y1"] == 0.01
    assert parse_scenario(sc.source, "<dict>") == sc
    assert sc.leading.name == "SLICE"
    with pytest.raises(ChainNotSupported, match="a chain of 3 ships: .* supports a pair"):
        _ = sc.towline
    with pytest.raises(ChainNotSupported, match="towfmu margins"):
        sc.require_pair("towfmu margins")
    assert sc.with_changes(initial={"psi3": 0.001}).initial["psi3"] == 0.001


BASE = {
    "name": "c",
    "ships": ["SLICE", "Kaimalino", "Kaimalino"],
    "towlines": [{"tension": 0.02, "length": 1.5}, {"tension": 0.01, "length": 1.5}],
    "controller": {"time_constant": 1.0},
}


@pytest.mark.parametrize(
    ("change", "field", "reason"),
    [
        ({"towlines": [{"tension": 0.02, "length": 1.5}]}, "towlines", "3 ships need 2 towlines"),
        ({"towline": {"tension": 0.02, "length": 1.5}}, "towline", "a list of ships takes towlines"),
        ({"ships": ["SLICE"]}, "ships", "at least 2 ships"),
        ({"ships": ["SLICE", "Kaimalino", "Kaimalin"]}, "ships[2]", "did you mean 'Kaimalino'"),
        ({"ships": ["Kaimalino", "SLICE", "SLICE"]}, "ships[0]", "the leading ship needs Ydelta"),
        ({"towlines": [{"tension": 0.02, "length": 1.5}, {"tension": -1, "length": 1}]}, "towlines[1].tension", "> 0"),
        ({"initial": {"y4": 0.1}}, "initial.y4", "unknown key"),
        ({"initial": {"y3": 2.0}}, "initial", "towline 2 (ship 2 to ship 3)"),
    ],
)
def test_chain_errors(change: dict, field: str, reason: str) -> None:
    with pytest.raises(ScenarioError) as info:
        parse_scenario({**BASE, **change})
    assert info.value.field == field and reason in info.value.reason


def _si_chain(**over) -> dict:
    data = json.loads((SCENARIOS / "mariner_tow.json").read_text())
    lead, tow = data["ships"]["leading"], data["ships"]["trailing"]
    data["ships"] = [lead, dict(tow), dict(tow, name="third")]
    data.pop("towline")
    data["towlines"] = [{"tension": 116000, "length": 200}, {"tension": "58 kN", "length": "150 m"}]
    data["initial"] = {"y3": "2 m", "psi2_deg": 1.0}
    data.update(over)
    return data


def test_si_chain_tensions_or_resistances() -> None:
    by_tension = parse_scenario(_si_chain(), "x/si3.json")
    assert by_tension.ship_lengths == (160.93,) * 3 and by_tension.notes == ()
    data = _si_chain()
    data["ships"][1]["resistance"] = 58000
    data["ships"][2]["resistance"] = "58 kN"
    data["towlines"] = [{"length": 200}, {"length": 150}]
    by_resistance = parse_scenario(data, "x/si3.json")
    assert [by_resistance.scale.to_si(t.tension, "N") for t in by_resistance.towlines] == [116000, 58000]
    assert by_resistance == by_tension  # the tensions follow by summing astern
    assert by_tension.scale.to_si(by_tension.initial["y3"], "m") == pytest.approx(2.0)
    assert parse_scenario(by_tension.source, "<x>") == by_tension


def test_si_chain_tension_warning_sums_astern() -> None:
    data = _si_chain(towlines=[{"tension": 58000, "length": 200}, {"tension": 58000, "length": 150}])
    sc = parse_scenario(data, "x/si3.json")
    assert [w.field for w in sc.warnings] == []  # 58 kN is 0.5 of two hulls' resistance: inside the band
    data = _si_chain(towlines=[{"tension": 5000, "length": 200}, {"tension": 58000, "length": 150}])
    (w,) = parse_scenario(data, "x/si3.json").warnings
    assert (
        w.field == "towlines[0].tension"
        and w.code == "tension_low"
        and w.values["ships_astern"] == ["Mariner (towed)", "third"]
    )


def test_si_resistance_errors() -> None:
    data = _si_chain()
    data["ships"][1]["resistance"] = 58000
    with pytest.raises(ScenarioError, match="not both"):
        parse_scenario(data, "x/si3.json")
    data["towlines"] = [{"length": 200}, {"length": 150}]
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data, "x/si3.json")
    assert info.value.field == "ships[2].resistance"
    data = _si_chain()
    data["ships"][0]["resistance"] = 1000
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data, "x/si3.json")
    assert info.value.field == "ships[0].resistance"


def test_si_chain_is_its_nondimensional_twin() -> None:
    """The same tandem tow in SI and nondimensional (on the leading ship's length) has the same model:
    the chain's closed form agrees to round-off, and the verdict's rates are U/L times apart."""
    import numpy as np

    from towfmu.linear.chain_stability import chain_stability_report

    si = parse_scenario(_si_chain(), "x/si3.json")
    sc = si.scale
    twin = parse_scenario(
        {
            "name": "twin",
            "ships": [s.coefficients() | {"name": s.name} if k == 0 else
                      {key: v for key, v in s.coefficients().items() if key not in ("Ydelta", "Ndelta") or v is not None}
                      for k, s in enumerate(si.ships)],
            "towlines": [dataclasses.asdict(t) for t in si.towlines],
            "controller": {"time_constant": si.controller.time_constant, "rudder_limit": si.controller.rudder_limit},
            "initial": si.initial,
        }
    )  # fmt: skip
    a, b = chain_stability_report(si, "analytic"), chain_stability_report(twin, "analytic")
    np.testing.assert_allclose(a.jacobian, b.jacobian, rtol=1e-12, atol=1e-15)
    per_second = a.to_json_dict()["degree_of_stability_per_second"]
    assert per_second == pytest.approx(b.analysis.degree_of_stability * sc.speed / sc.length, rel=1e-12)
    assert "1/s" in a.format() and " N" in a.format() and "1/s" not in b.format()

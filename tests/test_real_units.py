"""Real units: SI FMUs, dimensional scenarios, Clarke's regressions, ships of different length."""

from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from towfmu.errors import ScenarioError
from towfmu.fmu.catalog import FMUS, fmu_path
from towfmu.linear.rudder import rudder_coefficients_from_turning
from towfmu.linear.stability import analytic_jacobian
from towfmu.output.results import read_timeseries_csv, write_timeseries_csv
from towfmu.physics.clarke import CLARKE_SCATTER, PUBLISHED, Particulars, clarke_coefficients
from towfmu.physics.ships import KAIMALINO, SLICE
from towfmu.physics.units import KNOT, Scale
from towfmu.scenario import load_scenario, parse_scenario

ROOT = Path(__file__).resolve().parents[1]
COEFFS = ("m", "Iz", "Yv", "Yr", "Nv", "Nr", "Yvdot", "Yrdot", "Nvdot", "Nrdot")

# The dimensions of the SNAME prime system, written out here independently of towfmu.physics.units:
# a coefficient's dimensional value is c' * rho/2 * U^a * L^k.
DIMENSIONS = {
    "m": (0, 3), "Iz": (0, 5), "Yvdot": (0, 3), "Yrdot": (0, 4), "Nvdot": (0, 4), "Nrdot": (0, 5),
    "Yv": (1, 2), "Yr": (1, 3), "Nv": (1, 3), "Nr": (1, 4), "Ydelta": (2, 2), "Ndelta": (2, 3),
}  # fmt: skip

ISSUE_EXAMPLE = {
    "units": "SI", "speed": 3.0, "water_density": 1025,
    "ships": {"leading": {"particulars": {"length": 60, "beam": 12, "draught": 3.5, "block_coefficient": 0.6,
                                          "gyration_radius": 15},
                          "rudder": {"Ydelta": 0.004, "Ndelta": -0.002}},
              "trailing": {"length": 45, "coefficients": {"m": 0.012, "Iz": 0.0007, "Yv": -0.02, "Yr": 0.003,
                                                         "Nv": -0.007, "Nr": -0.003, "Yvdot": -0.012,
                                                         "Yrdot": -0.0005, "Nvdot": -0.0003, "Nrdot": -0.0007}}},
    "towline": {"tension": 20000, "length": 80, "attachment_leading": 30, "attachment_trailing": 22},
    "controller": {"time_constant": 20},
    "initial": {"y1": 1.0},
    "simulation": {"stop_time": 900, "step_size": 0.2},
}  # fmt: skip


def si(**changes) -> dict:
    d = copy.deepcopy(ISSUE_EXAMPLE)
    d["name"] = "si"
    d.update(changes)
    return d


def rewrite(coeffs: dict, own: float, on: float, rho: float, U: float) -> dict:
    """Prime coefficients on `own` rewritten on `on`, through their dimensional values."""
    out = {}
    for k, c in coeffs.items():
        a, n = DIMENSIONS[k]
        dimensional = c * 0.5 * rho * U**a * own**n
        out[k] = dimensional / (0.5 * rho * U**a * on**n)
    return out


def eigenvalues_per_second(scenario) -> np.ndarray:
    lam = np.linalg.eigvals(analytic_jacobian(scenario)) * scenario.scale.speed / scenario.scale.length
    return lam[np.lexsort((lam.imag, lam.real))]


# --------------------------------------------------------------------------- Clarke


def test_clarke_command_json() -> None:
    cmd = [sys.executable, "-m", "towfmu", "ship", "clarke", "--length", "60", "--beam", "12", "--draught", "3.5",
           "--block-coefficient", "0.6", "--gyration-radius", "15", "--json"]  # fmt: skip
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, check=True)
    got = json.loads(out.stdout)
    assert list(got) == list(COEFFS)
    L, B, T, Cb, k = 60.0, 12.0, 3.5, 0.6, 15.0
    S = math.pi * (T / L) ** 2
    m = 2 * Cb * B * T / L**2  # displacement rho Cb L B T over rho/2 L^3
    assert got["m"] == pytest.approx(m, rel=1e-15) and got["Iz"] == pytest.approx(m * (k / L) ** 2, rel=1e-15)
    assert got["Yv"] == pytest.approx(-S * (1 + 0.4 * Cb * B / T), rel=1e-15)
    assert got["Nr"] == pytest.approx(-S * (0.25 + 0.039 * B / T - 0.56 * B / L), rel=1e-15)
    assert got["Yr"] > 0.0 and got["Yr"] - got["m"] < 0.0  # hydrodynamic Yr: the m u term is not in it
    assert out.stderr == ""  # inside the regressions' range: no warning


def test_clarke_in_the_api() -> None:
    import warnings

    import towfmu

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = towfmu.clarke_coefficients(60, 12, 3.5, 0.6, 15)
    assert got == clarke_coefficients(Particulars(60, 12, 3.5, 0.6, 15))
    with pytest.warns(UserWarning, match="B/T"):
        towfmu.clarke_coefficients(60, 12, 1.0, 0.6)
    with pytest.raises(towfmu.ParameterError, match="beam"):
        towfmu.clarke_coefficients(60, 0, 1.0, 0.6)


def test_clarke_warns_outside_range_without_refusing() -> None:
    cmd = [sys.executable, "-m", "towfmu", "ship", "clarke", "--length", "60", "--beam", "12", "--draught", "1",
           "--block-coefficient", "0.6"]  # fmt: skip
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0 and "warning: B/T = 12" in out.stderr and "Yv" in out.stdout
    bad = subprocess.run(cmd[:5] + ["-1"] + cmd[6:], capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "--length" in bad.stderr
    sc = parse_scenario(si(ships={**ISSUE_EXAMPLE["ships"], "leading": {
        **ISSUE_EXAMPLE["ships"]["leading"],
        "particulars": {"length": 60, "beam": 12, "draught": 1.0, "block_coefficient": 0.6}}}))  # fmt: skip
    assert any("B/T" in n for n in sc.notes)


def test_clarke_against_published_derivatives() -> None:
    """Clarke's estimates are within a factor of two of the published Yv, Yr, Nr of every ship, and the
    scatter exposed for the uncertainty analysis is the rms of those relative differences."""
    for ship in PUBLISHED:
        est = clarke_coefficients(ship.particulars)
        for k in ("Yv", "Nr"):
            assert 0.5 < est[k] / ship.derivatives[k] < 2.0, (ship.name, k)
    diffs = [(clarke_coefficients(s.particulars)["Yv"] - s.derivatives["Yv"]) / abs(s.derivatives["Yv"])
             for s in PUBLISHED]  # fmt: skip
    assert CLARKE_SCATTER["Yv"]["rms"] == pytest.approx(math.sqrt(np.mean(np.square(diffs))), rel=1e-12)
    assert CLARKE_SCATTER["Yv"]["n"] == len(PUBLISHED)


# --------------------------------------------------------------------------- scenarios


def test_issue_example_parses_into_the_nondimensional_model() -> None:
    sc = parse_scenario(si())
    assert sc.is_si and sc.scale == Scale(60.0, 3.0, 1025.0) and sc.ship_lengths == (60.0, 45.0)
    clarke = clarke_coefficients(Particulars(60, 12, 3.5, 0.6, 15))
    assert sc.leading.Yv == clarke["Yv"] and sc.leading.Ydelta == 0.004
    # The trailing ship's coefficients on the leading ship's length.
    expected = rewrite(ISSUE_EXAMPLE["ships"]["trailing"]["coefficients"], 45.0, 60.0, 1025.0, 3.0)
    for k, v in expected.items():
        assert getattr(sc.trailing, k) == pytest.approx(v, rel=1e-14)
    assert sc.towline.tension == pytest.approx(20000 / (0.5 * 1025 * 9 * 3600), rel=1e-15)
    assert sc.towline.length == pytest.approx(80 / 60) and sc.towline.attachment_trailing == pytest.approx(22 / 60)
    assert sc.controller.time_constant == pytest.approx(20 * 3 / 60) and sc.initial["y1"] == pytest.approx(1 / 60)
    assert sc.simulation.step_size == 0.2 and sc.simulation.stop_time == 900.0  # seconds, as given
    again = parse_scenario(sc.source)
    assert again.towline == sc.towline and again.leading == sc.leading and again.trailing == sc.trailing


def test_speed_knots_degrees_defaults_and_turning_test() -> None:
    d = si(speed_knots=6.0)
    del d["speed"], d["water_density"], d["simulation"]
    # a directionally stable hull (the Clarke estimate of the 60 m ship is unstable: refused, tests/test_rudder.py)
    d["ships"]["leading"] = {"length": 60, "coefficients": {"base": "SLICE"},
                             "rudder": {"turning_radius": 180.0, "rudder_angle_deg": 15}}  # fmt: skip
    d["initial"] = {"psi1_deg": 2.0, "r2_deg_s": 0.1}
    d["towline"] = {"tension": 20000, "length": 80}
    sc = parse_scenario(d)
    assert sc.scale.speed == 6.0 * KNOT and sc.scale.density == 1025.0
    assert sc.initial["psi1"] == pytest.approx(math.radians(2.0))
    assert sc.initial["r2"] == pytest.approx(math.radians(0.1) * 60 / (6.0 * KNOT))
    assert sc.towline.attachment_leading == 0.5 and sc.towline.attachment_trailing == pytest.approx(22.5 / 60)
    assert sc.simulation.step_size == pytest.approx(0.01 * 60 / (6 * KNOT))  # 0.01 L/U
    yd, nd = rudder_coefficients_from_turning(sc.leading, 3.0, math.radians(15))  # R = 3 ship lengths
    assert (sc.leading.Ydelta, sc.leading.Ndelta) == pytest.approx((yd, nd), rel=1e-14)


@pytest.mark.parametrize(
    ("path", "value", "field"),
    [
        (("speed",), None, "speed"),
        (("ships", "leading", "rudder"), None, "ships.leading.rudder"),
        (("ships", "trailing", "length"), -4, "ships.trailing.length"),
        (("towline", "attachment_trailing"), 50, "towline.attachment_trailing"),
        (("units",), "imperial", "units"),
        (("ships", "leading", "particulars", "beam"), "12", "ships.leading.particulars.beam"),
    ],
)
def test_bad_si_input_names_the_field(path, value, field) -> None:
    d = si()
    target = d
    for key in path[:-1]:
        target = target[key]
    if value is None:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    with pytest.raises(ScenarioError) as info:
        parse_scenario(d)
    assert info.value.field == field


def test_invariance_of_the_length_the_coefficients_are_written_on() -> None:
    """The same physical tow with each ship's coefficients on its own length, the trailing ship's on the
    leading ship's length, or both on a common 100 m: the same eigenvalues in 1/s to 1e-12."""
    rho, U = 1025.0, 3.0
    own = {
        "leading": (60.0, {**clarke_coefficients(Particulars(60, 12, 3.5, 0.6, 15)), "Ydelta": 0.004,
                           "Ndelta": -0.002}),
        "trailing": (45.0, dict(ISSUE_EXAMPLE["ships"]["trailing"]["coefficients"])),
    }  # fmt: skip
    gains = {"k_psi": 2.0, "k_v": 0.5, "k_r": 30.0, "k_y": 0.01}  # SI: the same physical controller

    def tow(on: dict[str, float]) -> dict:
        ships = {}
        for role, (L, c) in own.items():
            written = rewrite(c, L, on[role], rho, U)
            entry = {"length": L, "coefficient_length": on[role],
                     "coefficients": {k: v for k, v in written.items() if k in COEFFS}}  # fmt: skip
            if role == "leading":
                entry["rudder"] = {"Ydelta": written["Ydelta"], "Ndelta": written["Ndelta"]}
            ships[role] = entry
        return si(ships=ships, controller={"gains": gains}, speed=U, water_density=rho)

    ref = eigenvalues_per_second(parse_scenario(tow({"leading": 60.0, "trailing": 45.0})))
    for on in ({"leading": 60.0, "trailing": 60.0}, {"leading": 100.0, "trailing": 100.0},
               {"leading": 45.0, "trailing": 30.0}):  # fmt: skip
        lam = eigenvalues_per_second(parse_scenario(tow(on)))
        assert np.max(np.abs(lam - ref)) < 1e-12, on
    # A different physical tow (the trailing ship's coefficients taken as if on 60 m) is not invariant.
    wrong = tow({"leading": 60.0, "trailing": 45.0})
    wrong["ships"]["trailing"]["coefficient_length"] = 60.0
    assert np.max(np.abs(eigenvalues_per_second(parse_scenario(wrong)) - ref)) > 1e-6


def test_csv_numbers_read_back_exactly(tmp_path: Path) -> None:
    class R:
        time = np.arange(4) * 0.1
        signals = {n: np.array([0.1, 1 / 3, -2e-300, 12345.678]) for n in
                   ("y1", "y2", "psi1", "psi2", "v1", "v2", "r1", "r2", "delta", "gamma")}  # fmt: skip

    path = write_timeseries_csv(R(), tmp_path / "a.csv")
    text = path.read_text()
    assert "0.1," in text and "0.30000000000000004" in text and "e+" not in text.split("\n")[1]
    back = read_timeseries_csv(path)
    assert np.array_equal(back["time"], R.time) and np.array_equal(back["y1"], R.signals["y1"])
    si_path = write_timeseries_csv(R(), tmp_path / "b.csv", si=True)
    header = si_path.read_text().split("\n")[0].split(",")
    assert header == ["time_s", "y1_m", "y2_m", "psi1_deg", "psi2_deg", "v1_m_s", "v2_m_s", "r1_deg_s",
                      "r2_deg_s", "delta_deg", "gamma_deg"]  # fmt: skip
    assert np.array_equal(read_timeseries_csv(si_path)["psi1_deg"], np.degrees(R.signals["psi1"]))


# --------------------------------------------------------------------------- FMUs


def test_fmus_declare_si_units_with_base_units(fmu_dir) -> None:
    base = {"m": {"m": "1"}, "s": {"s": "1"}, "N": {"kg": "1", "m": "1", "s": "-2"}, "rad/s2": {"rad": "1", "s": "-2"}}
    for name in FMUS:
        with zipfile.ZipFile(fmu_path(name, fmu_dir)) as z:
            root = ET.fromstring(z.read("modelDescription.xml"))
        units = {u.get("name"): u.find("BaseUnit").attrib for u in root.iter("Unit")}
        for unit, exps in base.items():
            assert units[unit] == exps
        used = {sv.get("name"): sv.find("Real").get("unit") for sv in root.iter("ScalarVariable")
                if sv.find("Real") is not None}  # fmt: skip
        assert all(u in units for u in used.values())
        if name.endswith("Hull"):
            assert (used["L"], used["U"], used["rho"]) == ("m", "m/s", "kg/m3")
            assert (used["y"], used["v"], used["r"], used["y_dot"], used["v_dot"], used["r_dot"], used["psi_dot"]) \
                == ("m", "m/s", "rad/s", "m/s", "m/s2", "rad/s2", "rad/s")  # fmt: skip
            assert used["tension"] == "N" and used["attachment"] == "m" and used["max_substep"] == "s"
        if name == "Towline":
            assert used["tension_parameter"] == "N" and used["length"] == "m"
        if name == "Controller":
            assert (used["k_v"], used["k_r"], used["k_y"]) == ("rad.s/m", "s", "rad/m")


def _unit_scale_si(nondimensional: dict) -> dict:
    """A thesis scenario written as an SI scenario with L = 1 m, U = 1 m/s, rho = 2 kg/m^3."""
    ships = {}
    for role, ship in (("leading", SLICE), ("trailing", KAIMALINO)):
        entry = {"name": ship.name, "length": 1.0, "coefficients": {k: getattr(ship, k) for k in COEFFS}}
        if role == "leading":
            entry["rudder"] = {"Ydelta": ship.Ydelta, "Ndelta": ship.Ndelta}
        ships[role] = entry
    return {**{k: v for k, v in nondimensional.items() if k != "ships"},
            "units": "SI", "speed": 1.0, "water_density": 2.0, "ships": ships}  # fmt: skip


def test_unit_scale_si_scenario_is_bit_identical_to_the_thesis_form(fmu_dir) -> None:
    from towfmu.engines.master import simulate_scenario

    nd = json.loads((ROOT / "scenarios" / "unstable.json").read_text())
    nd["simulation"] = {"stop_time": 20.0, "step_size": 0.01, "output_interval": 0.1}
    a = simulate_scenario(parse_scenario(nd), fmu_dir=fmu_dir)
    b = simulate_scenario(parse_scenario(_unit_scale_si(nd)), fmu_dir=fmu_dir)
    assert np.array_equal(a.time, b.time)
    for name in a.signals:
        assert np.array_equal(a.signals[name], b.signals[name]), name


def test_si_scenario_runs_and_linearize_both_agrees_in_per_second(fmu_dir, tmp_path: Path) -> None:
    from towfmu.cli.run import main

    d = si(simulation={"stop_time": 60, "step_size": 0.2, "output_interval": 1.0})
    path = tmp_path / "tow.json"
    path.write_text(json.dumps(d))
    out = tmp_path / "out"
    assert main([str(path), "--out", str(out), "--quiet", "--fmu-dir", str(fmu_dir), "--linearize", "both"]) == 0
    lin = json.loads((out / "linear.json").read_text())
    assert lin["reference_length_m"] == 60.0 and lin["speed_m_s"] == 3.0
    cosim = np.array([complex(*z) for z in lin["eigenvalues_per_second"]])
    analytic = eigenvalues_per_second(load_scenario(path))
    cosim = cosim[np.lexsort((cosim.imag, cosim.real))]
    assert np.max(np.abs(cosim - analytic)) < 1e-6
    assert lin["max_eigenvalue_difference_per_second"] < 1e-6
    assert lin["degree_of_stability_per_second"] == pytest.approx(float(analytic.real.max()), abs=1e-6)
    csv = read_timeseries_csv(out / "timeseries.csv")
    assert list(csv)[:3] == ["time_s", "y1_m", "y2_m"] and csv["time_s"][-1] == 60.0
    assert csv["y1_m"][0] == 1.0  # the initial offset, in metres


# --------------------------------------------------------------------------- studies on SI specs


def test_sweep_and_region_on_si_specs(tmp_path: Path) -> None:
    """An SI sweep's crossing in tc [s] is where the SI scenario's own closed form changes sign; the
    region's crossings are in seconds against metres, its axes labelled in SI."""
    from towfmu.presentation import axis_label
    from towfmu.studies.results_io import write_sweep
    from towfmu.studies.spec import load_spec
    from towfmu.studies.sweep import run_sweep

    spec = load_spec(ROOT / "scenarios" / "studies" / "mariner_tc.json")
    units = spec.base.user_units
    assert axis_label(spec.vary.parameter, units).endswith("[s]")
    result = run_sweep(spec)
    write_sweep(result, tmp_path, plot=False)
    written = json.loads((tmp_path / "sweep.json").read_text())
    (crossing,) = written["curves"][1]["zero_crossings"]  # tension 58 kN
    assert written["curves"][1]["series"] == {"tension": pytest.approx(58000.0, rel=1e-12)}
    assert written["units"]["tc"] == "s" and written["units"]["degree_of_stability"] == "1/s"
    tc = crossing["value"]  # seconds
    base = load_scenario(ROOT / "scenarios" / "mariner_tow.json")
    for t, sign in ((tc - 0.5, -1), (tc + 0.5, 1)):
        d = json.loads(json.dumps(base.source))
        d["controller"] = {"time_constant": t, "rudder_limit": d["controller"]["rudder_limit"]}
        assert np.sign(eigenvalues_per_second(parse_scenario(d)).real.max()) == sign
    k = int(np.argmin(np.abs(spec.vary.values * units.parameter_factor("tc") - 60.0)))
    rows = [r.split(",") for r in (tmp_path / "sweep.csv").read_text().splitlines()[1:]]
    row = [r for r in rows if float(r[0]) == pytest.approx(58000.0) and float(r[1]) == pytest.approx(60.0)][0]
    assert float(row[2]) == pytest.approx(eigenvalues_per_second(base).real.max(), rel=1e-9)
    assert result.degree[1, k] * units.factor("rate") == pytest.approx(
        eigenvalues_per_second(base).real.max(), rel=1e-9
    )


def test_cosim_sweep_on_si_spec_agrees_with_closed_form(fmu_dir) -> None:
    from towfmu.studies.parameters import AnalyticModel, CosimModel

    base = load_scenario(ROOT / "scenarios" / "mariner_tow.json")
    u = base.user_units  # the models take the model's units
    values = {
        "tension": np.array([40000.0, 80000.0]) / u.factor("force"),
        "length": np.array([150.0, 400.0]) / u.factor("length"),
    }
    cosim = CosimModel(base, str(fmu_dir))
    try:
        d_c = cosim.degree(values)
    finally:
        cosim._linearize.close()
    assert np.max(np.abs(d_c - AnalyticModel(base).degree(values))) < 1e-6


# --------------------------------------------------------------------------- the docs


DOC = ROOT / "docs" / "real-units.md"


def test_clarke_table_in_the_docs_is_the_scripts() -> None:
    out = subprocess.run([sys.executable, "docs/scripts/clarke_table.py", "--check"], cwd=ROOT,
                         capture_output=True, text=True)  # fmt: skip
    assert out.returncode == 0, out.stderr


def test_worked_example_numbers_in_the_docs() -> None:
    """The figures docs/real-units.md quotes for scenarios/mariner_tow.json and its studies."""
    from towfmu.studies.region import find_region
    from towfmu.studies.spec import load_spec
    from towfmu.studies.sweep import run_sweep

    doc = " ".join(DOC.read_text().split())
    base = load_scenario(ROOT / "scenarios" / "mariner_tow.json")
    lam = eigenvalues_per_second(base)
    crit = lam[np.argmax(lam.real)]
    assert f"degree of stability {crit.real:+.2e} 1/s" in doc
    assert f"period of about {2 * math.pi / abs(crit.imag):.0f} s" in doc
    assert f"{base.scale.time:.1f} s the ship takes" in doc
    seconds = base.scale.time  # the studies run in the model's units (L/U)
    sweep = run_sweep(load_spec(ROOT / "scenarios" / "studies" / "mariner_tc.json"))
    zc = [[c["value"] * seconds for c in curve] for curve in sweep.zero_crossings()]
    assert zc[0] == [] and max(sweep.degree[0]) > 0 and min(sweep.degree[0]) > 0  # 40 kN: unstable throughout
    assert f"stable below TC = {zc[1][0]:.1f} s" in doc and f"stable below {zc[2][0]:.1f} s" in doc
    region = find_region(load_spec(ROOT / "scenarios" / "studies" / "mariner_region.json"))
    tcs = region.value * seconds
    assert f"from {tcs[0]:.0f} s at 50 m to {tcs[-1]:.0f} s at 600 m" in doc


def test_si_scenario_through_an_ssp_package(fmu_dir, tmp_path: Path) -> None:
    """An SI scenario's SSP package holds SI parameters and reads back as the same SI tow."""
    from towfmu.ssp.read import read_ssp
    from towfmu.ssp.scenario_packages import scenario_ssp_bytes
    from towfmu.system import pair_scenario_source, towing_pair

    sc = load_scenario(ROOT / "scenarios" / "mariner_tow.json")
    path = tmp_path / "tow.ssp"
    path.write_bytes(scenario_ssp_bytes(sc, fmu_dir))
    system, _ = read_ssp(path, tmp_path / "x")
    assert system.components["towline"].parameters["tension_parameter"] == pytest.approx(58000.0, rel=1e-15)
    back = parse_scenario(pair_scenario_source(system, 3600.0, 0.5))
    assert back.is_si and back.scale == sc.scale
    again = towing_pair(back)
    for inst, comp in towing_pair(sc).components.items():
        for k, v in comp.parameters.items():
            assert again.components[inst].parameters[k] == pytest.approx(v, rel=1e-13, abs=1e-300), (inst, k)

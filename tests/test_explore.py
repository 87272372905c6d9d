"""towfmu explore without a browser: the explorer's state against the closed form and the margins,
SI against its nondimensional twin, deep links, Export reproduced by towfmu run, the simulation
child (progress, cancel) against towfmu run's time series, and the command's bad input."""

from __future__ import annotations

import json
import subprocess
import sys
import threading

import numpy as np
import pytest

from towfmu.api import load_scenario
from towfmu.errors import ScenarioError
from towfmu.explore.state import Explorer
from towfmu.linear.stability import analytic_jacobian
from towfmu.nonlinear.margins import compute_margins
from towfmu.scenario import parse_scenario
from towfmu.scenario.schema import nondimensional_twin

pytest.importorskip("bokeh")


@pytest.fixture(scope="module")
def unstable():
    return Explorer(load_scenario("unstable"))


@pytest.fixture(scope="module")
def tug():
    return Explorer(load_scenario("tug_barge"))


def test_controls_and_ranges_hold_the_nearest_crossings(unstable):
    ex = unstable
    assert list(ex.controls) == ["tc", "tension", "length", "xp1", "xp2"]
    m = compute_margins(ex.original, hopf=False)
    for name, c in ex.controls.items():
        assert c.start < c.value < c.end
        g = m.margins[name]
        for cross in (g.below, g.above):
            if cross is not None and name in ("xp1", "xp2"):  # the whole attachment range
                assert (c.start, c.end) == (0.0, 1.0) and c.start < cross.value < c.end
            elif cross is not None:  # well inside: a factor 1.5 from either end
                assert 1.5 * c.start < cross.value < c.end / 1.5


def test_verdict_is_the_closed_form_on_each_side_of_the_critical_tc():
    ex = Explorer(load_scenario("unstable"))
    tc = compute_margins(ex.original, hopf=False).margins["tc"].below.value
    for factor, word in ((0.98, "stable"), (1.02, "unstable")):
        ex.set_values({"tc": tc * factor})
        v = ex.verdict()
        ref = np.linalg.eigvals(analytic_jacobian(load_scenario("unstable", time_constant=tc * factor)))
        assert v.verdict == word and v.text.startswith(f"{word}: degree of stability ")
        assert v.degree == pytest.approx(ref.real.max(), rel=1e-9)
        assert v.text.endswith(" per L/U")


def test_si_verdict_equals_its_nondimensional_twin_times_u_over_l(tug):
    sc = tug.original
    v = tug.verdict()
    twin = np.linalg.eigvals(analytic_jacobian(nondimensional_twin(sc))).real.max()
    assert v.degree == pytest.approx(twin * sc.scale.speed / sc.scale.length, rel=1e-9)
    assert v.text.endswith(" 1/s")
    assert tug.controls["length"].unit == "m" and tug.controls["tension"].unit == "N"
    assert tug.controls["speed"].value == pytest.approx(6 * 0.514444, rel=1e-5)


def test_speed_rescales_the_model_as_a_reparsed_scenario(tug):
    ex = Explorer(tug.original)
    ex.set_values({"speed": 2.5})
    src = json.loads(json.dumps(tug.original.source))
    src["speed"] = 2.5
    ref = np.linalg.eigvals(analytic_jacobian(parse_scenario(src))).real.max() * 2.5 / 32.0
    assert ex.verdict().degree == pytest.approx(ref, rel=1e-9)
    x, lam = ex.path("speed", 5)
    k = int(np.argmin(abs(x - 2.5)))
    ex2 = Explorer(tug.original)
    ex2.set_values({"speed": float(x[k])})
    assert lam[k].real == pytest.approx(ex2.verdict().degree, rel=1e-9)


def test_path_and_map_agree_with_the_verdict(unstable):
    ex = Explorer(unstable.original)
    x, lam = ex.path("tc", 7)
    for xi, li in zip(x[[0, -1]], lam[[0, -1]], strict=True):
        ex.set_values({"tc": float(xi)})
        assert li.real == pytest.approx(ex.verdict().degree, rel=1e-9)
    m = ex.stability_map("tc", "length", 9)
    ex.set_values({"tc": float(m.x[3]), "length": float(m.y[5])})
    assert m.degree[5, 3] == pytest.approx(ex.verdict().degree, rel=1e-9)
    assert m.classical is not None and m.classical.shape == (9, 9)
    with pytest.raises(ScenarioError):
        ex.stability_map("tc", "tc")


def test_deep_link_values_and_bad_values(unstable):
    ex = Explorer(unstable.original)
    ex.set_values({"TC": "1.05", "l": "1.3"})
    assert ex.values["tc"] == 1.05 and ex.values["length"] == 1.3
    assert "tc=1.05" in ex.query() and "length=1.3" in ex.query()
    with pytest.raises(ScenarioError, match="speed"):
        ex.set_values({"speed": 2})  # a nondimensional scenario has no speed control
    with pytest.raises(ScenarioError, match="number"):
        ex.set_values({"tc": "fast"})
    with pytest.raises(ScenarioError):
        ex.set_values({"length": -1})
    assert ex.values["length"] == 1.3  # nothing changed


def test_export_is_the_scenario_with_the_current_values(unstable, tmp_path):
    ex = Explorer(unstable.original)
    ex.set_values({"tc": 1.05, "length": 1.3})
    data = json.loads(ex.export_json())
    sc = parse_scenario(data)
    assert sc.controller.time_constant == 1.05 and sc.towline.length == 1.3
    ref = load_scenario("unstable", time_constant=1.05, length=1.3)
    assert np.array_equal(analytic_jacobian(sc), analytic_jacobian(ref))


def _short(name: str, **values) -> Explorer:
    ex = Explorer(load_scenario(name, stop_time=20.0))
    if values:
        ex.set_values(values)
    return ex


def test_simulate_equals_towfmu_run_of_the_export(tmp_path):
    from towfmu.explore.simulation import SimulationRun
    from towfmu.output.results import read_timeseries_csv

    ex = _short("unstable", tc=1.05, length=1.3)
    path = tmp_path / "exported.json"
    path.write_text(ex.export_json())
    fractions, out = [], {}
    run = SimulationRun(ex.export_json(), fractions.append, out.update)
    cmd = [sys.executable, "-m", "towfmu", "run", str(path), "--out", str(tmp_path / "run"), "--no-plots",
           "--quiet", "--no-linearize"]  # fmt: skip
    assert subprocess.run(cmd, capture_output=True, text=True).returncode == 0
    run.wait(120)
    assert out["completed"] and fractions and fractions[-1] == 1.0
    csv = read_timeseries_csv(tmp_path / "run" / "timeseries.csv")
    assert np.array_equal(out["time"], csv["time"])
    for name in ("y1", "y2", "psi1", "psi2", "delta", "gamma"):
        assert np.array_equal(out["signals"][name], csv[name]), name


def test_cancel_stops_the_run_and_keeps_the_rows():
    from towfmu.explore.simulation import SimulationRun

    ex = Explorer(load_scenario("unstable", stop_time=2000.0))
    started, out = threading.Event(), {}
    run = SimulationRun(ex.export_json(), lambda f: started.set(), out.update)
    assert started.wait(60)
    run.cancel()
    run.wait(60)
    assert out["completed"] is False and "interrupted at t = " in out["message"]
    assert 0 < out["time"][-1] < 2000.0 and len(out["time"]) == len(out["signals"]["y1"])


@pytest.mark.parametrize(
    "args, field",
    [(["no_such_scenario.json"], "no_such_scenario"), (["unstable", "--port", "70000"], "--port")],
)
def test_bad_input_is_one_line_and_exit_2(args, field):
    r = subprocess.run([sys.executable, "-m", "towfmu", "explore", *args, "--no-browser"], capture_output=True,
                       text=True, timeout=60)  # fmt: skip
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and field in lines[0]


def _registry_has_chains() -> bool:
    import towfmu.studies.parameters as registry

    return hasattr(registry, "scenario_parameters")


def _chain3():
    try:
        sc = load_scenario("chain3")
    except ScenarioError:
        pytest.skip("no bundled chain scenario (chains, issue 20, not merged yet)")
    if not _registry_has_chains():
        pytest.skip("the study-parameter registry has no chains yet (issue 20's studies)")
    return sc


def test_a_chain_before_the_registry_has_chains_is_refused_in_one_line():
    if _registry_has_chains():
        pytest.skip("the registry has chains: the explorer shows them")
    r = subprocess.run([sys.executable, "-m", "towfmu", "explore", "chain3", "--no-browser"], capture_output=True,
                       text=True, timeout=60)  # fmt: skip
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert lines[0].startswith("error: ships: a chain of 3 ships: towfmu explore supports a pair"), lines


def test_a_chain_has_each_line_as_controls_and_its_values_go_to_the_source():
    from towfmu.studies.parameters import AnalyticModel

    sc = _chain3()
    ex = Explorer(sc)
    assert {"towlines[0].length", "towlines[1].length", "towlines[1].tension"} <= set(ex.controls)
    v0 = ex.verdict()
    assert len(v0.eigenvalues) == 4 * sc.n_ships
    ex.set_values({"towlines[1].length": 1.7, "l": 1.4})  # "l": the first line, by the pair's alias
    data = json.loads(ex.export_json())
    assert data["towlines"][1]["length"] == 1.7 and data["towlines"][0]["length"] == 1.4
    ref = np.linalg.eigvals(AnalyticModel(parse_scenario(data)).matrices({})).real.max()
    assert ex.verdict().degree == pytest.approx(ref, rel=1e-12)
    assert "towlines[1].length=1.7" in ex.query()
    x, lam = ex.path("towlines[1].length", 5)
    assert lam.shape == (5,) and x[0] == ex.controls["towlines[1].length"].start


def test_fixed_gains_are_four_controls_and_the_same_tow_as_its_tc():
    tc = load_scenario("unstable")
    gains = dict(zip(("k_psi", "k_v", "k_r", "k_y"), tc.controller.resolved_gains(tc.leading), strict=True))
    ex = Explorer(load_scenario("unstable", gains=gains))
    assert list(ex.controls)[:4] == ["gain.k_psi", "gain.k_v", "gain.k_r", "gain.k_y"] and "tc" not in ex.controls
    assert ex.verdict().degree == pytest.approx(Explorer(tc).verdict().degree, rel=1e-12)
    x, lam = ex.path("gain.k_y", 5)  # batched over the gain = re-read with that gain
    one = Explorer(load_scenario("unstable", gains={**gains, "k_y": float(x[3])}))
    assert lam[3].real == pytest.approx(one.verdict().degree, rel=1e-12)
    m = ex.stability_map("gain.k_psi", "length", 5)
    ex.set_values({"gain.k_psi": float(m.x[2]), "length": float(m.y[4])})
    assert m.degree[4, 2] == pytest.approx(ex.verdict().degree, rel=1e-12)
    data = json.loads(ex.export_json())
    assert data["controller"]["gains"]["k_psi"] == float(m.x[2]) and "time_constant" not in data["controller"]


@pytest.mark.parametrize("name, overrides", [("unstable", {}), ("tug_barge", {}), ("stable", {"gains": "fixed"})])
def test_the_page_builds_for_each_kind_of_scenario(name, overrides):
    from bokeh.document import Document

    from towfmu.explore.app import make_document

    sc = load_scenario(name)
    if overrides:
        g = sc.controller.resolved_gains(sc.leading)
        sc = load_scenario(name, gains=dict(zip(("k_psi", "k_v", "k_r", "k_y"), g, strict=True)))
    doc = Document()
    make_document(doc, Explorer(sc), arguments={"length": "1.3" if not sc.is_si else "160", "bogus": "1"})
    divs = [m for m in doc.models if type(m).__name__ == "Div"]
    verdict = next(d.text for d in divs if 'id="verdict"' in d.text)
    assert ">stable: degree of stability" in verdict or ">unstable: degree of stability" in verdict
    assert any("error: bogus: not a control" in d.text for d in divs)
    assert doc.get_model_by_name("map-point").data["y"] == [1.3 if not sc.is_si else 160.0]


def test_the_server_serves_its_own_scripts_warns_for_another_host_and_stops_on_ctrl_c():
    import re
    import urllib.request

    from towfmu.explore.browser import serve

    with serve("unstable", extra=("--host", "0.0.0.0")) as info:
        assert re.fullmatch(r"serving on http://127\.0\.0\.1:\d+/", info["line"])
        page = urllib.request.urlopen(info["url"] + "?tc=1.0", timeout=30).read().decode()
        refs = re.findall(r'(?:src|href)="([^"]+)"', page)
        assert refs and all(r.startswith("/static/") for r in refs), refs
        assert "cdn" not in page.lower() and "https://" not in page
        for r in refs[:2]:  # and they are really there
            assert urllib.request.urlopen(info["url"].rstrip("/") + r, timeout=30).status == 200
    assert info["returncode"] in (0, 130)
    err = info["process"].stderr.read()
    assert "warning: --host 0.0.0.0: the explorer is reachable from other machines" in err


def test_a_simulation_that_cannot_run_says_why_in_one_line(tmp_path):
    from towfmu.explore.simulation import SimulationRun

    out = {}
    run = SimulationRun(_short("unstable").export_json(), lambda f: None, out.update, str(tmp_path / "no_fmus"))
    run.wait(60)
    assert "error" in out and "\n" not in out["error"] and "FMU" in out["error"], out


def test_the_same_tow_in_three_units_gives_the_same_page():
    """tests/test_units_boundary.py's tow written nondimensionally and in SI at two scales: the same
    controls, verdict, path and map, each in its units (the test's own table of factors)."""
    from test_units_boundary import ND, VARIANTS, scenario_dict

    pages = {}
    for v in VARIANTS:
        ex = Explorer(parse_scenario(scenario_dict(v)))
        ex.set_values({"tc": 1.1 * v.factor("time"), "length": 1.3 * v.factor("length")})
        x, lam = ex.path("length", 9)
        m = ex.stability_map("tc", "xp2", 7)
        pages[v] = (ex, x, lam, m)
    ex0, x0, lam0, m0 = pages[ND]
    for v, (ex, x, lam, m) in pages.items():
        kinds = {"tc": "time", "tension": "force", "length": "length", "xp1": "length", "xp2": "length"}
        for name, kind in kinds.items():
            c, c0 = ex.controls[name], ex0.controls[name]
            if name != "xp2":  # the trailing ship's own length sets the xp2 range
                assert (c.start, c.end) == pytest.approx((c0.start * v.factor(kind), c0.end * v.factor(kind)), rel=1e-9)
            assert ex.values[name] == pytest.approx(ex0.values[name] * v.factor(kind), rel=1e-12)
        r = v.factor("rate")
        assert ex.verdict().degree == pytest.approx(ex0.verdict().degree * r, rel=1e-9)
        assert ex.verdict().verdict == ex0.verdict().verdict
        assert x == pytest.approx(x0 * v.factor("length"), rel=1e-12)
        assert lam.real == pytest.approx(lam0.real * r, rel=1e-7, abs=1e-12 * r)
        assert m.x == pytest.approx(m0.x * v.factor("time"), rel=1e-12)
        if v is not ND and v.L2 == v.L:
            assert m.degree == pytest.approx(m0.degree * r, rel=1e-7, abs=1e-12 * r)
        assert ex.verdict().text.split(":")[0] == ex0.verdict().text.split(":")[0]
        assert ex.verdict().text.endswith(" 1/s" if v.si else " per L/U")


def test_si_export_keeps_the_values_in_si_and_reads_back_to_the_same_verdict(tug):
    ex = Explorer(tug.original)
    ex.set_values({"tension": 150000, "length": 180, "speed": 3.5, "tc": 12})
    data = json.loads(ex.export_json())
    assert data["units"] == "SI" and data["speed"] == 3.5 and data["controller"]["time_constant"] == 12
    assert data["towline"]["tension"] == 150000 and data["towline"]["length"] == 180
    again = Explorer(parse_scenario(data))
    assert again.verdict().degree == pytest.approx(ex.verdict().degree, rel=1e-12)
    assert again.values == pytest.approx(ex.values, rel=1e-12)


def test_a_port_in_use_is_one_line_and_exit_2():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = subprocess.run([sys.executable, "-m", "towfmu", "explore", "unstable", "--port", str(port), "--no-browser"],
                           capture_output=True, text=True, timeout=60)  # fmt: skip
    assert (
        r.returncode == 2
        and r.stderr.strip() == f"error: --port: cannot listen on 127.0.0.1:{port}: Address already in use"
    )

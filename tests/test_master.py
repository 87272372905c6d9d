"""The co-simulation master: accuracy against the monolithic reference, the exchange
order, the verdicts of the thesis' cases, early stops, output times, algebraic loops."""

from __future__ import annotations

import copy
import re

import numpy as np
import pytest

from towfmu.engines.master import simulate_scenario
from towfmu.engines.reference import solve_reference
from towfmu.errors import SimulationError
from towfmu.master import Execution, simulate
from towfmu.physics.ships import KAIMALINO, SLICE
from towfmu.scenario import GAIN_NAMES, load_scenario, parse_scenario
from towfmu.system import Component, Connection, SystemDescription, towing_pair

SIGNALS = ("y1", "y2", "psi1", "psi2")
STEPS = (0.04, 0.02, 0.01, 0.005)
STOP = 200.0


def max_relative_error(result, reference):
    """Max over y1, y2, psi1, psi2 of max |co - ref| / max |ref| on the recorded times."""
    assert np.array_equal(result.time, reference.time)
    return max(float(np.max(np.abs(result[s] - reference[s])) / np.max(np.abs(reference[s]))) for s in SIGNALS)


@pytest.fixture(scope="module")
def scenario(scenarios_dir):
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = load_scenario(scenarios_dir / f"{name}.json")
        return cache[name]

    return get


@pytest.fixture(scope="module")
def run(fmu_dir, scenario):
    """run(name, algorithm, h) -> (result, error against the reference), cached per module."""
    cache = {}

    def get(name, algorithm, h):
        key = (name, algorithm, h)
        if key not in cache:
            sc = scenario(name).with_changes(stop_time=STOP)
            result = simulate_scenario(sc, fmu_dir=fmu_dir, algorithm=algorithm, step_size=h, output_interval=0.04)
            assert result.completed, result.message
            reference = solve_reference(sc, t_eval=result.time)
            assert reference.completed
            cache[key] = (result, max_relative_error(result, reference))
        return cache[key]

    return get


# ----------------------------------------------------------------------------- (a) convergence


@pytest.mark.parametrize("name", ["stable", "unstable"])
def test_gauss_seidel_first_order(run, name):
    errors = np.array([run(name, "gauss-seidel", h)[1] for h in STEPS])
    orders = np.log2(errors[:-1] / errors[1:])
    print(f"\n{name} gauss-seidel errors {errors} orders {orders}")
    assert np.all(orders >= 0.9), (errors, orders)
    assert np.all(orders <= 1.2), (errors, orders)  # first order, not better


@pytest.mark.parametrize("algorithm", ["second-order", "predictor-corrector"])
@pytest.mark.parametrize("name", ["stable", "unstable"])
def test_second_order_second_order(run, name, algorithm):
    errors = np.array([run(name, algorithm, h)[1] for h in STEPS])
    orders = np.log2(errors[:-1] / errors[1:])
    print(f"\n{name} {algorithm} errors {errors} orders {orders}")
    assert errors[0] < 1e-3
    assert np.all(orders >= 1.8), (errors, orders)
    # ... and it beats Gauss-Seidel by far at every step size
    assert all(run(name, algorithm, h)[1] < 0.05 * run(name, "gauss-seidel", h)[1] for h in STEPS)


def test_derivative_extrapolation_needs_declared_derivatives(fmu_dir, scenario):
    """Second-order reads the rates the model descriptions declare (FMI ``derivative``); a hull
    whose FMU declared none is refused with a message naming it and the way out."""
    with Execution(towing_pair(scenario("stable")), fmu_dir) as ex:
        c = ex.coupling
        declared = {n.name: (n.rates.names, [n.outputs.names[i] for i, _ in n.extrapolated]) for n in c.dynamic}
        assert declared == {
            "leading": (("y_dot", "psi_dot", "v_dot", "r_dot"), ["y", "psi", "v", "r"]),
            "trailing": (("y_dot", "psi_dot"), ["y", "psi"]),  # v2, r2 are recorded, not connected
        }
        lead = c.nodes["leading"]
        lead.missing_rates = ("psi",)  # as if LeadingHull.fmu declared no derivative of psi
        with pytest.raises(SimulationError, match="leading's outputs psi .*'predictor-corrector'"):
            ex.run(1.0, 0.1, "second-order")


def _without_derivatives(src, dst):
    """A copy of an FMU whose model description declares no derivatives (an FMU of another tool,
    or one of towfmu's from an earlier build)."""
    import zipfile

    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = re.sub(r' derivative="\d+"', "", data.decode())
                data = re.sub(r"<Derivatives>.*?</Derivatives>", "", text, flags=re.S).encode()
            zout.writestr(item, data)


def test_fmus_without_derivatives_run_with_the_predictor_corrector(fmu_dir, scenario, tmp_path):
    """The second-order coupling refuses a hull FMU that declares no derivatives, naming the outputs,
    the rebuild and the other masters; the predictor-corrector runs it, with the same numbers."""
    import shutil

    for name in ("TrailingHull", "Towline", "Controller"):
        shutil.copy(fmu_dir / f"{name}.fmu", tmp_path)
    _without_derivatives(fmu_dir / "LeadingHull.fmu", tmp_path / "LeadingHull.fmu")
    system = towing_pair(scenario("unstable"))
    with Execution(system, tmp_path) as ex:
        assert ex.coupling.nodes["leading"].missing_rates == ("y", "psi", "v", "r")
        ex.initialize()
        with pytest.raises(SimulationError, match="leading's outputs y, psi, v, r .*rebuild.*'predictor-corrector'"):
            ex.run(2.0, 0.02, "second-order")
        ours = ex.run(2.0, 0.02, "predictor-corrector")
    assert ours.completed
    theirs = simulate(system, 2.0, 0.02, "predictor-corrector", fmu_dir=fmu_dir)
    for name in theirs.signals:
        np.testing.assert_array_equal(ours[name], theirs[name], err_msg=name)


# ----------------------------------------------------------------------------- (b) other data


def scaled(ship, rng):
    return {k: (v if k == "u" else v * float(rng.uniform(0.8, 1.2))) for k, v in ship.coefficients().items()}


def custom_scenario(base, seed=5):
    rng = np.random.default_rng(seed)
    data = copy.deepcopy(base.source)
    data["name"] = "custom"
    data["ships"] = {"leading": scaled(SLICE, rng), "trailing": scaled(KAIMALINO, rng)}
    data["towline"] = {"tension": 0.008, "length": 0.8, "attachment_leading": 0.4, "attachment_trailing": 0.3}
    data["controller"] = {"time_constant": 0.9, "rudder_limit": 0.4}
    data["initial"] = {"y1": 0.01, "psi2": 0.02, "v1": 0.005, "r2": -0.003}
    return parse_scenario(data)


def test_other_ships_and_towing_parameters(fmu_dir, scenario):
    sc = custom_scenario(scenario("stable")).with_changes(stop_time=STOP)
    result = simulate_scenario(sc, fmu_dir=fmu_dir, algorithm="second-order", step_size=0.02)
    assert result.completed, result.message
    reference = solve_reference(sc, t_eval=result.time)
    error = max_relative_error(result, reference)
    print(f"\ncustom scenario second-order h=0.02: {error:.3g}")
    assert error < 1e-3
    # The reference is not the bundled case: the data changed the answer.
    bundled = solve_reference(scenario("stable").with_changes(stop_time=STOP), t_eval=result.time)
    assert max_relative_error(result, bundled) > 0.1


# ----------------------------------------------------------------------------- (c) exchange order


def geometry_gamma(signals, sc):
    tow = sc.towline
    s = (signals["y2"] + tow.attachment_trailing * np.sin(signals["psi2"]) - signals["y1"]
         + tow.attachment_leading * np.sin(signals["psi1"])) / tow.length  # fmt: skip
    return np.arcsin(s)


def test_gauss_seidel_order_feedthrough_between_hulls(fmu_dir, scenario):
    with Execution(towing_pair(scenario("stable")), fmu_dir) as ex:
        c = ex.coupling
        assert {n.name for n in c.dynamic} == {"leading", "trailing"}
        assert {n.name for n in c.feedthrough} == {"towline", "controller"}
        order = c.order
        assert set(order[:2]) == {"leading", "trailing"} and set(order[2:]) == {"towline", "controller"}


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "second-order"])
def test_recorded_towline_angle_has_no_delay(fmu_dir, scenario, algorithm):
    sc = scenario("unstable")
    h = 0.05
    result = simulate(towing_pair(sc), 20.0, h, algorithm, output_every=1, fmu_dir=fmu_dir)
    assert result.completed
    np.testing.assert_allclose(result["gamma"], geometry_gamma(result.signals, sc), rtol=0, atol=1e-15)
    k = sc.controller.resolved_gains(sc.leading)
    demand = -(k[0] * result["psi1"] + k[1] * result["v1"] + k[2] * result["r1"] + k[3] * result["y1"])
    np.testing.assert_allclose(result["delta"], np.clip(demand, -0.4, 0.4), rtol=0, atol=1e-15)
    assert np.ptp(result["gamma"]) > 1e-3  # it did move


def test_jacobi_towline_angle_one_step_late(fmu_dir, scenario):
    sc = scenario("unstable")
    h = 0.05
    result = simulate(towing_pair(sc), 20.0, h, "jacobi", output_every=1, fmu_dir=fmu_dir)
    assert result.completed
    geo = geometry_gamma(result.signals, sc)
    gamma = result["gamma"]
    assert gamma[0] == pytest.approx(geo[0], abs=1e-15)  # initial propagation
    np.testing.assert_allclose(gamma[1:], geo[:-1], rtol=0, atol=1e-15)  # the angle at t is the geometry at t - h
    assert np.max(np.abs(gamma[1:] - geo[1:])) > 1e-5  # and not the geometry at t


# ----------------------------------------------------------------------------- (d) verdicts


def sign_changes(x):
    s = np.sign(x[np.abs(x) > 0])
    return int(np.sum(s[1:] != s[:-1]))


def quarters_peak(result):
    t, y = result.time, np.abs(result["y1"])
    second = y[(t >= STOP / 4) & (t < STOP / 2)].max()
    last = y[t >= 3 * STOP / 4].max()
    return second, last


def test_stable_case_decays(run):
    result, _ = run("stable", "second-order", 0.01)
    second, last = quarters_peak(result)
    print(f"\nstable: peak |y1| second quarter {second:.3g}, last quarter {last:.3g}")
    assert last < 0.5 * second
    assert sign_changes(result["y1"]) >= 4  # an oscillation, not a creep


def test_unstable_case_grows_in_an_oscillation(run):
    result, _ = run("unstable", "second-order", 0.01)
    second, last = quarters_peak(result)
    print(f"\nunstable: peak |y1| second quarter {second:.3g}, last quarter {last:.3g}")
    assert last > 1.5 * second
    assert sign_changes(result["y1"]) >= 10  # period ~20.7 over 200 time units


def test_appendix_h_runs_to_completion(fmu_dir, scenario):
    sc = scenario("appendix_h")
    result = simulate_scenario(sc, fmu_dir=fmu_dir)
    assert result.completed, result.message
    assert result.stop_time_reached == pytest.approx(sc.simulation.stop_time)
    assert result.time[-1] == pytest.approx(200.0)
    assert all(np.all(np.isfinite(v)) for v in result.signals.values())
    assert max_relative_error(result, solve_reference(sc, t_eval=result.time)) < 1e-2


# ----------------------------------------------------------------------------- (e) early stop


def wrong_sign_scenario(sc):
    """stable.json with its gains negated: the autopilot steers away from the track."""
    data = copy.deepcopy(sc.source)
    data["name"] = "wrong_sign"
    gains = [-g for g in sc.controller.resolved_gains(sc.leading)]
    data["controller"] = {"gains": dict(zip(GAIN_NAMES, gains, strict=True)), "rudder_limit": 0.4}
    return parse_scenario(data)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "second-order", "jacobi"])
def test_early_stop_past_90_degrees(fmu_dir, scenario, algorithm):
    sc = wrong_sign_scenario(scenario("stable"))
    h = 0.01
    result = simulate_scenario(sc, fmu_dir=fmu_dir, algorithm=algorithm, step_size=h)
    assert result.completed is False
    assert "towline" in result.message and "90 degrees" in result.message
    match = re.search(r"t = ([0-9.]+)", result.message)
    assert match, result.message
    t_stop = result.stop_time_reached
    assert float(match.group(1)) == pytest.approx(t_stop, abs=1e-9)
    # The monolithic solution passes 90 degrees at t ~ 6.061: the co-simulation stops within a step or two.
    reference = solve_reference(sc)
    assert reference.completed is False
    t_ref = float(re.search(r"at t = ([0-9.]+)", reference.message).group(1))  # the event time
    assert t_ref - h <= t_stop <= t_ref + 6 * h, (t_stop, t_ref)
    # Data up to then, every output interval; a guard stop records the state at t_stop, a
    # refused step (Jacobi: the towline FMU refuses the step after the one that crossed)
    # ends at the last output time before it (the cached values are half-way through the step).
    times = result.time
    interval = sc.simulation.output_interval
    if result.failure is not None:  # the FMU refused a step (FmuCallError)
        assert t_stop - interval - 1e-9 <= times[-1] <= t_stop
        np.testing.assert_allclose(times, np.arange(len(times)) * interval, atol=1e-9)
    else:
        assert times[-1] == pytest.approx(t_stop)
        np.testing.assert_allclose(times[:-1], np.arange(len(times) - 1) * interval, atol=1e-9)
    assert all(len(v) == len(times) for v in result.signals.values())
    assert abs(result["y1"][-1]) > 1.0  # the leading ship ran off

    # The last row holds the values AT its time: the same as a run that records every step.
    fine = simulate(towing_pair(sc), sc.simulation.stop_time, h, algorithm, output_every=1, fmu_dir=fmu_dir)
    assert fine.message == result.message
    j = int(np.argmin(np.abs(fine.time - times[-1])))
    assert fine.time[j] == pytest.approx(times[-1], abs=1e-9)
    for name, values in result.signals.items():
        assert values[-1] == fine[name][j], (name, values[-1], fine[name][j])


def test_instances_freed_after_an_early_stop(fmu_dir, scenario):
    sc = wrong_sign_scenario(scenario("stable"))
    ex = Execution(towing_pair(sc), fmu_dir)
    with ex:
        ex.initialize()
        result = ex.run(sc.simulation.stop_time, 0.02, "second-order")
    assert not result.completed
    assert all(inst.state == "freed" for inst in ex.instances.values())
    # The process can go on: a normal run after it.
    after = simulate_scenario(scenario("stable").with_changes(stop_time=10.0), fmu_dir=fmu_dir, step_size=0.02)
    assert after.completed and after.time[-1] == pytest.approx(10.0)


# ----------------------------------------------------------------------------- (f) output interval


@pytest.mark.parametrize("h,interval", [(0.02, 0.1), (0.01, 0.5), (0.05, 0.05)])
def test_output_interval(fmu_dir, scenario, h, interval):
    sc = scenario("stable").with_changes(stop_time=10.0, step_size=h, output_interval=interval)
    result = simulate_scenario(sc, fmu_dir=fmu_dir)
    n = int(round(10.0 / interval))
    assert len(result.time) == n + 1
    np.testing.assert_allclose(result.time, np.arange(n + 1) * interval, rtol=0, atol=1e-12)
    assert result.n_steps == int(round(10.0 / h))


# ----------------------------------------------------------------------------- (g) algebraic loop


def test_algebraic_loop_is_refused(fmu_dir):
    comps = {"towline": Component("Towline", {"length": 1.0}), "controller": Component("Controller", {"k_y": 1.0})}
    loop = (
        Connection(("towline", "gamma"), ("controller", "psi1")),
        Connection(("controller", "delta"), ("towline", "y1")),
    )
    with pytest.raises(SimulationError) as info:
        Execution(SystemDescription(comps, loop, name="loop"), fmu_dir)
    message = str(info.value)
    assert "algebraic loop" in message
    assert "towline" in message and "controller" in message
    assert re.search(r"(towline -> controller -> towline)|(controller -> towline -> controller)", message)

    # Without the back edge it is a chain: towline before controller, and it runs.
    chain = SystemDescription(comps, loop[:1], signals={"delta": ("controller", "delta")}, name="chain")
    with Execution(chain, fmu_dir) as ex:
        assert [n.name for n in ex.coupling.feedthrough] == ["towline", "controller"]
        ex.initialize()
        result = ex.run(1.0, 0.1, "gauss-seidel")
    assert result.completed


# ----------------------------------------------------------------------------- (f) the docs' accuracy table

ACCURACY_ROW = re.compile(r"^\| (stable|unstable) \| (gauss-seidel|second-order|predictor-corrector) \| (.+) \|$", re.M)


def test_docs_accuracy_table_is_these_runs(run):
    """docs/validation.md's table of the master against the reference is exactly these errors and
    orders, at the precision printed (the same runs as the convergence tests above, cached)."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "validation.md").read_text(encoding="utf-8")
    header = "| scenario | master | " + " | ".join(f"h = {STEPS[0]:g}" if i == 0 else f"{h:g}" for i, h in
                                                  enumerate(STEPS)) + " | order |"  # fmt: skip
    assert header in text, header
    rows = {(m.group(1), m.group(2)): [c.strip() for c in m.group(3).split("|")] for m in ACCURACY_ROW.finditer(text)}
    algorithms = ("gauss-seidel", "second-order", "predictor-corrector")
    assert set(rows) == {(n, a) for n in ("stable", "unstable") for a in algorithms}
    for (name, algorithm), cells in rows.items():
        errors = np.array([run(name, algorithm, h)[1] for h in STEPS])
        orders = np.log2(errors[:-1] / errors[1:])
        printed = [float(c) for c in cells[: len(STEPS)]]
        # each printed error is the computed one rounded to 3 digits (half a unit of the last digit)
        ulp = [10.0 ** (np.floor(np.log10(p)) - 2) for p in printed]
        assert all(abs(p - e) <= 0.5001 * u for p, e, u in zip(printed, errors, ulp, strict=True)), (
            name,
            algorithm,
            cells,
            errors,
        )
        printed_orders = [float(o) for o in cells[-1].split(",")]
        assert np.all(np.abs(np.array(printed_orders) - orders) <= 0.005001), (name, algorithm, cells, orders)

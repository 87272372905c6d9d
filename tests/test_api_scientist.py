"""The Python API as scientists expect it (issue 23): self-describing results, python-control
interop, every command in the API, validation, doctested examples."""

from __future__ import annotations

import doctest
import json
import math

import numpy as np
import pytest

import towfmu
from towfmu.errors import ScenarioError
from towfmu.linear.state_space import feedback_row
from towfmu.presentation.result_view import MAX_REPR, ResultView

# --------------------------------------------------------------------------- python-control


def test_open_loop_closed_in_python_control_recovers_the_closed_loop() -> None:
    """Closing loop="open" with the scenario's gains in python-control gives loop="closed"'s
    eigenvalues: exactly for the closed form, to the extractor's accuracy for the co-simulation."""
    control = pytest.importorskip("control")
    sc = towfmu.load_scenario("unstable")
    k = feedback_row(sc)
    for method, tol in (("analytic", 1e-12), ("cosim", 1e-9)):
        op = towfmu.linearize(sc, method=method, loop="open")
        closed = towfmu.linearize(sc, method=method)
        sys = op.to_control()
        assert list(sys.state_labels) == list(towfmu.STATE_ORDER) and list(sys.input_labels) == ["delta"]
        assert np.array_equal(op.C, np.eye(8)) and np.array_equal(op.D, np.zeros((8, 1)))
        loop = control.feedback(sys, k)  # u = -k y, y = x
        got = np.sort_complex(np.linalg.eigvals(loop.A))
        want = np.sort_complex(closed.eigenvalues)
        assert np.max(np.abs(got - want)) < tol, method
    # the co-simulation's rudder column (the FMUs perturbed) is the closed form's (C1v, C1r)
    b_cosim = towfmu.linearize(sc, loop="open").B
    b_form = towfmu.linearize(sc, method="analytic", loop="open").B
    assert np.max(np.abs(b_cosim - b_form)) < 1e-8 * np.max(np.abs(b_form))
    assert b_form[towfmu.STATE_ORDER.index("v1"), 0] != 0.0 and b_form[0, 0] == 0.0  # the trailing ship: none


def test_closed_loop_model_has_no_input_and_named_states() -> None:
    pytest.importorskip("control")
    lin = towfmu.linearize("unstable", method="analytic")
    sys = lin.to_control()
    assert lin.B.shape == (8, 0) and sys.ninputs == 0 and sys.nstates == 8
    assert np.allclose(np.sort_complex(sys.poles()), np.sort_complex(lin.eigenvalues), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["chain3", "tandem_tow"])
def test_chain_open_loop_closed_in_python_control_recovers_the_closed_loop(name: str) -> None:
    """A chain of 3 ships (chain3 nondimensional, tandem_tow SI): loop="open" has the rudder as its
    input and named states in the chain's order; closing it with the scenario's gains in
    python-control gives loop="closed"'s eigenvalues (the closed form to round-off, the
    co-simulation to its extractor's accuracy), and the FMUs' rudder column is the closed form's."""
    control = pytest.importorskip("control")
    from towfmu.names import chain_state_order

    sc = towfmu.load_scenario(name)
    order = list(chain_state_order(3))
    k = feedback_row(sc)
    assert k.shape == (1, 12) and k[0, order.index("y1")] != 0.0 and not np.any(k[0, 4:])
    forms = {}
    for method, tol in (("analytic", 1e-12), ("cosim", 1e-8)):
        op = forms[method] = towfmu.linearize(sc, method=method, loop="open")
        closed = towfmu.linearize(sc, method=method)
        sys = op.to_control()
        assert list(sys.state_labels) == order and list(sys.input_labels) == ["delta"]
        assert np.array_equal(op.C, np.eye(12)) and np.array_equal(op.D, np.zeros((12, 1)))
        loop = control.feedback(sys, k)  # u = -k y, y = x
        got = np.sort_complex(np.linalg.eigvals(loop.A))
        want = np.sort_complex(closed.eigenvalues)
        assert np.max(np.abs(got - want)) < tol * max(1.0, np.max(np.abs(want))), method
    b_form, b_cosim = forms["analytic"].B, forms["cosim"].B
    assert np.max(np.abs(b_cosim - b_form)) < 1e-8 * np.max(np.abs(b_form))
    assert np.flatnonzero(b_form[:, 0]).tolist() == [order.index("v1"), order.index("r1")]  # ship 1's rudder only
    # the closed loop A - B k is the chain's closed form, independently assembled
    from towfmu.linear.chain_stability import chain_analytic_jacobian

    assert np.max(np.abs(forms["analytic"].A - b_form @ k - chain_analytic_jacobian(sc))) < 1e-12


# --------------------------------------------------------------------------- self-describing results


@pytest.fixture(scope="module")
def results() -> dict[str, ResultView]:
    """One of each result (quick cases)."""
    out: dict[str, ResultView] = {
        "simulation": towfmu.simulate("unstable", stop_time=2),
        "linear": towfmu.linearize("unstable", method="analytic", loop="open"),
        "stability": towfmu.stability_report("unstable", method="analytic", margins=False),
        "sweep": towfmu.sweep({"base": "unstable", "vary": {"parameter": "tc", "values": [0.5, 1.0, 2.0]}}),
        "region": towfmu.stability_region(
            {
                "base": "unstable",
                "x": {"parameter": "length", "values": [1.0, 2.0]},
                "y": {"parameter": "tc", "start": 0.2, "stop": 4.0, "step": 0.2},
            },
            workers=1,
        ),  # fmt: skip
        "hopf": towfmu.hopf_points("unstable"),
        "uncertainty": towfmu.uncertainty("stable", spread=0.1, samples=300, tc_samples=0, seed=3),
        "limit_cycle": towfmu.limit_cycle("stable", engine="reference", max_time=150, hopf=False),
        "design": towfmu.design_autopilot(
            {"base": "unstable", "effort": {"pole_placement_time_constant": 1.2}, "starts": 1, "candidates": 8}
        ),  # fmt: skip
    }
    return out


KINDS = ["simulation", "linear", "stability", "sweep", "region", "hopf", "uncertainty", "limit_cycle", "design"]


@pytest.mark.parametrize("kind", KINDS)
def test_every_result_describes_itself(results: dict[str, ResultView], kind: str) -> None:
    r = results[kind]
    assert isinstance(r, ResultView)
    assert len(repr(r)) <= MAX_REPR and type(r).__name__ in repr(r)
    html = r._repr_html_()
    assert html.startswith("<table") and "<tr>" in html
    units = r.units
    assert units and all(isinstance(v, str) for v in units.values())
    text = json.dumps(r.to_json_dict())  # plain JSON types all the way down
    assert json.loads(text)
    df = r.to_pandas()
    assert len(df) >= 1
    assert r == r and not (r != r)
    with pytest.raises(TypeError):
        hash(r)


#: Every API call on a chain (chain3, 3 ships): quick cases.
CHAIN_CALLS = {
    "simulation": lambda: towfmu.simulate("chain3", stop_time=5),
    "linear": lambda: towfmu.linearize("chain3", method="analytic", loop="open"),
    "linear_cosim": lambda: towfmu.linearize("chain3"),
    "stability": lambda: towfmu.stability_report("chain3", method="analytic"),
    "sweep": lambda: towfmu.sweep({"base": "chain3", "vary": {"parameter": "tc", "values": [0.5, 1.0, 2.0]}}),
    "region": lambda: towfmu.stability_region(
        {
            "base": "chain3",
            "x": {"parameter": "length", "values": [1.0, 2.0]},
            "y": {"parameter": "tc", "start": 0.2, "stop": 4.0, "step": 0.4},
        },
        workers=1,
    ),  # fmt: skip
    "hopf": lambda: towfmu.hopf_points("chain3"),
    "uncertainty": lambda: towfmu.uncertainty("chain3", spread=0.1, samples=50, tc_samples=0, seed=3),
    "limit_cycle": lambda: towfmu.limit_cycle("chain3", engine="reference", max_time=30, hopf=False),
    "design": lambda: towfmu.design_autopilot(
        {"base": "chain3", "effort": {"pole_placement_time_constant": 1.2}, "starts": 1, "candidates": 4}
    ),  # fmt: skip
    "session": lambda: _session_on_chain(),
}


def _session_on_chain() -> ResultView:
    with towfmu.Session() as s:
        s.simulate("chain3", stop_time=1)
        return s.linearize("chain3", loop="open")


@pytest.mark.parametrize("kind", CHAIN_CALLS)
def test_every_call_on_a_chain_describes_itself_or_refuses_clearly(kind: str) -> None:
    """On a chain each API call returns a self-describing result, or refuses in one error that
    names the chain (a ScenarioError on the field "ships")."""
    try:
        r = CHAIN_CALLS[kind]()
    except ScenarioError as e:
        assert e.field == "ships" and "3 ships" in str(e) and "\n" not in str(e), kind
        return
    assert isinstance(r, ResultView)
    assert len(repr(r)) <= MAX_REPR and type(r).__name__ in repr(r)
    assert r._repr_html_().startswith("<table")
    assert r.units and all(isinstance(v, str) for v in r.units.values())
    assert json.loads(json.dumps(r.to_json_dict()))
    assert len(r.to_pandas()) >= 1
    assert r == r and not (r != r)


def test_chain_stability_report_is_a_result() -> None:
    """The chain's report: one row per eigenvalue with the ship that moves most (its largest share),
    units from the one table, SI's rate per second U/L times the model's, the eigenvalue figure."""
    from matplotlib.figure import Figure

    nd = towfmu.stability_report("chain3", method="analytic", margins=False)
    df = nd.to_pandas()
    assert len(df) == 12 and np.allclose(df["real"] + 1j * df["imag"], nd.analysis.analysis.eigenvalues)
    shares = df[["share1", "share2", "share3"]].to_numpy()
    assert np.array_equal(df["dominant_ship"].to_numpy(), shares.argmax(axis=1) + 1)
    assert np.allclose(shares.sum(axis=1), 1.0)
    assert nd.units["real"] == "U/L" and "degree_of_stability_per_second" not in repr(nd)
    assert str(nd) == nd.format() and nd.state_order[:5] == ("psi1", "v1", "r1", "y1", "psi2")
    si = towfmu.stability_report("tandem_tow", method="analytic", margins=False)
    scale = si.user_units.scale
    d = si._summary()
    assert d["degree_of_stability_per_second"] == pytest.approx(d["degree_of_stability"] * scale.speed / scale.length)
    fig = nd.plot()
    assert isinstance(fig, Figure) and len(fig.axes[0].lines[-1].get_xdata()) == 12
    assert nd != si and nd == towfmu.stability_report("chain3", method="analytic", margins=False)


@pytest.mark.parametrize("name", ["chain3", "tandem_tow"])
def test_chain_simulation_plot(name: str) -> None:
    """A chain's run plots its offsets y1..y3, the rudder, the towline angles gamma1, gamma2 and the
    headings, the curves being the run's signals (angles in degrees)."""
    run = towfmu.simulate(name, stop_time=5)
    assert "max|y3|" in repr(run) and run.units["max|y3|"] == run.units["y3"]  # the last ship's peak
    fig = run.plot()
    labels = [[line.get_label() for line in ax.lines] for ax in fig.axes]
    assert [len(x) for x in labels] == [3, 1, 2, 3]
    assert labels[2] == ["gamma1 (line 1)", "gamma2 (line 2)"] and labels[0][2].startswith("y3")
    assert np.array_equal(fig.axes[0].lines[2].get_ydata(), run["y3"])
    assert np.allclose(fig.axes[2].lines[1].get_ydata(), np.degrees(run["gamma2"]))
    assert ("[s]" in fig.axes[0].get_xlabel()) == run.user_units.si
    del run.signals["gamma2"]
    with pytest.raises(KeyError, match="gamma2"):
        run.plot()
    import matplotlib.pyplot as plt

    plt.close("all")


def test_units_follow_the_scenario_and_the_one_table() -> None:
    """The same tow nondimensional and in SI: the units differ as KINDS says, the numbers agree."""
    from towfmu.physics.units import KINDS

    nd = towfmu.simulate("unstable", stop_time=1)
    assert nd.units["time"] == KINDS["time"].nondimensional_unit and nd.units["y1"] == "L"
    si = towfmu.simulate("mariner_tow", stop_time=5)
    assert si.units["time"] == "s" and si.units["y1"] == "m" and si.units["r1"] == "rad/s"
    lin = towfmu.linearize("mariner_tow", method="analytic")
    assert lin.units["degree_of_stability"] == "U/L" and lin.units["degree_of_stability_user"] == "1/s"
    d = lin.to_json_dict()
    assert math.isclose(d["degree_of_stability_per_second"], lin.degree_of_stability * lin.user_units.factor("rate"))


def test_simulation_mapping_access_and_equality() -> None:
    a = towfmu.simulate("unstable", stop_time=1)
    b = towfmu.simulate("unstable", stop_time=1)
    assert a["time"] is a.time and a["y1"] is a.signals["y1"] and a.keys()[0] == "time"
    with pytest.raises(KeyError):
        a["y3"]
    b.wall_time = a.wall_time
    assert a == b  # arrays compared element by element
    b.signals["y1"] = b.signals["y1"].copy()
    b.signals["y1"][-1] += 1e-9
    assert a != b
    df = a.to_pandas()
    assert list(df.columns) == ["time", *towfmu.SIGNAL_NAMES] and np.array_equal(df["y1"].to_numpy(), a["y1"])
    with pytest.raises(TypeError):
        json.dumps(a)  # the docs say: json.dumps(run.to_json_dict())


@pytest.mark.parametrize("kind", ["simulation", "linear", "stability", "sweep", "region", "uncertainty", "design"])
def test_plot_returns_a_figure(results: dict[str, ResultView], kind: str) -> None:
    from matplotlib.figure import Figure

    fig = results[kind].plot()
    assert isinstance(fig, Figure) and fig.axes
    import matplotlib.pyplot as plt

    plt.close("all")


def test_sweep_to_pandas_matches_the_arrays(results: dict[str, ResultView]) -> None:
    s = results["sweep"]
    df = s.to_pandas()
    assert np.array_equal(df["degree"].to_numpy(), s.degree.ravel()) and list(df["tc"]) == [0.5, 1.0, 2.0]


def test_hopf_points_is_still_a_list(results: dict[str, ResultView]) -> None:
    h = results["hopf"]
    assert isinstance(h, list) and h == list(h) and h[0].kind == "subcritical"
    assert h.to_pandas()["tc"].iloc[0] == h[0].tc


# --------------------------------------------------------------------------- the API covers every command


def test_bundled_names_everywhere(tmp_path) -> None:
    spec = towfmu.load_study("appendix_i")
    assert spec.kind == "sweep"
    s = towfmu.load_study({"base": "unstable", "vary": {"parameter": "tc", "values": [1.0]}})
    assert s.base.towline.tension == towfmu.load_scenario("unstable").towline.tension
    from towfmu.studies.design_spec import load_design_spec

    assert load_design_spec("unstable_tc12").name == "unstable_tc12"


def test_progress_true_false_callable() -> None:
    seen: list[tuple[float, float]] = []
    towfmu.simulate("unstable", stop_time=1, progress=lambda d, t: seen.append((d, t)))
    assert seen and seen[-1][0] == pytest.approx(seen[-1][1])
    towfmu.simulate("unstable", stop_time=1, progress=True)
    done: list[tuple[int, int]] = []
    towfmu.sweep({"base": "unstable", "vary": {"parameter": "tc", "values": [1.0, 2.0]}}, workers=1,
                 progress=lambda d, t: done.append((d, t)))  # fmt: skip
    assert done and done[-1][0] == done[-1][1]
    with pytest.raises(ScenarioError, match="progress"):
        towfmu.simulate("unstable", stop_time=1, progress="yes")  # type: ignore[arg-type]


def test_progress_on_every_long_call() -> None:
    import inspect

    calls = {
        "linearize": lambda p: towfmu.linearize("unstable", method="analytic", progress=p),
        "stability_report": lambda p: towfmu.stability_report("unstable", method="analytic", margins=False, progress=p),
        "hopf_points": lambda p: towfmu.hopf_points("unstable", progress=p),
        "limit_cycle": lambda p: towfmu.limit_cycle("stable", engine="reference", max_time=150, hopf=False, progress=p),
        "uncertainty": lambda p: towfmu.uncertainty("stable", samples=50, tc_samples=0, progress=p),
    }
    for name, call in calls.items():
        seen: list[tuple[float, float]] = []
        call(lambda d, t: seen.append((d, t)))  # noqa: B023
        assert seen and seen[-1][0] == seen[-1][1], name
        call(True)
    long_calls = ("simulate", "linearize", "stability_report", "sweep", "stability_region", "design_autopilot",
                  "uncertainty", "limit_cycle", "hopf_points")  # fmt: skip
    for name in long_calls:
        assert "progress" in inspect.signature(getattr(towfmu, name)).parameters, name


def test_session_reuses_the_instances() -> None:
    with towfmu.Session() as s:
        a = s.simulate("unstable", stop_time=1)
        b = s.simulate("unstable", stop_time=1, tension=0.02)
        c = s.simulate("unstable", stop_time=1)
        lin1 = s.linearize("unstable")
        lin2 = s.linearize("unstable", tension=0.02)
        assert len(s) == 2  # one Execution, one Linearizer
    ref = towfmu.simulate("unstable", stop_time=1)
    assert np.array_equal(a["y1"], ref["y1"]) and np.array_equal(c["y1"], ref["y1"])
    assert np.array_equal(b["y1"], towfmu.simulate("unstable", stop_time=1, tension=0.02)["y1"])
    assert np.allclose(lin2.A, towfmu.linearize("unstable", tension=0.02).A, rtol=0, atol=1e-12)
    assert lin1 != lin2
    assert len(s) == 0


# --------------------------------------------------------------------------- validation


@pytest.mark.parametrize("workers", [0, -1, 1.5, True])
def test_workers_must_be_at_least_one(workers: object) -> None:
    spec = {"base": "unstable", "vary": {"parameter": "tc", "values": [1.0]}}
    with pytest.raises(ScenarioError, match="workers: must be a whole number >= 1"):
        towfmu.sweep(spec, workers=workers)  # type: ignore[arg-type]
    with pytest.raises(ScenarioError, match="workers"):
        towfmu.uncertainty("stable", samples=10, workers=workers)  # type: ignore[arg-type]


def test_unknown_override_did_you_mean() -> None:
    with pytest.raises(ScenarioError, match="did you mean 'tension'"):
        towfmu.simulate("unstable", tensoin=0.01)
    with pytest.raises(ScenarioError, match="did you mean 'max_time'"):
        towfmu.limit_cycle("stable", max_tme=10)
    with pytest.raises(ScenarioError, match="did you mean 'analytic'"):
        towfmu.linearize("unstable", method="analytc")


@pytest.mark.parametrize("override", [{"y1": 0.05}, {"stop_time": 5.0}, {"rudder_limit": 0.1}, {"master": "jacobi"}])
def test_ignored_overrides_are_refused(override: dict[str, object]) -> None:
    with pytest.raises(ScenarioError, match="would ignore"):
        towfmu.linearize("unstable", method="analytic", **override)
    with pytest.raises(ScenarioError, match="would ignore"):
        towfmu.stability_report("unstable", method="analytic", margins=False, **override)


def test_engine_ignored_overrides_are_refused() -> None:
    with pytest.raises(ScenarioError, match="master: the reference engine would ignore"):
        towfmu.simulate("unstable", engine="reference", master="jacobi")
    with pytest.raises(ScenarioError, match="step_size: the reference engine would ignore"):
        towfmu.simulate("unstable", engine="reference", step_size=0.02)
    seen: list[float] = []
    run = towfmu.simulate("unstable", engine="reference", stop_time=1, progress=lambda d, t: seen.append(d))
    assert seen == [0.0, 1.0] and run.units["y1"] == "L"


# --------------------------------------------------------------------------- docstrings


def test_every_public_name_has_a_docstring() -> None:
    import inspect

    for name in towfmu.__all__:
        obj = getattr(towfmu, name)
        if inspect.isfunction(obj) or inspect.isclass(obj):
            assert inspect.getdoc(obj), name
    for name in (
        "simulate",
        "linearize",
        "stability_report",
        "sweep",
        "stability_region",
        "design_autopilot",
        "uncertainty",
        "limit_cycle",
        "hopf_points",
        "load_scenario",
        "load_study",
        "export_ssp",
    ):
        doc = inspect.getdoc(getattr(towfmu, name)) or ""
        for section in ("Parameters", "Returns", "Raises", "Examples"):
            assert f"\n{section}\n" in doc, (name, section)


#: The public modules whose docstrings carry examples (the API and the results it returns).
DOCTEST_MODULES = (
    "towfmu.api",
    "towfmu.master.execution",
    "towfmu.linear.extract",
    "towfmu.linear.stability",
    "towfmu.studies.sweep",
    "towfmu.studies.region",
    "towfmu.nonlinear.cycle",
    "towfmu.nonlinear.normal_form",
    "towfmu.studies.uncertainty",
    "towfmu.studies.design",
    "towfmu.studies.clarke_trust",
)


@pytest.mark.parametrize("module", DOCTEST_MODULES)
def test_examples_run_as_doctests(module: str) -> None:
    import importlib

    mod = importlib.import_module(module)
    result = doctest.testmod(mod, extraglobs={"towfmu": towfmu},
                             optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)  # fmt: skip
    assert result.attempted >= (30 if module == "towfmu.api" else 1) and result.failed == 0


def test_every_result_class_has_an_example() -> None:
    import inspect

    for name in ("SimulationResult", "LinearModel", "StabilityReport", "SweepResult", "RegionResult",
                 "LimitCycleResult", "HopfPoints", "UncertaintyResult", "DesignResult"):  # fmt: skip
        doc = inspect.getdoc(getattr(towfmu, name)) or ""
        assert "\nExamples\n--------\n>>> " in doc, name

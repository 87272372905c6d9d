"""Margins (exact roots, checked against the region code and the eigenvalues at the root) and
sensitivities (the eigenvector formula against finite differences of the degree of stability)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from towfmu.linear.stability import analytic_jacobian
from towfmu.nonlinear.margins import compute_margins, least_damped_mode
from towfmu.output.results import motion_trend
from towfmu.scenario import load_scenario
from towfmu.studies.executors import InlineExecutor
from towfmu.studies.parameters import AnalyticModel
from towfmu.studies.region import find_region
from towfmu.studies.sensitivity import finite_difference, sensitivities, sensitivity_parameters
from towfmu.studies.spec import parse_spec

REPO = Path(__file__).resolve().parents[1]
BUNDLED = ("stable", "unstable", "appendix_h")


def _scenario(name: str):
    return load_scenario(REPO / "scenarios" / f"{name}.json")


@pytest.fixture(scope="module")
def stable_margins():
    return compute_margins(_scenario("stable"))


def _region_roots(sc, x_name: str, y_name: str, lo: float, hi: float) -> list[float]:
    """The region code's crossings in y_name at the scenario's point (x_name held at its value)."""
    tow = sc.towline
    fixed = {"tension": tow.tension, "length": tow.length, "xp1": tow.attachment_leading,
             "xp2": tow.attachment_trailing, "tc": sc.controller.time_constant}  # fmt: skip
    xv = fixed.pop(x_name)
    fixed.pop(y_name)
    spec = parse_spec(
        {"study": "region", "name": "check", "base": str(REPO / "scenarios" / f"{sc.name}.json"), "fixed": fixed,
         "x": {"parameter": x_name, "values": [xv]},
         "y": {"parameter": y_name, "values": list(np.linspace(lo, hi, 97))}, "classical": False},
        origin="<test>", kind="region",
    )  # fmt: skip
    return [float(v) for v in find_region(spec, executor=InlineExecutor(progress=False)).value]


@pytest.mark.parametrize("name", BUNDLED)
def test_margins_are_exact_roots_and_match_the_region_code(name: str) -> None:
    sc = _scenario(name)
    m = compute_margins(sc, hopf=False)
    model = AnalyticModel(sc)
    other = {"tc": "length", "tension": "length", "length": "tension", "xp1": "length", "xp2": "length"}
    for pname, margin in m.margins.items():
        for c in (margin.below, margin.above):
            if c is None:
                continue
            # the degree of stability changes sign within 1e-9 of the root
            d = model.degree({pname: np.array([c.value - 1e-9, c.value + 1e-9])})
            assert d[0] * d[1] < 0.0, (pname, c.value, d)
            assert np.sign(d[1]) == c.direction
            # the region code (another grid, the same finder) finds the same root to 1e-9
            lo, hi = margin.range
            roots = _region_roots(sc, other[pname], pname, lo, hi)
            assert min(abs(r - c.value) for r in roots) < 1e-9, (pname, c.value, roots)


def test_stable_margins_in_words(stable_margins) -> None:
    m = stable_margins
    assert m.verdict == "stable"
    tc = m.margins["tc"]
    assert tc.below is None and tc.above is not None
    assert tc.above.value == pytest.approx(1.0835091662, abs=1e-9)  # Figure 14's T = 0.005, l = 1.2 point
    assert tc.to_json_dict()["below_text"] == "none in [0.05, 1]"
    assert m.margins["length"].below is not None and m.margins["length"].above is None
    assert m.sentence.startswith("stable; slowing the autopilot past TC = 1.084 (+8.4 %)")
    assert "shortening the towline below l = 0.991 L (-17 %)" in m.sentence
    assert m.sentence.endswith("makes it unstable")


def test_least_damped_mode_and_hopf(stable_margins) -> None:
    from towfmu.nonlinear.normal_form import nearest_hopf

    sc = _scenario("stable")
    A = analytic_jacobian(sc)
    w = np.linalg.eigvals(A)
    z = w[np.argmax(w.real + 1e-12 * w.imag)]
    mode = least_damped_mode(A)
    assert mode.period == pytest.approx(2 * math.pi / abs(z.imag), rel=1e-12)
    assert mode.damping_ratio == pytest.approx(-z.real / abs(z), rel=1e-12)
    assert mode.ship == "trailing"
    h = stable_margins.hopf
    ref = nearest_hopf(sc)  # the nonlinear module's own scan
    assert h.kind == ref.kind == "subcritical"
    assert h.tc == pytest.approx(ref.tc, abs=1e-9)
    amp, _ = ref.cycle(complex(z.real, abs(z.imag)))
    assert h.basin_edge["y1"] == pytest.approx(amp["y1"], rel=1e-6)


@pytest.mark.parametrize("name", BUNDLED)
def test_sensitivities_match_finite_differences(name: str) -> None:
    sc = _scenario(name)
    s = sensitivities(sc)
    assert {r.name for r in s.ranked} == set(sensitivity_parameters(sc))
    for r in s.ranked:
        fd = finite_difference(sc, r.name)
        assert abs(fd - r.derivative) <= 1e-6 * abs(r.derivative), (r.name, r.derivative, fd)
        assert r.elasticity == pytest.approx(r.value * r.derivative / s.degree_of_stability, rel=1e-12)
    el = [abs(r.elasticity) for r in s.ranked]
    assert el == sorted(el, reverse=True)


def test_sensitivities_with_fixed_gains() -> None:
    sc = _scenario("stable")
    gains = sc.controller.resolved_gains(sc.leading)
    from towfmu.scenario import Controller

    fixed = sc.with_changes(controller=Controller(time_constant=None, gains=tuple(gains), rudder_limit=0.4))
    s = sensitivities(fixed)
    assert "tc" not in s.by_name()
    # fixed gains: a rudder coefficient acts through the gains only, no re-tuning
    for name in ("leading.Ydelta", "trailing.Nv", "gain.k_r"):
        fd = finite_difference(fixed, name)
        assert abs(fd - s.by_name()[name].derivative) <= 1e-6 * abs(fd)
    m = compute_margins(fixed)
    assert "tc" not in m.margins and m.hopf is None and "fixed gains" in m.notes[0]


def test_envelope_too_short_until_enough_periods() -> None:
    t = np.linspace(0.0, 10.0, 1001)
    y = 0.01 * np.exp(0.3 * t) * np.cos(2 * math.pi * t / 2.0)  # grows, period 2
    assert motion_trend(t, y) == "grows"
    assert motion_trend(t, y, min_span=4 * 19.5) == "too short"
    assert motion_trend(t, y, min_span=4 * 2.0) == "grows"


def test_run_writes_margins_and_sensitivities(tmp_path: Path) -> None:
    from towfmu.run import main

    assert main([str(REPO / "scenarios" / "unstable.json"), "--stop-time", "0", "--linearize", "analytic",
                 "--out", str(tmp_path), "--quiet"]) == 0  # fmt: skip
    data = json.loads((tmp_path / "linear.json").read_text())
    marg = data["margins"]
    assert marg["verdict"] == "unstable"
    assert marg["parameters"]["tc"]["below"]["value"] == pytest.approx(1.0835091662, abs=1e-9)
    assert marg["sentence"].startswith("unstable; quickening the autopilot below TC = 1.084")
    assert marg["least_damped_mode"]["ship"] == "trailing"
    ranked = data["sensitivities"]["ranked"]
    assert len(ranked) == len(sensitivity_parameters(_scenario("unstable")))
    names = [r["parameter"] for r in ranked]
    assert names[:2] == ["speed", "tc"]  # the tow's speed (T and TC held in their own units), then TC
    assert "leading.u" not in names and "trailing.u" not in names


def test_docs_margins_block_is_the_printout(stable_margins) -> None:
    doc = (REPO / "docs" / "margins.md").read_text(encoding="utf-8")
    for line in stable_margins.format().splitlines():
        assert line in doc, line

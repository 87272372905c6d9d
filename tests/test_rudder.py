"""Appendix F: the rudder coefficients from the assumed turning test."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from towfmu.cli.rudder import main
from towfmu.linear.rudder import rudder_coefficients_from_turning, turning_radius
from towfmu.physics.ships import SLICE

ROOT = Path(__file__).resolve().parents[1]


def test_slice_rudder_reproduces_the_thesis_values():
    yd, nd = rudder_coefficients_from_turning(SLICE, 3.0, math.radians(15.0), -0.5)
    assert round(yd, 4) == SLICE.Ydelta == 0.0103
    assert round(nd, 4) == SLICE.Ndelta == -0.0051
    # Appendix F transcribed, with its rounded del = -0.262
    m1, Yv1, Yr1, Nv1, Nr1, R, dl = 0.018078, -0.07893, -0.004044, -0.016428, -0.010332, 3, -0.262
    ydel = (Yv1 * Nr1 - (Nv1 * (Yr1 - m1))) / ((Nv1 + (0.5 * Yv1)) * R * dl)
    assert rudder_coefficients_from_turning(SLICE, 3.0, 0.262)[0] == pytest.approx(ydel, rel=1e-14)
    assert ydel == pytest.approx(0.010291, abs=5e-7)


def test_steady_turn_has_the_requested_radius():
    """Solve the linear steady-turn equations directly for (v, r) at delta = -rudder_angle."""
    for ship, R, angle, ratio in [(SLICE, 3.0, 0.262, -0.5), (SLICE.replace(u=1.3), 5.0, 0.2, -0.3)]:
        yd, nd = rudder_coefficients_from_turning(ship, R, angle, ratio)
        assert nd == pytest.approx(ratio * yd)
        delta = -angle
        K = np.array([[ship.Yv, ship.Yr - ship.m * ship.u], [ship.Nv, ship.Nr]])
        v, r = np.linalg.solve(K, [-yd * delta, -nd * delta])
        assert ship.u / r == pytest.approx(R, rel=1e-12)
        assert turning_radius(ship, yd, nd, delta) == pytest.approx(R, rel=1e-12)


@pytest.mark.parametrize(
    "args, field",
    [
        ((SLICE, -3.0, 0.26), "turning_radius"),
        ((SLICE, 3.0, 0.0), "rudder_angle"),
        ((SLICE, 3.0, 2.0), "rudder_angle"),
        ((SLICE, 3.0, 0.26, SLICE.Nv / SLICE.Yv), "ndelta_over_ydelta"),
        (({"m": 0.01, "Yv": -0.1, "Yr": 0.0, "Nv": -0.02}, 3.0, 0.26), "Nr"),
    ],
)
def test_bad_input_names_the_field(args, field):
    with pytest.raises(ValueError) as info:
        rudder_coefficients_from_turning(*args)
    assert info.value.field == field


def test_cli_prints_the_coefficients(capsys):
    assert main(["--ship", "SLICE", "--radius", "3", "--rudder-angle-deg", "15"]) == 0
    out = capsys.readouterr().out
    values = dict(line.split(" = ") for line in out.splitlines() if line.startswith(("Ydelta", "Ndelta")))
    assert round(float(values["Ydelta"]), 4) == 0.0103 and round(float(values["Ndelta"]), 4) == -0.0051
    coeffs = '{"m": 0.018078, "Yv": -0.07893, "Yr": -0.004044, "Nv": -0.016428, "Nr": -0.010332}'
    assert main(["--coefficients", coeffs, "--radius", "3", "--rudder-angle-deg", "15", "--ratio", "-0.5"]) == 0
    assert capsys.readouterr().out.splitlines()[1:] == out.splitlines()[1:]


@pytest.mark.parametrize(
    "argv, field",
    [
        (["--ship", "Nope", "--radius", "3", "--rudder-angle-deg", "15"], "ship"),
        (["--ship", "SLICE", "--radius", "x", "--rudder-angle-deg", "15"], "radius"),
        (["--ship", "SLICE", "--radius", "0", "--rudder-angle-deg", "15"], "radius"),
        (["--ship", "SLICE", "--rudder-angle-deg", "15"], "radius"),
        (["--ship", "SLICE", "--radius", "3", "--rudder-angle-deg", "95"], "rudder_angle_deg"),
        (["--ship", "SLICE", "--radius", "3", "--rudder-angle-deg", "15", "--ratio", "nan"], "ratio"),
        (["--coefficients", "{bad", "--radius", "3", "--rudder-angle-deg", "15"], "coefficients"),
        (["--coefficients", '{"m": 1}', "--radius", "3", "--rudder-angle-deg", "15"], "coefficients.Yv"),
        (
            ["--ship", "SLICE", "--coefficients", '{"Zq": 1}', "--radius", "3", "--rudder-angle-deg", "15"],
            "coefficients.Zq",
        ),
        (["--radius", "3", "--rudder-angle-deg", "15"], "ship"),
    ],
)
def test_cli_bad_input(argv, field, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"error: {field}: ")


def test_cli_as_a_module():
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [
        sys.executable,
        "-m",
        "towfmu",
        "rudder",
        "--ship",
        "SLICE",
        "--radius",
        "3",
        "--rudder-angle-deg",
        "-15",
    ]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env, timeout=60)
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.startswith("error: rudder_angle_deg: ") and p.stderr.count("\n") == 1
    p = subprocess.run(cmd[:-1] + ["15"], capture_output=True, text=True, cwd=ROOT, env=env, timeout=60)
    assert p.returncode == 0 and "Ydelta = 0.0102985" in p.stdout

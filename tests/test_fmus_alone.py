"""Each FMU alone, through fmpy, against responses computed independently here.

The reference part of these tests does not import towfmu.physics: the hull ODE is
written below from /work/shared/design/model.md (the 2x2 added-mass system solved with
numpy at every evaluation) and integrated by scipy's solve_ivp at rtol 1e-12; the ship
data are the table of model.md. Only the FMU driver (towfmu.master.fmu_instance, a thin
layer on fmpy.fmi2.FMU2Slave) comes from towfmu.
"""

from __future__ import annotations

import contextlib
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from towfmu.master.fmu_instance import FmuCallError, FmuInstance

# model.md, "Ship data (Appendix H)": the FMUs' defaults must be these.
SLICE = dict(
    m=0.018078, Iz=0.0007, Yv=-0.07893, Yr=-0.004044, Nv=-0.016428, Nr=-0.010332,
    Yvdot=-0.051328, Yrdot=0.005617, Nvdot=-0.001945, Nrdot=-0.00564, u=1.0,
    Ydelta=0.0103, Ndelta=-0.0051,
)  # fmt: skip
KAIMALINO = dict(
    m=0.018, Iz=0.00069412, Yv=-0.1183, Yr=-0.0042, Nv=-0.0187, Nr=-0.0176,
    Yvdot=-0.0184, Yrdot=-0.0011, Nvdot=-0.0008489, Nrdot=-0.0090, u=1.0,
)  # fmt: skip
HULLS = {"LeadingHull": ("leading", SLICE), "TrailingHull": ("trailing", KAIMALINO)}
STATES = ("v", "r", "psi", "y")
# Non-zero initial states and held inputs of the hull tests.
X0 = {"v": 0.01, "r": -0.02, "psi": 0.15, "y": 0.05}
INPUTS = {"tension": 0.008, "gamma": 0.2, "delta": -0.12}


# ----------------------------------------------------------------------------- reference


def hull_rhs(ship, role, attachment, tension, gamma, delta=0.0):
    """f(t, [v, r, psi, y]) of one hull with held inputs, straight from model.md."""
    m, Iz, u = ship["m"], ship["Iz"], ship["u"]
    mass = np.array([[m - ship["Yvdot"], -ship["Yrdot"]], [-ship["Nvdot"], Iz - ship["Nrdot"]]])
    sign = 1.0 if role == "leading" else -1.0  # +T on the leading ship, -T on the trailing one
    Yd, Nd = (ship["Ydelta"], ship["Ndelta"]) if role == "leading" else (0.0, 0.0)

    def f(t, x):
        v, r, psi, _y = x
        s = math.sin(psi + gamma)
        Y = ship["Yv"] * v + (ship["Yr"] - m * u) * r + sign * tension * s + Yd * delta
        N = ship["Nv"] * v + ship["Nr"] * r - attachment * tension * s + Nd * delta
        vd, rd = np.linalg.solve(mass, [Y, N])
        return [vd, rd, r, u * math.sin(psi) + v * math.cos(psi)]

    return f


def reference_states(ship, role, attachment, x0, t_end, inputs):
    f = hull_rhs(ship, role, attachment, inputs["tension"], inputs["gamma"], inputs.get("delta", 0.0))
    sol = solve_ivp(f, (0.0, t_end), [x0[s] for s in STATES], method="DOP853", rtol=1e-12, atol=1e-15)
    assert sol.success
    return sol.y[:, -1]


def scaled_ship(ship, seed):
    """Every coefficient but u scaled by a factor in [0.8, 1.2]."""
    rng = np.random.default_rng(seed)
    return {k: (v if k == "u" else v * float(rng.uniform(0.8, 1.2))) for k, v in ship.items()}


# ----------------------------------------------------------------------------- helpers


@contextlib.contextmanager
def opened(fmu_dir, identifier, name=None):
    inst = FmuInstance(fmu_dir / f"{identifier}.fmu", name or identifier)
    try:
        yield inst
    finally:
        inst.close()


def read_all(inst):
    """Every variable of the FMU, Real and Boolean, by name."""
    out = {}
    for name, info in inst.variables.items():
        if info.type == "Real":
            out[name] = inst.fmu.getReal([info.value_reference])[0]
        elif info.type == "Boolean":
            out[name] = bool(inst.fmu.getBoolean([info.value_reference])[0])
        else:  # pragma: no cover - the FMUs have no other types
            raise AssertionError(f"unexpected type {info.type} of {name}")
    return out


def boolean(inst, name):
    return bool(inst.fmu.getBoolean([inst.info(name).value_reference])[0])


def run_hull(fmu_dir, identifier, params, inputs, t_end=20.0, h=0.05):
    """Step a hull FMU with held inputs to t_end; its states at t_end."""
    with opened(fmu_dir, identifier) as inst:
        inst.setup(0.0, params)
        inst.exit_initialization()
        inst.set_parameters({k: v for k, v in inputs.items() if k in inst.variables})
        n = int(round(t_end / h))
        for k in range(n):
            inst.do_step(k * h, h)
        return np.array(inst.get(list(STATES)))


def hull_params(identifier, ship=None, max_substep=None, attachment=0.5):
    p = {f"{s}_start": X0[s] for s in STATES}
    p["attachment"] = attachment
    if ship is not None:
        p.update({k: v for k, v in ship.items() if identifier == "LeadingHull" or k not in ("Ydelta", "Ndelta")})
    if max_substep is not None:
        p["max_substep"] = max_substep
    return p


# ----------------------------------------------------------------------------- (a) hulls


@pytest.mark.parametrize("identifier", list(HULLS))
def test_hull_defaults_are_model_md_ship_data(fmu_dir, identifier):
    _role, ship = HULLS[identifier]
    with opened(fmu_dir, identifier) as inst:
        values = inst.get(list(ship))
    assert dict(zip(ship, values, strict=True)) == pytest.approx(ship, rel=1e-15)


@pytest.mark.parametrize("identifier", list(HULLS))
def test_hull_against_solve_ivp_default_ships(fmu_dir, identifier):
    role, ship = HULLS[identifier]
    x_fmu = run_hull(fmu_dir, identifier, hull_params(identifier, attachment=0.45), INPUTS)
    x_ref = reference_states(ship, role, 0.45, X0, 20.0, INPUTS)
    assert np.max(np.abs(x_fmu - x_ref)) < 1e-9  # measured ~2e-13 (RK4 substeps of 0.01)
    # ... and the motion is not trivial: the states moved well away from the start.
    assert np.max(np.abs(x_ref - [X0[s] for s in STATES])) > 0.05


@pytest.mark.parametrize("identifier", list(HULLS))
def test_hull_against_solve_ivp_scaled_ships(fmu_dir, identifier):
    role, ship = HULLS[identifier]
    other = scaled_ship(ship, seed=7 if role == "leading" else 11)
    x_fmu = run_hull(fmu_dir, identifier, hull_params(identifier, other, attachment=0.3), INPUTS)
    x_ref = reference_states(other, role, 0.3, X0, 20.0, INPUTS)
    assert np.max(np.abs(x_fmu - x_ref)) < 1e-9
    # The coefficients matter: the default ship gives a clearly different answer.
    x_default = reference_states(ship, role, 0.3, X0, 20.0, INPUTS)
    assert np.max(np.abs(x_default - x_ref)) > 1e-3


@pytest.mark.parametrize("identifier", list(HULLS))
def test_hull_internal_rk4_converges_at_fourth_order(fmu_dir, identifier):
    """Halving max_substep divides the error by ~16. At h = 0.05 the default substep
    (0.01) is already at solve_ivp's own error (~2e-13), so the order is measured at
    h = 0.05 with 1 and 2 substeps, and at h = 0.4 with 2, 4 and 8 substeps."""
    role, ship = HULLS[identifier]
    x_ref = reference_states(ship, role, 0.5, X0, 20.0, INPUTS)
    for h, substeps in ((0.05, (0.05, 0.025)), (0.4, (0.2, 0.1, 0.05))):
        errors = []
        for max_substep in substeps:
            x = run_hull(fmu_dir, identifier, hull_params(identifier, max_substep=max_substep), INPUTS, h=h)
            errors.append(float(np.max(np.abs(x - x_ref))))
        orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
        assert errors[-1] > 1e-12  # well above solve_ivp's own error
        assert np.all((orders > 3.7) & (orders < 4.5)), (h, errors, orders)


# ----------------------------------------------------------------------------- (e) derivatives


@pytest.mark.parametrize("identifier", list(HULLS))
def test_hull_derivative_outputs_equal_rhs(fmu_dir, identifier):
    role, ship = HULLS[identifier]
    other = scaled_ship(ship, seed=3)
    dots = [f"{s}_dot" for s in STATES]
    with opened(fmu_dir, identifier) as inst:
        inst.setup(0.0, hull_params(identifier, other, attachment=0.4))
        inst.exit_initialization()
        inst.set_parameters({k: v for k, v in INPUTS.items() if k in inst.variables})
        f = hull_rhs(other, role, 0.4, INPUTS["tension"], INPUTS["gamma"], INPUTS["delta"])
        np.testing.assert_allclose(inst.get(dots), f(0.0, [X0[s] for s in STATES]), rtol=1e-12, atol=1e-16)
        # After some steps and with other inputs, at whatever state the FMU is in.
        for k in range(7):
            inst.do_step(k * 0.1, 0.1)
        new_inputs = {"tension": 0.003, "gamma": -0.35, "delta": 0.25}
        inst.set_parameters({k: v for k, v in new_inputs.items() if k in inst.variables})
        x = inst.get(list(STATES))
        f = hull_rhs(other, role, 0.4, new_inputs["tension"], new_inputs["gamma"], new_inputs["delta"])
        np.testing.assert_allclose(inst.get(dots), f(0.0, x), rtol=1e-12, atol=1e-16)
        # Read in any order and any subset (one evaluation of the rates answers the group): the
        # same numbers as one at a time.
        one_by_one = [inst.get([d])[0] for d in dots]
        assert inst.get(dots[::-1]) == one_by_one[::-1]
        assert inst.get(["y_dot", "psi_dot"]) == [one_by_one[3], one_by_one[2]]
        assert inst.get(["y_dot", "y", "v_dot"]) == [one_by_one[3], x[3], one_by_one[0]]


def test_rudder_moves_only_the_leading_hull(fmu_dir):
    with opened(fmu_dir, "TrailingHull") as inst:
        assert "delta" not in inst.variables and "Ydelta" not in inst.variables
    with opened(fmu_dir, "LeadingHull") as inst:
        inst.setup(0.0, {})
        inst.exit_initialization()
        inst.set_parameters({"delta": 0.1})
        vd, rd = inst.get(["v_dot", "r_dot"])
    f = hull_rhs(SLICE, "leading", 0.5, 0.0, 0.0, 0.1)
    np.testing.assert_allclose([vd, rd], f(0.0, [0, 0, 0, 0])[:2], rtol=1e-12)
    assert vd > 0 and rd < 0  # Ydelta > 0, Ndelta < 0 dominate from rest


# ----------------------------------------------------------------------------- (b) towline


def towline(fmu_dir, length, xp1, xp2, tension=0.006):
    inst = FmuInstance(fmu_dir / "Towline.fmu", "towline")
    inst.setup(0.0, {"length": length, "xp1": xp1, "xp2": xp2, "tension_parameter": tension})
    inst.exit_initialization()
    return inst


# (l, xp1, xp2, y1, psi1, y2, psi2) -> hand-computed gamma
GEOMETRIES = [
    ((1.2, 0.5, 0.5, 0.0, 0.0, 0.0, 0.0), 0.0),  # straight towing
    ((1.2, 0.5, 0.5, 0.0, 0.0, 0.6, 0.0), math.pi / 6),  # sin = 0.6 / 1.2 = 1/2
    ((1.2, 0.5, 0.5, 0.6, 0.0, 0.0, 0.0), -math.pi / 6),  # the leading ship off to starboard
    ((2.0, 0.5, 0.5, 0.0, 0.0, math.sqrt(2.0), 0.0), math.pi / 4),  # sin = sqrt(2)/2
    # headings with offsets: xp1 sin(pi/6) = 0.4 * 0.5 = 0.2, xp2 sin(pi/2) = 0.3 -> (0.1 + 0.3 - 0.1 + 0.2) / 1
    ((1.0, 0.4, 0.3, 0.1, math.pi / 6, 0.1, math.pi / 2), math.pi / 6),
    # xp1 sin(-pi/2) = -0.8, xp2 sin(-pi/6) = -0.2 * 0.5 = -0.1: (0.2 - 0.1 - 0 - 0.8) / 1.4 = -1/2
    ((1.4, 0.8, 0.2, 0.0, -math.pi / 2, 0.2, -math.pi / 6), -math.pi / 6),
    # only the trailing ship's bow swings: xp2 sin(pi/6) = 0.25, over l = 0.25 * 2 -> sin = 1/2
    ((0.5, 0.5, 0.5, 0.0, 0.0, 0.0, math.pi / 6), math.pi / 6),
]


@pytest.mark.parametrize("geometry,gamma", GEOMETRIES)
def test_towline_angle_at_known_geometries(fmu_dir, geometry, gamma):
    length, xp1, xp2, y1, psi1, y2, psi2 = geometry
    inst = towline(fmu_dir, length, xp1, xp2, tension=0.0123)
    try:
        inst.set_parameters({"y1": y1, "psi1": psi1, "y2": y2, "psi2": psi2})
        g, s, t = inst.get(["gamma", "sin_gamma", "tension"])
        assert g == pytest.approx(gamma, abs=1e-14)
        assert s == pytest.approx(math.sin(gamma), abs=1e-14)
        assert t == 0.0123
        assert boolean(inst, "past_limit") is False
        inst.do_step(0.0, 0.1)  # accepted
    finally:
        inst.close()


@pytest.mark.parametrize(
    "y2,expected", [(1.2, math.pi / 2), (3.0, math.pi / 2), (-1.2, -math.pi / 2), (-5.0, -math.pi / 2)]
)
def test_towline_past_90_degrees(fmu_dir, y2, expected):
    inst = towline(fmu_dir, 1.2, 0.5, 0.5)
    try:
        inst.set_parameters({"y2": 0.3})
        inst.do_step(0.0, 0.1)
        inst.set_parameters({"y2": y2})
        g, s = inst.get(["gamma", "sin_gamma"])
        assert not math.isnan(g) and g == expected
        assert s == pytest.approx(y2 / 1.2, rel=1e-15) and abs(s) >= 1.0
        assert boolean(inst, "past_limit") is True
        with pytest.raises(FmuCallError):
            inst.do_step(0.1, 0.1)
        assert "90 degrees" in inst.last_message() and "t = 0.1" in inst.last_message()
    finally:
        inst.close()


# ----------------------------------------------------------------------------- (c) controller

GAINS = {"k_psi": 1.7, "k_v": -0.6, "k_r": 2.3, "k_y": 0.9}


@pytest.mark.parametrize(
    "x",
    [
        {"psi1": 0.01, "v1": 0.02, "r1": -0.03, "y1": 0.04},  # inside the limit
        {"psi1": 0.0, "v1": 0.0, "r1": 0.0, "y1": 0.0},
        {"psi1": 0.2, "v1": 0.1, "r1": 0.3, "y1": 0.4},  # demand -1.25: saturated low
        {"psi1": -0.2, "v1": -0.1, "r1": -0.3, "y1": -0.4},  # demand +1.25: saturated high
        {"psi1": 0.0, "v1": 0.0, "r1": 0.0, "y1": -0.3 / 0.9},  # demand exactly +0.3 = limit
    ],
)
def test_controller_feedback_and_saturation(fmu_dir, x):
    limit = 0.3
    with opened(fmu_dir, "Controller") as inst:
        inst.setup(0.0, {**GAINS, "rudder_limit": limit})
        inst.exit_initialization()
        inst.set_parameters(x)
        delta, demand = inst.get(["delta", "delta_demand"])
        inst.do_step(0.0, 0.1)
    expected = -(GAINS["k_psi"] * x["psi1"] + GAINS["k_v"] * x["v1"] + GAINS["k_r"] * x["r1"] + GAINS["k_y"] * x["y1"])
    assert demand == pytest.approx(expected, rel=1e-15, abs=1e-17)
    assert delta == pytest.approx(min(limit, max(-limit, expected)), rel=1e-15, abs=1e-17)
    assert abs(delta) <= limit


def test_controller_default_limit_is_the_thesis_0_4(fmu_dir):
    with opened(fmu_dir, "Controller") as inst:
        inst.setup(0.0, {"k_y": 10.0})
        inst.exit_initialization()
        inst.set_parameters({"y1": 1.0})
        assert inst.get(["delta", "delta_demand"]) == [-0.4, -10.0]
        inst.set_parameters({"y1": -1.0})
        assert inst.get(["delta", "delta_demand"]) == [0.4, 10.0]


# ----------------------------------------------------------------------------- (d) getters, FMU state

ALL_FMUS = ("LeadingHull", "TrailingHull", "Towline", "Controller")


@pytest.mark.parametrize("identifier", ALL_FMUS)
def test_every_variable_readable(fmu_dir, identifier):
    """A getter that raises inside pythonfmu crashes the host: read them all, in
    initialisation mode, after it, and after a step."""
    with opened(fmu_dir, identifier) as inst:
        assert inst.variables
        inst.setup(0.0, {})
        in_init = read_all(inst)
        inst.exit_initialization()
        after = read_all(inst)
        inst.do_step(0.0, 0.05)
        stepped = read_all(inst)
    assert set(in_init) == set(after) == set(stepped) == set(inst.variables)
    for values in (in_init, after, stepped):
        assert all(isinstance(v, bool) or math.isfinite(v) for v in values.values()), values


def drive(inst, identifier, k):
    """Give the FMU some inputs that change with k (so that a rollback has something to undo)."""
    if identifier in HULLS:
        inputs = {"tension": 0.005 + 0.001 * k, "gamma": 0.1 * math.sin(k), "delta": 0.05 * math.cos(k)}
    elif identifier == "Towline":
        inputs = {"y1": 0.01 * k, "psi1": 0.02 * math.sin(k), "y2": -0.01 * k, "psi2": 0.03}
    else:
        inputs = {"psi1": 0.01 * k, "v1": -0.02, "r1": 0.005 * k, "y1": 0.1 * math.sin(k)}
    inst.set_parameters({n: v for n, v in inputs.items() if n in inst.variables})


@pytest.mark.parametrize("identifier", ALL_FMUS)
def test_fmu_state_round_trip(fmu_dir, identifier):
    h = 0.1
    with opened(fmu_dir, identifier) as inst:
        params = hull_params(identifier) if identifier in HULLS else {}
        if identifier == "Controller":
            params = dict(GAINS)
        inst.setup(0.0, params)
        inst.exit_initialization()
        for k in range(3):
            drive(inst, identifier, k)
            inst.do_step(k * h, h)
        saved_values = read_all(inst)
        state = inst.get_state()

        def advance():
            rows = []
            for k in range(3, 6):
                drive(inst, identifier, k)
                inst.do_step(k * h, h)
                rows.append(read_all(inst))
            return rows

        first = advance()
        inst.set_state(state)
        assert read_all(inst) == saved_values  # states and held inputs are back
        second = advance()
        assert first == second
        if identifier in HULLS:
            assert first[-1]["y"] != saved_values["y"]  # the rollback undid a real change
        # Many saved states, restored out of order, then all freed.
        more = []
        for k in range(6, 9):
            drive(inst, identifier, k)
            inst.do_step(k * h, h)
            more.append((inst.get_state(), read_all(inst)))
        for st, values in reversed(more):
            inst.set_state(st)
            assert read_all(inst) == values
        inst.set_state(state)
        assert read_all(inst) == saved_values
        for st, _ in more:
            inst.free_state(st)
        inst.free_state(state)
        drive(inst, identifier, 3)
        inst.do_step(3 * h, h)  # still works after freeing (from the restored time, 0.3)
        assert all(isinstance(v, bool) or math.isfinite(v) for v in read_all(inst).values())


# ----------------------------------------------------------------------------- (f) together, twice


def _run_pair_by_hand(fmu_dir, n_steps=200, h=0.05):
    """The four FMUs wired by hand (Gauss-Seidel), in one process; all freed at the end."""
    names = {"leading": "LeadingHull", "trailing": "TrailingHull", "towline": "Towline", "controller": "Controller"}
    insts = {}
    try:
        for inst_name, ident in names.items():
            insts[inst_name] = FmuInstance(fmu_dir / f"{ident}.fmu", inst_name)
        lead, trail, tow, ctrl = (insts[n] for n in names)
        lead.setup(0.0, {"y_start": 0.05})
        trail.setup(0.0, {})
        tow.setup(0.0, {"length": 1.2, "tension_parameter": 0.005})
        # About the gains of stable.json (pole placement with TC = 1).
        ctrl.setup(0.0, {"k_psi": -3.6, "k_v": 2.0, "k_r": -1.6, "k_y": -1.05})
        for inst in insts.values():
            inst.exit_initialization()
        rows = []
        for k in range(n_steps + 1):
            v1, r1, psi1, y1 = lead.get(list(STATES))
            _, _, psi2, y2 = trail.get(list(STATES))
            tow.set_parameters({"y1": y1, "psi1": psi1, "y2": y2, "psi2": psi2})
            gamma, tension = tow.get(["gamma", "tension"])
            ctrl.set_parameters({"psi1": psi1, "v1": v1, "r1": r1, "y1": y1})
            (delta,) = ctrl.get(["delta"])
            lead.set_parameters({"tension": tension, "gamma": gamma, "delta": delta})
            trail.set_parameters({"tension": tension, "gamma": gamma})
            rows.append((y1, y2, psi1, psi2, gamma, delta))
            if k < n_steps:
                for inst in insts.values():
                    inst.do_step(k * h, h)
        return np.array(rows), insts
    finally:
        for inst in insts.values():
            inst.close()


def test_all_four_fmus_together_twice(fmu_dir):
    first, insts1 = _run_pair_by_hand(fmu_dir)
    assert all(inst.state == "freed" for inst in insts1.values())  # freed
    second, insts2 = _run_pair_by_hand(fmu_dir)
    assert all(inst.state == "freed" for inst in insts2.values())
    assert np.all(np.isfinite(first))
    np.testing.assert_array_equal(first, second)  # a fresh load starts from scratch: identical
    assert np.max(np.abs(first[:, 1])) > 1e-3  # the trailing ship was pulled off the track


def test_two_instances_of_one_fmu_are_independent(fmu_dir):
    with opened(fmu_dir, "TrailingHull", "a") as a, opened(fmu_dir, "TrailingHull", "b") as b:
        a.setup(0.0, {"y_start": 0.1, "psi_start": 0.05})
        b.setup(0.0, {"Yv": -0.2})
        a.exit_initialization()
        b.exit_initialization()
        a.set_parameters({"tension": 0.01, "gamma": 0.3})
        for k in range(10):
            a.do_step(k * 0.1, 0.1)
            b.do_step(k * 0.1, 0.1)
        assert b.get(list(STATES)) == [0.0, 0.0, 0.0, 0.0]  # b has no load and starts at rest
        assert b.get(["Yv"]) == [-0.2] and a.get(["Yv"]) == [KAIMALINO["Yv"]]
        x_ref = reference_states(KAIMALINO, "trailing", 0.5, {"v": 0, "r": 0, "psi": 0.05, "y": 0.1}, 1.0,
                                 {"tension": 0.01, "gamma": 0.3})  # fmt: skip
        np.testing.assert_allclose(a.get(list(STATES)), x_ref, atol=1e-9)

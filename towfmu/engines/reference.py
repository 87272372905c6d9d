"""The monolithic reference: the same nonlinear equations as one ODE for solve_ivp.

It uses the physics package (the same equations the FMUs bundle) but none of
the FMU or master code, and integrates at tight tolerance, so the difference
between it and a co-simulation is the coupling error of the master.

State order: the thesis' x = [v2, r2, v1, r1, y2, y1, psi2, psi1].
"""

from __future__ import annotations

import math
import time as _time
from typing import Optional, Sequence

import numpy as np
from scipy.integrate import solve_ivp

from towfmu.engines.support import ivp_result
from towfmu.master.execution import SimulationResult
from towfmu.names import STATE_ORDER
from towfmu.physics.equations import (
    LEADING,
    TRAILING,
    hull_coefficients,
    hull_derivatives,
    rudder_command,
    towline_load,
    towline_sin_gamma,
)
from towfmu.physics.ships import ShipData
from towfmu.scenario import Scenario


def _coeffs(ship: ShipData):
    return hull_coefficients(
        ship.m, ship.Iz, ship.Yv, ship.Yr, ship.Nv, ship.Nr, ship.Yvdot, ship.Yrdot, ship.Nvdot, ship.Nrdot, ship.u
    )


class PairOde:
    """Right-hand side f(t, x) of the coupled pair, and its algebraic outputs."""

    def __init__(self, scenario: Scenario, gains: Optional[Sequence[float]] = None) -> None:
        self.c1 = _coeffs(scenario.leading)
        self.c2 = _coeffs(scenario.trailing)
        self.Yd, self.Nd = scenario.leading.Ydelta, scenario.leading.Ndelta
        tow = scenario.towline
        self.T, self.l, self.xp1, self.xp2 = tow.tension, tow.length, tow.attachment_leading, tow.attachment_trailing
        self.k = tuple(gains) if gains is not None else tuple(scenario.controller.resolved_gains(scenario.leading))
        self.limit = scenario.controller.rudder_limit

    def algebraic(self, x: Sequence[float]):
        """(sin gamma, gamma, delta) at state x."""
        v2, r2, v1, r1, y2, y1, psi2, psi1 = x
        s = towline_sin_gamma(y1, psi1, y2, psi2, self.l, self.xp1, self.xp2)
        gamma = math.asin(max(-1.0, min(1.0, s)))
        delta = rudder_command(psi1, v1, r1, y1, *self.k, self.limit)
        return s, gamma, delta

    def __call__(self, t: float, x: Sequence[float]) -> list:
        v2, r2, v1, r1, y2, y1, psi2, psi1 = x
        _s, gamma, delta = self.algebraic(x)
        Y1, N1 = towline_load(LEADING, self.T, gamma, psi1, self.xp1)
        Y2, N2 = towline_load(TRAILING, self.T, gamma, psi2, self.xp2)
        dv1, dr1, dpsi1, dy1 = hull_derivatives(self.c1, v1, r1, psi1, Y1 + self.Yd * delta, N1 + self.Nd * delta)
        dv2, dr2, dpsi2, dy2 = hull_derivatives(self.c2, v2, r2, psi2, Y2, N2)
        return [dv2, dr2, dv1, dr1, dy2, dy1, dpsi2, dpsi1]


def chain_ode(scenario: Scenario, gains: Optional[Sequence[float]] = None):
    """The scenario's :class:`towfmu.engines.chain_reference.ChainOde` (any N; nondimensional; chain
    state order), gains (k_psi, k_v, k_r, k_y) default the controller's."""
    from towfmu.engines.chain_reference import ChainOde

    lines = scenario.towlines
    k = gains if gains is not None else scenario.controller.resolved_gains(scenario.leading)
    return ChainOde(scenario.ships, [t.tension for t in lines], [t.length for t in lines],
                    [t.attachment_leading for t in lines], [t.attachment_trailing for t in lines], k,
                    scenario.controller.rudder_limit)  # fmt: skip


def initial_state(scenario: Scenario) -> np.ndarray:
    """The scenario's initial state in STATE_ORDER."""
    return np.array([scenario.initial.get(n, 0.0) for n in STATE_ORDER], dtype=float)


def solve_reference(
    scenario: Scenario,
    t_eval: Optional[np.ndarray] = None,
    rtol: float = 1e-11,
    atol: float = 1e-13,
    method: str = "DOP853",
    gains: Optional[Sequence[float]] = None,
) -> SimulationResult:
    """Integrate the pair (or a chain: :mod:`towfmu.engines.chain_reference`) monolithically; the
    result has the co-simulation's signal names (y1, y2, psi1, psi2, v1, v2, r1, r2, delta, gamma;
    a chain's :func:`towfmu.names.chain_signal_names`). Stops at a towline past
    90 degrees (completed False). Times and signals are those of the nondimensional model
    (the scenario's simulation times [s] are divided by L/U, 1 for the thesis' scenarios)."""
    sim = scenario.simulation
    if t_eval is None:
        n = int(round(sim.stop_time / sim.output_interval))
        t_eval = np.linspace(0.0, n * sim.output_interval / scenario.scale.time, n + 1)
    if scenario.n_ships > 2:  # a chain: its monolithic ODE (towfmu.engines.chain_reference)
        from towfmu.engines.chain_reference import chain_initial_state, solve_chain_reference

        ode = chain_ode(scenario, gains)
        return solve_chain_reference(ode, chain_initial_state(scenario.n_ships, scenario.initial), t_eval, rtol,
                                     atol, method)  # fmt: skip
    ode = PairOde(scenario, gains)

    def past_limit(t, x):
        return 1.0 - abs(ode.algebraic(x)[0])

    past_limit.terminal = True
    wall0 = _time.perf_counter()
    sol = solve_ivp(
        ode,
        (float(t_eval[0]), float(t_eval[-1])),
        initial_state(scenario),
        method=method,
        t_eval=t_eval,
        rtol=rtol,
        atol=atol,
        events=past_limit,
    )
    x = sol.y
    signals = {name: x[i].copy() for i, name in enumerate(STATE_ORDER)}
    alg = np.array([ode.algebraic(x[:, j]) for j in range(x.shape[1])]).reshape(-1, 3)
    signals["gamma"], signals["delta"] = alg[:, 1].copy(), alg[:, 2].copy()
    return ivp_result(sol, signals, "towline angle past 90 degrees", method, rtol, wall0)

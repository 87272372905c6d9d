"""The monolithic reference for a chain of N ships: the nonlinear equations as one ODE for solve_ivp.

The pair's :mod:`towfmu.engines.reference` generalised. Ship 1 leads (rudder, saturated full-state
autopilot on ship 1 alone); line j joins ship j (ahead) and ship j + 1 (astern):

    sin(gamma_j) = (y_{j+1} + xf_{j+1} sin(psi_{j+1}) - y_j + xa_j sin(psi_j)) / l_j

with the pair's towline loads (:func:`towfmu.physics.equations.towline_load`): the "leading" load
of line j on ship j, the "trailing" load on ship j + 1, summed on a ship in the middle. It uses the
physics package (the equations the FMUs bundle) and none of the FMU, master or scenario code: its
inputs are plain arrays, so that it can be wired to any scenario format. For N = 2 it is the pair's
:class:`~towfmu.engines.reference.PairOde`, operation for operation (the same trajectory to
round-off, ``tests/test_chain_linear.py``).

State order :func:`towfmu.names.chain_state_order`: (psi1, v1, r1, y1, ..., psiN, vN, rN, yN).
Nondimensional (lengths in ship lengths of ship 1, time in L/U).
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Mapping, Sequence
from typing import Optional, Union

import numpy as np
from scipy.integrate import solve_ivp

from towfmu.engines.support import ivp_result
from towfmu.master.execution import SimulationResult
from towfmu.names import chain_state_order, chain_towline_angle_names
from towfmu.physics.equations import (
    LEADING,
    TRAILING,
    HullCoefficients,
    hull_coefficients,
    hull_derivatives,
    rudder_command,
    towline_load,
    towline_sin_gamma,
)
from towfmu.physics.ships import ShipData

__all__ = ["ChainOde", "chain_initial_state", "solve_chain_reference"]

ShipInput = Union[ShipData, Mapping]


def _ship(ship: ShipInput) -> ShipData:
    if isinstance(ship, ShipData):
        return ship
    return ShipData(**{k: (v if k == "name" else float(v)) for k, v in ship.items()})


def _coeffs(ship: ShipData) -> HullCoefficients:
    return hull_coefficients(
        ship.m, ship.Iz, ship.Yv, ship.Yr, ship.Nv, ship.Nr, ship.Yvdot, ship.Yrdot, ship.Nvdot, ship.Nrdot, ship.u
    )


class ChainOde:
    """Right-hand side f(t, x) of the chain, and its algebraic outputs.

    ships: N ships (ShipData or mappings of floats), leading first, the first with Ydelta, Ndelta;
    tensions, lengths: N - 1 floats, one per line; xa: N - 1 floats, xa_j aft of amidships on ship
    j; xf: N - 1 floats, xf_{j+1} forward of amidships on ship j + 1; gains: (k_psi, k_v, k_r, k_y)
    of ship 1; rudder_limit: the saturation [rad] (math.inf: none). Raises ValueError on bad counts.
    """

    def __init__(
        self,
        ships: Sequence[ShipInput],
        tensions: Sequence[float],
        lengths: Sequence[float],
        xa: Sequence[float],
        xf: Sequence[float],
        gains: Sequence[float],
        rudder_limit: float = 0.4,
    ) -> None:
        self.ships = [_ship(s) for s in ships]
        self.n = len(self.ships)
        if self.n < 2:
            raise ValueError(f"a chain needs at least 2 ships, got {self.n}")
        lines = [tuple(float(a) for a in seq) for seq in (tensions, lengths, xa, xf)]
        for name, seq in zip(("tensions", "lengths", "xa", "xf"), lines, strict=True):
            if len(seq) != self.n - 1:
                raise ValueError(f"{name}: expected {self.n - 1} entries (one per towline), got {len(seq)}")
        self.T, self.l, self.xa, self.xf = lines
        if not self.ships[0].has_rudder:
            raise ValueError("the leading ship needs Ydelta and Ndelta")
        self.c = [_coeffs(s) for s in self.ships]
        self.Yd, self.Nd = self.ships[0].Ydelta, self.ships[0].Ndelta
        self.k = tuple(float(g) for g in gains)
        if len(self.k) != 4:
            raise ValueError(f"gains: expected 4 (k_psi, k_v, k_r, k_y), got {len(self.k)}")
        self.limit = float(rudder_limit)
        self.state_order = chain_state_order(self.n)

    def sin_gammas(self, x: Sequence[float]) -> list[float]:
        """sin(gamma_j) of every line at state x (may exceed 1 in magnitude)."""
        return [
            towline_sin_gamma(x[4 * j + 3], x[4 * j], x[4 * j + 7], x[4 * j + 4], self.l[j], self.xa[j], self.xf[j])
            for j in range(self.n - 1)
        ]

    def algebraic(self, x: Sequence[float]) -> tuple[list[float], list[float], float]:
        """(sin gammas, gammas, delta) at state x."""
        s = self.sin_gammas(x)
        gammas = [math.asin(max(-1.0, min(1.0, sj))) for sj in s]
        delta = rudder_command(x[0], x[1], x[2], x[3], *self.k, self.limit)
        return s, gammas, delta

    def __call__(self, t: float, x: Sequence[float]) -> list[float]:
        _s, gammas, delta = self.algebraic(x)
        loads: list[Optional[tuple[float, float]]] = [None] * self.n
        for j, gamma in enumerate(gammas):
            ahead = towline_load(LEADING, self.T[j], gamma, x[4 * j], self.xa[j])
            astern = towline_load(TRAILING, self.T[j], gamma, x[4 * j + 4], self.xf[j])
            # Ship j + 1 gets the line ahead first; a middle ship then adds the line astern.
            loads[j + 1] = astern
            prev = loads[j]
            loads[j] = ahead if prev is None else (prev[0] + ahead[0], prev[1] + ahead[1])
        out: list[float] = []
        for k in range(self.n):
            psi, v, r = x[4 * k], x[4 * k + 1], x[4 * k + 2]
            Yk, Nk = loads[k]  # type: ignore[misc]
            if k == 0:
                Yk, Nk = Yk + self.Yd * delta, Nk + self.Nd * delta
            dv, dr, dpsi, dy = hull_derivatives(self.c[k], v, r, psi, Yk, Nk)
            out += [dpsi, dv, dr, dy]
        return out


def chain_initial_state(n_ships: int, initial: Mapping[str, float]) -> np.ndarray:
    """The state vector (4N,) in chain order from a mapping such as {"y1": 0.01} (missing: 0)."""
    order = chain_state_order(n_ships)
    unknown = set(initial) - set(order)
    if unknown:
        raise ValueError(f"initial: unknown state {sorted(unknown)[0]!r}; states are {', '.join(order)}")
    return np.array([float(initial.get(n, 0.0)) for n in order])


def solve_chain_reference(
    ode: ChainOde,
    x0: Sequence[float],
    t_eval: np.ndarray,
    rtol: float = 1e-11,
    atol: float = 1e-13,
    method: str = "DOP853",
) -> SimulationResult:
    """Integrate the chain monolithically over t_eval (nondimensional times).

    The result's signals are the states (y1 .. yN, psi1 .., v1 .., r1 ..), ``delta`` and the
    towline angles (:func:`towfmu.names.chain_towline_angle_names`: ``gamma`` for a pair). It
    stops when a towline passes 90 degrees (completed False, message says when).
    """
    t_eval = np.asarray(t_eval, dtype=float)
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (4 * ode.n,):
        raise ValueError(f"x0: expected {4 * ode.n} states, got shape {x0.shape}")

    def past_limit(t, x):
        return 1.0 - max(abs(s) for s in ode.sin_gammas(x))

    past_limit.terminal = True
    wall0 = _time.perf_counter()
    sol = solve_ivp(
        ode,
        (float(t_eval[0]), float(t_eval[-1])),
        x0,
        method=method,
        t_eval=t_eval,
        rtol=rtol,
        atol=atol,
        events=past_limit,
    )
    x = sol.y
    signals = {name: x[i].copy() for i, name in enumerate(ode.state_order)}
    n_lines = ode.n - 1
    gam = np.empty((n_lines, x.shape[1]))
    delta = np.empty(x.shape[1])
    for i in range(x.shape[1]):
        _s, g, d = ode.algebraic(x[:, i])
        gam[:, i], delta[i] = g, d
    signals["delta"] = delta
    for j, name in enumerate(chain_towline_angle_names(ode.n)):
        signals[name] = gam[j].copy()
    return ivp_result(sol, signals, "a towline angle past 90 degrees", method, rtol, wall0)

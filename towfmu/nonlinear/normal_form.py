"""The linear and normal-form predictions: the critical TC, the first Lyapunov coefficient of the
Hopf bifurcation (Kuznetsov's invariant formula on the monolithic ODE) and its type."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Optional

import numpy as np
from numpy.typing import NDArray

from towfmu.errors import ScenarioError
from towfmu.names import STATE_ORDER, chain_state_order, chain_towline_angle_names
from towfmu.physics.units import NONDIMENSIONAL_UNITS, Units
from towfmu.presentation.result_view import ResultView, equal_values
from towfmu.scenario import Controller, Scenario
from towfmu.studies.crossing import crossings
from towfmu.studies.parameters import AnalyticModel

if TYPE_CHECKING:
    import pandas

# --------------------------------------------------------------------------- linear and normal form


def with_time_constant(scenario: Scenario, tc: float) -> Scenario:
    """The scenario with the control time constant ``tc`` (gains by pole placement), same rudder limit."""
    return scenario.with_changes(
        controller=Controller(time_constant=float(tc), gains=None, rudder_limit=scenario.controller.rudder_limit)
    )


@dataclass(frozen=True)
class LinearPrediction:
    """The linearisation at straight-line towing: ``eigenvalue`` the critical one (largest real part,
    Im >= 0) [1/time unit], ``degree`` its real part (the degree of stability), ``frequency`` |Im|
    [rad/time unit], ``period`` 2 pi / |Im| [time units] (None for a real eigenvalue)."""

    eigenvalue: complex
    degree: float
    frequency: float
    period: Optional[float]

    def describe(self, units: Units = NONDIMENSIONAL_UNITS) -> str:
        """One line (:func:`towfmu.presentation.nonlinear.linear_text`)."""
        from towfmu.presentation.nonlinear import linear_text

        return linear_text(self, units)


def linear_prediction(scenario: Scenario) -> LinearPrediction:
    """The critical eigenvalue of the closed-form 8x8 at the scenario's parameters and gains."""
    from towfmu.linear.eigen import eigen_analysis
    from towfmu.studies.parameters import scenario_jacobian

    A = scenario_jacobian(scenario)  # a pair's 8x8 or a chain's 4N x 4N
    if scenario.n_ships > 2:
        from towfmu.linear.chain_eigen import chain_eigen_analysis

        a = chain_eigen_analysis(A).analysis
    else:
        a = eigen_analysis(A)
    z = complex(a.eigenvalues[0])
    z = complex(z.real, abs(z.imag))
    return LinearPrediction(z, float(z.real), abs(z.imag), 2.0 * math.pi / abs(z.imag) if z.imag != 0.0 else None)


def critical_time_constant(
    scenario: Scenario, tc_range: tuple[float, float] = (0.05, 20.0), n: int = 160
) -> list[tuple[float, int]]:
    """Every TC in ``tc_range`` where the degree of stability changes sign: (TC_crit, direction),
    direction +1 for stable below / unstable above, -1 for the reverse; the shared crossing finder
    (:func:`towfmu.studies.crossing.crossings`) on a geometric grid of ``n`` points, to 1e-12."""
    tcs = np.geomspace(tc_range[0], tc_range[1], n)
    _, _, roots, sign, _ = crossings(AnalyticModel(scenario), {}, "tc", tcs)
    return [(float(r), int(d)) for r, d in zip(roots, sign, strict=True)]


def _multilinear(f: Any, h: float, n: int = 8) -> tuple[Any, Any]:
    """B(a, b) and C(a, b, c): the second and third derivatives of f: R^n -> R^n at 0, applied to
    complex vectors, by central differences with step h."""

    def b_real(u: NDArray, v: NDArray) -> NDArray:
        return (f(h * (u + v)) - f(h * (u - v)) - f(h * (v - u)) + f(-h * (u + v))) / (4.0 * h * h)

    def c_real(u: NDArray, v: NDArray, w: NDArray) -> NDArray:
        tot = np.zeros(n)
        for s1 in (1.0, -1.0):
            for s2 in (1.0, -1.0):
                for s3 in (1.0, -1.0):
                    tot = tot + s1 * s2 * s3 * f(h * (s1 * u + s2 * v + s3 * w))
        return tot / (8.0 * h**3)

    def parts(a: NDArray) -> tuple[tuple[NDArray, complex], tuple[NDArray, complex]]:
        return (a.real, 1.0), (a.imag, 1j)

    def B(a: NDArray, b: NDArray) -> NDArray:
        out = np.zeros(n, dtype=complex)
        for ua, ca in parts(a):
            for ub, cb in parts(b):
                if ua.any() and ub.any():
                    out = out + ca * cb * b_real(ua, ub)
        return out

    def C(a: NDArray, b: NDArray, c: NDArray) -> NDArray:
        out = np.zeros(n, dtype=complex)
        for ua, ca in parts(a):
            for ub, cb in parts(b):
                for uc, cc in parts(c):
                    if ua.any() and ub.any() and uc.any():
                        out = out + ca * cb * cc * c_real(ua, ub, uc)
        return out

    return B, C


def _ode_and_jacobian(scenario: Scenario) -> tuple[Any, NDArray]:
    """The monolithic right-hand side f(x) and its closed-form Jacobian at x = 0: a pair's
    (thesis state order, 8) or a chain's (:func:`towfmu.names.chain_state_order`, 4N)."""
    if scenario.n_ships > 2:
        from towfmu.engines.reference import chain_ode
        from towfmu.linear.chain_stability import chain_analytic_jacobian

        ode: Any = chain_ode(scenario)
        A = chain_analytic_jacobian(scenario)
    else:
        from towfmu.engines.reference import PairOde
        from towfmu.linear.stability import analytic_jacobian

        ode = PairOde(scenario)
        A = analytic_jacobian(scenario)

    def f(x: NDArray) -> NDArray:
        return np.asarray(ode(0.0, x), dtype=float)

    return f, A


def first_lyapunov(scenario: Scenario, h: float = 2e-3) -> tuple[complex, complex, NDArray, float]:
    """The cubic normal-form coefficient at the scenario's (Hopf) parameters, a pair or a chain.

    Returns (lambda, c1, q, l1): the critical eigenvalue [1/time unit], Kuznetsov's
    c1 = <p, C(q,q,q*) + B(q*, h20) + 2 B(q, h11)> / 2 with h11 = -A^-1 B(q,q*),
    h20 = (2 i omega - A)^-1 B(q,q), the critical eigenvector q (a pair: thesis state order, 8;
    a chain: :func:`towfmu.names.chain_state_order`, 4N; |q| = 1, <p, q> = 1) and
    l1 = Re(c1) / omega. On the centre manifold z' = lambda z + c1 z |z|^2, x ~ 2 Re(z q): a
    cycle of |z|^2 = -Re(lambda) / Re(c1), frequency Im(lambda) + Im(c1) |z|^2. The right-hand
    side is the monolithic reference's (:mod:`towfmu.engines.reference`, :mod:`towfmu.engines.chain_reference`).
    The system is odd (f(-x) = -f(x)), so B vanishes; it is computed anyway. The rudder
    saturation is not smooth: the normal form holds while the rudder stays inside its limit.
    """
    f, A = _ode_and_jacobian(scenario)
    n = A.shape[0]
    w, V = np.linalg.eig(A)
    i = int(np.argmax(w.real + 1e-12 * w.imag))
    lam = complex(w[i])
    if lam.imag < 0.0:
        lam, q = lam.conjugate(), V[:, i].conjugate()
    else:
        q = V[:, i]
    if abs(lam.imag) < 1e-9:
        raise ScenarioError("controller.time_constant", "the critical eigenvalue is real: not a Hopf point")
    wl, U = np.linalg.eig(A.T)
    p = U[:, int(np.argmin(np.abs(wl - lam.conjugate())))]
    p = p / np.vdot(p, q).conjugate()
    omega = lam.imag
    B, C = _multilinear(f, h, n)
    qb = q.conjugate()
    h11 = -np.linalg.solve(A, B(q, qb))
    h20 = np.linalg.solve(2j * omega * np.eye(n) - A, B(q, q))
    c1 = 0.5 * np.vdot(p, C(q, q, qb) + B(qb, h20) + 2.0 * B(q, h11))
    return lam, complex(c1), q, float(c1.real / omega)


@dataclass(frozen=True)
class HopfPoint:
    """A Hopf point in TC: ``tc`` the critical TC, ``direction`` +1 (unstable above) / -1,
    ``frequency`` omega = Im of the critical pair there [rad/time unit], ``period`` 2 pi / omega,
    ``c1`` the normal-form coefficient, ``l1`` = Re(c1) / omega the first Lyapunov coefficient,
    ``kind`` "subcritical" (l1 > 0: an unstable cycle on the stable side) or "supercritical" (l1 < 0:
    a stable cycle on the unstable side), ``mode`` signal -> |2 q_k| (the normal form's amplitude of
    each signal per unit |z|; delta unsaturated, gamma linearised)."""

    tc: float
    direction: int
    frequency: float
    c1: complex
    l1: float
    mode: dict[str, float]

    @property
    def period(self) -> float:
        """2 pi / omega [time units]."""
        return 2.0 * math.pi / self.frequency

    @property
    def kind(self) -> str:
        """ "subcritical" or "supercritical" (or "degenerate" for l1 == 0)."""
        return "subcritical" if self.l1 > 0.0 else "supercritical" if self.l1 < 0.0 else "degenerate"

    def cycle(self, eigenvalue: complex) -> Optional[tuple[dict[str, float], float]]:
        """The normal form's cycle where the critical eigenvalue is ``eigenvalue`` (Im > 0):
        (amplitude per signal, period), or None where it has none. |z|^2 = -Re(lambda) / Re(c1)
        (a cycle where that is > 0), frequency Im(lambda) + Im(c1) |z|^2."""
        r2 = -eigenvalue.real / self.c1.real if self.c1.real != 0.0 else -1.0
        if r2 <= 0.0:
            return None
        r = math.sqrt(r2)
        w = abs(eigenvalue.imag) + self.c1.imag * r2
        return {k: v * r for k, v in self.mode.items()}, (2.0 * math.pi / w if w > 0.0 else math.nan)

    def describe(self, units: Units = NONDIMENSIONAL_UNITS) -> str:
        """One line (:func:`towfmu.presentation.nonlinear.hopf_point_text`)."""
        from towfmu.presentation.nonlinear import hopf_point_text

        return hopf_point_text(self, units)


class HopfPoints(ResultView, list):  # type: ignore[misc]
    """:func:`hopf_points`' answer: a list of :class:`HopfPoint` (ascending TC) that also says its
    units, exports (``to_json_dict``, ``to_pandas``: one row per point) and plots (degree of
    stability against TC, the Hopf points marked).

    Attributes
    ----------
    scenario : str
        The scenario's name.
    tc_range : tuple of float
        The TC range searched [L/U].
    user_units : Units
        The scenario's units, in which ``to_json_dict`` and ``to_pandas`` present the numbers.

    Examples
    --------
    >>> pts = towfmu.hopf_points("unstable")
    >>> pts.to_pandas()[["tc", "kind"]].round(3).values.tolist()
    [[1.084, 'subcritical']]
    """

    def __init__(self, points: list[HopfPoint], scenario: str = "", tc_range: tuple[float, float] = (0.05, 20.0),
                 user_units: Units = NONDIMENSIONAL_UNITS) -> None:  # fmt: skip
        list.__init__(self, points)
        self.scenario = scenario
        self.tc_range = tc_range
        self.user_units = user_units

    def __eq__(self, other: object) -> bool:
        if isinstance(other, HopfPoints):
            return list(self) == list(other) and equal_values(self.tc_range, other.tc_range)
        return list.__eq__(self, other)  # a plain list compares by its points

    __hash__ = None  # type: ignore[assignment]

    def _unit_kinds(self) -> dict[str, str]:
        return {"tc": "time", "period": "time", "frequency": "rate", "tc_range": "time"}

    def _summary(self) -> dict[str, Any]:
        t = self.user_units.factor("time")
        pts = ", ".join(f"{p.tc * t:.4g} ({p.kind})" for p in self[:6]) + (", ..." if len(self) > 6 else "")
        return {"scenario": self.scenario, "points": len(self), "tc": pts or "none in range"}

    def _rows(self) -> list[dict[str, Any]]:
        u = self.user_units
        t, r = u.factor("time"), u.factor("rate")
        return [{"tc": p.tc * t, "direction": p.direction, "frequency": p.frequency * r, "period": p.period * t,
                 "l1": p.l1, "kind": p.kind} for p in self]  # fmt: skip

    def to_json_dict(self) -> dict[str, Any]:
        """The points (TC, direction, frequency, period, l1, kind) in the scenario's units."""
        t = self.user_units.factor("time")
        return {"scenario": self.scenario, "tc_range": [x * t for x in self.tc_range], "points": self._rows(),
                "units": self.units}  # fmt: skip

    def to_pandas(self) -> pandas.DataFrame:
        """One row per Hopf point."""
        import pandas

        return pandas.DataFrame(self._rows(), columns=["tc", "direction", "frequency", "period", "l1", "kind"])

    def __repr__(self) -> str:
        return ResultView.__repr__(self)


def _mode_amplitudes(scenario: Scenario, q: NDArray) -> dict[str, float]:
    """|2 q_k| per signal: offsets and headings of every ship, delta (unsaturated) and every
    towline angle (linearised; a pair's ``gamma``, a chain's ``gamma1`` ...)."""
    n = scenario.n_ships
    order = STATE_ORDER if n == 2 else chain_state_order(n)
    x = dict(zip(order, q, strict=True))
    k_psi, k_v, k_r, k_y = scenario.controller.resolved_gains(scenario.leading)
    delta = -(k_psi * x["psi1"] + k_v * x["v1"] + k_r * x["r1"] + k_y * x["y1"])
    vals = {f"y{k}": x[f"y{k}"] for k in range(1, n + 1)} | {f"psi{k}": x[f"psi{k}"] for k in range(1, n + 1)}
    if n == 2:  # the pair's keys in the pair's order
        vals = {"y1": x["y1"], "y2": x["y2"], "psi1": x["psi1"], "psi2": x["psi2"]}
    vals["delta"] = delta
    for j, (name, tow) in enumerate(zip(chain_towline_angle_names(n), scenario.towlines, strict=True), start=1):
        vals[name] = (x[f"y{j + 1}"] - x[f"y{j}"] + tow.attachment_trailing * x[f"psi{j + 1}"]
                      + tow.attachment_leading * x[f"psi{j}"]) / tow.length  # fmt: skip
    return {k: 2.0 * abs(v) for k, v in vals.items()}


def hopf_points(scenario: Scenario, tc_range: tuple[float, float] = (0.05, 20.0), n: int = 160) -> HopfPoints:
    """Every Hopf point in TC of the scenario's T, l, xp (see :func:`critical_time_constant`)."""
    out = HopfPoints([], scenario.name, (float(tc_range[0]), float(tc_range[1])), scenario.user_units)
    for tc, direction in critical_time_constant(scenario, tc_range, n):
        sc = with_time_constant(scenario, tc)
        lam, c1, q, l1 = first_lyapunov(sc)
        out.append(HopfPoint(tc, direction, lam.imag, c1, l1, _mode_amplitudes(sc, q)))
    return out


def nearest_hopf(scenario: Scenario, tc: Optional[float] = None) -> Optional[HopfPoint]:
    """The Hopf point in TC nearest to ``tc`` (default the scenario's), or None (no TC crossing,
    or a controller given by its gains)."""
    tc = tc if tc is not None else scenario.controller.time_constant
    if tc is None:
        return None
    points = hopf_points(scenario)
    return min(points, key=lambda p: abs(math.log(p.tc / tc))) if points else None

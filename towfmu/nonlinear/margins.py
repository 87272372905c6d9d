"""Stability margins of one scenario: how far each design parameter is from the stability boundary.

For each parameter the user controls (the control time constant TC, the towline tension T and
length l, the attachment points xp1 and xp2), holding the others at the scenario's values, the
degree of stability of the closed-form 8x8 (:mod:`towfmu.linear.closed_form`, the largest real part
of the eigenvalues) is scanned over a range around the scenario's value and every sign change is
refined to an exact root by the shared crossing finder (:func:`towfmu.studies.crossing.crossings`,
to 1e-12 in the parameter, the same finder as the stability regions). The *margin* on each side
is the nearest crossing below and above the scenario's value, or "none in [range]".

Also: the least-damped mode (the eigenvalue with the largest real part, the slowest to die out or
the fastest to grow: its damping ratio, period and which ship moves most); for a controller given
by TC, the type of the nearest Hopf point in TC (the first Lyapunov coefficient of the normal form,
:func:`towfmu.nonlinear.normal_form.first_lyapunov`) and, when it is subcritical and the tow is stable, the
normal form's estimate of the basin edge (the unstable cycle's amplitude at the scenario's
eigenvalue); and one sentence in words.

Units: the model's nondimensional units throughout (lengths in L, times in L/U, rates per L/U);
the attachment points are scanned over [0, the ship's own length]. Text and JSON in the scenario's
units are written by :mod:`towfmu.presentation.analyses` (``Margins.units`` says which).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np
from numpy.typing import NDArray

from towfmu.output.results import MIN_PERIODS
from towfmu.physics.units import NONDIMENSIONAL_UNITS, Units
from towfmu.presentation import analyses as text
from towfmu.presentation.analyses import format_change
from towfmu.presentation.quantities import parameter_value_text

__all__ = [
    "MARGIN_PARAMETERS",
    "MIN_PERIODS",
    "attach_margins",
    "Crossing",
    "HopfMargin",
    "LeastDampedMode",
    "Margin",
    "Margins",
    "compute_margins",
    "format_change",
    "format_value",
    "chain_least_damped_mode",
    "least_damped_mode",
    "scan_grid",
]

#: The design parameters whose margins are computed, in the order they are reported.
MARGIN_PARAMETERS = ("tc", "tension", "length", "xp1", "xp2")
#: Points of each parameter's scan (the crossings between them are exact roots).
SCAN_POINTS = 241
#: Factor of the geometric scan range of TC, T and l around the scenario's value: [v/F, v*F].
RANGE_FACTOR = 20.0


def format_value(name: str, value: float, digits: int = 4) -> str:
    """``"TC = 1.535"``, ``"l = 0.9 L"``: a parameter value in the thesis' nondimensional form."""
    return parameter_value_text(name, value, NONDIMENSIONAL_UNITS, digits)


def _is_attachment(name: str) -> bool:
    from towfmu.studies.parameters import parameter

    return parameter(name).line_field in ("attachment_leading", "attachment_trailing")


def scan_grid(name: str, value: float, own_length: float = 1.0) -> NDArray[np.float64]:
    """The scan of one parameter around its scenario value [model units]: geometric over [v/20, 20 v]
    for TC, T, l (every line's); the attachment range [0, own_length] (the ship's own length in L, 1
    for the thesis' ships) for xp1, xp2 and a chain's attachments. Strictly increasing, SCAN_POINTS."""
    if _is_attachment(name):
        return np.linspace(0.0, own_length, SCAN_POINTS)
    return np.geomspace(value / RANGE_FACTOR, value * RANGE_FACTOR, SCAN_POINTS)


@dataclass(frozen=True)
class Crossing:
    """One crossing of the stability boundary along a parameter: ``value`` [the parameter's unit];
    ``direction`` +1 stable below / unstable above, -1 the reverse; ``frequency`` |Im| of the
    critical eigenvalue there (0: a real eigenvalue crosses, a divergence; > 0: a Hopf point);
    ``change`` the relative change from the scenario's value (value / current - 1; None when that
    value is 0)."""

    value: float
    direction: int
    frequency: float
    change: Optional[float]

    def to_json_dict(self, name: str = "", units: Units = NONDIMENSIONAL_UNITS) -> dict[str, Any]:
        """JSON-ready (:func:`towfmu.presentation.analyses.crossing_json`)."""
        return text.crossing_json(self, name, units)


@dataclass(frozen=True)
class Margin:
    """The margin along one parameter: ``value`` the scenario's; ``range`` the scanned [lo, hi];
    ``below``/``above`` the nearest crossing on each side (None: none in the range); ``crossings``
    every crossing found, ascending."""

    parameter: str
    value: float
    range: tuple[float, float]
    below: Optional[Crossing]
    above: Optional[Crossing]
    crossings: tuple[Crossing, ...]

    def describe(self, units: Units = NONDIMENSIONAL_UNITS) -> str:
        """One line, e.g. ``TC = 1: below none in [0.05, 1]; above 1.0835 (+8.4 %, Hopf)``."""
        return text.margin_text(self, units)

    def to_json_dict(self, units: Units = NONDIMENSIONAL_UNITS) -> dict[str, Any]:
        """JSON-ready; a missing side is ``null`` with ``below_text``/``above_text`` saying so."""
        return text.margin_json(self, units)


@dataclass(frozen=True)
class LeastDampedMode:
    """The eigenvalue with the largest real part (Im >= 0) [1 / time unit]: ``damping_ratio``
    -Re/|lambda|; ``period`` 2 pi / Im [time units] (None: a real eigenvalue); ``time_constant``
    1/|Re| (the e-folding time of its decay or growth; None for Re = 0); ``ship`` which ship moves
    most (the larger share of the eigenvector's squared magnitude); ``share`` the shares."""

    eigenvalue: complex
    damping_ratio: float
    period: Optional[float]
    time_constant: Optional[float]
    ship: str
    share: dict[str, float]

    def describe(self, units: Units = NONDIMENSIONAL_UNITS) -> str:
        """One line."""
        return text.mode_text(self, units)

    def to_json_dict(self, units: Units = NONDIMENSIONAL_UNITS) -> dict[str, Any]:
        """JSON-ready."""
        return text.mode_json(self, units, MIN_PERIODS)


@dataclass(frozen=True)
class HopfMargin:
    """The Hopf point in TC nearest the scenario's TC: ``tc``, ``kind`` ("subcritical" /
    "supercritical"), ``l1`` the first Lyapunov coefficient, ``period`` 2 pi / omega there;
    ``basin_edge`` (subcritical, on the stable side): the normal form's unstable cycle at the
    scenario's eigenvalue, signal -> amplitude (y1, y2 [L], psi1, psi2, delta, gamma [rad]), None
    otherwise; ``saturates``: that cycle's rudder amplitude exceeds the limit (the smooth normal
    form then overestimates the edge)."""

    tc: float
    kind: str
    l1: float
    period: float
    basin_edge: Optional[dict[str, float]]
    saturates: bool

    def describe(self, units: Units = NONDIMENSIONAL_UNITS) -> str:
        """One line."""
        return text.hopf_text(self, units)

    def to_json_dict(self, units: Units = NONDIMENSIONAL_UNITS) -> dict[str, Any]:
        """JSON-ready."""
        return text.hopf_json(self, units)


@dataclass
class Margins:
    """Everything :func:`compute_margins` finds (nondimensional; see the module docstring); ``units``
    the scenario's, in which :meth:`format`, :attr:`sentence` and :meth:`to_json_dict` present it."""

    scenario: str
    degree_of_stability: float
    verdict: str
    margins: dict[str, Margin]
    mode: LeastDampedMode
    hopf: Optional[HopfMargin]
    notes: list[str] = field(default_factory=list)
    units: Units = NONDIMENSIONAL_UNITS
    n_ships: int = 2

    @property
    def sentence(self) -> str:
        """The margins in one sentence, in the scenario's units."""
        return text.margins_sentence(self, self.units)

    def format(self) -> str:
        """The lines ``towfmu run`` prints."""
        return text.margins_text(self, self.units)

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-ready (``linear.json``'s ``margins``), in the scenario's units."""
        return text.margins_json(self, self.units, MIN_PERIODS)


def least_damped_mode(matrix: NDArray[np.float64]) -> LeastDampedMode:
    """The least-damped mode of an 8x8 in :data:`towfmu.linear.closed_form.STATE_ORDER`."""
    from towfmu.linear.eigen import eigen_analysis

    a = eigen_analysis(matrix)
    m = a.critical_mode
    z = complex(m.eigenvalue.real, abs(m.eigenvalue.imag))
    ship = "leading" if m.share.get("leading", 0.0) >= m.share.get("trailing", 0.0) else "trailing"
    return LeastDampedMode(
        eigenvalue=z,
        damping_ratio=float(m.damping_ratio),
        period=2.0 * math.pi / z.imag if z.imag > 0.0 else None,
        time_constant=1.0 / abs(z.real) if z.real != 0.0 else None,
        ship=ship,
        share={k: float(v) for k, v in m.share.items()},
    )


def chain_least_damped_mode(matrix: NDArray[np.float64]) -> LeastDampedMode:
    """The least-damped mode of a chain's 4N x 4N (:func:`towfmu.names.chain_state_order`):
    ``ship`` is ``"ship k"`` (1 = leading), the one that moves most; ``share`` per ship."""
    from towfmu.linear.chain_eigen import chain_eigen_analysis

    m = chain_eigen_analysis(matrix).critical_mode
    lam = complex(m.eigenvalue)
    z = complex(lam.real, abs(lam.imag))
    return LeastDampedMode(
        eigenvalue=z,
        damping_ratio=float(m.damping_ratio),
        period=2.0 * math.pi / z.imag if z.imag > 0.0 else None,
        time_constant=1.0 / abs(z.real) if z.real != 0.0 else None,
        ship=f"ship {m.dominant_ship}",
        share={f"ship {k + 1}": float(v) for k, v in enumerate(m.ship_share)},
    )


def _margin(model: Any, name: str, value: float, own_length: float = 1.0) -> Margin:
    from towfmu.studies.crossing import crossings

    y = scan_grid(name, value, own_length)
    _, _, roots, sign, freq = crossings(model, {}, name, y)
    found = tuple(
        Crossing(float(r), int(s), float(f), float(r / value - 1.0) if value != 0.0 else None)
        for r, s, f in zip(roots, sign, freq, strict=True)
    )
    below = [c for c in found if c.value < value]
    above = [c for c in found if c.value > value]
    return Margin(name, float(value), (float(y[0]), float(y[-1])), below[-1] if below else None,
                  above[0] if above else None, found)  # fmt: skip


def _hopf(scenario: Any, tc_margin: Margin, eigenvalue: complex, degree: float) -> Optional[HopfMargin]:
    from towfmu.nonlinear.normal_form import HopfPoint, _mode_amplitudes, first_lyapunov, with_time_constant

    candidates = [c for c in (tc_margin.below, tc_margin.above) if c is not None and c.frequency > 0.0]
    if not candidates:
        return None
    c = min(candidates, key=lambda c: abs(math.log(c.value / tc_margin.value)))
    sc = with_time_constant(scenario, c.value)
    lam, c1, q, l1 = first_lyapunov(sc)
    point = HopfPoint(c.value, c.direction, lam.imag, c1, l1, _mode_amplitudes(sc, q))
    edge = None
    saturates = False
    if point.kind == "subcritical" and degree < 0.0:
        cyc = point.cycle(eigenvalue)
        if cyc is not None:
            edge = {k: float(v) for k, v in cyc[0].items()}
            saturates = edge["delta"] > scenario.controller.rudder_limit
    return HopfMargin(point.tc, point.kind, point.l1, point.period, edge, saturates)


def compute_margins(
    scenario: Any,
    parameters: tuple[str, ...] = MARGIN_PARAMETERS,
    hopf: bool = True,
) -> Margins:
    """The margins of ``scenario`` (a :class:`towfmu.scenario.Scenario`, a pair or a chain) on the
    closed form.

    parameters: which of :data:`MARGIN_PARAMETERS` (``tc`` is skipped for a controller given by
    fixed gains); a chain's default is every line's tension, length and attachment points by
    their indexed names (:func:`towfmu.studies.parameters.scenario_parameters`); hopf: also the
    nearest Hopf point's type and the normal-form basin edge (TC controllers; a pair or a chain).
    Nondimensional throughout.
    """
    from towfmu.studies.parameters import (
        AnalyticModel,
        attachment_limit,
        base_value,
        scenario_jacobian,
        scenario_parameters,
    )

    chain = scenario.n_ships > 2
    if chain and parameters == MARGIN_PARAMETERS:
        parameters = tuple(["tc"] + [n for n in scenario_parameters(scenario) if n != "tc"])
    model = AnalyticModel(scenario)
    A = scenario_jacobian(scenario)
    mode = chain_least_damped_mode(A) if chain else least_damped_mode(A)
    degree = float(mode.eigenvalue.real)
    verdict = "stable" if degree < -1e-9 else "unstable" if degree > 1e-9 else "marginal"
    notes = []
    out: dict[str, Margin] = {}
    for name in parameters:
        value = base_value(scenario, name)
        if value is None:
            notes.append("the controller is given by fixed gains: no TC margin (see the gains' sensitivities)")
            continue
        own = attachment_limit(scenario, name) if _is_attachment(name) else 1.0
        out[name] = _margin(model, name, float(value), own)
    hp = None
    if hopf and "tc" in out:
        try:
            hp = _hopf(scenario, out["tc"], mode.eigenvalue, degree)
        except Exception as exc:  # the normal form is a refinement: say why it is missing, keep the margins
            notes.append(f"no normal form at the nearest Hopf point: {exc}")
    return Margins(scenario.name, degree, verdict, out, mode, hp, notes, scenario.user_units, scenario.n_ships)


def attach_margins(report: Any, scenario: Any) -> Any:
    """Set ``report.margins`` (:func:`compute_margins`) and ``report.sensitivities``
    (:func:`towfmu.studies.sensitivity.sensitivities`) of a
    :class:`~towfmu.linear.stability.StabilityReport` (or a chain's
    :class:`~towfmu.linear.chain_stability.ChainStabilityReport`); returns the report."""
    from towfmu.studies.sensitivity import sensitivities

    report.margins = compute_margins(scenario)
    report.sensitivities = sensitivities(scenario)
    return report

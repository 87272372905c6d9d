"""Sensitivities of the degree of stability to every parameter of the closed-form 8x8.

The degree of stability D is the real part of the critical eigenvalue lambda of the closed-loop
matrix A (:func:`towfmu.linear.closed_form.coupled_matrix`). For a simple eigenvalue with right
eigenvector v (A v = lambda v) and left eigenvector w (w* A = lambda w*),

    d lambda / dp = w* (dA/dp) v / (w* v),        dD/dp = Re(d lambda / dp),

the first-order perturbation formula. dA/dp is the derivative of the closed-form matrix itself,
by a fourth-order central difference of the matrix (A is a rational function of every
parameter; the stencil's error is ~1e-12 of the entries): only the matrix is differenced, the
eigen-derivative is the formula.

Parameters: every ship coefficient but the forward speed u (``leading.<c>`` including the rudder's
``Ydelta``, ``Ndelta``; ``trailing.<c>``), the tow's speed ``speed`` (both ships at once, every
dimensional quantity the user sets (the tension in newtons, TC in seconds, the gains) held, the
prime coefficients kept: see :func:`speed_matrices`), the tension, the towline length, the attachment points, the
control time constant ``tc`` (a TC controller) and the four feedback gains ``gain.k_psi``,
``gain.k_v``, ``gain.k_r``, ``gain.k_y``. With a TC controller the gains follow the leading ship's
coefficients and TC by pole placement (as in the scenario), so a leading-ship coefficient's
sensitivity includes the autopilot's re-tuning; a gain's sensitivity is the partial derivative
with the other gains and everything else held.

Normalised sensitivity (elasticity): (p / D) dD/dp, the percent change of the margin |D| per
percent change of the parameter; positive: increasing p moves the tow away from the boundary
(more stable when stable), negative: towards it. Ranked by |elasticity|.
Units: nondimensional (D per time unit L/U, the speed in units of U); :mod:`towfmu.presentation.analyses`
writes the table and the JSON in the scenario's units (``Sensitivities.units``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np
from numpy.typing import NDArray

from towfmu.linear.closed_form import GAIN_ORDER
from towfmu.physics.ships import HULL_COEFFICIENT_NAMES, RUDDER_COEFFICIENT_NAMES
from towfmu.physics.units import NONDIMENSIONAL_UNITS, Units
from towfmu.presentation import analyses as text

__all__ = [
    "RELATIVE_STEP",
    "Sensitivities",
    "Sensitivity",
    "critical_eigenpair",
    "degree_at",
    "eigenvalue_derivative",
    "finite_difference",
    "matrix_derivative",
    "matrix_at",
    "sensitivities",
    "sensitivity_parameters",
    "speed_matrices",
]

#: Step of the matrix difference relative to the parameter's size.
RELATIVE_STEP = 1e-3
_STENCIL = np.array([-2.0, -1.0, 1.0, 2.0])
_WEIGHTS = np.array([1.0, -8.0, 8.0, -1.0]) / 12.0


def sensitivity_parameters(scenario: Any) -> list[str]:
    """Every parameter of the scenario's closed form, in a fixed order (see the module docstring);
    a chain's by their indexed names: every ship's coefficients, every line's tension, length and
    attachments, the speed, TC and the gains."""
    if scenario.n_ships > 2:
        from towfmu.studies.parameters import scenario_parameters

        names = scenario_parameters(scenario, coefficients=True)
        ships = [n for n in names if n.startswith("ships[")]
        lines = [n for n in names if n.startswith("towlines[")]
        names = ships + lines + ["speed"] + (["tc"] if "tc" in names else [])
        return names + [f"gain.{g}" for g in GAIN_ORDER]
    hull = [c for c in HULL_COEFFICIENT_NAMES if c != "u"]
    names = [f"leading.{c}" for c in hull + list(RUDDER_COEFFICIENT_NAMES)]
    names += [f"trailing.{c}" for c in hull]
    names += ["tension", "length", "xp1", "xp2", "speed"]
    if scenario.controller.time_constant is not None:
        names.append("tc")
    names += [f"gain.{g}" for g in GAIN_ORDER]
    return names


def _value(scenario: Any, name: str) -> float:
    from towfmu.studies.parameters import base_value

    if name.startswith("gain."):
        gains = scenario.controller.resolved_gains(scenario.leading)
        return float(gains[GAIN_ORDER.index(name[5:])])
    if name == "speed":
        return 1.0  # the model's speed unit is the scenario's U
    v = base_value(scenario, name)
    if v is None:
        raise ValueError(f"{name}: not defined for this scenario")
    return float(v)


def matrix_at(scenario: Any, name: str, values: NDArray[np.float64]) -> NDArray[np.float64]:
    """The closed-form matrix with parameter ``name`` set to each of ``values`` (k,) -> (k, 8, 8)
    (a chain's (k, 4N, 4N))."""
    from towfmu.studies.parameters import closed_form_inputs, closed_form_matrices

    values = np.asarray(values, dtype=float)
    if name == "speed":
        return speed_matrices(scenario, values)
    if name.startswith("gain."):
        inputs = closed_form_inputs(scenario, {})
        K = np.broadcast_to(np.asarray(inputs["gains"], dtype=float), values.shape + (4,)).copy()
        K[..., GAIN_ORDER.index(name[5:])] = values
        inputs["gains"] = K
        return closed_form_matrices(inputs)
    A = closed_form_matrices(closed_form_inputs(scenario, {name: values}))
    return np.broadcast_to(A, values.shape + A.shape[-2:])


def speed_matrices(scenario: Any, s: NDArray[np.float64]) -> NDArray[np.float64]:
    """The closed-form 8x8 (k, 8, 8) [per L/U of the scenario] with the tow at ``s`` (k,) times its speed U.

    Every dimensional quantity the user sets is held: a quantity of kind k scales as U^a
    (:func:`towfmu.physics.units.speed_power`), so its model value becomes p' s^-a (the tension
    T'/s^2, TC' s, fixed gains k_v' s, k_r' s); the prime coefficients (u' = 1 included) are kept;
    and the rates per the new L/U are s times the scenario's.
    """
    from towfmu.physics.units import GAIN_KINDS, speed_power
    from towfmu.studies.parameters import closed_form_inputs, closed_form_matrices, line_parameter

    s = np.asarray(s, dtype=float)
    values = {
        line_parameter(j, "tension").name: t.tension * s ** -speed_power("force")
        for j, t in enumerate(scenario.towlines)
    }
    tc = scenario.controller.time_constant
    if tc is not None:
        values["tc"] = tc * s ** -speed_power("time")
    inputs = closed_form_inputs(scenario, values)
    if tc is None:
        k = np.asarray(inputs["gains"], dtype=float)
        powers = np.array([speed_power(GAIN_KINDS[g]) for g in GAIN_ORDER], dtype=float)
        inputs["gains"] = k * s[..., None] ** -powers
    return s[..., None, None] * closed_form_matrices(inputs)


def _step(value: float) -> float:
    return RELATIVE_STEP * (abs(value) if value != 0.0 else 1.0)


def matrix_derivative(scenario: Any, name: str) -> NDArray[np.float64]:
    """dA/dp (8, 8) at the scenario, by the fourth-order central difference of the matrix."""
    p = _value(scenario, name)
    h = _step(p)
    A = matrix_at(scenario, name, p + h * _STENCIL)
    return np.tensordot(_WEIGHTS, A, axes=1) / h


def critical_eigenpair(A: NDArray[np.float64]) -> tuple[complex, NDArray, NDArray, float]:
    """(lambda, v, w, gap): the eigenvalue with the largest real part (Im >= 0), its right and left
    eigenvectors, and the gap in real part to the next eigenvalue that is not its conjugate."""
    lam_all, V = np.linalg.eig(A)
    order = np.lexsort((-lam_all.imag, -lam_all.real))
    i = int(order[0])
    lam = complex(lam_all[i])
    v = V[:, i]
    others = [z for z in lam_all[order[1:]] if abs(z - lam.conjugate()) > 1e-9 * max(1.0, abs(lam))]
    gap = float(lam.real - max(z.real for z in others)) if others else math.inf
    mu, W = np.linalg.eig(A.conj().T)  # w* A = lambda w*  <=>  A^H w = conj(lambda) w
    w = W[:, int(np.argmin(np.abs(mu - lam.conjugate())))]
    return lam, v, w, gap


def eigenvalue_derivative(lam_v_w: tuple[complex, NDArray, NDArray, float], dA: NDArray) -> complex:
    """d lambda = w* dA v / (w* v) for the eigenpair of :func:`critical_eigenpair`."""
    _, v, w, _ = lam_v_w
    return complex(np.vdot(w, dA @ v) / np.vdot(w, v))


def degree_at(scenario: Any, name: str, values: NDArray[np.float64]) -> NDArray[np.float64]:
    """The degree of stability with ``name`` set to each of ``values`` (k,) -> (k,)."""
    return np.linalg.eigvals(matrix_at(scenario, name, values)).real.max(axis=-1)


def finite_difference(scenario: Any, name: str, relative_step: float = 1e-3) -> float:
    """dD/dp by a fourth-order central difference of the degree of stability itself (the check)."""
    p = _value(scenario, name)
    h = relative_step * (abs(p) if p != 0.0 else 1.0)
    return float(np.dot(_WEIGHTS, degree_at(scenario, name, p + h * _STENCIL)) / h)


@dataclass(frozen=True)
class Sensitivity:
    """One parameter: ``value``; ``derivative`` dD/dp [D's unit per p's unit]; ``elasticity``
    (p / D) dD/dp [% of |D| per %]; ``eigenvalue_derivative`` d lambda / dp (complex)."""

    name: str
    value: float
    derivative: float
    elasticity: float
    eigenvalue_derivative: complex

    def effect(self) -> str:
        """ "stabilising" if increasing the parameter lowers D, "destabilising" if it raises it."""
        return "stabilising" if self.derivative < 0.0 else "destabilising" if self.derivative > 0.0 else "none"

    def to_json_dict(self, units: Units = NONDIMENSIONAL_UNITS) -> dict[str, Any]:
        """JSON-ready, in ``units``."""
        return text.sensitivity_json(self, units)


@dataclass
class Sensitivities:
    """The ranked sensitivities (largest |elasticity| first) at the critical eigenvalue."""

    degree_of_stability: float
    eigenvalue: complex
    gap: float
    ranked: list[Sensitivity]
    notes: list[str] = field(default_factory=list)

    def by_name(self) -> dict[str, Sensitivity]:
        """name -> sensitivity."""
        return {s.name: s for s in self.ranked}

    units: Units = NONDIMENSIONAL_UNITS

    def format(self, top: Optional[int] = None) -> str:
        """A text table of the ``top`` most influential parameters (all if None), in the scenario's units."""
        return text.sensitivities_text(self, self.units, top)

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-ready (``linear.json``'s ``sensitivities``), in the scenario's units."""
        return text.sensitivities_json(self, self.units)


def sensitivities(scenario: Any, parameters: Optional[list[str]] = None) -> Sensitivities:
    """The sensitivities of the degree of stability of ``scenario``'s closed form to
    ``parameters`` (default :func:`sensitivity_parameters`), ranked by |elasticity|."""
    from towfmu.studies.parameters import scenario_jacobian

    A = scenario_jacobian(scenario)
    pair = critical_eigenpair(A)
    lam, _, _, gap = pair
    D = lam.real
    rows = []
    for name in parameters or sensitivity_parameters(scenario):
        p = _value(scenario, name)
        dlam = eigenvalue_derivative(pair, matrix_derivative(scenario, name))
        elasticity = p * dlam.real / D if D != 0.0 else math.inf
        rows.append(Sensitivity(name, p, dlam.real, elasticity, dlam))
    rows.sort(key=lambda s: (-abs(s.elasticity), -abs(s.derivative), s.name))
    notes = []
    if gap < 1e-6 * max(1.0, abs(lam)):
        notes.append(f"two modes share the largest real part (gap {gap:.2g}): D is not differentiable here")
    return Sensitivities(D, lam, gap, rows, notes, scenario.user_units)

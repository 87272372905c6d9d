"""Rudder coefficients from the rudder's particulars: the MMG standard method, linearised.

Yasukawa and Yoshimura (2015), "Introduction of MMG standard method for ship maneuvering
predictions", J. Mar. Sci. Technol. 20, 37-52, write the rudder's forces on the hull (origin
amidships, x forward, y to starboard, N clockwise, delta > 0 to starboard) as

    Y_R = -(1 + a_H) F_N cos(delta),   N_R = -(x_R + a_H x_H) F_N cos(delta),   X_R = -(1 - t_R) F_N sin(delta)
    F_N = 1/2 rho A_R U_R^2 f_alpha sin(alpha_R),   f_alpha = 6.13 Lambda / (Lambda + 2.25)   (Fujii)

with A_R the rudder's (movable) area, Lambda its aspect ratio (span^2 / A_R), x_R its longitudinal
position (-0.5 L: at the stern), a_H the rudder-to-hull force increase and x_H where that increase
acts, U_R the inflow speed and alpha_R the effective inflow angle. In a straight run (v = r = 0,
alpha_R = delta) the force is linear in delta for small delta; on the thesis' prime scale
(rho/2 U^2 L^2 and rho/2 U^2 L^3) and with the thesis' sign of delta (delta > 0 turns the ship to
port: Ydelta > 0, Ndelta < 0 for a stern rudder, the opposite sign of the MMG delta):

    Ydelta =  (1 + a_H)             (A_R / L^2) (U_R/U)^2 f_alpha
    Ndelta =  (x_R + a_H x_H) / L   (A_R / L^2) (U_R/U)^2 f_alpha

Only the straight-run slope enters: the flow-straightening factor gamma_R and l_R change the hull's
Yv, Yr, Nv, Nr (given separately), and t_R acts on the surge force, which the sway-yaw model does not
have. U_R/U is ``inflow_speed_ratio`` (default 1: the rudder in the free stream; a working propeller's
slipstream raises it, the hull's wake lowers it, e.g. (1 - w_R) for an idle propeller).

Defaults (:data:`DEFAULTS`): a_H = 0.312, x_H = -0.464 L and x_R = -0.5 L, the paper's values for the
KVLCC2 tanker (x_R = -0.5 L is the MMG convention for a stern rudder); a_H grows with the block
coefficient, so a finer hull has a smaller one. Positions are from the origin of the hull's
coefficients: amidships in the MMG method, the centre of gravity in Clarke's estimates (close to
amidships for most ships).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from towfmu.errors import ParameterError

__all__ = ["DEFAULTS", "RudderParticulars", "fujii_normal_force_slope", "rudder_coefficients_from_particulars"]

#: Defaults: Yasukawa and Yoshimura (2015), KVLCC2 (x_R and x_H as fractions of the ship's length).
DEFAULTS = {"a_H": 0.312, "x_H_over_L": -0.464, "x_R_over_L": -0.5, "inflow_speed_ratio": 1.0}


def fujii_normal_force_slope(aspect_ratio: float) -> float:
    """f_alpha = 6.13 Lambda / (Lambda + 2.25), the rudder normal force's slope per radian (Fujii)."""
    if not (isinstance(aspect_ratio, (int, float)) and math.isfinite(aspect_ratio) and aspect_ratio > 0.0):
        raise ParameterError("aspect_ratio", f"must be a finite number > 0, got {aspect_ratio!r}")
    return 6.13 * aspect_ratio / (aspect_ratio + 2.25)


@dataclass(frozen=True)
class RudderParticulars:
    """A rudder: area A_R [m^2], aspect ratio Lambda [-], position x_R [m] from amidships (aft negative),
    a_H [-], x_H [m] from amidships (aft negative), inflow speed ratio U_R/U [-]."""

    area: float
    aspect_ratio: float
    x_R: float
    a_H: float = DEFAULTS["a_H"]
    x_H: float = 0.0
    inflow_speed_ratio: float = DEFAULTS["inflow_speed_ratio"]

    @classmethod
    def with_defaults(
        cls,
        length: float,
        area: float,
        aspect_ratio: float | None = None,
        span: float | None = None,
        x_R: float | None = None,
        a_H: float | None = None,
        x_H: float | None = None,
        inflow_speed_ratio: float | None = None,
    ) -> RudderParticulars:
        """The rudder of a ship of ``length`` [m], the defaults of :data:`DEFAULTS` filled in;
        give ``aspect_ratio`` or ``span`` [m] (Lambda = span^2 / area)."""
        if (aspect_ratio is None) == (span is None):
            raise ParameterError("aspect_ratio", "give the aspect ratio or the span (not both)")
        if aspect_ratio is None:
            aspect_ratio = span * span / area  # type: ignore[operator]
        return cls(
            area=area,
            aspect_ratio=aspect_ratio,
            x_R=DEFAULTS["x_R_over_L"] * length if x_R is None else x_R,
            a_H=DEFAULTS["a_H"] if a_H is None else a_H,
            x_H=DEFAULTS["x_H_over_L"] * length if x_H is None else x_H,
            inflow_speed_ratio=DEFAULTS["inflow_speed_ratio"] if inflow_speed_ratio is None else inflow_speed_ratio,
        )


def rudder_coefficients_from_particulars(rudder: RudderParticulars, length: float) -> tuple[float, float]:
    """(Ydelta, Ndelta), prime on ``length`` [m] (the length the hull's coefficients are written on),
    in the thesis' sign convention (see the module). Raises ParameterError naming a bad input."""
    for name in ("area", "aspect_ratio", "inflow_speed_ratio"):
        x = getattr(rudder, name)
        if not (isinstance(x, (int, float)) and math.isfinite(x) and x > 0.0):
            raise ParameterError(name, f"must be a finite number > 0, got {x!r}")
    for name in ("x_R", "a_H", "x_H"):
        x = getattr(rudder, name)
        if not (isinstance(x, (int, float)) and math.isfinite(x)):
            raise ParameterError(name, f"must be a finite number, got {x!r}")
    if not (math.isfinite(length) and length > 0.0):
        raise ParameterError("length", f"must be a finite number > 0, got {length!r}")
    force = (rudder.area / length**2) * rudder.inflow_speed_ratio**2 * fujii_normal_force_slope(rudder.aspect_ratio)
    ydelta = (1.0 + rudder.a_H) * force
    ndelta = (rudder.x_R + rudder.a_H * rudder.x_H) / length * force
    return ydelta, ndelta

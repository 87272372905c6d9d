"""The nonlinear equations of the towing pair (thesis eqs. 2, 3, 8, 9, 13, 42-44).

State of one hull: (v, r, psi, y): sway velocity, yaw rate, heading [rad],
lateral offset of the ship's centre from the nominal track [ship lengths].

Each hull obeys, with its own added-mass matrix,

    (m - Yvdot) v' - Yrdot r'  = Yv v + (Yr - m u) r + Y_ext
    -Nvdot v' + (Iz - Nrdot) r' = Nv v + Nr r + N_ext
    psi' = r
    y'   = u sin(psi) + v cos(psi)

where (Y_ext, N_ext) is the towline load plus, for the leading ship, the
rudder load (Ydelta delta, Ndelta delta).

The towline is straight, of length l, between the point xp1 aft of amidships
on the leading ship and xp2 forward of amidships on the trailing ship:

    sin(gamma) = (y2 + xp2 sin(psi2) - y1 + xp1 sin(psi1)) / l

It pulls the trailing ship forward and the leading ship back with the
constant tension T; its lateral force on a hull is s T sin(psi + gamma)
(s = +1 on the leading ship, -1 on the trailing one), applied at the
attachment point x_a (-xp1 on the leading ship, +xp2 on the trailing one).

A ship in the middle of a chain (role MIDDLE) is towed by the line ahead at xf forward of
amidships and tows the line astern from xa aft of amidships: the trailing-ship terms of the line
ahead plus the leading-ship terms of the line astern,

    Y_ext = -T_a sin(psi + gamma_a) + T_b sin(psi + gamma_b)
    N_ext = -xf T_a sin(psi + gamma_a) - xa T_b sin(psi + gamma_b)

Pure standard-library code on floats: it runs inside the FMUs.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Tuple

#: Role of a hull in the pair; MIDDLE: a towed ship of a chain that tows the next one (issue 20).
LEADING = "leading"
TRAILING = "trailing"
MIDDLE = "middle"


class HullCoefficients(NamedTuple):
    """The hull's equations solved for (v', r') (thesis eqs. 24-39, 52-55).

    v' = Avv v + Avr r + Ev Y_ext + Fv N_ext
    r' = Arv v + Arr r + Er Y_ext + Fr N_ext
    """

    Avv: float
    Avr: float
    Arv: float
    Arr: float
    Ev: float
    Fv: float
    Er: float
    Fr: float
    u: float


def hull_coefficients(
    m: float,
    Iz: float,
    Yv: float,
    Yr: float,
    Nv: float,
    Nr: float,
    Yvdot: float,
    Yrdot: float,
    Nvdot: float,
    Nrdot: float,
    u: float = 1.0,
) -> HullCoefficients:
    """Invert the hull's 2x2 added-mass matrix once; raises ValueError if singular."""
    a11, a12 = m - Yvdot, -Yrdot
    a21, a22 = -Nvdot, Iz - Nrdot
    den = a11 * a22 - a12 * a21  # (m - Yvdot)(Iz - Nrdot) - Nvdot Yrdot
    if den == 0.0 or not math.isfinite(den):
        raise ValueError("the hull's added-mass matrix is singular: (m-Yvdot)(Iz-Nrdot) = Nvdot*Yrdot")
    # Inverse of [[a11, a12], [a21, a22]].
    i11, i12, i21, i22 = a22 / den, -a12 / den, -a21 / den, a11 / den
    Yr_eff = Yr - m * u
    return HullCoefficients(
        Avv=i11 * Yv + i12 * Nv,
        Avr=i11 * Yr_eff + i12 * Nr,
        Arv=i21 * Yv + i22 * Nv,
        Arr=i21 * Yr_eff + i22 * Nr,
        Ev=i11,
        Fv=i12,
        Er=i21,
        Fr=i22,
        u=u,
    )


def hull_derivatives(
    c: HullCoefficients, v: float, r: float, psi: float, Y_ext: float, N_ext: float
) -> Tuple[float, float, float, float]:
    """Time derivatives (v', r', psi', y') of one hull under an external load."""
    return (
        c.Avv * v + c.Avr * r + c.Ev * Y_ext + c.Fv * N_ext,
        c.Arv * v + c.Arr * r + c.Er * Y_ext + c.Fr * N_ext,
        r,
        c.u * math.sin(psi) + v * math.cos(psi),
    )


def towline_sin_gamma(y1: float, psi1: float, y2: float, psi2: float, length: float, xp1: float, xp2: float) -> float:
    """sin of the towline angle gamma to the x axis (may exceed 1 in magnitude:
    the caller decides what a towline past 90 degrees means)."""
    return (y2 + xp2 * math.sin(psi2) - y1 + xp1 * math.sin(psi1)) / length


def towline_load(role: str, tension: float, gamma: float, psi: float, attachment: float) -> Tuple[float, float]:
    """Lateral force and yaw moment (Y, N) of the towline on one hull.

    role: LEADING or TRAILING; attachment: xp1 (aft of amidships) on the
    leading ship, xp2 (forward of amidships) on the trailing ship.
    """
    s = math.sin(psi + gamma)
    if role == LEADING:
        return tension * s, -attachment * tension * s
    if role == TRAILING:
        return -tension * s, -attachment * tension * s
    raise ValueError(f"role must be {LEADING!r} or {TRAILING!r}, not {role!r}")


def rudder_command(
    psi1: float,
    v1: float,
    r1: float,
    y1: float,
    k_psi: float,
    k_v: float,
    k_r: float,
    k_y: float,
    limit: float,
) -> float:
    """Full-state feedback delta = -(k_psi psi1 + k_v v1 + k_r r1 + k_y y1) [rad],
    saturated at +-limit."""
    delta = -(k_psi * psi1 + k_v * v1 + k_r * r1 + k_y * y1)
    if delta > limit:
        return limit
    if delta < -limit:
        return -limit
    return delta

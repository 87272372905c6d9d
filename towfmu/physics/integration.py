"""Integration of one hull across a communication step, with its inputs held.

The hull FMUs and nothing else use this: within a communication step the
towline tension and angle (and the rudder angle) are held constant, the
towline load is re-evaluated with the hull's own changing heading, and the
hull's four states are advanced with classical RK4 substeps.
"""

from __future__ import annotations

import math
from typing import Tuple

from .equations import LEADING, TRAILING, HullCoefficients

State = Tuple[float, float, float, float]  # (v, r, psi, y)


def substep_count(step_size: float, max_substep: float) -> int:
    """Number of equal RK4 substeps so that none is longer than max_substep."""
    return max(1, math.ceil(step_size / max_substep - 1e-9))


def hull_rates(
    c: HullCoefficients,
    role: str,
    attachment: float,
    tension: float,
    gamma: float,
    rudder_Y: float,
    rudder_N: float,
    v: float,
    r: float,
    psi: float,
) -> State:
    """(v', r', psi', y') of a hull under the held towline and rudder inputs.

    Written out (rather than calling towline_load and hull_derivatives) because
    it is the innermost loop of every co-simulation step.
    """
    s = math.sin(psi + gamma)
    Y = (tension * s if role == LEADING else -tension * s) + rudder_Y
    N = -attachment * tension * s + rudder_N
    return (
        c.Avv * v + c.Avr * r + c.Ev * Y + c.Fv * N,
        c.Arv * v + c.Arr * r + c.Er * Y + c.Fr * N,
        r,
        c.u * math.sin(psi) + v * math.cos(psi),
    )


def advance_hull(
    c: HullCoefficients,
    role: str,
    attachment: float,
    tension: float,
    gamma: float,
    rudder_Y: float,
    rudder_N: float,
    state: State,
    step_size: float,
    substeps: int,
) -> State:
    """Advance (v, r, psi, y) by step_size with `substeps` RK4 steps, inputs held.

    The four stages of hull_rates written out, with the same floating-point
    operations in the same order (so the same results to the last bit), as this
    is the inner loop of every hull doStep.
    """
    if role not in (LEADING, TRAILING):
        raise ValueError(f"role must be {LEADING!r} or {TRAILING!r}, not {role!r}")
    v, r, psi, y = state
    h = step_size / substeps
    h2 = 0.5 * h
    h6 = h / 6.0
    ty = tension if role == LEADING else -tension  # Y = ty * sin(psi + gamma) + rudder_Y
    tn = -attachment * tension  # N = tn * sin(psi + gamma) + rudder_N
    Avv, Avr, Ev, Fv, Arv, Arr, Er, Fr, u = c.Avv, c.Avr, c.Ev, c.Fv, c.Arv, c.Arr, c.Er, c.Fr, c.u
    sin, cos = math.sin, math.cos
    for _ in range(substeps):
        r1 = r  # psi' = r at each stage
        s = sin(psi + gamma)
        Y = ty * s + rudder_Y
        N = tn * s + rudder_N
        k1v = Avv * v + Avr * r + Ev * Y + Fv * N
        k1r = Arv * v + Arr * r + Er * Y + Fr * N
        k1y = u * sin(psi) + v * cos(psi)
        v2, r2, p2 = v + h2 * k1v, r + h2 * k1r, psi + h2 * r
        s = sin(p2 + gamma)
        Y = ty * s + rudder_Y
        N = tn * s + rudder_N
        k2v = Avv * v2 + Avr * r2 + Ev * Y + Fv * N
        k2r = Arv * v2 + Arr * r2 + Er * Y + Fr * N
        k2y = u * sin(p2) + v2 * cos(p2)
        v3, r3, p3 = v + h2 * k2v, r + h2 * k2r, psi + h2 * r2
        s = sin(p3 + gamma)
        Y = ty * s + rudder_Y
        N = tn * s + rudder_N
        k3v = Avv * v3 + Avr * r3 + Ev * Y + Fv * N
        k3r = Arv * v3 + Arr * r3 + Er * Y + Fr * N
        k3y = u * sin(p3) + v3 * cos(p3)
        v4, r4, p4 = v + h * k3v, r + h * k3r, psi + h * r3
        s = sin(p4 + gamma)
        Y = ty * s + rudder_Y
        N = tn * s + rudder_N
        k4v = Avv * v4 + Avr * r4 + Ev * Y + Fv * N
        k4r = Arv * v4 + Arr * r4 + Er * Y + Fr * N
        k4y = u * sin(p4) + v4 * cos(p4)
        v += h6 * (k1v + 2.0 * (k2v + k3v) + k4v)
        r += h6 * (k1r + 2.0 * (k2r + k3r) + k4r)
        psi += h6 * (r1 + 2.0 * (r2 + r3) + r4)
        y += h6 * (k1y + 2.0 * (k2y + k3y) + k4y)
    return v, r, psi, y


def middle_hull_rates(
    c: HullCoefficients,
    attachment: float,
    tension: float,
    gamma: float,
    attachment_astern: float,
    tension_astern: float,
    gamma_astern: float,
    v: float,
    r: float,
    psi: float,
) -> State:
    """(v', r', psi', y') of a middle hull of a chain: towed by the line ahead (tension, gamma, at
    ``attachment`` forward of amidships), towing the line astern (at ``attachment_astern`` aft)."""
    sa = math.sin(psi + gamma)
    sb = math.sin(psi + gamma_astern)
    Y = -tension * sa + tension_astern * sb
    N = -attachment * tension * sa - attachment_astern * tension_astern * sb
    return (
        c.Avv * v + c.Avr * r + c.Ev * Y + c.Fv * N,
        c.Arv * v + c.Arr * r + c.Er * Y + c.Fr * N,
        r,
        c.u * math.sin(psi) + v * math.cos(psi),
    )


def advance_middle_hull(
    c: HullCoefficients,
    attachment: float,
    tension: float,
    gamma: float,
    attachment_astern: float,
    tension_astern: float,
    gamma_astern: float,
    state: State,
    step_size: float,
    substeps: int,
) -> State:
    """Advance a middle hull's (v, r, psi, y) by step_size with `substeps` RK4 steps, both lines'
    inputs held: the four stages of :func:`middle_hull_rates` written out, as :func:`advance_hull`
    (the inner loop of a chain's every middle-hull doStep)."""
    v, r, psi, y = state
    h = step_size / substeps
    h2 = 0.5 * h
    h6 = h / 6.0
    ta, tb = -tension, tension_astern  # Y = ta sa + tb sb
    na, nb = -attachment * tension, -attachment_astern * tension_astern  # N = na sa + nb sb
    Avv, Avr, Ev, Fv, Arv, Arr, Er, Fr, u = c.Avv, c.Avr, c.Ev, c.Fv, c.Arv, c.Arr, c.Er, c.Fr, c.u
    sin, cos = math.sin, math.cos
    ga, gb = gamma, gamma_astern
    for _ in range(substeps):
        r1 = r
        sa, sb = sin(psi + ga), sin(psi + gb)
        Y = ta * sa + tb * sb
        N = na * sa + nb * sb
        k1v = Avv * v + Avr * r + Ev * Y + Fv * N
        k1r = Arv * v + Arr * r + Er * Y + Fr * N
        k1y = u * sin(psi) + v * cos(psi)
        v2, r2, p2 = v + h2 * k1v, r + h2 * k1r, psi + h2 * r
        sa, sb = sin(p2 + ga), sin(p2 + gb)
        Y = ta * sa + tb * sb
        N = na * sa + nb * sb
        k2v = Avv * v2 + Avr * r2 + Ev * Y + Fv * N
        k2r = Arv * v2 + Arr * r2 + Er * Y + Fr * N
        k2y = u * sin(p2) + v2 * cos(p2)
        v3, r3, p3 = v + h2 * k2v, r + h2 * k2r, psi + h2 * r2
        sa, sb = sin(p3 + ga), sin(p3 + gb)
        Y = ta * sa + tb * sb
        N = na * sa + nb * sb
        k3v = Avv * v3 + Avr * r3 + Ev * Y + Fv * N
        k3r = Arv * v3 + Arr * r3 + Er * Y + Fr * N
        k3y = u * sin(p3) + v3 * cos(p3)
        v4, r4, p4 = v + h * k3v, r + h * k3r, psi + h * r3
        sa, sb = sin(p4 + ga), sin(p4 + gb)
        Y = ta * sa + tb * sb
        N = na * sa + nb * sb
        k4v = Avv * v4 + Avr * r4 + Ev * Y + Fv * N
        k4r = Arv * v4 + Arr * r4 + Er * Y + Fr * N
        k4y = u * sin(p4) + v4 * cos(p4)
        v += h6 * (k1v + 2.0 * (k2v + k3v) + k4v)
        r += h6 * (k1r + 2.0 * (k2r + k3r) + k4r)
        psi += h6 * (r1 + 2.0 * (r2 + r3) + r4)
        y += h6 * (k1y + 2.0 * (k2y + k3y) + k4y)
    return v, r, psi, y

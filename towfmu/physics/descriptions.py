"""Descriptions and units of the model's variables, for the FMUs' model descriptions.

Units: every quantity is nondimensional (lengths in ship lengths L, time in
L/U, forces in 0.5 rho U^2 L^2, moments in 0.5 rho U^2 L^3); angles are in
radians. The unit names below are declared in each FMU's UnitDefinitions.
"""

from __future__ import annotations

#: name -> (description, unit)
HULL_COEFFICIENTS = {
    "m": ("Mass, nondimensional (m / (0.5 rho L^3))", "1"),
    "Iz": ("Yaw moment of inertia, nondimensional", "1"),
    "Yv": ("Sway force derivative with respect to sway velocity v", "1"),
    "Yr": ("Sway force derivative with respect to yaw rate r", "1"),
    "Nv": ("Yaw moment derivative with respect to sway velocity v", "1"),
    "Nr": ("Yaw moment derivative with respect to yaw rate r", "1"),
    "Yvdot": ("Added mass: sway force derivative with respect to dv/dt", "1"),
    "Yrdot": ("Added mass: sway force derivative with respect to dr/dt", "1"),
    "Nvdot": ("Added mass: yaw moment derivative with respect to dv/dt", "1"),
    "Nrdot": ("Added mass: yaw moment derivative with respect to dr/dt", "1"),
    "u": ("Forward speed (1 at the towing speed)", "1"),
}
RUDDER_COEFFICIENTS = {
    "Ydelta": ("Rudder sway force per radian of rudder angle", "1/rad"),
    "Ndelta": ("Rudder yaw moment per radian of rudder angle", "1/rad"),
}
HULL_STATES = {
    "v": ("Sway velocity (ship-fixed, to starboard), per towing speed", "1"),
    "r": ("Yaw rate", "rad/T"),
    "psi": ("Heading angle from the nominal track", "rad"),
    "y": ("Lateral offset of the ship's centre from the nominal track", "L"),
}
#: Time derivative units: unit of x -> unit of dx/dt (time in T = L/U).
RATE_UNITS = {"1": "1/T", "rad/T": "rad/T2", "rad": "rad/T", "L": "L/T"}
#: Unit definitions declared in every FMU (all nondimensional: L = ship length,
#: T = L/U the time one ship length takes at the towing speed U).
UNIT_DEFINITIONS = {
    "1": "nondimensional (velocities per towing speed U; forces per 0.5 rho U^2 L^2)",
    "L": "ship lengths",
    "T": "time one ship length takes at the towing speed, L/U",
    "rad": "radian",
    "1/rad": "per radian",
    "1/T": "per unit time L/U",
    "L/T": "ship lengths per unit time (= per towing speed)",
    "rad/T": "radians per unit time L/U",
    "rad/T2": "radians per unit time squared",
    "rad/L": "radians per ship length",
}

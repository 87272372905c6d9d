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
    "r": ("Yaw rate", "rad"),
    "psi": ("Heading angle from the nominal track", "rad"),
    "y": ("Lateral offset of the ship's centre from the nominal track", "L"),
}
#: Unit definitions declared in every FMU: name -> SI base-unit exponents (dimensionless here).
UNIT_DEFINITIONS = {
    "1": "nondimensional (ship lengths, towing speed, 0.5 rho U^2 L^2 based)",
    "L": "ship lengths",
    "rad": "radian",
    "1/rad": "per radian",
}

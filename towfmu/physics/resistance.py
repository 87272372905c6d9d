"""A ship's calm-water resistance, roughly: the ITTC-1957 friction line with a form factor.

Used only to check that a tow's tension is plausible (a sanity warning, not a result):

    R = 1/2 rho S U^2 (1 + k) C_F,   C_F = 0.075 / (log10 Re - 2)^2   (ITTC-1957),   Re = U L / nu

- the wetted surface S: Denny-Mumford, S = L (1.7 T + Cb B) (= 1.7 L T + displaced volume / T);
  for a ship given by its prime coefficients and length only, S = 2.6 sqrt(V L) with the displaced
  volume V = m' L^3 / 2 from the prime mass (m' = m / (rho/2 L^3)); 2.6 is a round middle value of
  S / sqrt(V L) for ordinary hulls (2.6 for a Mariner, 3.0 for a wide barge);
- the form factor: Watanabe's k = -0.095 + 25.6 Cb / ((L/B)^2 sqrt(B/T)) (as quoted by Schneekluth
  and Bertram, Ship Design for Efficiency and Economy, 2nd ed., 1998); for a ship given by
  coefficients, k = 0.2 (its form is unknown);
- nu: sea water at 15 degrees C, 1.1883e-6 m^2/s (ITTC 7.5-02-01-03, fresh and sea water properties).

Wave resistance, appendages, a locked or idling propeller, wind and the correlation allowance are
left out: the estimate is low for a fast or bluff ship, which the tension check's wide band
(0.2 to 5 times) allows for.

Standard library only (physics/ is bundled into the FMUs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: Kinematic viscosity of sea water at 15 degrees C [m^2/s] (ITTC 2011).
SEA_WATER_VISCOSITY = 1.1883e-6
#: Standard gravity [m/s^2].
GRAVITY = 9.80665
#: S / sqrt(V L) assumed for a ship given by its coefficients only.
WETTED_SURFACE_FACTOR = 2.6
#: Form factor k assumed for a ship given by its coefficients only.
DEFAULT_FORM_FACTOR = 0.2


@dataclass(frozen=True)
class Resistance:
    """A resistance estimate [N] and what it rests on: wetted surface [m^2], Reynolds number,
    C_F, form factor k and ``basis`` ("particulars" or "coefficients")."""

    resistance: float
    wetted_surface: float
    reynolds: float
    friction_coefficient: float
    form_factor: float
    basis: str


def froude_number(speed: float, length: float) -> float:
    """Fn = U / sqrt(g L) (speed [m/s], length [m])."""
    return speed / math.sqrt(GRAVITY * length)


def ittc1957(reynolds: float) -> float:
    """The ITTC-1957 model-ship correlation line C_F = 0.075 / (log10 Re - 2)^2."""
    if not reynolds > 100.0:
        raise ValueError(f"Reynolds number {reynolds!r} below the friction line's range")
    return 0.075 / (math.log10(reynolds) - 2.0) ** 2


def denny_mumford(length: float, beam: float, draught: float, block_coefficient: float) -> float:
    """Wetted surface S = L (1.7 T + Cb B) [m^2] (lengths in m)."""
    return length * (1.7 * draught + block_coefficient * beam)


def watanabe_form_factor(length: float, beam: float, draught: float, block_coefficient: float) -> float:
    """Form factor k = -0.095 + 25.6 Cb / ((L/B)^2 sqrt(B/T))."""
    return -0.095 + 25.6 * block_coefficient / ((length / beam) ** 2 * math.sqrt(beam / draught))


def _estimate(speed: float, length: float, density: float, surface: float, k: float, basis: str) -> Resistance:
    re = speed * length / SEA_WATER_VISCOSITY
    cf = ittc1957(re)
    r = 0.5 * density * surface * speed * speed * (1.0 + k) * cf
    return Resistance(r, surface, re, cf, k, basis)


def resistance_from_particulars(
    speed: float, density: float, length: float, beam: float, draught: float, block_coefficient: float
) -> Resistance:
    """The estimate for a ship of these particulars (m) at ``speed`` [m/s] in water of ``density`` [kg/m^3]."""
    s = denny_mumford(length, beam, draught, block_coefficient)
    k = watanabe_form_factor(length, beam, draught, block_coefficient)
    return _estimate(speed, length, density, s, k, "particulars")


def resistance_from_prime_mass(speed: float, density: float, length: float, prime_mass: float) -> Resistance:
    """The estimate for a ship given by its length [m] and prime mass m' (on that length) only."""
    volume = 0.5 * prime_mass * length**3
    s = WETTED_SURFACE_FACTOR * math.sqrt(volume * length)
    return _estimate(speed, length, density, s, DEFAULT_FORM_FACTOR, "coefficients")

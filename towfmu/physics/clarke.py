"""Hydrodynamic derivatives from main particulars: Clarke, Gedling and Hine (1983).

D. Clarke, P. Gedling and G. Hine, "The application of manoeuvring criteria in
hull design using linear theory", Trans. RINA 125 (1983) 45-68: multiple linear
regressions of rotating-arm and PMM data, as coded in Fossen's Marine Systems
Simulator (``clarke83``). With S = pi (T/L)^2, on the ship's own length L
(SNAME prime system):

    Yvdot = -S (1 + 0.16 Cb B/T - 5.1 (B/L)^2)
    Yrdot = -S (0.67 B/L - 0.0033 (B/T)^2)
    Nvdot = -S (1.1 B/L - 0.041 B/T)
    Nrdot = -S (1/12 + 0.017 Cb B/T - 0.33 B/L)
    Yv    = -S (1 + 0.4 Cb B/T)
    Yr    = -S (-1/2 + 2.2 B/L - 0.08 B/T)
    Nv    = -S (1/2 + 2.4 T/L)
    Nr    = -S (1/4 + 0.039 B/T - 0.56 B/L)

and the rigid body m' = 2 Cb B T / L^2 (displacement rho Cb L B T over rho/2 L^3),
Iz' = m' (k/L)^2 with k the yaw radius of gyration, the origin at the centre of
gravity as in the thesis. The derivatives are hydrodynamic: they enter the
thesis' equations (where the m u r term is written separately) as they are.

:data:`PUBLISHED` holds captive-model linear derivatives of real ships with their
particulars, and :data:`CLARKE_SCATTER` the relative differences of Clarke's
estimates from them (per coefficient, and their root mean square): the default
spreads of an uncertainty analysis.

Standard library only (bundled into the FMUs with the rest of physics/).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, List, Mapping, Optional, Tuple

#: Coefficients Clarke's regressions give, in order (m and Iz from the particulars).
CLARKE_COEFFICIENTS = ("m", "Iz", "Yv", "Yr", "Nv", "Nr", "Yvdot", "Yrdot", "Nvdot", "Nrdot")
#: The hydrodynamic derivatives alone (the ones the regressions estimate).
DERIVATIVES = ("Yv", "Yr", "Nv", "Nr", "Yvdot", "Yrdot", "Nvdot", "Nrdot")

#: Ranges of the hull-form ratios outside which a warning is given (not a refusal): an approximation
#: of the conventional single-hull merchant forms of Clarke et al.'s data set (the paper's own table of
#: ranges was not at hand; see docs/real-units.md).
VALID_RANGES: Dict[str, Tuple[float, float]] = {
    "L/B": (4.0, 8.5),
    "B/T": (2.0, 4.5),
    "Cb": (0.5, 0.85),
    "k/L": (0.15, 0.35),
}


@dataclass(frozen=True)
class Particulars:
    """Main particulars: length between perpendiculars L, beam B, draught T, radius of gyration in yaw
    k [m] and block coefficient Cb [-]."""

    length: float
    beam: float
    draught: float
    block_coefficient: float
    gyration_radius: float

    def ratios(self) -> Dict[str, float]:
        """L/B, B/T, Cb and k/L."""
        return {
            "L/B": self.length / self.beam,
            "B/T": self.beam / self.draught,
            "Cb": self.block_coefficient,
            "k/L": self.gyration_radius / self.length,
        }


def check_particulars(p: Particulars) -> None:
    """Raise ValueError naming the first particular that is not a finite number > 0 (Cb also <= 1)."""
    for name in ("length", "beam", "draught", "block_coefficient", "gyration_radius"):
        x = getattr(p, name)
        if not (isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and x > 0.0):
            raise ValueError(f"{name}: must be a finite number > 0, got {x!r}")
    if p.block_coefficient > 1.0:
        raise ValueError(f"block_coefficient: must be <= 1, got {p.block_coefficient!r}")


def range_violations(p: Particulars) -> List[Tuple[str, float, float, float]]:
    """(ratio name, value, low, high) for each hull-form ratio outside :data:`VALID_RANGES`."""
    out = []
    for name, value in p.ratios().items():
        lo, hi = VALID_RANGES[name]
        if not lo <= value <= hi:
            out.append((name, value, lo, hi))
    return out


def range_warnings(p: Particulars) -> List[str]:
    """One sentence per hull-form ratio outside :data:`VALID_RANGES` (empty inside)."""
    return [
        f"{name} = {value:.3g} is outside [{lo:g}, {hi:g}], the range of hull forms Clarke's "
        "regressions were fitted to: the estimates may be far off"
        for name, value, lo, hi in range_violations(p)
    ]


def clarke_coefficients(p: Particulars) -> Dict[str, float]:
    """The prime coefficients m, Iz, Yv, Yr, Nv, Nr, Yvdot, Yrdot, Nvdot, Nrdot on the ship's own length."""
    check_particulars(p)
    L, B, T, Cb = p.length, p.beam, p.draught, p.block_coefficient
    S = math.pi * (T / L) ** 2
    m = 2.0 * Cb * B * T / L**2
    return {
        "m": m,
        "Iz": m * (p.gyration_radius / L) ** 2,
        "Yv": -S * (1.0 + 0.4 * Cb * B / T),
        "Yr": -S * (-0.5 + 2.2 * B / L - 0.08 * B / T),
        "Nv": -S * (0.5 + 2.4 * T / L),
        "Nr": -S * (0.25 + 0.039 * B / T - 0.56 * B / L),
        "Yvdot": -S * (1.0 + 0.16 * Cb * B / T - 5.1 * (B / L) ** 2),
        "Yrdot": -S * (0.67 * B / L - 0.0033 * (B / T) ** 2),
        "Nvdot": -S * (1.1 * B / L - 0.041 * B / T),
        "Nrdot": -S * (1.0 / 12.0 + 0.017 * Cb * B / T - 0.33 * B / L),
    }


@dataclass(frozen=True)
class PublishedShip:
    """A ship's particulars and its published captive-model linear derivatives (prime, hydrodynamic,
    on its own length; a derivative the source does not give is absent). source: where they come from;
    note: how they were brought to this form."""

    name: str
    particulars: Particulars
    derivatives: Mapping[str, float]
    source: str
    note: str = ""


_MARINER_M = 798e-5
_MARINER_XG = -0.023
#: Mariner class vessel: Chislett and Stroem-Tejsen (1965) PMM tests, as in Fossen's MSS ``mariner.m``.
#: mariner.m writes the sway and yaw equations without Coriolis terms, so its Yr is Yr - m' and its Nr
#: is Nr - m' xG' (xG' = -0.023); the hydrodynamic values are restored here. B = 23.17 m (76 ft); T =
#: 7.47 m and Cb = 0.60 make 2 Cb B T / L^2 equal mariner.m's m' = 798e-5; k = L sqrt(Iz'/m').
MARINER = PublishedShip(
    name="Mariner",
    particulars=Particulars(160.93, 23.17, 7.47, 0.60, 160.93 * math.sqrt(39.2e-5 / _MARINER_M)),
    derivatives={
        "Yv": -1160e-5,
        "Yr": -499e-5 + _MARINER_M,
        "Nv": -264e-5,
        "Nr": -166e-5 + _MARINER_M * _MARINER_XG,
        "Yvdot": -748e-5,
        "Yrdot": -9.354e-5,
        "Nvdot": 4.646e-5,
        "Nrdot": -43.8e-5,
    },
    source="Chislett and Stroem-Tejsen (1965), Hy-5, Lyngby; Fossen's MSS VESSELS/mariner.m",
    note="Yr and Nr restored to hydrodynamic values (mariner.m lumps -m' and -m' xG' into them)",
)

_KVLCC2_DL = 20.8 / 320.0  # d/L: MMG coefficients are on rho/2 L d (forces) and rho/2 L^2 d (moments)
_KVLCC2_MX = 0.022  # m'x, the surge added mass on rho/2 L^2 d
#: KVLCC2 (SIMMAN), the MMG standard method's captive-model hull derivatives (Yasukawa and Yoshimura 2015,
#: J. Mar. Sci. Technol. 20, 37-52, Table 2), full scale L = 320 m, B = 58 m, d = 20.8 m, Cb = 0.810.
#: The MMG coefficients are nondimensional on rho/2 L d U (..) and are multiplied by d/L here to give the
#: SNAME prime values; the added masses m'y, J'z give Yvdot = -m'y d/L, Nrdot = -J'z d/L; k = 0.25 L.
#: The MMG sway equation carries (m + m_x) u r on its left, (m + m_y) v' + (m + m_x) u r = Y_H + ...,
#: so its Y'_R = 0.083 leaves out the added-mass part -m_x u r of the fluid's force; the thesis (and
#: Clarke's regressions of measured hydrodynamic forces) write only m u r separately, so their Yr is
#: Y'_R - m'_x = 0.061 (on L d), times d/L. N'_v, N'_R need no such change (no added-mass term on the
#: left of the MMG yaw equation).
KVLCC2 = PublishedShip(
    name="KVLCC2",
    particulars=Particulars(320.0, 58.0, 20.8, 0.810, 0.25 * 320.0),
    derivatives={
        "Yv": -0.315 * _KVLCC2_DL,
        "Yr": (0.083 - _KVLCC2_MX) * _KVLCC2_DL,
        "Nv": -0.137 * _KVLCC2_DL,
        "Nr": -0.049 * _KVLCC2_DL,
        "Yvdot": -0.223 * _KVLCC2_DL,
        "Nrdot": -0.011 * _KVLCC2_DL,
    },
    source="Yasukawa and Yoshimura (2015), MMG standard method, Table 2 (KVLCC2 captive model tests)",
    note="MMG coefficients (on L d) times d/L, Yr = Y'_R - m'_x (the MMG's (m + m_x) u r moved to the "
    "hydrodynamic side); origin amidships in the source",
)

_ESSO_L, _ESSO_T = 325.0, 21.73
#: Esso Osaka (280000 dwt tanker), Abkowitz (1980), as in Fossen's MSS ``EssoOsaka.m``: Yv, Yr, Nv, Nr
#: (system identification from full-scale trials, not captive tests; listed for the spread of estimates).
#: Their nondimensionalisation is rho/2 L^2 U (forces), i.e. the prime system; Yr is hydrodynamic (the
#: script writes Yr - m u separately). k = 0.25 L.
ESSO_OSAKA = PublishedShip(
    name="Esso Osaka",
    particulars=Particulars(_ESSO_L, 53.0, _ESSO_T, 0.831, 0.25 * _ESSO_L),
    derivatives={"Yv": -0.0261, "Yr": 0.00365, "Nv": -0.0105, "Nr": -0.00480},
    source="Abkowitz (1980), Trans. SNAME 88, 283-318 (trials identification); Fossen's MSS VESSELS/EssoOsaka.m",
    note="identified from full-scale trials",
)

#: The ships Clarke's estimates are compared with.
PUBLISHED: Tuple[PublishedShip, ...] = (MARINER, KVLCC2, ESSO_OSAKA)


def relative_differences(ship: PublishedShip) -> Dict[str, float]:
    """(Clarke - published) / |published| for each derivative the source gives."""
    est = clarke_coefficients(ship.particulars)
    return {k: (est[k] - v) / abs(v) for k, v in ship.derivatives.items() if v != 0.0}


def clarke_scatter(ships: Tuple[PublishedShip, ...] = PUBLISHED) -> Dict[str, Dict[str, float]]:
    """Per derivative: the root mean square of the relative differences over the ships that give it
    (``rms``), their number (``n``) and the largest magnitude (``max``)."""
    diffs: Dict[str, List[float]] = {k: [] for k in DERIVATIVES}
    for ship in ships:
        for k, d in relative_differences(ship).items():
            diffs[k].append(d)
    out: Dict[str, Dict[str, float]] = {}
    for k, ds in diffs.items():
        if ds:
            out[k] = {
                "rms": math.sqrt(sum(d * d for d in ds) / len(ds)),
                "max": max(abs(d) for d in ds),
                "n": float(len(ds)),
            }
    return out


#: Relative scatter of Clarke's estimates against :data:`PUBLISHED` (see :func:`clarke_scatter`).
CLARKE_SCATTER: Dict[str, Dict[str, float]] = clarke_scatter()


def default_spread(name: str, fallback: Optional[float] = None) -> Optional[float]:
    """The relative standard deviation to assume for a Clarke estimate of ``name``: the rms
    relative difference of :data:`CLARKE_SCATTER` (``fallback`` when no ship gives it)."""
    entry = CLARKE_SCATTER.get(name)
    return entry["rms"] if entry else fallback

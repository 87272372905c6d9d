"""The classical towing criteria for each towed ship of a chain (Appendix M generalised).

The classical analysis (Bernitsas and Kekridis, as the thesis quotes them) looks at one towed ship
alone, everything else moving on the straight track. In a chain, ship k > 1 hangs on line k - 1
(tension T_a, length l_a, attachment xf forward of amidships) and, unless it is the last, tows
line k (tension T_s, length l_s, attachment xa aft of amidships). What is assumed here:

* **The towing point ahead and the ship astern both stay on the track.** The line ahead then
  acts as the pair's trailing-ship term with the towing point fixed, and the line astern as the
  pair's *leading-ship* term with the ship astern fixed (y_{k+1} = psi_{k+1} = 0). Ship k's motion
  is then exactly the 4x4 diagonal block of the chain matrix (:func:`towfmu.linear.chain.chain_matrix`,
  rows and columns psi_k .. y_k): the classical criteria are a statement about that block alone,
  and the coupled chain's eigenvalues say what the blocks miss.
* Its characteristic polynomial, multiplied by A0 = (m - Yvdot)(Iz - Nrdot) - Nvdot Yrdot > 0, is
  (derived with sympy from the model's equations; checked against the block in the tests)

      a4 s^4 + a3 s^3 + a2 s^2 + a1 s + a0,   a4 = A0,  a3 = B0,
      a2 = C0 + T_a (C1 + C2/l_a)|xf  - T_s (C1 - C2/l_s)|-xa
      a1 =      T_a (D1 + D2/l_a)|xf  - T_s (D1 - D2/l_s)|-xa
      a0 = u T_a D1(xf)/l_a + u T_s D1(-xa)/l_s + T_a T_s (xa + xf)(l_a + l_s + xa + xf)/(l_a l_s)

  with A0 .. D2 of eqs. 62-69 (:func:`towfmu.linear.criteria.classical_coefficients`) evaluated at
  the attachment given after the bar: the line astern is the line ahead mirrored (T -> -T_s,
  xp -> -xa, l -> -l_s), and only a0 has a term in both tensions.
* The two criteria become the Routh-Hurwitz conditions of that quartic:

  1. **attachment**: a0 > 0. With no line astern it is u T_a (Nv - Yv xf)/l_a > 0, i.e. eq. 58's
     xf > Nv/Yv. A line astern adds u T_s (Nv + Yv xa)/l_s, negative for the usual Nv, Yv < 0
     (it pulls the ship's stern sideways, like a towline attached aft of the neutral point), and
     the stabilising product term.
  2. **tension**: H3 = a3 a2 a1 - a4 a1^2 - a3^2 a0 > 0 (eq. 59's Hurwitz determinant). With no line
     astern H3 = T_a (alpha2 + alpha1 T_a) with Appendix M's alpha1, alpha2 for E1 = u D1 (the
     model's constant term; :mod:`towfmu.linear.criteria`, ``e1="model"``). H3 is quadratic in
     T_a: :func:`critical_tension_ahead` is the tension of the line ahead above which it holds.

  and all coefficients positive (a3 > 0, a2 > 0, a1 > 0 besides); ``stable`` is all of them.
* For every towed ship the thesis' Appendix M criteria are also given verbatim
  (:func:`towfmu.linear.criteria.classical_criteria_arrays` on the ship behind line k - 1, any line
  astern left out): for the last ship that *is* the classical analysis; for a middle ship it is
  what a user of the classical criteria would compute ignoring the tow astern.

Nondimensional throughout; every argument broadcasts as in :mod:`towfmu.linear.chain`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from towfmu.control.plant import ShipLike, ship_arrays
from towfmu.linear.chain import _lines
from towfmu.linear.criteria import ClassicalArrays, E1Choice, classical_coefficients, classical_criteria_arrays

__all__ = [
    "TowedShipCriteria",
    "towed_ship_quartic",
    "hurwitz_determinant",
    "critical_tension_ahead",
    "chain_classical_criteria",
]


def towed_ship_quartic(
    ship: ShipLike,
    tension_ahead: ArrayLike,
    length_ahead: ArrayLike,
    xf: ArrayLike,
    tension_astern: ArrayLike = 0.0,
    length_astern: ArrayLike = 1.0,
    xa: ArrayLike = 0.0,
) -> tuple[NDArray[np.float64], ...]:
    """(a4, a3, a2, a1, a0) of one towed ship between two points on the track (module docstring).

    tension_astern = 0 (the default): no line astern, the classical single towed ship.
    """
    c = ship_arrays(ship)
    Ta, La, xf = (np.asarray(a, dtype=float) for a in (tension_ahead, length_ahead, xf))
    Ts, Ls, xa = (np.asarray(a, dtype=float) for a in (tension_astern, length_astern, xa))
    f = classical_coefficients(ship, xf, e1="model")  # the line ahead, at xf
    s = classical_coefficients(ship, -xa, e1="model")  # the line astern, mirrored, at -xa
    u = c["u"]
    a4, a3 = f["A0"], f["B0"]
    a2 = f["C0"] + Ta * (f["C1"] + f["C2"] / La) - Ts * (s["C1"] - s["C2"] / Ls)
    a1 = Ta * (f["D1"] + f["D2"] / La) - Ts * (s["D1"] - s["D2"] / Ls)
    a0 = u * Ta * f["D1"] / La + u * Ts * s["D1"] / Ls + Ta * Ts * (xa + xf) * (La + Ls + xa + xf) / (La * Ls)
    shape = np.broadcast_shapes(*(np.shape(a) for a in (a4, a3, a2, a1, a0)))
    return tuple(np.broadcast_to(a, shape) for a in (a4, a3, a2, a1, a0))


def hurwitz_determinant(coefficients: Sequence[ArrayLike]) -> NDArray[np.float64]:
    """H3 = a3 a2 a1 - a4 a1^2 - a3^2 a0 of a quartic (a4, a3, a2, a1, a0) (eq. 59 generalised)."""
    a4, a3, a2, a1, a0 = (np.asarray(a, dtype=float) for a in coefficients)
    return a3 * a2 * a1 - a4 * a1**2 - a3**2 * a0


def critical_tension_ahead(
    ship: ShipLike,
    length_ahead: ArrayLike,
    xf: ArrayLike,
    tension_astern: ArrayLike = 0.0,
    length_astern: ArrayLike = 1.0,
    xa: ArrayLike = 0.0,
) -> NDArray[np.float64]:
    """The tension of the line ahead above which the tension criterion H3 > 0 holds (Appendix M's
    critical tension generalised), the line astern given.

    a2, a1, a0 are linear in T_a, so H3 is a quadratic c2 T_a^2 + c1 T_a + c0. With c2 > 0 the
    criterion holds for T_a above its larger real root (returned; -inf if it has none: it always
    holds); with c2 <= 0 no tension is large enough (+inf). Without a line astern c0 = 0,
    c1 = alpha2 and c2 = alpha1 (E1 = u D1), the roots are 0 and -alpha2/alpha1, and the result is
    max(0, -alpha2/alpha1).
    """
    base = towed_ship_quartic(ship, 0.0, length_ahead, xf, tension_astern, length_astern, xa)
    unit = towed_ship_quartic(ship, 1.0, length_ahead, xf, tension_astern, length_astern, xa)
    a4, a3, p2, p1, p0 = base
    q2, q1, q0 = unit[2] - p2, unit[3] - p1, unit[4] - p0
    c2 = a3 * q2 * q1 - a4 * q1**2
    c1 = a3 * (p2 * q1 + q2 * p1) - 2 * a4 * p1 * q1 - a3**2 * q0
    c0 = a3 * p2 * p1 - a4 * p1**2 - a3**2 * p0
    disc = c1**2 - 4 * c2 * c0
    with np.errstate(divide="ignore", invalid="ignore"):
        root = (-c1 + np.sqrt(np.maximum(disc, 0.0))) / (2 * c2)
    return np.where(c2 > 0, np.where(disc >= 0, root, -np.inf), np.inf)[()]


@dataclass(frozen=True)
class TowedShipCriteria:
    """The criteria for one towed ship of a chain (arrays of the broadcast batch shape).

    ship: its number (2 .. N; 1 = leading); line_astern: whether it tows a line; coefficients:
    (a4, a3, a2, a1, a0) of :func:`towed_ship_quartic`; attachment_ok: a0 > 0; hurwitz: H3;
    tension_ok: H3 > 0; critical_tension: :func:`critical_tension_ahead` (the line ahead's tension
    above which H3 > 0, the line astern as given); coefficients_ok: a3, a2, a1 > 0; stable: all three;
    appendix_m: the thesis' criteria for the ship behind its line ahead, the line astern left out
    (a :class:`ClassicalArrays`).
    """

    ship: int
    line_astern: bool
    coefficients: tuple[NDArray[np.float64], ...]
    attachment_ok: NDArray[np.bool_]
    hurwitz: NDArray[np.float64]
    tension_ok: NDArray[np.bool_]
    critical_tension: NDArray[np.float64]
    coefficients_ok: NDArray[np.bool_]
    stable: NDArray[np.bool_]
    appendix_m: ClassicalArrays

    def _tension_text(self) -> str:
        t = float(self.critical_tension)
        if t == np.inf:
            return "for no tension of the line ahead"
        if t <= 0:
            return "for any tension of the line ahead"
        return f"for a line-ahead tension above {t:.6g}"

    def describe(self) -> str:
        """Two lines for a scalar result."""
        a0, h3 = float(self.coefficients[4]), float(self.hurwitz)
        where = "between its line ahead and its line astern" if self.line_astern else "behind its line"
        m = self.appendix_m
        return "\n".join(
            [
                f"ship {self.ship} ({where}, neighbours on the track): "
                f"attachment a0 = {a0:.6g} {'holds' if self.attachment_ok else 'fails'}; "
                f"tension H3 = {h3:.6g} {'holds' if self.tension_ok else 'fails'} "
                f"({self._tension_text()}); "
                f"{'stable' if self.stable else 'unstable'}",
                f"  Appendix M (line astern left out): xf = {float(m.xp2):g} vs Nv/Yv = {float(m.nv_over_yv):.6g}, "
                f"critical tension {float(m.critical_tension):.6g}: {'stable' if m.stable else 'unstable'}",
            ]
        )


def chain_classical_criteria(
    ships: Sequence[ShipLike],
    tensions: Sequence[ArrayLike],
    lengths: Sequence[ArrayLike],
    xa: Sequence[ArrayLike],
    xf: Sequence[ArrayLike],
    e1: E1Choice = "thesis",
) -> list[TowedShipCriteria]:
    """The criteria for ships 2 .. N (a list of N - 1), inputs as :func:`towfmu.linear.chain.chain_matrix`.

    e1: the Appendix M variant of the verbatim criteria (``"thesis"``: E1 = 0 as eq. 69; ``"model"``).
    """
    T, L, XA, XF = _lines(ships, tensions, lengths, xa, xf)
    n = len(ships)
    out = []
    for k in range(1, n):
        j = k - 1  # the line ahead of ship k (0-based)
        astern = k < n - 1
        Ts, Ls, xa_k = (T[k], L[k], XA[k]) if astern else (0.0, 1.0, 0.0)
        coeffs = towed_ship_quartic(ships[k], T[j], L[j], XF[j], Ts, Ls, xa_k)
        a4, a3, a2, a1, a0 = coeffs
        h3 = hurwitz_determinant(coeffs)
        attachment = a0 > 0.0
        tension = h3 > 0.0
        positive = (a3 > 0.0) & (a2 > 0.0) & (a1 > 0.0)
        out.append(
            TowedShipCriteria(
                ship=k + 1,
                line_astern=astern,
                coefficients=coeffs,
                attachment_ok=attachment,
                hurwitz=h3,
                tension_ok=tension,
                critical_tension=critical_tension_ahead(ships[k], L[j], XF[j], Ts, Ls, xa_k),
                coefficients_ok=positive,
                stable=attachment & tension & positive,
                appendix_m=classical_criteria_arrays(ships[k], T[j], L[j], XF[j], e1),
            )
        )
    return out

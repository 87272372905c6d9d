"""Sanity warnings of an SI scenario: values that read but are probably a slip (a unit, a digit).

Each is a :class:`ScenarioWarning` (field, code, message, values) kept on the Scenario
(``Scenario.warnings``); the terminal, ``linear.json`` (``"warnings"``) and the report show them.
A warning never refuses the scenario.

- ``froude_high`` / ``froude_low``: Fn = U / sqrt(g L) on a ship's own length above 0.45 (planing and
  wave-making speeds, outside the linear manoeuvring derivatives) or below 0.02 (a speed in the wrong
  unit, e.g. knots written as m/s);
- ``tension_low`` / ``tension_high``: the towline tension outside 0.2 to 5 times the towed ship's
  calm-water resistance (:mod:`towfmu.physics.resistance`: ITTC-1957 friction line, form factor);
- ``clarke_range``: a hull form outside the range of Clarke's regressions (:mod:`towfmu.physics.clarke`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from towfmu.physics.clarke import Particulars, range_violations
from towfmu.physics.resistance import Resistance, froude_number

__all__ = [
    "FROUDE_RANGE",
    "TENSION_BAND",
    "ScenarioWarning",
    "clarke_warnings",
    "froude_warnings",
    "chain_tension_warning",
    "tension_warning",
]

#: Froude numbers outside which a speed is flagged.
FROUDE_RANGE = (0.02, 0.45)
#: Tension / estimated resistance of the towed ship outside which the tension is flagged.
TENSION_BAND = (0.2, 5.0)


@dataclass(frozen=True)
class ScenarioWarning:
    """A warning of the reading: the scenario ``field`` it is about, a ``code`` (see the module),
    the ``message`` in words and the ``values`` it rests on (SI, the unit in each key's name)."""

    field: str
    code: str
    message: str
    values: Mapping[str, Any] = field(default_factory=dict, hash=False)

    def __str__(self) -> str:
        return f"{self.field}: {self.message}"

    def to_json_dict(self) -> dict[str, Any]:
        return {"field": self.field, "code": self.code, "message": self.message, "values": dict(self.values)}


def froude_warnings(speed_field: str, speed: float, ships: Mapping[str, tuple[str, float]]) -> list[ScenarioWarning]:
    """One warning per ship whose Froude number is outside :data:`FROUDE_RANGE`.

    speed [m/s]; ships: role -> (name, length [m])."""
    lo, hi = FROUDE_RANGE
    out = []
    for role, (name, length) in ships.items():
        fn = froude_number(speed, length)
        if lo <= fn <= hi:
            continue
        if fn > hi:
            code, why = (
                "froude_high",
                f"above {hi:g}: beyond the displacement speeds linear manoeuvring derivatives describe",
            )
        else:
            code, why = "froude_low", f"below {lo:g}: a very slow tow; is the speed in the right unit (speed in m/s, speed_knots in knots)?"  # fmt: skip
        out.append(
            ScenarioWarning(
                speed_field,
                code,
                f"the Froude number on the {role} ship {name!r} ({length:g} m) is {fn:.3g} at {speed:.4g} m/s, {why}",
                {"froude_number": fn, "speed_m_s": speed, "length_m": length, "ship": role},
            )
        )
    return out


def tension_warning(tension: float, speed: float, name: str, estimate: Resistance) -> list[ScenarioWarning]:
    """A warning when the tension [N] is outside :data:`TENSION_BAND` times the towed ship's estimated
    resistance (``estimate``, at ``speed`` [m/s]); empty inside."""
    lo, hi = TENSION_BAND
    ratio = tension / estimate.resistance
    if lo <= ratio <= hi:
        return []
    code = "tension_high" if ratio > hi else "tension_low"
    basis = "its particulars" if estimate.basis == "particulars" else "its length and prime mass"
    message = (
        f"{tension / 1000:.4g} kN is {ratio:.3g} times the calm-water resistance of the towed ship {name!r}, "
        f"{estimate.resistance / 1000:.3g} kN at {speed:.4g} m/s (ITTC-1957 friction line with form factor "
        f"1 + k = {1 + estimate.form_factor:.3g}, from {basis}); expected {lo:g} to {hi:g} times: "
        "check the tension and the speed and their units"
    )
    values = {
        "tension_N": tension,
        "resistance_N": estimate.resistance,
        "ratio": ratio,
        "speed_m_s": speed,
        "wetted_surface_m2": estimate.wetted_surface,
        "friction_coefficient": estimate.friction_coefficient,
        "form_factor": estimate.form_factor,
        "basis": estimate.basis,
    }
    return [ScenarioWarning("towline.tension", code, message, values)]


def chain_tension_warning(
    tension: float, speed: float, field: str, names: list[str], estimates: list[Resistance]
) -> list[ScenarioWarning]:
    """A chain's line: a warning when its tension [N] is outside :data:`TENSION_BAND` times the summed
    estimated resistance of everything astern of it (``names``, ``estimates``; at ``speed`` [m/s])."""
    lo, hi = TENSION_BAND
    total = sum(e.resistance for e in estimates)
    ratio = tension / total
    if lo <= ratio <= hi:
        return []
    code = "tension_high" if ratio > hi else "tension_low"
    who = ", ".join(repr(n) for n in names)
    message = (
        f"{tension / 1000:.4g} kN is {ratio:.3g} times the calm-water resistance of everything astern of "
        f"this line ({who}), {total / 1000:.3g} kN at {speed:.4g} m/s (ITTC-1957 friction line with form "
        f"factor); expected {lo:g} to {hi:g} times: check the tension and the speed and their units"
    )
    values = {"tension_N": tension, "resistance_N": total, "ratio": ratio, "speed_m_s": speed,
              "ships_astern": list(names), "resistances_N": [e.resistance for e in estimates]}  # fmt: skip
    return [ScenarioWarning(field, code, message, values)]


def clarke_warnings(path: str, particulars: Particulars) -> list[ScenarioWarning]:
    """One warning per hull-form ratio outside the range of Clarke's regressions."""
    out = []
    for name, value, lo, hi in range_violations(particulars):
        message = (
            f"{name} = {value:.3g} is outside [{lo:g}, {hi:g}], the range of hull forms Clarke's "
            "regressions were fitted to: the estimates may be far off"
        )
        out.append(
            ScenarioWarning(path, "clarke_range", message, {"ratio": name, "value": value, "low": lo, "high": hi})
        )
    return out

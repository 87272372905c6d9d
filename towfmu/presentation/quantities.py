"""One value in the scenario's units: the number, its unit label, a parameter's label and symbol.

Every function takes a model (nondimensional) value and a :class:`~towfmu.physics.units.Units`
(``scenario.user_units``); a nondimensional scenario keeps the thesis' labels (L, L/U, no unit on
the tension or on TC in the margins' sentences), an SI one names m, s, N, 1/s.
"""

from __future__ import annotations

from typing import Any, Optional

from towfmu.physics.units import NONDIMENSIONAL_UNITS, Units, parameter_kind

__all__ = [
    "axis_label",
    "number",
    "degree_label",
    "parameter_value_text",
    "quantity",
    "rate_text",
    "time_text",
    "unit_suffix",
    "units_description",
    "user_parameter",
    "user_value",
]

#: The symbol of each towline and controller parameter in text.
SYMBOLS = {"tc": "TC", "tension": "T", "length": "l", "xp1": "xp1", "xp2": "xp2", "speed": "U"}
#: The thesis' nondimensional labels of the margins' parameters (TC and T shown without one).
_ND_TEXT_UNITS = {"tc": "", "tension": "", "length": "L", "xp1": "L", "xp2": "L", "speed": "U"}


def number(value: float, digits: int = 4) -> str:
    """``digits`` significant digits, without an exponent for 1 <= |value| < 1e9 (``58000``, not
    ``5.8e+04``)."""
    text = f"{value:.{digits}g}"
    if "e+" in text and abs(value) < 1e9:
        return f"{float(text):.0f}"
    return text


def user_value(value: Optional[float], kind: str, units: Units = NONDIMENSIONAL_UNITS) -> Optional[float]:
    """A model value of ``kind`` in the scenario's units (None stays None)."""
    return None if value is None else float(value) * units.factor(kind)


def user_parameter(name: str, value: Optional[float], units: Units = NONDIMENSIONAL_UNITS) -> Optional[float]:
    """A model value of the study parameter ``name`` in the scenario's units (None stays None)."""
    return None if value is None else float(value) * units.parameter_factor(name)


def unit_suffix(kind: str, units: Units = NONDIMENSIONAL_UNITS) -> str:
    """``" m"``, ``" 1/s"``; empty for a pure number."""
    u = units.unit(kind)
    return "" if u in ("-", "1") else f" {u}"


def quantity(value: float, kind: str, units: Units = NONDIMENSIONAL_UNITS, digits: int = 4) -> str:
    """``"200 m"``, ``"0.0162 1/s"``: a model value in the scenario's units with its unit."""
    return f"{number(float(value) * units.factor(kind), digits)}{unit_suffix(kind, units)}"


def time_text(value: float, units: Units = NONDIMENSIONAL_UNITS, digits: int = 4) -> str:
    """A time, period or time constant: ``"16.88 s"`` (SI) or ``"2.97 L/U"``."""
    return quantity(value, "time", units, digits)


def rate_text(value: float, units: Units = NONDIMENSIONAL_UNITS, fmt: str = ".6e") -> str:
    """A degree of stability or eigenvalue part: ``"2.68e-04 1/s"`` or ``"... per L/U"``."""
    x = float(value) * units.factor("rate")
    return f"{x:{fmt}} 1/s" if units.si else f"{x:{fmt}} per L/U"


def parameter_unit_text(name: str, units: Units = NONDIMENSIONAL_UNITS) -> str:
    """The unit a parameter's value is written with in sentences ("" for none)."""
    if not units.si:
        if name in _ND_TEXT_UNITS:
            return _ND_TEXT_UNITS[name]
        return "L" if parameter_kind(name) == "length" else ""
    if parameter_kind(name) == "coefficient":
        return ""
    return units.parameter_unit(name)


def parameter_value_text(name: str, value: float, units: Units = NONDIMENSIONAL_UNITS, digits: int = 4) -> str:
    """``"TC = 1.535"``, ``"l = 0.9 L"`` (the thesis' form) or ``"l = 200 m"``, ``"TC = 60 s"`` (SI)."""
    v = float(value) * units.parameter_factor(name)
    unit = parameter_unit_text(name, units)
    text = f"{SYMBOLS.get(name, name)} = {number(v, digits) if units.si else f'{v:.{digits}g}'}"
    return f"{text} {unit}" if unit else text


def axis_label(p: Any, units: Units = NONDIMENSIONAL_UNITS) -> str:
    """A plot axis label of a study parameter ``p`` (a :class:`towfmu.studies.parameters.Parameter`):
    ``"towline length $l$ [ship lengths]"`` or ``"towline length $l$ [m]"``."""
    if not units.si:
        return f"{p.description} {p.symbol} [{p.unit}]"
    return f"{p.description} {p.symbol} [{units.parameter_unit(p.name)}]"


def degree_label(units: Units = NONDIMENSIONAL_UNITS) -> str:
    """The degree of stability's axis label."""
    return "degree of stability (max Re $\\lambda$) [1/s]" if units.si else "degree of stability (max Re $\\lambda$)"


def units_description(units: Units = NONDIMENSIONAL_UNITS) -> str:
    """The units a page or file is written in, in words."""
    if not units.si:
        return "nondimensional: lengths in ship lengths L, time in L/U (U the towing speed), angles in radians"
    sc = units.scale
    return (
        f"SI: lengths in m, times in s, tension in N, rates in 1/s, angles in radians (reference length "
        f"L = {sc.length:g} m, speed U = {sc.speed:.6g} m/s, L/U = {sc.time:.6g} s)"
    )

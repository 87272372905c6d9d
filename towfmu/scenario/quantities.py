"""Quantities with units at the reading boundary: ``"6 kn"``, ``"120 kN"``, ``"150 m"``, ``"35 deg"``.

A dimensional value of an SI scenario (or of a study, design or uncertainty spec whose base is SI)
may be a plain number, in the SI unit of its kind (:data:`towfmu.physics.units.KINDS`), or a string
with a unit, read with pint and converted to that SI unit once, here: nothing downstream sees pint.
A string of the wrong dimension is refused naming the field and both dimensions::

    towline.tension: "95 m" is a length, expected a force [N]

A nondimensional scenario takes plain numbers (its values are in ship lengths, L/U, ...: a unit
would have no meaning there).

The text is a decimal number followed by a unit (``"6 kn"``, ``"1.025 t/m^3"``, ``"0.1 deg/s"``): pint
reads the unit only, so no arithmetic is evaluated. One :class:`pint.UnitRegistry` serves the whole
package, created at the first string read (:func:`registry`); the conversion is
``number x factor(unit)``, so ``"6 kn"`` gives exactly ``6 * KNOT`` (the value of ``"speed_knots": 6``)
and ``"35 deg"`` exactly ``math.radians(35)``.
"""

from __future__ import annotations

import functools
import math
import re
from typing import Any

from towfmu.errors import ScenarioError
from towfmu.physics.units import KINDS
from towfmu.scenario.validation import HugeInteger, number

__all__ = ["PINT_UNITS", "dimension_name", "is_quantity_text", "quantity", "quantity_tree", "registry"]

#: The SI unit strings of :data:`towfmu.physics.units.KINDS` in pint's syntax.
PINT_UNITS: dict[str, str] = {
    "1": "dimensionless",
    "rad": "radian",
    "1/rad": "1/radian",
    "m": "meter",
    "m2": "meter**2",
    "s": "second",
    "m/s": "meter/second",
    "rad/s": "radian/second",
    "1/s": "1/second",
    "m/s2": "meter/second**2",
    "rad/s2": "radian/second**2",
    "N": "newton",
    "N.m": "newton*meter",
    "kg": "kilogram",
    "kg.m2": "kilogram*meter**2",
    "kg/m3": "kilogram/meter**3",
    "rad.s/m": "radian*second/meter",
    "rad/m": "radian/meter",
}

#: How a kind reads in an error ("a force", "an angle"); default: "a <kind name>".
_KIND_WORDS = {
    "dimensionless": "a pure number",
    "gain_v": "a gain on sway velocity",
    "gain_r": "a gain on yaw rate",
    "gain_y": "a gain on the offset",
    "rate": "a rate",
}
#: Kinds that name a dimensionality, in order of preference when several share one.
_NAMING_ORDER = (
    "length", "time", "speed", "rate", "force", "moment", "mass", "inertia", "area", "density",
    "acceleration", "angular_acceleration", "gain_v", "gain_y", "dimensionless",
)  # fmt: skip


#: A quantity's text: a decimal number, then its unit (read by pint's unit parser only: no arithmetic
#: on numbers, so no "9**9**9" to evaluate).
_QUANTITY = re.compile(r"^\s*(?P<number>[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*(?P<unit>.*?)\s*$", re.S)
#: Unit text refused before pint sees it: digit runs of more than two digits or chained powers.
_UNSAFE_UNIT = re.compile(r"\d{3,}|(\*\*|\^)\s*[-+(]*\s*\d*\.?\d*\s*\)?\s*(\*\*|\^)")
#: The longest unit text read.
MAX_UNIT_TEXT = 40


@functools.lru_cache(maxsize=1)
def registry() -> Any:
    """The package's one pint UnitRegistry (created at the first call; pint is imported then)."""
    import pint

    return pint.UnitRegistry()


def _words(kind: str) -> str:
    if kind in _KIND_WORDS:
        return _KIND_WORDS[kind]
    text = kind.replace("_", " ")
    return ("an " if text[0] in "aeiou" else "a ") + text


def dimension_name(dimensionality: Any) -> str:
    """A pint dimensionality in words ("a length", "a speed"; pint's own form when no kind has it)."""
    ureg = registry()
    if dimensionality == ureg.parse_units("radian").dimensionality:
        return "an angle or a pure number"
    for kind in _NAMING_ORDER:
        if kind in KINDS and ureg.parse_units(PINT_UNITS[KINDS[kind].si_unit]).dimensionality == dimensionality:
            return _words(kind)
    return f"of dimension {dimensionality}"


def is_quantity_text(value: Any) -> bool:
    """True for a string that looks like a number with a unit (a digit and a letter)."""
    return isinstance(value, str) and any(c.isdigit() for c in value) and any(c.isalpha() for c in value)


def quantity(value: Any, kind: str, path: str, *, si: bool = True) -> float:
    """A value of ``kind`` (a key of KINDS) as a plain float in the kind's SI unit.

    value: a JSON number (already in that SI unit) or, when ``si``, a string such as ``"120 kN"``;
    path: the field's dotted path, for the error. Raises ScenarioError (wrong dimension, unknown unit,
    a string without a unit, a string in a nondimensional scenario, a non-finite value).
    """
    if isinstance(value, HugeInteger) or not isinstance(value, str) or not (si or is_quantity_text(value)):
        return number(value, path)  # "expected a number, got a string" for a bare "0.1" here
    if not si:
        raise ScenarioError(
            path, f'"{value}": a nondimensional scenario takes plain numbers (units need "units": "SI")'
        )
    si_unit = KINDS[kind].si_unit
    expected = f"{_words(kind)} [{si_unit}]"
    if not any(c.isdigit() for c in value):
        raise ScenarioError(path, f'"{value}" has no number; expected {expected}, e.g. a plain number')
    match = _QUANTITY.match(value)
    if match is None:
        raise ScenarioError(path, f'cannot read "{value}" as a number followed by a unit; expected {expected}')
    magnitude, unit_text = float(match.group("number")), match.group("unit").strip()
    if not unit_text:
        raise ScenarioError(path, f'"{value}" has no unit: write a plain number (in {si_unit}) or a unit')
    if len(unit_text) > MAX_UNIT_TEXT or _UNSAFE_UNIT.search(unit_text):
        raise ScenarioError(path, f'cannot read the unit of "{value}" (write it plainly, e.g. "kg/m^3")')
    ureg = registry()
    try:
        units = ureg.parse_units(unit_text)
    except Exception as exc:  # noqa: BLE001 - pint raises several kinds of parse errors
        raise ScenarioError(path, f'cannot read "{value}" as a quantity ({_short(exc)}); expected {expected}') from None
    if units.dimensionless and str(units) in ("", "dimensionless"):
        raise ScenarioError(path, f'"{value}" has no unit: write a plain number (in {si_unit}) or a unit')
    target = ureg.parse_units(PINT_UNITS[si_unit])
    if units.dimensionality != target.dimensionality:
        raise ScenarioError(path, f'"{value}" is {dimension_name(units.dimensionality)}, expected {expected}')
    try:
        factor = float(ureg.Quantity(1.0, units).to(target).magnitude)
        x = magnitude * factor
    except Exception as exc:  # noqa: BLE001 - offset units (degC) and overflow
        raise ScenarioError(path, f'cannot convert "{value}" to {si_unit} ({_short(exc)})') from None
    if not math.isfinite(x):
        raise ScenarioError(path, f'must be finite, got "{value}"')
    return x


def _short(exc: Exception) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def quantity_tree(value: Any, kind: str | None, path: str, *, si: bool = True) -> Any:
    """``value`` with its strings read as quantities of ``kind`` (:func:`quantity`): a number or a
    string, a list of them, or a spec's range object (its ``values``, ``start``, ``stop``, ``step``).
    Anything else is returned as it is, for the spec's own reader to judge. ``kind`` None: a field
    that takes plain numbers (a prime coefficient), where a string with a unit is refused."""
    if isinstance(value, str) and not isinstance(value, HugeInteger):
        if kind is None:
            if is_quantity_text(value):
                raise ScenarioError(path, f'"{value}": this field takes a plain number')
            return value
        return quantity(value, kind, path, si=si)
    if isinstance(value, list):
        if not any(isinstance(v, str) for v in value):
            return value
        return [quantity_tree(v, kind, f"{path}[{i}]", si=si) if isinstance(v, str) else v for i, v in enumerate(value)]
    if isinstance(value, dict):
        keys = [k for k in ("values", "start", "stop", "step") if k in value]
        if not any(isinstance(value[k], (str, list)) for k in keys):
            return value
        out = type(value)(value)
        if hasattr(value, "duplicates"):
            out.duplicates = value.duplicates
        for k in keys:
            out[k] = quantity_tree(value[k], kind, f"{path}.{k}", si=si)
        return out
    return value

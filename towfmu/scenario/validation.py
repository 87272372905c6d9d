"""Primitives for validating JSON-like input (scenarios, study specs).

Every failure is a :class:`~towfmu.errors.ScenarioError` naming the dotted
field path and the reason. ``root`` names the document when the path is empty
("scenario", "spec").
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping, Sequence
from typing import Any

from towfmu.errors import ScenarioError


def join(path: str, key: str) -> str:
    """The dotted path of `key` inside `path`."""
    return f"{path}.{key}" if path else str(key)


#: Integers with more digits than this are not read as numbers (no float holds them; Python's int()
#: refuses more than 4300 digits).
MAX_INTEGER_DIGITS = 308


class HugeInteger(str):
    """An integer literal of a JSON document too long for a float, kept as its text
    (``json.loads(..., parse_int=parse_int)``); validation reports it as too large."""

    @property
    def digits(self) -> int:
        return len(self.lstrip("+-"))


def parse_int(text: str) -> int | HugeInteger:
    """``parse_int`` for json.loads: an int, or a HugeInteger beyond MAX_INTEGER_DIGITS digits."""
    if len(text.lstrip("+-")) > MAX_INTEGER_DIGITS:
        return HugeInteger(text)
    return int(text)


def type_name(value: Any) -> str:
    """What a JSON value is, in words (bools are not numbers)."""
    if value is None:
        return "null"
    if isinstance(value, HugeInteger):
        return f"an integer of {value.digits} digits (too large)"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, Mapping):
        return "an object"
    return type(value).__name__


def suggest(word: str, choices: Sequence[str], cutoff: float = 0.6) -> str | None:
    """The choice closest to ``word`` (case-insensitively), if any is close enough."""
    lower = {c.lower(): c for c in choices}
    if word.lower() in lower:
        return lower[word.lower()]
    close = difflib.get_close_matches(word.lower(), list(lower), n=1, cutoff=cutoff)
    return lower[close[0]] if close else None


def check_object(value: Any, path: str, allowed: Sequence[str], root: str = "scenario") -> Mapping[str, Any]:
    """Check that ``value`` is a JSON object with only ``allowed`` keys, none given twice
    (a mapping may list repeated keys in a ``duplicates`` attribute)."""
    if not isinstance(value, Mapping):
        raise ScenarioError(path or root, f"expected an object, got {type_name(value)}")
    for key in getattr(value, "duplicates", ()):
        raise ScenarioError(join(path, key), "given more than once")
    for key in value:
        if not isinstance(key, str):
            raise ScenarioError(path or root, f"keys must be strings, got {key!r}")
        if key not in allowed:
            close = suggest(key, allowed)
            hint = f"; did you mean {close!r}?" if close else f"; expected one of {', '.join(allowed)}"
            raise ScenarioError(join(path, key), f"unknown key{hint}")
    return value


#: Why a string with a unit is refused where a plain number is expected (a nondimensional scenario's field).
NONDIMENSIONAL_TEXT = 'a nondimensional scenario takes plain numbers (units need "units": "SI")'
#: The same for a field of an SI scenario that is a pure number (a prime coefficient, a ratio, degrees).
PLAIN_TEXT = "this field takes a plain number"


def number(value: Any, path: str, text: str = NONDIMENSIONAL_TEXT) -> float:
    """A finite JSON number (not a boolean) as a float. A string that looks like a quantity
    (``"6 kn"``) is refused with ``text`` as the reason."""
    if isinstance(value, HugeInteger):
        raise ScenarioError(path, f"must be finite, got {type_name(value)}")
    if isinstance(value, str) and any(c.isdigit() for c in value) and any(c.isalpha() for c in value):
        raise ScenarioError(path, f'"{value}": {text}')
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(path, f"expected a number, got {type_name(value)}")
    try:
        x = float(value)
    except OverflowError:
        raise ScenarioError(
            path, f"must be finite, got an integer of {len(str(abs(value)))} digits (too large)"
        ) from None
    if not math.isfinite(x):
        raise ScenarioError(path, f"must be finite, got {x}")
    return x

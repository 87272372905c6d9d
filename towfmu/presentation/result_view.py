"""What every result of the API shares: units, export, a short repr, an HTML table, equality, a figure.

A result class (simulation, linear model, stability report, sweep, region, limit cycle, Hopf points,
uncertainty, design) mixes in :class:`ResultView` and says three things about itself:

- ``_user_units()``: the scenario's :class:`~towfmu.physics.units.Units` (SI or nondimensional);
- ``_unit_kinds()``: each field (or signal, or column) -> its kind, a key of
  :data:`towfmu.physics.units.KINDS` (or ``"parameter:NAME"`` for a study parameter, or
  ``"model:KIND"`` for a number that stays in the model's nondimensional units, such as the Jacobian;
  ``"literal:UNIT"`` for a unit that does not depend on the scenario, such as a wall time in s);
- ``_summary()``: a few (name -> short text) pairs for ``repr`` and ``_repr_html_``;

and writes its own ``to_json_dict()`` (what the command line writes, in the scenario's units). The mixin
then gives ``units`` (field -> unit string, from the one units table), ``to_pandas()`` (pandas optional;
by default the JSON flattened to one row), a ``repr`` under :data:`MAX_REPR` characters,
``_repr_html_`` (a summary table), ``__eq__`` comparing arrays field by field (``np.array_equal``;
results are mutable and unhashable) and ``plot()`` where a class has a natural figure.

The result objects hold the model's numbers (nondimensional, but a simulation's time series, which are
in the scenario's units); ``units`` names the units of the numbers as ``to_json_dict`` and ``to_pandas``
present them, in the scenario's units. ``json.dumps(result)`` is an error: use
``json.dumps(result.to_json_dict())``.
"""

from __future__ import annotations

import dataclasses
import html
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from towfmu.physics.units import NONDIMENSIONAL_UNITS, Units

if TYPE_CHECKING:
    import pandas
    from matplotlib.figure import Figure

__all__ = ["MAX_REPR", "ResultView", "equal_values", "modes_frame", "unit_strings"]

#: The longest ``repr`` of a result [characters].
MAX_REPR = 499


def unit_strings(kinds: Mapping[str, str], units: Units) -> dict[str, str]:
    """Each name -> its unit string in ``units``, from its kind (see the module docstring)."""
    out = {}
    for name, kind in kinds.items():
        if kind.startswith("parameter:"):
            out[name] = units.parameter_unit(kind[len("parameter:") :])
        elif kind.startswith("model:"):
            out[name] = NONDIMENSIONAL_UNITS.unit(kind[len("model:") :])
        elif kind.startswith("literal:"):
            out[name] = kind[len("literal:") :]
        else:
            out[name] = units.unit(kind)
    return out


def equal_values(a: Any, b: Any) -> bool:
    """Equality that compares arrays element by element (NaN equal to NaN), through dicts, lists,
    tuples and dataclasses."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        x, y = np.asarray(a), np.asarray(b)
        if x.shape != y.shape:
            return False
        try:
            return bool(np.array_equal(x, y, equal_nan=True))
        except TypeError:  # strings, objects
            return bool(np.array_equal(x, y))
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        return a.keys() == b.keys() and all(equal_values(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(equal_values(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, ResultView) or isinstance(b, ResultView):
        return type(a) is type(b) and a._fields_equal(b)
    if dataclasses.is_dataclass(a) and dataclasses.is_dataclass(b) and not isinstance(a, type):
        if type(a) is not type(b):
            return False
        return all(equal_values(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, float) and isinstance(b, float) and a != a and b != b:
        return True
    try:
        return bool(a == b)
    except (ValueError, TypeError):
        return a is b


def _short(value: Any) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.6g}"
    if isinstance(value, (complex, np.complexfloating)):
        return f"{complex(value):.6g}"
    if isinstance(value, np.ndarray):
        return f"array{value.shape}"
    return str(value)


class ResultView:
    """The shared behaviour of every result (see the module docstring)."""

    #: Results hold arrays and are mutable: not hashable.
    __hash__: ClassVar[None] = None  # type: ignore[assignment]

    # -- what a class says about itself ----------------------------------------------------------
    def _user_units(self) -> Units:
        """The scenario's units (default: the attribute ``user_units``, else nondimensional)."""
        units = getattr(self, "user_units", None)
        return units if isinstance(units, Units) else NONDIMENSIONAL_UNITS

    def _unit_kinds(self) -> dict[str, str]:
        return {}

    def _summary(self) -> dict[str, Any]:
        return {}

    def to_json_dict(self) -> dict[str, Any]:
        """The result as plain JSON types, as the command line writes it (in the scenario's units)."""
        raise NotImplementedError

    # -- what the mixin gives --------------------------------------------------------------------
    @property
    def units(self) -> dict[str, str]:
        """Each field, signal or column -> its unit string in the scenario's units (as
        :meth:`to_json_dict` and :meth:`to_pandas` present the numbers), from
        :data:`towfmu.physics.units.KINDS`."""
        return unit_strings(self._unit_kinds(), self._user_units())

    def to_pandas(self) -> pandas.DataFrame:
        """The result as a :class:`pandas.DataFrame` in the scenario's units (pandas is the optional
        extra ``pandas``); by default :meth:`to_json_dict` flattened to one row."""
        pd = _pandas()
        frame: pandas.DataFrame = pd.json_normalize(self.to_json_dict(), max_level=1)
        return frame

    def plot(self) -> Figure:
        """A figure of the result (matplotlib); NotImplementedError where there is no natural one."""
        raise NotImplementedError(f"{type(self).__name__} has no natural figure")

    def _fields_equal(self, other: Any) -> bool:
        if dataclasses.is_dataclass(self):
            return all(equal_values(getattr(self, f.name), getattr(other, f.name)) for f in dataclasses.fields(self))
        return self is other

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return self._fields_equal(other)

    def __repr__(self) -> str:
        parts = ", ".join(f"{k}={_short(v)}" for k, v in self._summary().items())
        text = f"{type(self).__name__}({parts})"
        return text if len(text) <= MAX_REPR else text[: MAX_REPR - 4] + "...)"

    def __str__(self) -> str:
        return self.__repr__()

    def _repr_html_(self) -> str:
        units = self._user_units()
        kinds = self.units
        rows = []
        for k, v in self._summary().items():
            unit = kinds.get(k, "")
            cell = html.escape(_short(v)) + (f" <small>[{html.escape(unit)}]</small>" if unit and unit != "-" else "")
            rows.append(f"<tr><th style='text-align:left'>{html.escape(k)}</th><td>{cell}</td></tr>")
        system = "SI" if units.si else "nondimensional (L, L/U)"
        return (
            f"<table><caption style='text-align:left'><b>{html.escape(type(self).__name__)}</b> "
            f"<small>units: {system}</small></caption>{''.join(rows)}</table>"
        )


def modes_frame(modes: Any) -> pandas.DataFrame:
    """One row per mode of an eigen-analysis (``real``, ``imag`` [per L/U], damping ratio, damped
    frequency, the leading ship's share): a linear model's and a stability report's ``to_pandas()``."""
    pd = _pandas()
    rows = [{"real": m.eigenvalue.real, "imag": m.eigenvalue.imag, "damping_ratio": m.damping_ratio,
             "damped_frequency": m.damped_frequency, "leading_share": m.share.get("leading", float("nan"))}
            for m in modes]  # fmt: skip
    frame: pandas.DataFrame = pd.DataFrame(rows)
    return frame


def _pandas() -> Any:
    try:
        import pandas
    except ImportError:  # pragma: no cover - pandas is an optional extra
        raise ImportError("to_pandas() needs pandas: pip install 'towfmu[pandas]'") from None
    return pandas

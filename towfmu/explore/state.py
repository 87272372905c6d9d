"""The explorer's state and its views as plain numbers: no web library here.

:class:`Explorer` holds the scenario being explored as its normalised source (``Scenario.source``,
in the scenario's own units) and the current value of each *control* (a study parameter of
:mod:`towfmu.studies.parameters` by its canonical name, plus ``speed`` for an SI scenario), in the
scenario's units. Every view is computed from the closed form (:class:`AnalyticModel`) at the current
values: the verdict, the eigenvalues, the path of the least-damped mode along one control, a
stability map of two controls, the margins. The page (:mod:`towfmu.explore.app`) only draws them;
the benchmark (``benchmarks/explore_speed.py``) times them.

Units: a control's value, range and every value handed to the page are in the scenario's units
(SI for an SI scenario, the thesis' nondimensional form otherwise); eigenvalues and degrees of
stability are per second (SI) or per L/U. Conversions go through the scenario's
:class:`~towfmu.physics.units.Units` (:func:`towfmu.studies.parameters.model_values`).
"""

from __future__ import annotations

import copy
import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Optional
from urllib.parse import quote

import numpy as np
from numpy.typing import NDArray

from towfmu.errors import ScenarioError
from towfmu.linear.closed_form import coupled_matrix
from towfmu.names import GAIN_NAMES
from towfmu.nonlinear.margins import Margins, compute_margins, least_damped_mode
from towfmu.presentation.quantities import SYMBOLS, parameter_unit_text, parameter_value_text, rate_text
from towfmu.scenario import Scenario, parse_scenario
from towfmu.studies.classical import classical_stable
from towfmu.studies.parameters import (
    GEOMETRY_PARAMETERS,
    AnalyticModel,
    attachment_limit,
    base_value,
    closed_form_inputs,
    model_values,
    parameter,
)

try:  # the registry's list of a scenario's parameters (issue 20: a chain's lines by index), when it has one
    from towfmu.studies.parameters import display_name as _display_name
    from towfmu.studies.parameters import scenario_parameters as _scenario_parameters
except ImportError:  # pragma: no cover - the pair-only registry
    _scenario_parameters = _display_name = None

__all__ = ["MAP_POINTS", "PATH_POINTS", "Control", "Explorer", "MapView", "Verdict"]

#: Points of a stability map on each axis.
MAP_POINTS = 40
#: Points of the least-damped mode's path along a control.
PATH_POINTS = 80
#: Where each control is written in a scenario's source (the normalised scenario JSON).
SOURCE_FIELDS: dict[str, tuple[str, ...]] = {
    "tc": ("controller", "time_constant"),
    "tension": ("towline", "tension"),
    "length": ("towline", "length"),
    "xp1": ("towline", "attachment_leading"),
    "xp2": ("towline", "attachment_trailing"),
    "speed": ("speed",),
    **{f"gain.{g}": ("controller", "gains", g) for g in GAIN_NAMES},
}
#: A range's ends beyond the outermost crossing (factor), so every crossing lies well inside.
RANGE_MARGIN = 1.6
#: A range's ends beyond the value on a side with no crossing (factor).
RANGE_NO_CROSSING = 3.0


@dataclass(frozen=True)
class Control:
    """One control: ``name`` (canonical, as in the URL), ``label`` (``"TC [s]"``), ``unit`` (in the
    scenario's units, "" for none), ``start``/``end`` its range, ``value`` its initial value."""

    name: str
    label: str
    unit: str
    start: float
    end: float
    value: float


@dataclass(frozen=True)
class Verdict:
    """The verdict at the current values: ``verdict`` (stable / unstable / marginal), ``degree``
    [per time unit of the scenario], ``eigenvalues`` (n,) complex [same], ``text`` the one line
    (``"stable: degree of stability -0.0123 per L/U"``)."""

    verdict: str
    degree: float
    eigenvalues: NDArray[np.complex128]
    text: str


@dataclass(frozen=True)
class MapView:
    """A stability map: ``x``, ``y`` the grids [the controls' units]; ``degree`` (ny, nx) [per time
    unit]; ``classical`` (ny, nx) True where the classical criteria hold (None: they do not depend on
    either axis, so it is the same everywhere)."""

    x_name: str
    y_name: str
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    degree: NDArray[np.float64]
    classical: Optional[NDArray[np.bool_]]


def _verdict_word(degree: float) -> str:
    return "stable" if degree < -1e-9 else "unstable" if degree > 1e-9 else "marginal"


class Explorer:
    """A scenario and the current values of its controls (see the module docstring).

    ``scenario``: the scenario to explore (a :class:`Scenario`). Raises ScenarioError for a scenario
    the explorer cannot show.
    """

    def __init__(self, scenario: Scenario) -> None:
        self.original = scenario
        self.units = scenario.user_units
        self.source: dict[str, Any] = copy.deepcopy(scenario.source)
        self.scenario = scenario
        self.controls: dict[str, Control] = {}
        self.values: dict[str, float] = {}
        margins = compute_margins(scenario, hopf=False)
        for name in self._control_names(scenario):
            value = self._initial_value(scenario, name)
            lo, hi = self._range(scenario, name, value, margins)
            self.controls[name] = Control(name, self._label(name), self._unit(name), lo, hi, value)
            self.values[name] = value
        self.last_moved = "tc" if "tc" in self.controls else next(iter(self.controls))
        self._model = AnalyticModel(scenario)

    # ------------------------------------------------------------------ controls

    @staticmethod
    def _control_names(scenario: Scenario) -> list[str]:
        if _scenario_parameters is not None:  # the registry's list (a chain's lines by index)
            names = list(_scenario_parameters(scenario))
        else:
            names = [n for n in ("tc", *GEOMETRY_PARAMETERS) if base_value(scenario, n) is not None]
            names = list(dict.fromkeys(names))  # tc first, as the registry lists them
        if scenario.controller.time_constant is None and getattr(scenario, "n_ships", 2) == 2:
            names = [f"gain.{g}" for g in GAIN_NAMES] + [n for n in names if n != "tc"]
        if scenario.is_si:
            names.append("speed")
        return names

    def _initial_value(self, scenario: Scenario, name: str) -> float:
        if name == "speed":
            return float(scenario.scale.speed)
        if name.startswith("gain."):
            gains = scenario.controller.resolved_gains(scenario.leading)
            return float(gains[GAIN_NAMES.index(name[5:])]) * self.units.parameter_factor(name)
        return float(base_value(scenario, name)) * self.units.parameter_factor(name)  # type: ignore[arg-type]

    def _unit(self, name: str) -> str:
        return parameter_unit_text(name, self.units)

    def _label(self, name: str) -> str:
        unit = self._unit(name)
        if name == "speed":
            text = "speed U"
        elif name.startswith("gain."):
            text = f"autopilot gain {name[5:]}"
        else:
            text = f"{parameter(name).description} {SYMBOLS.get(name, name)}"
        return f"{text} [{unit}]" if unit else text

    def _range(self, scenario: Scenario, name: str, value: float, margins: Margins) -> tuple[float, float]:
        """The control's range: the nearest crossing on each side (compute_margins) well inside."""
        if name == "speed":
            return value / 2.0, value * 2.0
        if name.startswith("gain."):  # no margins for a gain: a factor 3 either way (0: -1 .. 1)
            return (
                (-1.0, 1.0) if value == 0.0 else tuple(sorted((value / RANGE_NO_CROSSING, value * RANGE_NO_CROSSING)))
            )
        f = self.units.parameter_factor(name)
        m = margins.margins.get(name)
        lo = hi = value
        below = m.below.value * f if m is not None and m.below is not None else None
        above = m.above.value * f if m is not None and m.above is not None else None
        lo = below / RANGE_MARGIN if below is not None else value / RANGE_NO_CROSSING
        hi = above * RANGE_MARGIN if above is not None else value * RANGE_NO_CROSSING
        if _is_attachment(name):
            own = attachment_limit(scenario, name) * f
            lo, hi = 0.0, own
        return float(lo), float(hi)

    def set_values(self, values: Mapping[str, Any]) -> None:
        """Set controls (name or alias -> value in the scenario's units; a string is read as a number).
        Raises ScenarioError(name, reason) for an unknown control or a value the scenario refuses;
        nothing changes then."""
        new = dict(self.values)
        moved = None
        for key, raw in values.items():
            name = key if key in self.controls else self._canonical(key)
            if name not in self.controls:
                known = ", ".join(self.controls)
                raise ScenarioError(key, f"not a control of this scenario; known: {known}")
            try:
                x = float(raw)
            except (TypeError, ValueError):
                raise ScenarioError(key, f"expected a number, got {raw!r}") from None
            if not math.isfinite(x):
                raise ScenarioError(key, "must be finite")
            new[name] = x
            moved = name
        source = self._source_with(new)
        scenario = parse_scenario(source, origin=f"<{self.original.name}, explored>")  # ScenarioError if refused
        self.values, self.source, self.scenario = new, source, scenario
        self.units = scenario.user_units  # the speed sets the scale (a rate's factor is U/L)
        self._model = AnalyticModel(scenario)
        if moved is not None:
            self.last_moved = moved

    def _canonical(self, key: str) -> str:
        """A control's name from an alias (``TC``, ``l``) or the other spelling of a chain's line 0."""
        try:
            name = parameter(key, key).name
        except ScenarioError:
            return key
        if name not in self.controls and _display_name is not None:
            return _display_name(name, getattr(self.scenario, "n_ships", 2))
        return name

    def _source_with(self, values: Mapping[str, float]) -> dict[str, Any]:
        source = copy.deepcopy(self.source)
        for name, v in values.items():
            *path, key = source_path(name, source)
            block: Any = source
            for p in path:
                block = block[p] if isinstance(p, int) else block.setdefault(p, {})
            block[key] = float(v)
            if name == "tc":
                block.pop("gains", None)
            elif name.startswith("gain."):
                source["controller"].pop("time_constant", None)
        return source

    # ------------------------------------------------------------------ views

    def _model_values(self, values: Mapping[str, Any]) -> dict[str, Any]:
        """User values (name -> array) of the registry's parameters (not the speed, not a gain) in
        the model's units."""
        return model_values(self.scenario, {k: v for k, v in values.items() if not k.startswith("gain.")})

    def _matrices(self, values: Mapping[str, Any]) -> NDArray[np.float64]:
        """The closed form's matrices (..., n, n) at a batch of user values (name -> array; not the
        speed); a pair's fixed gains ``gain.<k>`` are set in the gains the closed form takes."""
        rest = self._model_values(values)
        gains = {k: v for k, v in values.items() if k.startswith("gain.")}
        if not gains:
            return self._model.matrices(rest)
        inputs = closed_form_inputs(self.scenario, rest)
        g = np.asarray(inputs["gains"], dtype=float)
        shape = np.broadcast_shapes(g.shape[:-1], *(np.shape(v) for v in gains.values()))
        g = np.broadcast_to(g, shape + (4,)).copy()
        for k, v in gains.items():
            g[..., GAIN_NAMES.index(k[5:])] = np.asarray(v, dtype=float) / self.units.parameter_factor(k)
        inputs["gains"] = g
        return coupled_matrix(**inputs)

    def verdict(self) -> Verdict:
        """The verdict and the eigenvalues at the current values (one 8x8 of the closed form)."""
        a = self._model.matrices({})
        w = np.linalg.eigvals(a) * self.units.factor("rate")
        degree = float(w.real.max())
        word = _verdict_word(degree / self.units.factor("rate"))
        text = f"{word}: degree of stability {rate_text(degree / self.units.factor('rate'), self.units, '.4g')}"
        return Verdict(word, degree, w, text)

    def margins(self) -> Margins:
        """The margins at the current values (compute_margins, without the normal form)."""
        return compute_margins(self.scenario, hopf=False)

    def mode_text(self) -> str:
        """The least-damped mode in one line (period, damping, which ship moves most)."""
        return least_damped_mode(self._model.matrices({})).describe(self.units)

    def grid(self, name: str, n: int) -> NDArray[np.float64]:
        """``n`` values of a control over its range [its unit]."""
        c = self.controls[name]
        return np.linspace(c.start, c.end, n)

    def _spectrum_along(self, name: str, values: NDArray[np.float64]) -> NDArray[np.complex128]:
        """The least-damped eigenvalue (Im >= 0) at each value of one control, others held [per time]."""
        if name == "speed":
            mats = []
            for u in values:
                src = self._source_with({"speed": float(u)})
                mats.append(AnalyticModel(parse_scenario(src, origin="<speed>")).matrices({}))
            w = np.linalg.eigvals(np.asarray(mats))
            r = np.array([u / self.units.scale.length for u in values])[:, None]  # 1/s per 1/(L/U) at each U
        else:
            w = np.linalg.eigvals(self._matrices({name: values}))
            r = self.units.factor("rate")
        w = w * r
        k = np.argmax(w.real, axis=-1)[..., None]
        lam = np.take_along_axis(w, k, axis=-1)[..., 0]
        return lam.real + 1j * np.abs(lam.imag)

    def path(self, name: Optional[str] = None, n: int = PATH_POINTS) -> tuple[NDArray, NDArray[np.complex128]]:
        """(values, least-damped eigenvalue) as control ``name`` (default the last moved) sweeps its range."""
        name = name or self.last_moved
        x = self.grid(name, n)
        return x, self._spectrum_along(name, x)

    def map_names(self) -> list[str]:
        """The controls a map can have on its axes (every one but the speed, which rescales the model)."""
        return [n for n in self.controls if n != "speed"]

    def stability_map(self, x_name: str, y_name: str, n: int = MAP_POINTS) -> MapView:
        """The degree of stability on an n x n grid of two controls over their ranges (closed form),
        with the classical criteria's verdict on the same grid."""
        if x_name == y_name:
            raise ScenarioError("map", f"the map needs two different controls, got {x_name} twice")
        for name in (x_name, y_name):
            if name not in self.map_names():
                raise ScenarioError("map", f"{name!r} cannot be a map axis; choose from {', '.join(self.map_names())}")
        x, y = self.grid(x_name, n), self.grid(y_name, n)
        values = {x_name: x[None, :], y_name: y[:, None]}
        mv = self._model_values(values)
        degree = np.linalg.eigvals(self._matrices(values)).real.max(axis=-1) * self.units.factor("rate")
        classical = None
        if {"tension", "length", "xp2"} & {x_name, y_name}:
            classical = np.broadcast_to(classical_stable(self.scenario, mv), degree.shape)
        return MapView(x_name, y_name, x, y, np.broadcast_to(degree, (n, n)), classical)

    # ------------------------------------------------------------------ links and export

    def degree_at(self, values: Mapping[str, Any]) -> NDArray[np.float64]:
        """The degree of stability [per time unit] at a batch of user values (not the speed)."""
        return np.linalg.eigvals(self._matrices(values)).real.max(axis=-1) * self.units.factor("rate")

    def query(self) -> str:
        """The URL query of the current values: ``tc=1.05&length=1.3`` (the scenario's units)."""
        return "&".join(f"{quote(n, safe='[].')}={_short(v)}" for n, v in self.values.items())

    def value_text(self, name: str) -> str:
        """``"TC = 1.2"``, ``"l = 150 m"``: a control's current value in words."""
        if name == "speed":
            return f"U = {self.values[name]:.4g} m/s"
        return parameter_value_text(name, self.values[name] / self.units.parameter_factor(name), self.units)

    def export_json(self) -> str:
        """The scenario with the current values, as JSON text that ``towfmu run`` reads."""
        return json.dumps(self.source, indent=2) + "\n"


def source_path(name: str, source: Mapping[str, Any]) -> tuple[Any, ...]:
    """Where a control is written in a scenario's source: ``("towline", "length")`` for a pair's
    ``length``, ``("towlines", 1, "length")`` for a chain's ``towlines[1].length`` (and for a pair name
    in a source written with ``towlines``)."""
    m = _LINE_NAME.fullmatch(name)
    if m is not None:
        j, field = int(m.group(1)), m.group(2)
        if "towlines" in source:
            return ("towlines", j, field)
        return ("towline", field)
    path = SOURCE_FIELDS[name]
    if path[0] == "towline" and "towlines" in source:
        return ("towlines", 0, path[1])
    return path


_LINE_NAME = re.compile(r"towlines\[(\d+)\]\.(tension|length|attachment_leading|attachment_trailing)")


def _is_attachment(name: str) -> bool:
    return name in ("xp1", "xp2") or name.endswith(("attachment_leading", "attachment_trailing"))


def _short(v: float) -> str:
    """The shortest text that reads back as the same float."""
    return repr(float(v))

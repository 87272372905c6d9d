"""Study parameters: how a named parameter maps onto the linear model, and the two ways to evaluate it.

A study varies *named parameters* of a base scenario. The names (canonical first, aliases after):

======================  =====================================  ==================================
name                    aliases                                meaning [unit]
======================  =====================================  ==================================
``tension``             ``T``                                  towline tension T [nondimensional]
``length``              ``l``, ``L``                           towline length l [ship lengths]
``tc``                  ``TC``, ``time_constant``              control time constant TC [nondim. time]
``xp1``                 ``attachment_leading``                 attachment aft of amidships, leading [ship lengths]
``xp2``                 ``attachment_trailing``                attachment forward of amidships, trailing [ship lengths]
``leading.<c>``         ``<c>`` also ``Yvd``, ``Ydel``, ...    a coefficient of the leading ship (SLICE)
``trailing.<c>``                                               a coefficient of the trailing ship (Kaimalino)
======================  =====================================  ==================================

``<c>`` is one of ``m, Iz, Yv, Yr, Nv, Nr, Yvdot, Yrdot, Nvdot, Nrdot, u`` (and ``Ydelta, Ndelta`` on
the leading ship, which carries the rudder); model.md's short names ``Yvd, Yrd, Nvd, Nrd, Ydel,
Ndel`` are accepted. Giving ``tc`` replaces fixed gains of the base scenario by pole-placement gains.

A chain of N ships (issue 20) addresses its lines and ships by index (0-based, ship 0 leads):

==================================  ===================================================
name                                meaning
==================================  ===================================================
``towlines[j].tension``             line j's tension (aliases ``T``)
``towlines[j].length``              line j's length (alias ``l``)
``towlines[j].attachment_leading``  xa: line j's attachment aft of amidships on ships[j] (alias ``xa``)
``towlines[j].attachment_trailing`` xf: its attachment forward of amidships on ships[j+1] (alias ``xf``)
``ships[k].<c>``                    a coefficient of ship k (the rudder's on ships[0] only)
==================================  ===================================================

Line 0 and ships 0 and 1 are the pair's: ``towlines[0].length`` *is* ``length`` (the canonical
name :func:`parameter` returns), ``ships[1].Nv`` is ``trailing.Nv``, and so on; a chain's studies
label their output with the indexed names (:func:`display_name`). :func:`scenario_parameters`
lists the parameters a scenario has.

Two models evaluate the degree of stability (largest real part of the 8x8's eigenvalues, per
nondimensional time; positive is unstable) at a batch of points:

* :class:`AnalyticModel`: the closed form of :mod:`towfmu.linear.closed_form` with the gains of
  :mod:`towfmu.linear.gains`, batched over any number of points (no Python loop).
* :class:`CosimModel`: the co-simulation extractor :mod:`towfmu.extract` (the FMUs' Jacobian), one
  point at a time, reusing its loaded FMUs for the life of the process (see :func:`get_model`).

Both take ``values``: a mapping canonical name -> array; the arrays broadcast against each other, and
every parameter not given keeps its base-scenario value.

Analyses work in the model's nondimensional units only, whatever units the scenario is written in:
every value here is on the reference length L (a ship coefficient prime on L, lengths in L, times
in L/U) and every degree of stability and frequency is per L/U. Reading a spec or a command-line
value in a scenario's units, and presenting a result in them, is the boundaries' job
(:meth:`towfmu.physics.units.Units.parameter_factor`, :mod:`towfmu.presentation`).
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from towfmu.control.gains import pole_placement_gains
from towfmu.errors import ScenarioError
from towfmu.linear.chain import chain_matrix
from towfmu.linear.closed_form import coupled_matrix
from towfmu.physics.ships import HULL_COEFFICIENT_NAMES, RUDDER_COEFFICIENT_NAMES
from towfmu.physics.units import indexed_name, ship_index
from towfmu.scenario import ATTACHMENT_RANGE, Controller, Scenario, parse_scenario

__all__ = [
    "EXTRACTIONS",
    "GEOMETRY_PARAMETERS",
    "METHODS",
    "AnalyticModel",
    "CosimModel",
    "ModelSpec",
    "Parameter",
    "apply_to_scenario",
    "model_values",
    "attachment_limit",
    "base_value",
    "closed_form_inputs",
    "closed_form_matrices",
    "critical_eigenvalue",
    "display_name",
    "line_parameter",
    "ordinal",
    "scenario_jacobian",
    "scenario_parameters",
    "get_model",
    "known_parameters_text",
    "parameter",
]

#: The evaluation methods: the closed form (default) and the co-simulation extractor.
METHODS = ("analytic", "cosim")
#: The canonical names of the towline and controller parameters.
GEOMETRY_PARAMETERS = ("tension", "length", "tc", "xp1", "xp2")

_ALIASES = {
    "t": "tension",
    "tension": "tension",
    "l": "length",
    "length": "length",
    "tc": "tc",
    "time_constant": "tc",
    "xp1": "xp1",
    "attachment_leading": "xp1",
    "xp2": "xp2",
    "attachment_trailing": "xp2",
}
_COEFFICIENT_ALIASES = {
    "Yvd": "Yvdot",
    "Yrd": "Yrdot",
    "Nvd": "Nvdot",
    "Nrd": "Nrdot",
    "Ydel": "Ydelta",
    "Ndel": "Ndelta",
}
_POSITIVE_COEFFICIENTS = ("m", "Iz", "u")
#: A chain line's fields (``towlines[j].<field>``) and their aliases; line 0's pair names.
LINE_FIELDS = ("tension", "length", "attachment_leading", "attachment_trailing")
_LINE_ALIASES = {
    "tension": "tension",
    "t": "tension",
    "length": "length",
    "l": "length",
    "attachment_leading": "attachment_leading",
    "xa": "attachment_leading",
    "attachment_trailing": "attachment_trailing",
    "xf": "attachment_trailing",
}
_PAIR_LINE_NAMES = {
    "tension": "tension",
    "length": "length",
    "attachment_leading": "xp1",
    "attachment_trailing": "xp2",
}
_ORDINALS = ("first", "second", "third", "fourth", "fifth", "sixth", "seventh", "eighth", "ninth", "tenth")


def ordinal(k: int) -> str:
    """``"first"`` for 0, ``"second"`` for 1, ...; ``"11th"`` beyond the tenth."""
    return _ORDINALS[k] if k < len(_ORDINALS) else f"{k + 1}th"


@dataclass(frozen=True)
class Parameter:
    """A study parameter.

    name: canonical name (``tension``, ``length``, ``tc``, ``xp1``, ``xp2``, ``leading.Yv``,
    ``towlines[1].length``, ``ships[2].Nv``, ...); symbol: a matplotlib mathtext symbol;
    description; unit; ship and coefficient: the role (``"leading"``/``"trailing"``/``"ships[k]"``)
    and coefficient name for a ship coefficient, else None; lower/upper: the admissible range
    (``lower_open``: lower bound excluded); line and line_field: the 0-based line and its field
    (``tension``, ``length``, ``attachment_leading``, ``attachment_trailing``) of a towline parameter.
    """

    name: str
    symbol: str
    description: str
    unit: str
    ship: Optional[str] = None
    coefficient: Optional[str] = None
    lower: Optional[float] = None
    lower_open: bool = False
    upper: Optional[float] = None
    line: Optional[int] = None
    line_field: Optional[str] = None

    @property
    def ship_index(self) -> Optional[int]:
        """The 0-based index of the ship a coefficient belongs to (None for other parameters)."""
        return None if self.ship is None else ship_index(self.ship)

    @property
    def label(self) -> str:
        """An axis label: ``"towline length $l$ [ship lengths]"``."""
        return f"{self.description} {self.symbol} [{self.unit}]"

    def check(self, values: ArrayLike, field: str) -> NDArray[np.float64]:
        """The values as a float array, or ScenarioError(field, reason) if any is out of range."""
        v = np.asarray(values, dtype=float)
        if not np.all(np.isfinite(v)):
            raise ScenarioError(field, "must be finite")
        if self.lower is not None:
            bad = v <= self.lower if self.lower_open else v < self.lower
            if np.any(bad):
                rel = ">" if self.lower_open else ">="
                raise ScenarioError(field, f"{self.name} must be {rel} {self.lower:g}, got {v[bad].flat[0]:g}")
        if self.upper is not None and np.any(v > self.upper):
            bad = v > self.upper
            raise ScenarioError(field, f"{self.name} must be <= {self.upper:g}, got {v[bad].flat[0]:g}")
        return v


_LO, _HI = ATTACHMENT_RANGE
_GEOMETRY = {
    "tension": Parameter("tension", "$T$", "towline tension", "nondimensional", lower=0.0, lower_open=True,
                         line=0, line_field="tension"),
    "length": Parameter("length", "$l$", "towline length", "ship lengths", lower=0.0, lower_open=True,
                        line=0, line_field="length"),
    "tc": Parameter("tc", "$T_C$", "control time constant", "nondimensional time", lower=0.0, lower_open=True),
    "xp1": Parameter("xp1", "$x_{p1}$", "leading-ship attachment aft of amidships", "ship lengths", lower=_LO,
                     upper=_HI, line=0, line_field="attachment_leading"),
    "xp2": Parameter("xp2", "$x_{p2}$", "trailing-ship attachment forward of amidships", "ship lengths",
                     lower=_LO, upper=_HI, line=0, line_field="attachment_trailing"),
}  # fmt: skip


def known_parameters_text() -> str:
    """One line naming the known parameters (for error messages)."""
    return (
        "known: tension (T), length (l), tc (TC), xp1, xp2, leading.<coefficient>, trailing.<coefficient>; "
        "for a chain towlines[j].tension|length|attachment_leading|attachment_trailing, ships[k].<coefficient>"
    )


def line_parameter(j: int, line_field: str) -> Parameter:
    """The parameter of line j's ``line_field`` (one of :data:`LINE_FIELDS`); line 0's are the pair's."""
    if line_field not in LINE_FIELDS:
        raise ScenarioError("parameter", f"unknown towline field {line_field!r}; known: {', '.join(LINE_FIELDS)}")
    if j == 0:
        return _GEOMETRY[_PAIR_LINE_NAMES[line_field]]
    n = j + 1
    name = f"towlines[{j}].{line_field}"
    if line_field == "tension":
        return Parameter(name, f"$T_{n}$", f"towline {n} tension", "nondimensional", lower=0.0, lower_open=True,
                         line=j, line_field=line_field)  # fmt: skip
    if line_field == "length":
        return Parameter(name, f"$l_{n}$", f"towline {n} length", "ship lengths", lower=0.0, lower_open=True,
                         line=j, line_field=line_field)  # fmt: skip
    if line_field == "attachment_leading":
        return Parameter(name, f"$x_{{a{n}}}$", f"towline {n} attachment aft of amidships on ship {n}",
                         "ship lengths", lower=_LO, upper=_HI, line=j, line_field=line_field)  # fmt: skip
    return Parameter(name, f"$x_{{f{n + 1}}}$", f"towline {n} attachment forward of amidships on ship {n + 1}",
                     "ship lengths", lower=_LO, upper=_HI, line=j, line_field=line_field)  # fmt: skip


def _coefficient_parameter(k: int, coef: str, name: str, field: str) -> Parameter:
    """ships[k]'s coefficient ``coef`` (k = 0, 1: the pair's leading./trailing. names)."""
    role = "leading" if k == 0 else "trailing" if k == 1 else f"ships[{k}]"
    coef = _COEFFICIENT_ALIASES.get(coef, coef)
    allowed = list(HULL_COEFFICIENT_NAMES) + (list(RUDDER_COEFFICIENT_NAMES) if k == 0 else [])
    if coef not in allowed:
        if k > 0 and coef in RUDDER_COEFFICIENT_NAMES:
            who = "the trailing ship" if k == 1 and not name.startswith("ships[") else f"ships[{k}]"
            raise ScenarioError(field, f"{name!r}: {who} has no rudder in the model")
        close = _suggest(coef, allowed)
        hint = f"did you mean '{role}.{close}'? " if close else ""
        who = f"the {role} ship" if k < 2 else role
        raise ScenarioError(field, f"unknown coefficient {coef!r} of {who}; {hint}known: {', '.join(allowed)}")
    lower = 0.0 if coef in _POSITIVE_COEFFICIENTS else None
    if k < 2:
        return Parameter(
            name=f"{role}.{coef}", symbol=f"${coef}$ ({role})", description=f"{role}-ship coefficient",
            unit="nondimensional", ship=role, coefficient=coef, lower=lower, lower_open=lower is not None,
        )  # fmt: skip
    return Parameter(
        name=f"{role}.{coef}", symbol=f"${coef}$ (ship {k + 1})", description=f"ship {k + 1} coefficient",
        unit="nondimensional", ship=role, coefficient=coef, lower=lower, lower_open=lower is not None,
    )  # fmt: skip


def _suggest(word: str, choices: list[str]) -> Optional[str]:
    lower = {c.lower(): c for c in choices}
    close = difflib.get_close_matches(word.lower(), list(lower), n=1, cutoff=0.6)
    return lower[close[0]] if close else None


def parameter(name: Any, field: str = "parameter") -> Parameter:
    """The :class:`Parameter` called ``name`` (canonical or alias); ScenarioError(field, ...) if unknown."""
    if not isinstance(name, str):
        raise ScenarioError(field, f"expected a parameter name (a string), got {type(name).__name__}")
    key = name.strip()
    if key.lower() in _ALIASES:
        return _GEOMETRY[_ALIASES[key.lower()]]
    parsed = indexed_name(key.replace(" ", ""))
    if parsed is not None:
        group, index, rest = parsed
        if group == "towlines":
            line_field = _LINE_ALIASES.get(rest.lower())
            if line_field is None:
                raise ScenarioError(field, f"unknown towline field {rest!r} in {name!r}; known: "
                                    f"{', '.join(LINE_FIELDS)} (aliases T, l, xa, xf)")  # fmt: skip
            return line_parameter(index, line_field)
        return _coefficient_parameter(index, rest, name, field)
    if key.startswith(("towlines[", "ships[")):
        raise ScenarioError(field, f"{name!r}: expected towlines[j].<field> or ships[k].<coefficient> with a "
                            f"0-based index j or k")  # fmt: skip
    if "." in key:
        role, coef = key.split(".", 1)
        if role not in ("leading", "trailing"):
            raise ScenarioError(field, f"unknown ship {role!r} in {name!r}: use leading.<coefficient>, "
                                f"trailing.<coefficient> or ships[k].<coefficient>")  # fmt: skip
        return _coefficient_parameter(0 if role == "leading" else 1, coef, name, field)
    bare = _COEFFICIENT_ALIASES.get(key, key)
    if bare in HULL_COEFFICIENT_NAMES or bare in RUDDER_COEFFICIENT_NAMES:
        raise ScenarioError(field, f"{name!r} is a ship coefficient: say which ship, e.g. 'leading.{bare}' or "
                            f"'trailing.{bare}'")  # fmt: skip
    close = _suggest(key, list(_GEOMETRY) + ["time_constant", "attachment_leading", "attachment_trailing"])
    hint = f"did you mean {close!r}? " if close else ""
    raise ScenarioError(field, f"unknown parameter {name!r}; {hint}{known_parameters_text()}")


def model_values(base: Scenario, values: Mapping[str, ArrayLike]) -> dict[str, Any]:
    """The boundary's conversion: values (canonical name -> array) given in the base scenario's units
    (SI for an SI base, ship coefficients prime on their ship's own length) in the model's units.
    The models and every analysis take the model's units; a reader of user values calls this."""
    units = base.user_units
    return {
        name: np.asarray(v, dtype=float) / units.parameter_factor(parameter(name).name) for name, v in values.items()
    }


def attachment_limit(base: Scenario, name: str) -> float:
    """The largest attachment [L] of an attachment parameter (``xp1``, ``xp2``,
    ``towlines[j].attachment_*``): the length of the ship it sits on (1 for the thesis' form)."""
    p = parameter(name)
    if p.line_field not in ("attachment_leading", "attachment_trailing"):
        raise ScenarioError("parameter", f"{name!r} is not an attachment point")
    k = (p.line or 0) + (0 if p.line_field == "attachment_leading" else 1)
    return base.user_units.own_length(k)


def display_name(name: str, n_ships: int) -> str:
    """The name a study shows for a parameter: the pair's names for N = 2, the indexed ones
    (``towlines[0].length``, ``ships[1].Nv``) for a chain, whose 'trailing' would be ambiguous."""
    if n_ships <= 2:
        return parameter(name).name
    p = parameter(name)
    if p.line is not None:
        return f"towlines[{p.line}].{p.line_field}"
    if p.ship is not None:
        return f"ships[{p.ship_index}].{p.coefficient}"
    return p.name


def _checked(scenario: Scenario, name: str, field: str = "parameter") -> Parameter:
    """The parameter, checked against the scenario's N (a ship or a line it has)."""
    p = parameter(name, field)
    n = scenario.n_ships
    if p.ship is not None and (p.ship_index or 0) >= n:
        raise ScenarioError(field, f"{name!r}: the scenario has {n} ships (ships[0] .. ships[{n - 1}])")
    if p.line is not None and p.line >= n - 1:
        last = "towlines[0]" if n == 2 else f"towlines[0] .. towlines[{n - 2}]"
        raise ScenarioError(field, f"{name!r}: the scenario has {n - 1} towline{'s' if n > 2 else ''} ({last})")
    return p


def scenario_parameters(scenario: Scenario, coefficients: bool = False) -> list[str]:
    """The parameters a user controls in ``scenario``, by the names its studies show
    (:func:`display_name`): ``tc`` (a TC controller), then each line's tension, length and
    attachment points; with ``coefficients`` also every ship's hull coefficients but u (the
    rudder's on ship 0). A pair: ``tc, tension, length, xp1, xp2`` (then ``leading.*``, ``trailing.*``)."""
    n = scenario.n_ships
    names = ["tc"] if scenario.controller.time_constant is not None else []
    for j in range(n - 1):
        names += [display_name(line_parameter(j, f).name, n) for f in LINE_FIELDS]
    if coefficients:
        hull = [c for c in HULL_COEFFICIENT_NAMES if c != "u"]
        for k in range(n):
            extra = list(RUDDER_COEFFICIENT_NAMES) if k == 0 else []
            names += [display_name(_coefficient_parameter(k, c, c, "parameter").name, n) for c in hull + extra]
    return names


def base_value(scenario: Scenario, name: str) -> Optional[float]:
    """The value of a parameter in a scenario (None for ``tc`` with fixed gains) [model units]."""
    p = _checked(scenario, name)
    if p.ship is not None:
        value = getattr(scenario.ships[p.ship_index or 0], p.coefficient or "")
        return None if value is None else float(value)
    if p.line is not None:
        return float(getattr(scenario.towlines[p.line], p.line_field or ""))
    return scenario.controller.time_constant


def closed_form_inputs(base: Scenario, values: Mapping[str, ArrayLike]) -> dict[str, Any]:
    """The inputs of the closed form for a batch of points (:func:`closed_form_matrices`).

    base: the base scenario; values: name -> array (broadcasting), overriding the base.
    A pair gives :func:`towfmu.linear.closed_form.coupled_matrix`'s inputs: ``leading``,
    ``trailing`` (mappings coefficient -> array), ``tension``, ``length``, ``xp1``, ``xp2`` and
    ``gains`` (..., 4) (pole placement on TC, or the base's fixed gains when neither the base nor
    ``values`` gives a TC). A chain gives :func:`towfmu.linear.chain.chain_matrix`'s: ``ships``
    (N mappings), ``tensions``, ``lengths``, ``xa``, ``xf`` (N - 1 each) and ``gains``.
    """
    n = base.n_ships
    ships: list[dict[str, Any]] = [dict(s.coefficients(), name=f"ships[{k}]") for k, s in enumerate(base.ships)]
    if n == 2:
        ships[0]["name"], ships[1]["name"] = "leading", "trailing"
    lines: dict[str, list[Any]] = {f: [getattr(t, f) for t in base.towlines] for f in LINE_FIELDS}
    tc: Any = base.controller.time_constant
    for name, v in values.items():
        p = _checked(base, name)
        arr = np.asarray(v, dtype=float)
        if p.ship is not None:
            ships[p.ship_index or 0][p.coefficient or ""] = arr
        elif p.line is not None:
            lines[p.line_field or ""][p.line] = arr
        else:
            tc = arr
    if tc is not None:
        gains = pole_placement_gains(ships[0], tc)
    else:
        gains = np.asarray(base.controller.gains, dtype=float)
    if n == 2:
        return {
            "leading": ships[0],
            "trailing": ships[1],
            "tension": lines["tension"][0],
            "length": lines["length"][0],
            "xp1": lines["attachment_leading"][0],
            "xp2": lines["attachment_trailing"][0],
            "gains": gains,
        }
    return {
        "ships": ships,
        "tensions": lines["tension"],
        "lengths": lines["length"],
        "xa": lines["attachment_leading"],
        "xf": lines["attachment_trailing"],
        "gains": gains,
    }


def closed_form_matrices(inputs: Mapping[str, Any]) -> NDArray[np.float64]:
    """The closed-loop matrices of :func:`closed_form_inputs`' output: the pair's (..., 8, 8) in the
    thesis' order, a chain's (..., 4N, 4N) in :func:`towfmu.names.chain_state_order`."""
    if "ships" in inputs:
        return chain_matrix(**inputs)
    return coupled_matrix(**inputs)


def scenario_jacobian(scenario: Any) -> NDArray[np.float64]:
    """The closed-form Jacobian of a pair (8x8, the thesis' order) or a chain (4N x 4N)."""
    if scenario.n_ships == 2:
        from towfmu.linear.stability import analytic_jacobian

        return analytic_jacobian(scenario)
    from towfmu.linear.chain_stability import chain_analytic_jacobian

    return chain_analytic_jacobian(scenario)


def critical_eigenvalue(matrices: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(degree of stability, |Im| of the eigenvalue with that real part) of a stack (..., n, n).

    The degree is the largest real part [per nondimensional time]; the frequency [rad per
    nondimensional time] is 0 for a real critical eigenvalue (a divergence) and > 0 for a
    complex pair (an oscillatory loss of stability).
    """
    w = np.linalg.eigvals(np.asarray(matrices, dtype=float))
    k = np.argmax(w.real, axis=-1)[..., None]
    lam = np.take_along_axis(w, k, axis=-1)[..., 0]
    return lam.real.copy(), np.abs(lam.imag)


def apply_to_scenario(base: Scenario, values: Mapping[str, float]) -> Scenario:
    """A re-validated copy of ``base`` with some parameters (name -> float) changed.

    ``tc`` sets a pole-placement controller (replacing fixed gains, keeping the rudder limit).
    Values in the model's units.
    """
    lines: dict[int, dict[str, float]] = {}
    ships: dict[int, dict[str, float]] = {}
    changes: dict[str, Any] = {}
    for name, v in values.items():
        p = _checked(base, name)
        x = float(v)
        if p.ship is not None:
            ships.setdefault(p.ship_index or 0, {})[p.coefficient or ""] = x
        elif p.line is not None:
            lines.setdefault(p.line, {})[p.line_field or ""] = x
        else:
            changes["controller"] = Controller(time_constant=x, gains=None,
                                               rudder_limit=base.controller.rudder_limit)  # fmt: skip
    if base.n_ships == 2:  # the pair's shortcuts (the same Scenario)
        if 0 in lines:
            changes["towline"] = dataclasses.replace(base.towline, **lines[0])
        if 0 in ships:
            changes["leading"] = base.leading.replace(**ships[0])
        if 1 in ships:
            changes["trailing"] = base.trailing.replace(**ships[1])
    else:
        if lines:
            changes["towlines"] = tuple(
                dataclasses.replace(t, **lines[j]) if j in lines else t for j, t in enumerate(base.towlines)
            )
        if ships:
            changes["ships"] = tuple(s.replace(**ships[k]) if k in ships else s for k, s in enumerate(base.ships))
    return base.with_changes(**changes) if changes else base


# --------------------------------------------------------------------------- models


class AnalyticModel:
    """The closed form batched: ``degree(values)`` for any broadcast batch. A pair's 8x8
    (Appendix H), a chain's 4N x 4N (:func:`towfmu.linear.chain.chain_matrix`)."""

    method = "analytic"
    batched = True

    def __init__(self, base: Scenario) -> None:
        self.base = base

    def matrices(self, values: Mapping[str, ArrayLike]) -> NDArray[np.float64]:
        """The matrices (..., 8, 8) in the thesis' state order at the batch of points (a chain's
        (..., 4N, 4N) in the chain's order)."""
        return closed_form_matrices(closed_form_inputs(self.base, values))

    def degree(self, values: Mapping[str, ArrayLike]) -> NDArray[np.float64]:
        """The degree of stability (...) [per L/U] at the batch of points."""
        return np.linalg.eigvals(self.matrices(values)).real.max(axis=-1)

    def spectrum(self, values: Mapping[str, ArrayLike]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(degree, critical frequency) at the batch of points; see :func:`critical_eigenvalue`."""
        return critical_eigenvalue(self.matrices(values))


#: The extractor's constructions (:mod:`towfmu.extract`): the FMUs' derivative outputs after the
#: master's exchange (default for studies: no coupling error, ~10 ms a point) or the co-simulation's
#: Richardson-extrapolated step map (as ``towfmu.run --linearize cosim``; ~5x slower).
EXTRACTIONS = ("derivatives", "step-map")


def _default_linearizer(base: Scenario, fmu_dir: Optional[str],
                        extraction: str = "derivatives") -> Callable[[Scenario], NDArray[np.float64]]:  # fmt: skip
    """scenario -> its (8, 8) Jacobian in the thesis' order, by the co-simulation extractor.

    One ``towfmu.extract.Linearizer`` of the base system (the FMUs loaded once, ~0.1-0.3 s) serves
    every point: a point's scenario becomes ``overrides``, the parameters of every instance of its
    ``towing_pair`` system (hull coefficients and attachment, towline length/xp/tension, controller
    gains and limit). Raises ImportError if :mod:`towfmu.extract` is missing.
    """
    from towfmu.linear.extract import Linearizer
    from towfmu.system import towing_chain, towing_pair

    system = towing_pair if base.n_ships == 2 else towing_chain
    worker = Linearizer(system(base), None if fmu_dir is None else Path(fmu_dir))

    def one(sc: Scenario) -> NDArray[np.float64]:
        overrides = {name: dict(c.parameters) for name, c in system(sc).components.items()}
        return np.asarray(worker.linearize(method=extraction, overrides=overrides).jacobian, dtype=float)

    one.close = worker.close  # type: ignore[attr-defined]
    return one


class CosimModel:
    """The co-simulation extractor at each point (not batched: ~10-50 ms a point).

    One instance per process (thread) holds the extractor's loaded FMUs; the points' scenarios
    are the base with the parameters changed (:func:`apply_to_scenario`).
    """

    method = "cosim"
    batched = False

    def __init__(self, base: Scenario, fmu_dir: Optional[str] = None, extraction: str = "derivatives",
                 linearizer: Optional[Callable[[Scenario], NDArray[np.float64]]] = None) -> None:  # fmt: skip
        self.base = base
        self.fmu_dir = fmu_dir
        self.extraction = extraction
        self._linearize = linearizer if linearizer is not None else _default_linearizer(base, fmu_dir, extraction)

    def _points(self, values: Mapping[str, ArrayLike]) -> tuple[tuple[int, ...], list[dict[str, float]]]:
        names = list(values)
        arrays = np.broadcast_arrays(*(np.asarray(values[n], dtype=float) for n in names)) if names else []
        shape = arrays[0].shape if names else ()
        flat = [a.ravel() for a in arrays]
        n = int(np.prod(shape)) if names else 1
        return shape, [{name: float(flat[j][i]) for j, name in enumerate(names)} for i in range(n)]

    def matrices(self, values: Mapping[str, ArrayLike]) -> NDArray[np.float64]:
        """The extractor's Jacobians (..., 8, 8), one linearisation per point."""
        shape, points = self._points(values)
        n = 4 * self.base.n_ships
        out = np.empty((len(points), n, n))
        for i, point in enumerate(points):
            out[i] = self._linearize(apply_to_scenario(self.base, point))
        return out.reshape(shape + (n, n))

    def degree(self, values: Mapping[str, ArrayLike]) -> NDArray[np.float64]:
        """The degree of stability (...) of the extractor's Jacobians [per L/U]."""
        return np.linalg.eigvals(self.matrices(values)).real.max(axis=-1)

    def spectrum(self, values: Mapping[str, ArrayLike]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(degree, critical frequency) of the extractor's Jacobians [per L/U]."""
        return critical_eigenvalue(self.matrices(values))


Model = Union[AnalyticModel, CosimModel]


@dataclass(frozen=True)
class ModelSpec:
    """What a worker needs to rebuild a model: the method, the base scenario (normalised JSON
    string of ``Scenario.source``), the FMU directory and the extraction (cosim). Picklable, hashable."""

    method: str
    base_json: str
    fmu_dir: Optional[str] = None
    extraction: str = "derivatives"

    @classmethod
    def of(
        cls, method: str, base: Scenario, fmu_dir: Optional[str] = None, extraction: str = "derivatives"
    ) -> ModelSpec:
        """The spec of ``method`` on ``base``."""
        if method not in METHODS:
            raise ScenarioError("method", f"unknown method {method!r}; known: {', '.join(METHODS)}")
        if extraction not in EXTRACTIONS:
            raise ScenarioError("extraction", f"unknown extraction {extraction!r}; known: {', '.join(EXTRACTIONS)}")
        fmu = None if fmu_dir is None else str(fmu_dir)
        return cls(method, json.dumps(base.source, sort_keys=True), fmu, extraction)

    def base(self) -> Scenario:
        """The base scenario."""
        return parse_scenario(json.loads(self.base_json), origin="<study base>")


_MODELS: dict[ModelSpec, AnalyticModel] = {}
_LOCAL = threading.local()
_LOCK = threading.Lock()


def get_model(spec: ModelSpec) -> Model:
    """The model of ``spec``, created once per process (analytic) or per thread (cosim: the
    extractor's FMU instances are not shared between threads) and reused by every later task."""
    if spec.method == "analytic":
        with _LOCK:
            model = _MODELS.get(spec)
            if model is None:
                model = _MODELS[spec] = AnalyticModel(spec.base())
        return model
    cache: dict[ModelSpec, CosimModel] = getattr(_LOCAL, "models", None) or {}
    _LOCAL.models = cache
    if spec not in cache:
        cache[spec] = CosimModel(spec.base(), spec.fmu_dir, spec.extraction)
    return cache[spec]

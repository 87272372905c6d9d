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
from towfmu.linear.closed_form import coupled_matrix
from towfmu.physics.ships import HULL_COEFFICIENT_NAMES, RUDDER_COEFFICIENT_NAMES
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
    "critical_eigenvalue",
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


@dataclass(frozen=True)
class Parameter:
    """A study parameter.

    name: canonical name (``tension``, ``length``, ``tc``, ``xp1``, ``xp2``, ``leading.Yv``, ...);
    symbol: a matplotlib mathtext symbol; description; unit; ship and coefficient: the role
    (``"leading"``/``"trailing"``) and coefficient name for a ship coefficient, else None;
    lower/upper: the admissible range (``lower_open``: lower bound excluded).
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
    "tension": Parameter("tension", "$T$", "towline tension", "nondimensional", lower=0.0, lower_open=True),
    "length": Parameter("length", "$l$", "towline length", "ship lengths", lower=0.0, lower_open=True),
    "tc": Parameter("tc", "$T_C$", "control time constant", "nondimensional time", lower=0.0, lower_open=True),
    "xp1": Parameter("xp1", "$x_{p1}$", "leading-ship attachment aft of amidships", "ship lengths", lower=_LO,
                     upper=_HI),
    "xp2": Parameter("xp2", "$x_{p2}$", "trailing-ship attachment forward of amidships", "ship lengths",
                     lower=_LO, upper=_HI),
}  # fmt: skip


def known_parameters_text() -> str:
    """One line naming the known parameters (for error messages)."""
    return "known: tension (T), length (l), tc (TC), xp1, xp2, leading.<coefficient>, trailing.<coefficient>"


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
    if "." in key:
        role, coef = key.split(".", 1)
        if role not in ("leading", "trailing"):
            raise ScenarioError(field, f"unknown ship {role!r} in {name!r}: use leading.<coefficient> or "
                                f"trailing.<coefficient>")  # fmt: skip
        coef = _COEFFICIENT_ALIASES.get(coef, coef)
        allowed = list(HULL_COEFFICIENT_NAMES) + (list(RUDDER_COEFFICIENT_NAMES) if role == "leading" else [])
        if coef not in allowed:
            if role == "trailing" and coef in RUDDER_COEFFICIENT_NAMES:
                raise ScenarioError(field, f"{name!r}: the trailing ship has no rudder in the model")
            close = _suggest(coef, allowed)
            hint = f"did you mean '{role}.{close}'? " if close else ""
            raise ScenarioError(field, f"unknown coefficient {coef!r} of the {role} ship; {hint}known: "
                                f"{', '.join(allowed)}")  # fmt: skip
        lower = 0.0 if coef in _POSITIVE_COEFFICIENTS else None
        return Parameter(
            name=f"{role}.{coef}", symbol=f"${coef}$ ({role})", description=f"{role}-ship coefficient",
            unit="nondimensional", ship=role, coefficient=coef, lower=lower, lower_open=lower is not None,
        )  # fmt: skip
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
    """The largest attachment ``xp1``/``xp2`` [L]: the ship's own length (1 for the thesis' form)."""
    return base.user_units.own_length("leading" if name == "xp1" else "trailing")


def base_value(scenario: Scenario, name: str) -> Optional[float]:
    """The value of a canonical parameter in a scenario (None for ``tc`` with fixed gains) [model units]."""
    p = parameter(name)
    if p.ship is not None:
        ship = scenario.leading if p.ship == "leading" else scenario.trailing
        value = getattr(ship, p.coefficient or "")
        return None if value is None else float(value)
    if name == "tension":
        return scenario.towline.tension
    if name == "length":
        return scenario.towline.length
    if name == "xp1":
        return scenario.towline.attachment_leading
    if name == "xp2":
        return scenario.towline.attachment_trailing
    return scenario.controller.time_constant


def closed_form_inputs(base: Scenario, values: Mapping[str, ArrayLike]) -> dict[str, Any]:
    """The inputs of :func:`towfmu.linear.closed_form.coupled_matrix` for a batch of points.

    base: the base scenario; values: canonical name -> array (broadcasting), overriding the base.
    Returns a dict with ``leading``, ``trailing`` (mappings coefficient -> array), ``tension``,
    ``length``, ``xp1``, ``xp2`` and ``gains`` (..., 4) (pole placement on TC, or the base's fixed
    gains when neither the base nor ``values`` gives a TC).
    """
    lead: dict[str, Any] = dict(base.leading.coefficients(), name="leading")
    trail: dict[str, Any] = dict(base.trailing.coefficients(), name="trailing")
    geometry: dict[str, Any] = {
        "tension": base.towline.tension,
        "length": base.towline.length,
        "xp1": base.towline.attachment_leading,
        "xp2": base.towline.attachment_trailing,
        "tc": base.controller.time_constant,
    }
    for name, v in values.items():
        p = parameter(name)
        arr = np.asarray(v, dtype=float)
        if p.ship == "leading":
            lead[p.coefficient or ""] = arr
        elif p.ship == "trailing":
            trail[p.coefficient or ""] = arr
        else:
            geometry[p.name] = arr
    if geometry["tc"] is not None:
        gains = pole_placement_gains(lead, geometry["tc"])
    else:
        gains = np.asarray(base.controller.gains, dtype=float)
    return {
        "leading": lead,
        "trailing": trail,
        "tension": geometry["tension"],
        "length": geometry["length"],
        "xp1": geometry["xp1"],
        "xp2": geometry["xp2"],
        "gains": gains,
    }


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
    """A re-validated copy of ``base`` with some parameters (canonical name -> float) changed.

    ``tc`` sets a pole-placement controller (replacing fixed gains, keeping the rudder limit).
    Values in the model's units.
    """
    values = {k: float(v) for k, v in values.items()}
    towline: dict[str, float] = {}
    lead: dict[str, float] = {}
    trail: dict[str, float] = {}
    changes: dict[str, Any] = {}
    keys = {"tension": "tension", "length": "length", "xp1": "attachment_leading", "xp2": "attachment_trailing"}
    for name, v in values.items():
        p = parameter(name)
        x = float(v)
        if p.ship == "leading":
            lead[p.coefficient or ""] = x
        elif p.ship == "trailing":
            trail[p.coefficient or ""] = x
        elif p.name == "tc":
            changes["controller"] = Controller(time_constant=x, gains=None,
                                               rudder_limit=base.controller.rudder_limit)  # fmt: skip
        else:
            towline[keys[p.name]] = x
    if towline:
        changes["towline"] = dataclasses.replace(base.towline, **towline)
    if lead:
        changes["leading"] = base.leading.replace(**lead)
    if trail:
        changes["trailing"] = base.trailing.replace(**trail)
    return base.with_changes(**changes) if changes else base


# --------------------------------------------------------------------------- models


class AnalyticModel:
    """The closed-form 8x8 (Appendix H), batched: ``degree(values)`` for any broadcast batch."""

    method = "analytic"
    batched = True

    def __init__(self, base: Scenario) -> None:
        self.base = base

    def matrices(self, values: Mapping[str, ArrayLike]) -> NDArray[np.float64]:
        """The 8x8 matrices (..., 8, 8) in the thesis' state order at the batch of points."""
        return coupled_matrix(**closed_form_inputs(self.base, values))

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
    from towfmu.system import towing_pair

    worker = Linearizer(towing_pair(base), None if fmu_dir is None else Path(fmu_dir))

    def one(sc: Scenario) -> NDArray[np.float64]:
        overrides = {name: dict(c.parameters) for name, c in towing_pair(sc).components.items()}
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
        out = np.empty((len(points), 8, 8))
        for i, point in enumerate(points):
            out[i] = self._linearize(apply_to_scenario(self.base, point))
        return out.reshape(shape + (8, 8))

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

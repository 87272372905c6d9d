"""What an uncertainty study samples: the parameters, their relative spreads (or a relative
covariance), the distribution, the sample count, the seed and the autopilot's gains.

``towfmu uncertainty --spread 20%`` / ``--spec FILE`` (see docs/uncertainty.md); the study itself is
:mod:`towfmu.studies.uncertainty`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np
from numpy.typing import NDArray

from towfmu.errors import ScenarioError

__all__ = [
    "CLARKE_CAP",
    "DEFAULT_PARAMETERS",
    "DEFAULT_SPREAD",
    "DISTRIBUTIONS",
    "GAIN_MODES",
    "UncertaintySpec",
    "clarke_spread",
    "chain_parameters",
    "for_chain",
    "load_uncertainty_spec",
    "parse_spread",
]

#: The default relative spread (a documented default: 20 %, the middle of the 10-30 % that
#: estimated or measured derivatives carry). The Clarke regressions' own scatter (issue 11's
#: comparison with captive-model data) replaces it for estimated ships once it is available.
DEFAULT_SPREAD = 0.20
#: The default uncertain parameters: the hydrodynamic derivatives of both ships and the rudder's.
_HYDRO = ("Yv", "Yr", "Nv", "Nr", "Yvdot", "Yrdot", "Nvdot", "Nrdot")
DEFAULT_PARAMETERS = tuple(f"leading.{c}" for c in _HYDRO + ("Ydelta", "Ndelta")) + tuple(
    f"trailing.{c}" for c in _HYDRO
)
DISTRIBUTIONS = ("normal", "uniform")


def chain_parameters(n_ships: int) -> tuple[str, ...]:
    """The default uncertain parameters of a chain of N ships: every ship's hydrodynamic
    derivatives and ship 0's rudder, by the chain's indexed names (``ships[k].Nv``)."""
    return tuple(f"ships[0].{c}" for c in _HYDRO + ("Ydelta", "Ndelta")) + tuple(
        f"ships[{k}].{c}" for k in range(1, n_ships) for c in _HYDRO
    )


def for_chain(spec: UncertaintySpec, n_ships: int) -> UncertaintySpec:
    """``spec`` for a chain of N ships: its default parameter list (the pair's) becomes every
    ship's (:func:`chain_parameters`), each towed ship taking the trailing ship's spread of that
    coefficient; a spec that names its parameters is kept. A pair's spec is returned unchanged."""
    if n_ships <= 2 or spec.parameters != DEFAULT_PARAMETERS or spec.covariance is not None:
        return spec
    spread = dict(zip(spec.parameters, spec.spreads, strict=True))
    names = chain_parameters(n_ships)

    def pair_name(name: str) -> str:
        k, coef = name[len("ships[") :].split("].", 1)
        return f"leading.{coef}" if k == "0" else f"trailing.{coef}"

    import dataclasses

    return dataclasses.replace(spec, parameters=names, spreads=tuple(spread[pair_name(n)] for n in names))


GAIN_MODES = ("retune", "nominal")

#: ``--spread clarke``: spreads larger than this are capped (a relative spread of 100 % or more flips
#: the coefficient's sign; Clarke's scatter of the small Yrdot, Nvdot exceeds it on one ship).
CLARKE_CAP = 0.5


def clarke_spread(name: str, field: str = "spread") -> float:
    """The relative spread of a coefficient from the Clarke regressions' scatter against published
    captive-model derivatives (issue 11: ``towfmu.physics.clarke.default_spread``, the rms relative
    difference), capped at :data:`CLARKE_CAP`; :data:`DEFAULT_SPREAD` where Clarke gives none (the
    rudder). ScenarioError(field) if this build has no Clarke table."""
    try:
        from towfmu.physics import clarke  # issue 11
    except ImportError:
        raise ScenarioError(field, "'clarke' needs the Clarke regressions' scatter table (towfmu.physics.clarke, "
                            "issue 11), which this build lacks; give a spread such as 20%") from None  # fmt: skip
    coef = name.split(".", 1)[-1]
    value = clarke.default_spread(coef, fallback=None)
    return DEFAULT_SPREAD if value is None else min(float(value), CLARKE_CAP)


def parse_spread(value: Any, field: str = "--spread") -> float:
    """``"20%"``, ``"0.2"`` or 0.2 -> 0.2 (a relative spread, >= 0); ScenarioError(field) otherwise."""
    text = str(value).strip()
    try:
        x = float(text[:-1]) / 100.0 if text.endswith("%") else float(text)
    except ValueError:
        raise ScenarioError(field, f"expected a relative spread such as 20% or 0.2, got {value!r}") from None
    if not math.isfinite(x) or x < 0.0:
        raise ScenarioError(field, f"the spread must be finite and >= 0, got {value!r}")
    if x >= 1.0:
        raise ScenarioError(field, f"a spread of {x:.0%} or more flips the coefficients' signs; give less than 100%")
    return x


@dataclass(frozen=True)
class UncertaintySpec:
    """What to sample: ``parameters`` (canonical names, :mod:`towfmu.studies.parameters`),
    ``spreads`` (relative, one per parameter), ``distribution`` in :data:`DISTRIBUTIONS`,
    ``covariance`` (relative, (d, d), normal only; overrides the spreads) or None, ``samples``,
    ``seed``, ``gains`` in :data:`GAIN_MODES`."""

    parameters: tuple[str, ...] = DEFAULT_PARAMETERS
    spreads: tuple[float, ...] = (DEFAULT_SPREAD,) * len(DEFAULT_PARAMETERS)
    distribution: str = "normal"
    covariance: Optional[tuple[tuple[float, ...], ...]] = None
    samples: int = 100_000
    seed: int = 20261215
    gains: str = "retune"

    def __post_init__(self) -> None:
        from towfmu.studies.parameters import parameter

        if len(self.parameters) == 0:
            raise ScenarioError("parameters", "no uncertain parameter")
        for i, n in enumerate(self.parameters):
            p = parameter(n, f"parameters[{i}]")
            if p.ship is None:
                raise ScenarioError(f"parameters[{i}]", f"{n!r} is not a ship coefficient")
        if len(set(self.parameters)) != len(self.parameters):
            raise ScenarioError("parameters", "a parameter is listed twice")
        if len(self.spreads) != len(self.parameters):
            raise ScenarioError("spread", "one spread per parameter")
        if self.distribution not in DISTRIBUTIONS:
            raise ScenarioError("distribution", f"unknown {self.distribution!r}; known: {', '.join(DISTRIBUTIONS)}")
        if self.gains not in GAIN_MODES:
            raise ScenarioError("gains", f"unknown {self.gains!r}; known: {', '.join(GAIN_MODES)}")
        if not (isinstance(self.samples, int) and self.samples >= 1):
            raise ScenarioError("samples", f"must be a whole number >= 1, got {self.samples!r}")
        if self.covariance is not None:
            if self.distribution != "normal":
                raise ScenarioError("covariance", "a covariance needs the normal distribution")
            self.cholesky()

    def cholesky(self) -> Optional[NDArray[np.float64]]:
        """The lower Cholesky factor of the relative covariance (None: independent spreads)."""
        if self.covariance is None:
            return None
        C = np.asarray(self.covariance, dtype=float)
        d = len(self.parameters)
        if C.shape != (d, d) or not np.all(np.isfinite(C)) or not np.allclose(C, C.T, rtol=0, atol=1e-15):
            raise ScenarioError("covariance.matrix", f"expected a symmetric finite {d}x{d} matrix")
        try:
            return np.linalg.cholesky(C)
        except np.linalg.LinAlgError:
            raise ScenarioError("covariance.matrix", "not positive definite") from None

    def standard_deviations(self) -> NDArray[np.float64]:
        """The relative standard deviation of each parameter's e."""
        if self.covariance is not None:
            return np.sqrt(np.diag(np.asarray(self.covariance, dtype=float)))
        s = np.asarray(self.spreads, dtype=float)
        return s if self.distribution == "normal" else s / math.sqrt(3.0)

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "parameters": list(self.parameters),
            "spreads": list(self.spreads),
            "spread_meaning": "relative standard deviation" if self.distribution == "normal" else "relative half-width",
            "distribution": self.distribution,
            "covariance": None if self.covariance is None else [list(r) for r in self.covariance],
            "samples": self.samples,
            "seed": self.seed,
            "gains": self.gains,
        }


def _as_int(v: Any, field: str) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or v != int(v):
        raise ScenarioError(field, f"expected a whole number, got {v!r}")
    return int(v)


def load_uncertainty_spec(source: Union[str, Path, Mapping], **overrides: Any) -> UncertaintySpec:
    """An :class:`UncertaintySpec` from a JSON file (or dict)::

        {"distribution": "normal", "spread": "20%",
         "parameters": {"trailing.Yv": "10%", "trailing.Nv": 0.3} | ["trailing.Yv", ...],
         "covariance": {"parameters": [...], "matrix": [[...]]},   (relative; normal only)
         "samples": 100000, "seed": 1, "gains": "retune"}

    ``spread`` is the default for parameters listed without one (and for the default list when
    ``parameters`` is absent); ``"clarke"`` (there or per parameter) takes each coefficient's
    spread from the Clarke regressions' scatter (:func:`clarke_spread`). ``overrides`` (samples,
    seed, distribution, gains, spread) win.
    """
    if isinstance(source, Mapping):
        data, origin = dict(source), "<spec>"
    else:
        origin = str(source)
        try:
            data = json.loads(Path(source).read_text(encoding="utf-8"))
        except OSError as exc:
            raise ScenarioError(origin, f"cannot read: {exc.strerror or exc}") from None
        except json.JSONDecodeError as exc:
            raise ScenarioError(origin, f"not valid JSON: {exc.msg} (line {exc.lineno})") from None
    if not isinstance(data, dict):
        raise ScenarioError(origin, "expected a JSON object")
    known = {"distribution", "spread", "parameters", "covariance", "samples", "seed", "gains", "description"}
    for k in data:
        if k not in known:
            raise ScenarioError(k, f"unknown field; known: {', '.join(sorted(known))}")
    for k, v in overrides.items():
        if v is not None:
            data[k] = v
    from towfmu.studies.parameters import parameter

    use_clarke = str(data.get("spread", "")).strip().lower() == "clarke"
    default = DEFAULT_SPREAD if use_clarke else parse_spread(data.get("spread", DEFAULT_SPREAD), "spread")

    def fallback(name: str) -> float:
        return clarke_spread(name) if use_clarke else default

    raw = data.get("parameters", list(DEFAULT_PARAMETERS))
    if isinstance(raw, Mapping):
        names = [parameter(k, f"parameters.{k}").name for k in raw]
        spreads = [clarke_spread(n, f"parameters.{k}") if str(v).strip().lower() == "clarke"
                   else parse_spread(v, f"parameters.{k}")
                   for n, (k, v) in zip(names, raw.items(), strict=True)]  # fmt: skip
    elif isinstance(raw, list):
        names = [parameter(k, f"parameters[{i}]").name for i, k in enumerate(raw)]
        spreads = [fallback(n) for n in names]
    else:
        raise ScenarioError("parameters", "expected an object name -> spread or a list of names")
    cov = None
    if data.get("covariance") is not None:
        c = data["covariance"]
        if not isinstance(c, Mapping) or "matrix" not in c:
            raise ScenarioError("covariance", 'expected {"parameters": [...], "matrix": [[...]]}')
        cnames = [parameter(k, f"covariance.parameters[{i}]").name for i, k in enumerate(c.get("parameters", names))]
        if sorted(cnames) != sorted(names):
            names = cnames
            spreads = [fallback(n) for n in names]
        try:
            M = np.asarray(c["matrix"], dtype=float)
        except (TypeError, ValueError):
            raise ScenarioError("covariance.matrix", "not a matrix of numbers") from None
        order = [cnames.index(n) for n in names]
        if M.shape != (len(cnames), len(cnames)):
            raise ScenarioError("covariance.matrix", f"expected {len(cnames)}x{len(cnames)}, got {M.shape}")
        M = M[np.ix_(order, order)]
        cov = tuple(tuple(float(x) for x in row) for row in M)
    return UncertaintySpec(
        parameters=tuple(names),
        spreads=tuple(spreads),
        distribution=str(data.get("distribution", "normal")),
        covariance=cov,
        samples=_as_int(data.get("samples", 100_000), "samples"),
        seed=_as_int(data.get("seed", 20261215), "seed"),
        gains=str(data.get("gains", "retune")),
    )

"""Trust in a verdict that rests on Clarke estimates: the probability of instability under Clarke's
own scatter.

When a ship of an SI scenario is given by its particulars, its hydrodynamic derivatives are the
Clarke, Gedling and Hine (1983) regressions (:mod:`towfmu.physics.clarke`), whose estimates differ
from published captive-model derivatives by :data:`towfmu.physics.clarke.CLARKE_SCATTER`. Each
such derivative is sampled as p = p0 (1 + e), e ~ N(0, s^2) with s the coefficient's rms relative
difference capped at 50 % (:func:`towfmu.studies.uncertainty_spec.clarke_spread`, the spreads of
``towfmu uncertainty --spread clarke``); m and Iz (from the displacement and the radius of
gyration) and a rudder given as derivatives or by a turning test are kept. Every sample's degree of
stability comes from the batched closed-form 8x8 with the autopilot placed on the sample's own
coefficients (:class:`towfmu.studies.uncertainty.SampleModel`); a sample that cannot be evaluated
(:data:`towfmu.studies.uncertainty.FAILURE_REASONS`) is counted and left out.

Numbers only; the sentence is written by the presentation (:mod:`towfmu.report.trust`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from towfmu.physics.clarke import DERIVATIVES
from towfmu.scenario import Scenario
from towfmu.studies.sample_stats import wilson_interval
from towfmu.studies.uncertainty import SampleModel, draw_samples, failure_counts
from towfmu.studies.uncertainty_spec import UncertaintySpec, clarke_spread

__all__ = ["CLARKE_SAMPLES", "CLARKE_SEED", "ClarkeProbability", "clarke_probability", "clarke_ships"]

#: Samples and seed of the probability (10,000: a 95 % interval of +-1 % at most).
CLARKE_SAMPLES = 10_000
CLARKE_SEED = 20261218


@dataclass(frozen=True)
class ClarkeProbability:
    """P(D > 0) under Clarke's scatter: ``unstable`` of ``valid`` samples (``samples`` drawn,
    ``failures`` {reason: count} left out), its 95 % Wilson interval, the ``seed``, the ships from
    Clarke (roles), the relative standard deviation used per sampled parameter (``scatter``), the
    nominal verdict (``nominal_unstable``) and the time taken [s]."""

    probability: float
    unstable: int
    valid: int
    samples: int
    failures: dict[str, int]
    wilson: tuple[float, float]
    seed: int
    ships: tuple[str, ...]
    scatter: dict[str, float]
    nominal_unstable: bool
    elapsed_s: float

    def to_json_dict(self) -> dict[str, Any]:
        """JSON-ready (linear.json's ``clarke_scatter``)."""
        return {
            "probability_of_instability": self.probability,
            "unstable": self.unstable,
            "valid_samples": self.valid,
            "samples": self.samples,
            "failed_samples": dict(self.failures),
            "wilson_95": list(self.wilson),
            "seed": self.seed,
            "ships_from_clarke": list(self.ships),
            "relative_standard_deviation": dict(self.scatter),
            "nominal_unstable": self.nominal_unstable,
            "method": "closed form (a pair's 8x8, a chain's 4N x 4N), autopilot placed on each sample, normal "
            "relative errors",
            "elapsed_s": self.elapsed_s,
        }


def clarke_ships(scenario: Scenario) -> tuple[str, ...]:
    """The roles ("leading", "trailing"; a chain's "ships[k]") of the ships whose derivatives come
    from Clarke (an SI scenario's ships given by ``particulars``); () for none."""
    if not scenario.is_si:
        return ()
    ships = (scenario.source or {}).get("ships", {})
    if isinstance(ships, list):  # a chain: its ships by index, "ships[k]"
        return tuple(f"ships[{k}]" for k, e in enumerate(ships) if isinstance(e, dict) and "particulars" in e)
    return tuple(r for r in ("leading", "trailing") if isinstance(ships.get(r), dict) and "particulars" in ships[r])


def clarke_spec(
    scenario: Scenario, samples: int = CLARKE_SAMPLES, seed: int = CLARKE_SEED
) -> Optional[UncertaintySpec]:
    """The sampling of :func:`clarke_probability` as an uncertainty spec (None: no Clarke ship)."""
    roles = clarke_ships(scenario)
    if not roles:
        return None
    names = tuple(f"{r}.{c}" for r in roles for c in DERIVATIVES)
    return UncertaintySpec(parameters=names, spreads=tuple(clarke_spread(n) for n in names), samples=samples,
                           seed=seed, gains="retune")  # fmt: skip


def clarke_probability(scenario: Scenario, samples: int = CLARKE_SAMPLES,
                       seed: int = CLARKE_SEED) -> Optional[ClarkeProbability]:  # fmt: skip
    """P(D > 0) under Clarke's scatter for a scenario with a ship from Clarke (see the module docstring).

    Parameters
    ----------
    scenario : Scenario
        A scenario one of whose ships' coefficients come from Clarke's regressions.
    samples : int
        Monte Carlo samples.
    seed : int
        The random seed.

    Returns
    -------
    ClarkeProbability or None
        The probability, its Wilson interval and the samples' record; None for a scenario with no
        ship from Clarke.

    Raises
    ------
    ScenarioError, ParameterError
        When the scenario itself does not evaluate (its own errors propagate).

    Examples
    --------
    >>> towfmu.clarke_probability(towfmu.load_scenario("unstable")) is None  # the thesis' ships
    True
    """
    spec = clarke_spec(scenario, samples, seed)
    if spec is None:
        return None
    t0 = time.perf_counter()
    model = SampleModel(scenario, "retune")
    nominal = float(model.degree({}))
    X = draw_samples(scenario, spec)
    D, codes = model.checked_degree({n: X[:, j] for j, n in enumerate(spec.parameters)})
    ok = codes == 0
    valid = int(np.sum(ok))
    k = int(np.sum(D[ok] > 0.0))
    return ClarkeProbability(
        probability=k / valid if valid else float("nan"),
        unstable=k,
        valid=valid,
        samples=samples,
        failures=failure_counts(codes),
        wilson=wilson_interval(k, valid),
        seed=seed,
        ships=clarke_ships(scenario),
        scatter=dict(zip(spec.parameters, spec.spreads, strict=True)),
        nominal_unstable=nominal > 0.0,
        elapsed_s=time.perf_counter() - t0,
    )

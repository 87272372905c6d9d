"""The sentence beside a verdict that rests on Clarke estimates (terminal and report).

One small function, kept apart so that it can move into the presentation layer as it is; the numbers
are :class:`towfmu.studies.clarke_trust.ClarkeProbability`.
"""

from __future__ import annotations

from typing import Any

__all__ = ["clarke_sentence"]


def clarke_sentence(cp: Any) -> str:
    """One paragraph: P(unstable) under Clarke's scatter, what it says about the verdict."""
    if cp.ships and cp.ships[0].startswith("ships["):  # a chain's
        ships = "every ship's" if len(cp.ships) > 2 else f"{' and '.join(cp.ships)}'"
    else:
        ships = "both ships'" if len(cp.ships) == 2 else f"the {cp.ships[0]} ship's"
    lo, hi = cp.wilson
    verdict, other = ("unstable", "stable") if cp.nominal_unstable else ("stable", "unstable")
    agree = cp.probability if cp.nominal_unstable else 1.0 - cp.probability
    text = (f"Clarke's scatter: {ships} derivatives are Clarke estimates; sampled with their rms error "
            f"against published captive-model derivatives ({cp.valid} samples, seed {cp.seed}), "
            f"P(unstable) = {cp.probability:.3g} (95 % interval [{lo:.3g}, {hi:.3g}]). ")  # fmt: skip
    if agree >= 0.95:
        text += f"The verdict ({verdict}) holds in {agree:.1%} of the samples."
    else:
        text += (f"The verdict ({verdict}) lies inside Clarke's error: {1.0 - agree:.0%} of the samples are "
                 f"{other}; measured derivatives (captive-model tests, CFD) would settle it.")  # fmt: skip
    if cp.failures:
        why = "; ".join(f"{n} {r}" for r, n in cp.failures.items())
        text += f" Left out: {cp.samples - cp.valid} of {cp.samples} samples ({why})."
    return text

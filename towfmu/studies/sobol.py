"""Sobol first- and total-order indices with SALib (``pip install towfmu[uncertainty]``)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Optional

import numpy as np
from numpy.typing import NDArray

__all__ = ["sobol_indices"]

#: Evaluations per task when an executor evaluates the Sobol sample.
CHUNK = 25_000


def sobol_indices(problem: Mapping[str, Any], evaluate: Any, n: int, seed: int, executor: Any = None,
                  outputs: Optional[Mapping[str, Any]] = None) -> dict[str, Any]:  # fmt: skip
    """First- and total-order Sobol indices with SALib (Saltelli's scheme on a scrambled Sobol'
    sequence, Jansen/Saltelli estimators, bootstrap 95 % intervals).

    problem: SALib's dict (num_vars, names, bounds, dists); evaluate: X (m, d) -> Y (m,) (called
    in chunks through ``executor.map`` if given, as ``evaluate(X_chunk)``); n: the base sample
    count (a power of 2; n (d + 2) evaluations). Returns {"names", "S1", "S1_conf", "ST",
    "ST_conf", "n", "evaluations", "blocks_dropped"}; with ``outputs`` (name -> function of Y), one
    such dict per output, from the same evaluations.

    A failed evaluation is NaN in Y. Saltelli's estimators pair each base point's rows A, AB_1, ...,
    AB_d, B (one block of d + 2 evaluations), so a block with a NaN is dropped whole and the indices
    are estimated from the remaining blocks (an unbiased estimate over the valid part of the input
    space); ``blocks_dropped`` counts them (``n`` stays the base count asked for).
    """
    from SALib.analyze import sobol as sobol_analyze
    from SALib.sample import sobol as sobol_sample

    X = sobol_sample.sample(dict(problem), n, calc_second_order=False, scramble=True, seed=seed)
    if executor is None:
        Y = np.asarray(evaluate(X), dtype=float)
    else:
        parts = executor.map(
            evaluate,
            [(X[s:e],) for s, e in ((s, min(len(X), s + CHUNK)) for s in range(0, len(X), CHUNK))],
            desc="sobol",
        )
        Y = np.concatenate(parts)
    blocks = np.asarray(Y, dtype=float).reshape(-1, int(problem["num_vars"]) + 2)
    keep = np.all(np.isfinite(blocks), axis=1)
    dropped = int(np.sum(~keep))
    if not np.any(keep):
        raise ValueError("every Saltelli block of the Sobol sample has a failed evaluation")
    Y = blocks[keep].ravel()

    def analyse(y: NDArray) -> dict[str, Any]:
        Si = sobol_analyze.analyze(dict(problem), np.asarray(y, dtype=float), calc_second_order=False, seed=seed)
        return {
            "names": list(problem["names"]),
            "S1": [float(v) for v in Si["S1"]],
            "S1_conf": [float(v) for v in Si["S1_conf"]],
            "ST": [float(v) for v in Si["ST"]],
            "ST_conf": [float(v) for v in Si["ST_conf"]],
            "n": int(n),
            "evaluations": int(len(X)),
            "blocks_dropped": dropped,
        }

    if outputs is None:
        return analyse(Y)
    return {name: analyse(fn(Y)) for name, fn in outputs.items()}

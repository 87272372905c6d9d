"""Parametric studies of the linear towing model: sweeps, stability regions, classical criteria.

- :mod:`.spec`        the study spec format (JSON) and its validation, the shared command-line bits
- :mod:`.parameters`  named parameters (l, T, TC, xp1, xp2, ship coefficients) -> the linear model;
                      the analytic (closed form, batched) and cosim (FMU extractor) evaluators
- :mod:`.executors`   inline, local process pool (default) or dask.distributed; identical results
- :mod:`.sweep`       the degree of stability against one parameter (``python -m towfmu.sweep``)
- :mod:`.region`      critical values, e.g. TC against l (Figure 14) (``python -m towfmu.region``)
- :mod:`.plots`       the PNGs

:func:`classical_vs_coupled` compares the classical criteria (trailing ship alone) with the coupled
8x8 for one scenario.
"""

from __future__ import annotations

from typing import Any

__all__ = ["classical_vs_coupled"]


def classical_vs_coupled(scenario: Any, tc_range: tuple[float, float, float] = (0.1, 2.0, 0.01),
                         e1: str = "thesis") -> dict[str, Any]:  # fmt: skip
    """The classical criteria against the coupled 8x8 for one scenario; see
    :func:`towfmu.studies.region.classical_vs_coupled` (imported lazily: this package stays light)."""
    from towfmu.studies.region import classical_vs_coupled as impl

    return impl(scenario, tc_range=tc_range, e1=e1)

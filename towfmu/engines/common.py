"""The same system in independent FMI engines: libcosim (libcosimpy) and ecos (ecospy): the registry.

Both engines load the SSP package that :mod:`towfmu.ssp` writes and step it with
a fixed-step Jacobi algorithm (every FMU steps with the inputs it was given
after the previous step; values travel one step late). The adapters return a
:class:`towfmu.master.SimulationResult`, the same shape as towfmu's master
(``time`` and ``signals`` y1..gamma), so :func:`max_differences` compares any two.

What each engine really does (measured on the towing pair, see tests/test_engines.py;
:func:`alignment` gives the sample offsets for :func:`max_differences`):

- libcosim applies the SSP parameter set before fmi2EnterInitializationMode,
  propagates the initial outputs through the connections, records its first
  sample after that initialisation (t = 0), then one per step, at exact times
  (integer nanoseconds). It steps like towfmu's ``Jacobi(initial_propagation=True)``,
  sample for sample. The only difference: libcosim passes each FMU the step size
  t_(k+1) - t_k of its floating-point time points (0.03 - 0.02 = 0.009999999999999998),
  so the hulls integrate some steps with h one ulp short: differences of 1e-17 at
  t = 20, growing with the unstable motion.
- ecos applies the SSP parameter set *inside* initialisation mode (after
  fmi2EnterInitializationMode; FMI 2.0 allows that). towfmu's hull outputs follow
  their start parameters until initialisation ends, so ecos' initial propagation
  carries the scenario's initial state and it steps like
  ``Jacobi(initial_propagation=True)``: its hull states equal towfmu's at the same
  t_k, bit for bit. (With FMUs that fix their outputs on entering initialisation
  mode ecos would propagate their built-in start values instead; ``alignment``
  probes the FMUs and handles that case too.) ecos re-reads every FMU's outputs
  after setting its inputs, so its towline angle and rudder at t_k are computed
  from the hulls at t_k, where towfmu's Jacobi (and libcosim) record those
  computed from the hulls at t_(k-1): the same values one sample apart. Its times
  are t_(k+1) = t_k + h in floating point (3e-13 off at t = 20).
- ``Jacobi(initial_propagation=False)`` (the first step with every input, the
  feedthrough FMUs' too, at its start value) is neither: with the hulls starting
  at rest its hull states lag libcosim's by two steps.
"""

from __future__ import annotations

from pathlib import Path
from typing import Dict, Optional

from towfmu.engines import ecos, libcosim
from towfmu.engines.support import (  # noqa: F401 - re-exported: the adapters' shared helpers
    EngineUnavailable,
    load_system,
    make_result,
    max_differences,
    recorded_variables,
    steps_of,
)
from towfmu.master import Jacobi, SimulationResult
from towfmu.master.algorithms import Algorithm
from towfmu.system import SystemDescription

__all__ = [
    "ENGINES",
    "alignment",
    "EngineUnavailable",
    "engine_unavailable_reason",
    "max_differences",
    "reference_algorithm",
    "run_engine",
]

#: The engines and the modules their Python packages are imported as.
ENGINES: Dict[str, str] = {"libcosim": "libcosimpy", "ecos": "ecospy"}


def engine_unavailable_reason(name: str) -> Optional[str]:
    """None if the engine can be used here, else why not (for a test's skip message)."""
    if name not in ENGINES:
        return f"unknown engine {name!r}; known: {', '.join(ENGINES)}"
    try:
        (libcosim if name == "libcosim" else ecos).load()
    except EngineUnavailable as exc:
        return str(exc)
    return None


def reference_algorithm(name: str) -> Algorithm:
    """towfmu's master mode that steps like the engine (align the samples with :func:`alignment`)."""
    if name not in ENGINES:
        raise ValueError(f"unknown engine {name!r}; known: {', '.join(ENGINES)}")
    return Jacobi(initial_propagation=True)


def alignment(name: str, ssp_path: Path) -> Dict[str, int]:
    """Per signal, the lag L such that the engine's sample k + L corresponds to sample k of
    towfmu's :func:`reference_algorithm` run (both recorded every step); see the module notes."""
    if name == "libcosim":
        return {}
    if name == "ecos":
        from towfmu.ssp import read_ssp

        system, fmu_dir = read_ssp(ssp_path)
        return ecos.ecos_alignment(system, fmu_dir)
    raise ValueError(f"unknown engine {name!r}; known: {', '.join(ENGINES)}")


def run_engine(
    name: str,
    ssp_path: Path,
    stop_time: float,
    step_size: float,
    output_every: int = 1,
    system: Optional[SystemDescription] = None,
) -> SimulationResult:
    """Run an .ssp from t = 0 to stop_time [L/U] with a fixed step [L/U] in engine `name`;
    record the system's signals (read from the .ssp's towfmu annotation unless `system`
    is given) at t = 0 and every output_every steps. Guards are checked on the recorded
    samples afterwards (the engines do not stop on them): the result is truncated at the
    first violation and says so, like towfmu's master."""
    if name not in ("libcosim", "ecos"):
        raise ValueError(f"unknown engine {name!r}; known: {', '.join(ENGINES)}")
    from towfmu.archives import check_archive

    check_archive(ssp_path, nested=True)  # the engine unpacks it itself: the limits first
    run = libcosim.run_libcosim if name == "libcosim" else ecos.run_ecos
    return run(ssp_path, stop_time, step_size, output_every, system)

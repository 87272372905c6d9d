"""The same system in independent FMI engines: libcosim (libcosimpy) and ecos (ecospy).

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

import math
from pathlib import Path
from typing import Dict, Mapping, Optional, Sequence, Tuple

import numpy as np

from towfmu.errors import TowfmuError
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


class EngineUnavailable(TowfmuError):
    """The engine's Python package (or a library it needs) cannot be loaded."""


def engine_unavailable_reason(name: str) -> Optional[str]:
    """None if the engine can be used here, else why not (for a test's skip message)."""
    if name not in ENGINES:
        return f"unknown engine {name!r}; known: {', '.join(ENGINES)}"
    try:
        if name == "libcosim":
            from towfmu.engines import libcosim  # noqa: F401

            libcosim.load()
        else:
            from towfmu.engines import ecos  # noqa: F401

            ecos.load()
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
        from towfmu.engines.ecos import ecos_alignment
        from towfmu.ssp import read_ssp

        system, fmu_dir = read_ssp(ssp_path)
        return ecos_alignment(system, fmu_dir)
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
    if name == "libcosim":
        from towfmu.engines.libcosim import run_libcosim as run
    else:
        from towfmu.engines.ecos import run_ecos as run
    return run(ssp_path, stop_time, step_size, output_every, system)


# -- shared by the adapters ---------------------------------------------------------------------------
def steps_of(stop_time: float, step_size: float) -> int:
    """The number of macro steps from 0 to stop_time; raises if it is not whole."""
    n = int(round(stop_time / step_size))
    if n < 1 or not math.isclose(n * step_size, stop_time, rel_tol=1e-9, abs_tol=1e-12):
        raise ValueError(f"stop time {stop_time} is not a positive whole number of steps {step_size}")
    return n


def recorded_variables(system: SystemDescription) -> Tuple[Tuple[str, str], ...]:
    """Every (instance, variable) a run records: the signals, then the guards' variables."""
    out = []
    for iv in list(system.signals.values()) + [(g.instance, g.variable) for g in system.guards]:
        if iv not in out:
            out.append(iv)
    return tuple(out)


def make_result(
    engine: str,
    system: SystemDescription,
    times: np.ndarray,
    values: Mapping[Tuple[str, str], np.ndarray],
    step_size: float,
    n_steps: int,
    wall_time: float,
    extras: Optional[Dict[str, object]] = None,
    failure: Optional[str] = None,
) -> SimulationResult:
    """A SimulationResult from recorded samples, truncated at the first guard violation."""
    end = len(times)
    completed, message = failure is None, failure or "completed"
    for i in range(len(times)):
        hit = next((g for g in system.guards if not abs(values[(g.instance, g.variable)][i]) < g.limit), None)
        if hit is not None:
            end, completed, message = i + 1, False, f"{hit.message} at t = {times[i]:.6g}"
            break
    signals = {sig: np.asarray(values[iv][:end], dtype=float) for sig, iv in system.signals.items()}
    t = np.asarray(times[:end], dtype=float)
    return SimulationResult(
        time=t,
        signals=signals,
        completed=completed,
        message=message,
        stop_time_reached=float(t[-1]) if len(t) else 0.0,
        wall_time=wall_time,
        algorithm=engine,
        step_size=step_size,
        n_steps=n_steps,
        extras=dict(extras or {}),
    )


def load_system(ssp_path: Path, system: Optional[SystemDescription]) -> SystemDescription:
    if system is not None:
        return system
    from towfmu.ssp import read_ssp

    return read_ssp(ssp_path)[0]


# -- comparison -------------------------------------------------------------------------------------
def max_differences(
    reference: SimulationResult,
    other: SimulationResult,
    lags: Optional[Mapping[str, int]] = None,
    signals: Optional[Sequence[str]] = None,
    time_tolerance: float = 1e-9,
) -> Dict[str, float]:
    """max |other[k + lag] - reference[k]| per signal over the samples both have.

    lags (per signal, default 0; may be negative) says which sample of `other`
    corresponds to sample k of `reference` (see :func:`alignment`). The two must
    share their output times (within time_tolerance [L/U]); raises ValueError otherwise."""
    lags = lags or {}
    n = min(len(reference.time), len(other.time))
    if n == 0:
        raise ValueError("nothing to compare: a result has no samples")
    dt = float(np.max(np.abs(reference.time[:n] - other.time[:n])))
    if dt > time_tolerance:
        raise ValueError(f"the output times differ by up to {dt:.3g} (tolerance {time_tolerance:g})")
    out = {}
    for name in signals or reference.signals:
        lag = int(lags.get(name, 0))
        a = reference.signals[name][max(0, -lag) :]
        b = other.signals[name][max(0, lag) :]
        m = min(len(a), len(b))
        if m <= 0:
            raise ValueError(f"{name}: no overlap with lag {lag}")
        out[name] = float(np.max(np.abs(b[:m] - a[:m])))
    return out

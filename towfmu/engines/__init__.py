"""The same system in independent FMI engines: libcosim (libcosimpy) and ecos (ecospy).

Both engines load the SSP package that :mod:`towfmu.ssp` writes and step it with
a fixed-step Jacobi algorithm (every FMU steps with the inputs it was given
after the previous step; values travel one step late). The adapters return a
:class:`towfmu.master.SimulationResult`, the same shape as towfmu's master
(``time`` and ``signals`` y1..gamma), so :func:`max_differences` compares any two.

What each engine really does (measured on the towing pair, see tests/test_engines.py):

- libcosim propagates the initial outputs through the connections before the
  first step (its SSP parameter set is applied before fmi2EnterInitializationMode),
  records its first sample after that initialisation, then one per step. It
  steps exactly like towfmu's ``Jacobi(initial_propagation=True)``: every signal
  agrees sample for sample (:data:`LAGS` ``["libcosim"]`` is empty).
- ecos applies the SSP parameter set *inside* initialisation mode, after
  fmi2EnterInitializationMode. towfmu's hull FMUs fix their initial outputs on
  entering initialisation mode, so ecos' initial propagation carries the FMUs'
  built-in start values (hulls on the track: towline angle 0, rudder 0), not
  the scenario's; the feedthrough FMUs (towline, controller) do get the hulls'
  true initial outputs when initialisation ends. So the hulls' first ecos step
  runs with gamma = delta = 0; when the hulls start with psi1 = psi2 = 0 (every
  bundled scenario) that step is force free and the hulls stay where they were,
  and from then on ecos steps exactly like ``Jacobi(initial_propagation=True)``,
  one step later. ecos also re-reads every FMU's outputs after setting its
  inputs, so its towline angle and rudder at t_k are computed from the hulls at
  t_k, where towfmu's Jacobi records those computed from the hulls at t_(k-1):
  the two one-step shifts cancel for gamma and delta. Net: ecos' hull states at
  t_(k+1) equal towfmu's at t_k; its gamma and delta at t_k equal towfmu's at
  t_k (:data:`LAGS` ``["ecos"]``). ``Jacobi(initial_propagation=False)`` (first
  step with every input, the feedthrough FMUs' too, at its start value) is not
  what ecos does: it lags ecos by one more step.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable, Dict, Mapping, Optional, Sequence, Tuple

import numpy as np

from ..errors import TowfmuError
from ..master import Jacobi, SimulationResult
from ..master.algorithms import Algorithm
from ..system import SystemDescription

__all__ = [
    "ENGINES",
    "LAGS",
    "EngineUnavailable",
    "engine_unavailable_reason",
    "max_differences",
    "reference_algorithm",
    "run_engine",
]

#: The engines and the modules their Python packages are imported as.
ENGINES: Dict[str, str] = {"libcosim": "libcosimpy", "ecos": "ecospy"}

#: The signals of the towing pair that come from the hulls (their states).
HULL_STATE_SIGNALS = ("y1", "y2", "psi1", "psi2", "v1", "v2", "r1", "r2")

#: For :func:`max_differences`: engine sample k + lag corresponds to towfmu's Jacobi sample k.
LAGS: Dict[str, Dict[str, int]] = {
    "libcosim": {},
    "ecos": {name: 1 for name in HULL_STATE_SIGNALS},
}


class EngineUnavailable(TowfmuError):
    """The engine's Python package (or a library it needs) cannot be loaded."""


def engine_unavailable_reason(name: str) -> Optional[str]:
    """None if the engine can be used here, else why not (for a test's skip message)."""
    if name not in ENGINES:
        return f"unknown engine {name!r}; known: {', '.join(ENGINES)}"
    try:
        if name == "libcosim":
            from . import libcosim_engine  # noqa: F401

            libcosim_engine.load()
        else:
            from . import ecos_engine  # noqa: F401

            ecos_engine.load()
    except EngineUnavailable as exc:
        return str(exc)
    return None


def reference_algorithm(name: str) -> Algorithm:
    """towfmu's master mode that steps like the engine (compare with :data:`LAGS`)."""
    if name not in ENGINES:
        raise ValueError(f"unknown engine {name!r}; known: {', '.join(ENGINES)}")
    return Jacobi(initial_propagation=True)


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
    if name == "libcosim":
        from .libcosim_engine import run_libcosim as run
    elif name == "ecos":
        from .ecos_engine import run_ecos as run
    else:
        raise ValueError(f"unknown engine {name!r}; known: {', '.join(ENGINES)}")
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
        time=t, signals=signals, completed=completed, message=message,
        stop_time_reached=float(t[-1]) if len(t) else 0.0, wall_time=wall_time, algorithm=engine,
        step_size=step_size, n_steps=n_steps, extras=dict(extras or {}),
    )


def load_system(ssp_path: Path, system: Optional[SystemDescription]) -> SystemDescription:
    if system is not None:
        return system
    from ..ssp import read_ssp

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

    lags (per signal, default 0) says which sample of `other` corresponds to sample k
    of `reference` (see :data:`LAGS`). The two must share their output times (within
    time_tolerance [L/U]); raises ValueError otherwise."""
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
        a = reference.signals[name]
        b = other.signals[name]
        m = min(len(a), len(b) - lag)
        if m <= 0:
            raise ValueError(f"{name}: no overlap with lag {lag}")
        out[name] = float(np.max(np.abs(b[lag:lag + m] - a[:m])))
    return out


def largest(differences: Mapping[str, float]) -> Tuple[str, float]:
    """(signal, difference) of the largest difference."""
    name = max(differences, key=lambda k: differences[k])
    return name, differences[name]


Runner = Callable[..., SimulationResult]

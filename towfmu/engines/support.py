"""What the engine adapters share: the error, the step count, the recorded variables, the result
and the comparison of two results.

The imports run one way: :mod:`towfmu.engines.common` (the registry: which engines, how to run
one) imports the adapters :mod:`~towfmu.engines.libcosim` and :mod:`~towfmu.engines.ecos`, which
import this module; nothing here imports an adapter or the registry
(tests/test_architecture.py).
"""

from __future__ import annotations

import math
import time as _time
from pathlib import Path
from typing import Dict, Mapping, Optional, Sequence, Tuple

import numpy as np

from towfmu.errors import TowfmuError
from towfmu.master import SimulationResult
from towfmu.system import SystemDescription

__all__ = [
    "EngineUnavailable",
    "load_system",
    "make_result",
    "max_differences",
    "recorded_variables",
    "steps_of",
]


class EngineUnavailable(TowfmuError):
    """The engine's Python package (or a library it needs) cannot be loaded."""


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


def ivp_result(sol, signals: dict, past_limit: str, method: str, rtol: float, wall0: float) -> SimulationResult:
    """The SimulationResult of a solve_ivp solution ``sol`` whose first event is a towline past 90
    degrees (``past_limit`` names it in the message); ``wall0``: perf_counter() at the start."""
    completed = sol.status == 0
    stop = float(sol.t_events[0][0]) if sol.status == 1 else float(sol.t[-1]) if len(sol.t) else 0.0
    message = (
        "completed"
        if completed
        else (f"{past_limit} at t = {sol.t_events[0][0]:.6g}" if sol.status == 1 else sol.message)
    )
    return SimulationResult(
        time=sol.t.copy(),
        signals=signals,
        completed=completed,
        message=message,
        stop_time_reached=stop,
        wall_time=_time.perf_counter() - wall0,
        algorithm=f"solve_ivp {method} rtol={rtol:g}",
        step_size=0.0,
        n_steps=int(sol.nfev),
    )

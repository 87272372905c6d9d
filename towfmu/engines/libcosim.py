"""Run an .ssp in libcosim (the Open Simulation Platform's engine) through libcosimpy.

libcosim loads the SSP (FMUs, connections, the parameter set applied as initial
values before initialisation), runs its fixed-step algorithm (Jacobi, FMUs
stepped on a worker-thread pool) with time in integer nanoseconds, and a
time-series observer records the signals: a first sample after initialisation
(t = 0), then one after every step.

libcosimpy's own sample getter drops samples whose step number is 0 (and so
loses the initial sample, or the last one); the samples are read here with the
C function it wraps.
"""

from __future__ import annotations

import ctypes
import time as _time
from pathlib import Path
from typing import Dict, Optional, Tuple

import numpy as np

from towfmu.engines.support import EngineUnavailable, load_system, make_result, recorded_variables, steps_of
from towfmu.master import SimulationResult
from towfmu.system import SystemDescription

NANOSECONDS = 1_000_000_000


def load():
    """The libcosimpy modules; raises EngineUnavailable if they cannot be imported."""
    try:
        from libcosimpy import CosimExecution, CosimLogging, CosimObserver
        from libcosimpy._internal import get_last_error_message, libcosimc, wrap_function
        from libcosimpy.CosimEnums import CosimVariableType

        libcosimc()
    except (ImportError, OSError) as exc:
        raise EngineUnavailable(f"libcosimpy cannot be imported ({exc}); pip install libcosimpy") from None
    return (
        CosimExecution,
        CosimObserver,
        CosimLogging,
        CosimVariableType,
        libcosimc,
        wrap_function,
        get_last_error_message,
    )


def to_nanoseconds(t: float) -> int:
    """A time [L/U, libcosim's seconds] as libcosim's integer nanoseconds."""
    return int(round(t * NANOSECONDS))


def run_libcosim(
    ssp_path: Path,
    stop_time: float,
    step_size: float,
    output_every: int = 1,
    system: Optional[SystemDescription] = None,
) -> SimulationResult:
    """Run the .ssp in libcosim from 0 to stop_time with a fixed step (both [L/U]);
    see towfmu.engines.run_engine."""
    (CosimExecution, CosimObserver, CosimLogging, CosimVariableType, libcosimc, wrap_function, last_error) = load()
    system = load_system(ssp_path, system)
    n_steps = steps_of(stop_time, step_size)
    if output_every < 1:
        raise ValueError("output_every must be >= 1")
    CosimLogging.log_output_level(CosimLogging.CosimLogLevel.WARNING)

    wall0 = _time.perf_counter()
    try:
        execution = CosimExecution.CosimExecution.from_ssp_file(str(ssp_path), step_size=to_nanoseconds(step_size))
    except AssertionError:
        raise EngineUnavailable(f"libcosim cannot load {ssp_path}: {last_error()}") from None
    observer = CosimObserver.CosimObserver.create_time_series(buffer_size=n_steps + 1)
    execution.add_observer(observer)
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    refs: Dict[str, Dict[str, int]] = {
        name: {v.name.decode(): v.reference for v in execution.slave_variables(i)} for name, i in index.items()
    }
    variables = recorded_variables(system)
    for inst, var in variables:
        observer.start_time_series(index[inst], refs[inst][var], CosimVariableType.REAL)
    t_loaded = _time.perf_counter()
    ok = execution.step(n_steps)
    t_stepped = _time.perf_counter()
    failure = None if ok else f"libcosim stopped: {last_error()}"

    get_samples = wrap_function(
        lib=libcosimc(),
        funcname="cosim_observer_slave_get_real_samples",
        argtypes=[
            ctypes.c_void_p,
            ctypes.c_int,
            ctypes.c_uint32,
            ctypes.c_int64,
            ctypes.c_size_t,
            ctypes.POINTER(ctypes.c_double),
            ctypes.POINTER(ctypes.c_int64),
            ctypes.POINTER(ctypes.c_int64),
        ],
        restype=ctypes.c_int64,
    )
    size = n_steps + 1
    values: Dict[Tuple[str, str], np.ndarray] = {}
    steps = times = None
    obs_ptr = ctypes.cast(observer.ptr(), ctypes.c_void_p)
    for inst, var in variables:
        vals = np.zeros(size)
        st = np.zeros(size, dtype=np.int64)
        tp = np.zeros(size, dtype=np.int64)
        count = get_samples(
            obs_ptr,
            index[inst],
            refs[inst][var],
            0,
            size,
            vals.ctypes.data_as(ctypes.POINTER(ctypes.c_double)),
            st.ctypes.data_as(ctypes.POINTER(ctypes.c_int64)),
            tp.ctypes.data_as(ctypes.POINTER(ctypes.c_int64)),
        )
        if count < 0:
            raise EngineUnavailable(f"libcosim: cannot read the samples of {inst}.{var}: {last_error()}")
        if steps is None:
            steps, times = st[:count], tp[:count]
        elif count != len(steps) or not np.array_equal(st[:count], steps):
            raise EngineUnavailable(f"libcosim: {inst}.{var} was sampled at other steps than the rest")
        values[(inst, var)] = vals[:count]
    del execution, observer
    wall = _time.perf_counter() - wall0

    keep = (steps % output_every == 0) | (steps == steps[-1])
    return make_result(
        "libcosim",
        system,
        times[keep] / NANOSECONDS,
        {k: v[keep] for k, v in values.items()},
        step_size,
        int(steps[-1]),
        t_stepped - t_loaded,
        extras={"total_wall_time": wall, "setup_time": t_loaded - wall0, "steps": steps[keep]},
        failure=failure,
    )

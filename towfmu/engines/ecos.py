"""Run an .ssp in ecos (Ecos-platform's engine) through ecospy.

ecos loads the SSP, applies the named parameter set (towfmu.ssp.PARAMETER_SET)
when it initialises (inside FMI initialisation mode), and steps with its
fixed-step algorithm (Jacobi, the FMUs stepped in parallel with TBB; ecospy
offers no way to turn that off for an SSP). After every step ecos transfers the
outputs along the connections, sets the inputs and reads every output again.

The signals are read with ``get_real("instance::variable")`` after initialisation
(t = 0) and after every ``output_every`` steps, which are taken in one call.
(ecos' CSV writer prints 6 significant digits: too few to compare runs.)

ecos' shared library needs TBB (Debian: ``apt-get install libtbb12``).
"""

from __future__ import annotations

import shutil
import time as _time
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from towfmu.engines.support import EngineUnavailable, load_system, make_result, recorded_variables, steps_of
from towfmu.master import SimulationResult
from towfmu.system import SystemDescription


def load():
    """The ecospy module; raises EngineUnavailable if it cannot be imported."""
    try:
        import ecospy
    except (ImportError, OSError) as exc:
        hint = " (it needs TBB: apt-get install libtbb12)" if "tbb" in str(exc).lower() else ""
        raise EngineUnavailable(f"ecospy cannot be imported: {exc}{hint}") from None
    return ecospy


def run_ecos(
    ssp_path: Path,
    stop_time: float,
    step_size: float,
    output_every: int = 1,
    system: Optional[SystemDescription] = None,
) -> SimulationResult:
    """Run the .ssp in ecos from 0 to stop_time with a fixed step (both [L/U]);
    see towfmu.engines.run_engine."""
    from towfmu.ssp import PARAMETER_SET

    ecospy = load()
    system = load_system(ssp_path, system)
    n_steps = steps_of(stop_time, step_size)
    if output_every < 1:
        raise ValueError("output_every must be >= 1")
    ecospy.EcosLib.set_log_level("warn")
    variables = recorded_variables(system)
    ids = [f"{inst}::{var}" for inst, var in variables]

    wall0 = _time.perf_counter()
    try:
        sim = ecospy.EcosSimulation(step_size=step_size, ssp_path=str(ssp_path))
    except Exception as exc:  # ecospy raises a bare Exception with ecos' message
        raise EngineUnavailable(f"ecos cannot load {ssp_path}: {exc}") from None
    failure = None
    times: List[float] = []
    rows: List[List[float]] = []
    get = sim.get_real
    try:
        if not sim.init(0.0, PARAMETER_SET):
            raise EngineUnavailable(f"ecos cannot initialise {ssp_path}: {ecospy.EcosLib.get_last_error()}")
        times.append(sim.get_time())
        rows.append([get(i) for i in ids])
        t_loaded = _time.perf_counter()
        done = 0
        while done < n_steps:
            k = min(output_every, n_steps - done)
            t = sim.step(k)
            done += k
            times.append(t)
            rows.append([get(i) for i in ids])
            if not all(np.isfinite(rows[-1])):
                failure = f"ecos: a signal is no longer finite at t = {t:.6g}"
                break
        t_stepped = _time.perf_counter()
        sim.terminate()
    finally:
        sim.free()
    wall = _time.perf_counter() - wall0
    data = np.asarray(rows, dtype=float)
    values: Dict[Tuple[str, str], np.ndarray] = {iv: data[:, j] for j, iv in enumerate(variables)}
    return make_result(
        "ecos",
        system,
        np.asarray(times),
        values,
        step_size,
        done,
        t_stepped - t_loaded,
        extras={"total_wall_time": wall, "setup_time": t_loaded - wall0},
        failure=failure,
    )


def _follows_start_parameters(fmu: Path, outputs: Sequence[str]) -> bool:
    """True if, in initialisation mode, each output X shows a value just set to its parameter X_start."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave

    from towfmu.archives import extract_archive

    directory = str(extract_archive(fmu, prefix="towfmu_probe_"))
    try:
        md = read_model_description(directory)
    except Exception:
        shutil.rmtree(directory, ignore_errors=True)
        raise
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(
        guid=md.guid, unzipDirectory=directory, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="probe"
    )
    try:
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        probe = [0.125 * (i + 1) for i in range(len(outputs))]
        slave.setReal([vr[f"{o}_start"] for o in outputs], probe)
        shown = slave.getReal([vr[o] for o in outputs])
        slave.exitInitializationMode()
        slave.terminate()
        return list(shown) == probe
    finally:
        slave.freeInstance()
        shutil.rmtree(directory, ignore_errors=True)


def ecos_alignment(system: SystemDescription, fmu_dir: Path) -> Dict[str, int]:
    """The lags of ecos' samples against towfmu's Jacobi(initial_propagation=True)
    (see towfmu.engines): probes whether the FMUs' outputs X follow their start
    parameters X_start in initialisation mode (what ecos needs to propagate the
    SSP's initial values). Feedthrough outputs (those depending on inputs) are the
    ones ecos samples one step ahead. The probe runs the FMU in this process: a
    process that already ran another build of the same FMU (towfmu's bundled
    physics packages have fixed names) probes that build's code."""
    from fmpy import read_model_description

    from towfmu.fmu.catalog import fmu_path

    feedthrough: Dict[Tuple[str, str], bool] = {}
    started: Dict[str, List[str]] = {}  # instance -> its outputs X with a parameter X_start
    probed: Dict[str, bool] = {}
    for name, comp in system.components.items():
        path = fmu_path(comp.fmu, fmu_dir)
        md = read_model_description(str(path))
        deps = {  # feedthrough: the output depends on an input (the model description also lists states)
            u.variable.name: bool(u.dependencies is None or any(v.causality == "input" for v in u.dependencies))
            for u in md.outputs
        }
        names = {v.name for v in md.modelVariables}
        feedthrough.update({(name, var): dep for var, dep in deps.items()})
        started[name] = [o for o, dep in deps.items() if not dep and f"{o}_start" in names]
        if started[name] and comp.fmu not in probed:
            probed[comp.fmu] = _follows_start_parameters(path, started[name])
    if all(probed.values()):
        return {sig: -1 for sig, iv in system.signals.items() if feedthrough.get(iv, False)}
    return {sig: 1 for sig, (inst, var) in system.signals.items() if var in started[inst]}

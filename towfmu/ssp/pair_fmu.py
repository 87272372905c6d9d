"""The whole tow as one FMU: the four FMUs in an FMU Manipulation Toolbox container.

:func:`container_description` turns a :class:`~towfmu.system.SystemDescription`
(for a scenario: ``system.towing_pair``) into the toolbox's JSON container
description: the FMUs, the connections as links, every parameter of every
instance as a ``start`` entry, and the recorded signals (y1, y2, psi1, psi2,
v1, v2, r1, r2, delta, gamma) plus the guard variables as outputs.
:func:`write_pair_fmu` runs ``fmucontainer`` on it (PyPI
``fmu-manipulation-toolbox``; its runtime is C), giving one FMI 2.0
co-simulation FMU with no inputs.

How the container steps (its default, "parallel" scheduling): before each
internal step it sets every embedded FMU's inputs from the outputs it read
after the previous step (after initialisation for the first), steps all the
FMUs, then reads all their outputs. That is towfmu's ``Jacobi`` master
(outputs one step late), with one difference at the start: the container never
exchanges during initialisation, so the feedthrough FMUs (towline, controller)
would compute their first outputs from their inputs' default values. The
description therefore also gives those inputs start values: the initial values
of the outputs that feed them (the hulls' ``*_start`` parameters), which is
what ``Jacobi(initial_propagation=True)`` sets them to. With that the
container's samples are towfmu's ``Jacobi(initial_propagation=True)`` samples,
bit for bit (tests/test_pair_fmu.py).
"""

from __future__ import annotations

import json
import logging
import shutil
import tempfile
from pathlib import Path
from typing import Dict, List, Optional

from towfmu.errors import TowfmuError
from towfmu.fmu.catalog import fmu_path
from towfmu.system import SystemDescription


class PairFmuError(TowfmuError):
    """The pair FMU cannot be made (the toolbox missing or failing, a system it cannot express)."""


def _fmu_file(system: SystemDescription, instance: str) -> str:
    return f"{system.components[instance].fmu}.fmu"


def _initial_output(system: SystemDescription, instance: str, variable: str) -> Optional[float]:
    """The value an output has after initialisation if it follows a parameter <variable>_start, else None."""
    return system.components[instance].parameters.get(f"{variable}_start")


def pair_outputs(system: SystemDescription) -> Dict[str, tuple]:
    """The container's outputs: exposed name -> (instance, variable): the recorded
    signals, then the guards' variables (named instance.variable)."""
    outputs = dict(system.signals)
    for g in system.guards:
        outputs.setdefault(f"{g.instance}.{g.variable}", (g.instance, g.variable))
    return outputs


def container_description(system: SystemDescription, step_size: float, name: str) -> dict:
    """The toolbox's JSON container description of system (one instance per FMU),
    stepping with step_size [the FMUs' time unit: s, or L/U for the thesis' form] inside; name: the container FMU's file name (X.fmu)."""
    system.validate()
    files = [_fmu_file(system, inst) for inst in system.components]
    if len(set(files)) != len(files):
        raise PairFmuError("each FMU can be one instance only in a pair FMU")
    feeds = {c.target: c.source for c in system.connections}
    start: List[list] = []
    for inst, comp in system.components.items():
        for param, value in comp.parameters.items():
            start.append([_fmu_file(system, inst), param, repr(float(value))])
    for (t_inst, t_var), (s_inst, s_var) in feeds.items():
        value = _initial_output(system, s_inst, s_var)
        if value is not None:  # the initial exchange the container does not make
            start.append([_fmu_file(system, t_inst), t_var, repr(float(value))])
    return {
        "name": name,
        "step_size": step_size,
        "mt": False,
        "profiling": False,
        "sequential": False,
        "auto_link": False,
        "auto_input": False,
        "auto_output": False,
        "auto_parameter": False,
        "auto_local": False,
        "fmu": files,
        "link": [[_fmu_file(system, s[0]), s[1], _fmu_file(system, t[0]), t[1]] for t, s in feeds.items()],
        "output": [[_fmu_file(system, i), v, exposed] for exposed, (i, v) in pair_outputs(system).items()],
        "start": start,
    }


def _toolbox():
    try:
        from fmu_manipulation_toolbox.assembly import Assembly, AssemblyError
    except ImportError as exc:
        raise PairFmuError(
            f"fmu-manipulation-toolbox is not installed ({exc}): pip install fmu-manipulation-toolbox"
        ) from None
    return Assembly, AssemblyError


def write_pair_fmu(system: SystemDescription, step_size: float, out: Path, fmu_dir: Optional[Path] = None) -> Path:
    """Write the container FMU of system to out (a path ending in .fmu), from the FMUs in
    fmu_dir (default: towfmu's fmus/); the container's internal step is step_size [the FMUs' time unit: s, or L/U for the thesis' form]."""
    Assembly, AssemblyError = _toolbox()
    out = Path(out)
    if out.suffix != ".fmu":
        raise PairFmuError(f"out: {out} does not end in .fmu")
    with tempfile.TemporaryDirectory(prefix="towfmu_pair_") as tmp:
        work = Path(tmp)
        for comp in system.components.values():
            source = fmu_path(comp.fmu, fmu_dir)
            if not source.exists():
                raise PairFmuError(f"no {source.name} in {source.parent}: run python build_fmus.py")
            shutil.copy2(source, work / source.name)
        description = work / f"{out.stem}.json"
        description.write_text(json.dumps(container_description(system, step_size, out.name), indent=2))
        quiet = logging.getLogger("fmu_manipulation_toolbox")
        level = quiet.level
        quiet.setLevel(logging.ERROR)
        try:
            Assembly(description.name, fmu_directory=work).make_fmu()
        except (AssemblyError, Exception) as exc:  # the toolbox raises its own and plain errors
            raise PairFmuError(f"fmucontainer failed on {description.name}: {exc}") from exc
        finally:
            quiet.setLevel(level)
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(str(work / out.name), out)
    return out


def write_scenario_pair_fmus(scenarios: List[Path], fmu_dir: Path, out_dir: Path) -> List[tuple]:
    """<out_dir>/<scenario>_pair.fmu for each scenario file, unless it is newer than
    the scenario, the four FMUs and this module; [(path, written)]."""
    from towfmu.scenario import load_scenario
    from towfmu.system import towing_pair

    results = []
    for path in scenarios:
        scenario = load_scenario(path)
        system = towing_pair(scenario)
        out = Path(out_dir) / f"{scenario.name}_pair.fmu"
        inputs = [Path(path), Path(__file__), *(fmu_path(c.fmu, fmu_dir) for c in system.components.values())]
        if out.exists() and all(out.stat().st_mtime >= p.stat().st_mtime for p in inputs):
            results.append((out, False))
            continue
        write_pair_fmu(system, scenario.simulation.step_size, out, fmu_dir)
        results.append((out, True))
    return results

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

What :func:`write_pair_fmu` adds to the toolbox's FMU, to make it one to hand on:

- the scenario's parameters at the container level (:data:`PAIR_PARAMETERS`: tension, length,
  attachments, gains, rudder limit, initial offsets; a quantity held by two FMUs, the towline's
  attachment points, is one parameter set in both), with the scenario's values as start values;
- units on every Real (the embedded FMUs' own) and their UnitDefinitions; author, licence,
  version and generationTool; ``documentation/index.html`` and ``documentation/licenses/``
  (towfmu's, pythonfmu's, fmu-manipulation-toolbox's);
- towfmu's front binary (towfmu/fmu/sources/towfmu_pair.c) before the toolbox's runtime, which
  refuses a doStep that is not a whole number of internal steps (the runtime would return the
  outputs of its last internal point: stale values), and hands the runtime's start-up notes to
  the host as information, not errors. The model description says
  ``canHandleVariableCommunicationStepSize="false"`` and gives the internal step as
  DefaultExperiment stepSize.

The container's linux64 runtime is fmu-manipulation-toolbox's prebuilt binary: it needs
GLIBC_2.34 (dlopen, pthread_create moved into libc); towfmu strips it but cannot rebuild it.
On an older Linux the front says so at fmi2Instantiate; the .ssp of the four FMUs runs there.
"""

from __future__ import annotations

import json
import logging
import shutil
import tempfile
from pathlib import Path
from typing import Dict, List, Optional, Tuple

from towfmu._version import __version__
from towfmu.errors import TowfmuError
from towfmu.fmu.catalog import FMUS, SOURCES_DIR, fmu_path
from towfmu.physics.descriptions import UNIT_DEFINITIONS
from towfmu.system import SystemDescription

#: The container's parameters: exposed name -> the (instance, parameter) pairs it sets. One physical
#: quantity held by two FMUs (the towline's attachment points) is one parameter.
PAIR_PARAMETERS: Dict[str, Tuple[Tuple[str, str], ...]] = {
    "tension": (("towline", "tension_parameter"),),
    "length": (("towline", "length"),),
    "attachment1": (("leading", "attachment"), ("towline", "xp1")),
    "attachment2": (("trailing", "attachment"), ("towline", "xp2")),
    "k_psi": (("controller", "k_psi"),),
    "k_v": (("controller", "k_v"),),
    "k_r": (("controller", "k_r"),),
    "k_y": (("controller", "k_y"),),
    "rudder_limit": (("controller", "rudder_limit"),),
    "y1_start": (("leading", "y_start"),),
    "psi1_start": (("leading", "psi_start"),),
    "v1_start": (("leading", "v_start"),),
    "r1_start": (("leading", "r_start"),),
    "y2_start": (("trailing", "y_start"),),
    "psi2_start": (("trailing", "psi_start"),),
    "v2_start": (("trailing", "v_start"),),
    "r2_start": (("trailing", "r_start"),),
}
FRONT_SOURCE = SOURCES_DIR / "towfmu_pair.c"
CONTAINER_SUFFIX = "_container.so"  # the toolbox's runtime, behind towfmu's front
AUTHOR = "towfmu developers"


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
    parameters = [
        [name, _fmu_file(system, inst), param]
        for name, ports in PAIR_PARAMETERS.items()
        for inst, param in ports
        if inst in system.components and param in system.components[inst].parameters
    ]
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
        "input": parameters,
        "output": [[_fmu_file(system, i), v, exposed] for exposed, (i, v) in pair_outputs(system).items()],
        "start": start,
    }


def pair_parameters(system: SystemDescription) -> Dict[str, Tuple[Tuple[str, str], ...]]:
    """The container's parameters for system: exposed name -> the (instance, parameter) pairs it sets."""
    return {
        name: tuple(p for p in ports if p[0] in system.components and p[1] in system.components[p[0]].parameters)
        for name, ports in PAIR_PARAMETERS.items()
        if any(p[0] in system.components and p[1] in system.components[p[0]].parameters for p in ports)
    }


def _spec(system: SystemDescription, instance: str, variable: str):
    """The VariableSpec of an embedded FMU's variable (its unit and meaning)."""
    specs = {v.name: v for v in FMUS[system.components[instance].fmu].component().variables()}
    return specs[variable]


def _front(work: Path) -> Tuple[Optional[Path], str]:
    """towfmu's front binary (towfmu_pair.c) compiled into work, or (None, why not)."""
    from towfmu.fmu.toolchain import toolchain

    chain = toolchain()
    if chain is None or not chain.cc:
        return None, "no C compiler"
    out = work / "towfmu_pair.so"
    code, messages = chain.compile("c", [FRONT_SOURCE], out, ["-lm"])
    return (out, "") if code == 0 else (None, messages)


def _toolbox_license() -> bytes:
    from importlib.metadata import distribution

    dist = distribution("fmu_manipulation_toolbox")
    for f in dist.files or []:
        if "licen" in str(f).lower() and not str(f).endswith(".py"):
            return Path(dist.locate_file(f)).read_bytes()
    return b"fmu-manipulation-toolbox: BSD 2-Clause License, Copyright (c) Renault SAS\n"


def _pair_documentation(system: SystemDescription, step_size: float, name: str, front: bool) -> str:
    """documentation/index.html of the pair FMU: what it is, its parameters and outputs with units, how it steps."""
    import html

    def table(header, rows):
        head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
        body = "\n".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
        return f"<table>\n<tr>{head}</tr>\n{body}\n</table>"

    params = []
    for exposed, ports in pair_parameters(system).items():
        inst, var = ports[0]
        spec = _spec(system, inst, var)
        value = system.components[inst].parameters[var]
        params.append(
            (exposed, spec.unit, repr(float(value)), ", ".join(f"{i}.{v}" for i, v in ports), spec.description)
        )
    outputs = []
    for exposed, (inst, var) in pair_outputs(system).items():
        spec = _spec(system, inst, var)
        outputs.append((exposed, spec.unit, f"{inst}.{var}", spec.description))
    stepping = (
        f"The container steps the four FMUs with its internal step of {step_size:g} s (DefaultExperiment "
        "stepSize); a host's communication step must be a whole number of internal steps: any other is refused "
        "with fmi2Error (canHandleVariableCommunicationStepSize is false)."
        if front
        else f"The container steps the four FMUs with its internal step of {step_size:g} s; use that step: "
        "between its internal points it returns the outputs of the last one."
    )
    return "\n".join(
        [
            "<!DOCTYPE html>",
            '<html lang="en"><head><meta charset="utf-8">',
            f"<title>{html.escape(name)} (towfmu)</title>",
            "<style>body{font-family:sans-serif;max-width:60em;margin:1em auto}"
            "table{border-collapse:collapse}td,th{border:1px solid #999;padding:2px 6px;text-align:left}</style>",
            "</head><body>",
            f"<h1>{html.escape(name)}</h1>",
            "<p>The whole towing pair of towfmu as one FMI 2.0 co-simulation FMU: the leading hull, the trailing "
            "hull, the towline and the controller (towfmu's four FMUs, inside, with their own documentation), "
            "connected as in the scenario's .ssp, in an fmu-manipulation-toolbox container. It has no inputs.</p>",
            "<h2>Stepping</h2>",
            f"<p>{html.escape(stepping)} Inside, every FMU steps on the outputs the others gave after the previous "
            "internal step (towfmu's master Jacobi with the initial exchange): the samples are towfmu's "
            "Jacobi(initial_propagation=True) ones, bit for bit.</p>",
            "<h2>Parameters</h2>",
            "<p>Set them before fmi2ExitInitializationMode. Units are SI as declared; the start values are the "
            "scenario's.</p>",
            table(["name", "unit", "start", "sets", "meaning"], params),
            "<h2>Outputs</h2>",
            table(["name", "unit", "from", "meaning"], outputs),
            "<h2>Host requirements</h2>",
            "<p>Linux x86-64 with glibc 2.34 or later (the container runtime is fmu-manipulation-toolbox's "
            "prebuilt binary; the four FMUs inside need only glibc 2.17), and a shared CPython 3.10 or later: "
            "each FMU inside loads it itself (see its documentation). On Windows the container's win64 binary "
            "and the FMUs' python3.dll (a CPython 3.10 or later on PATH).</p>",
            "<h2>Licences</h2>",
            "<p>towfmu (MIT), pythonfmu (MIT) and fmu-manipulation-toolbox (BSD 2-Clause): "
            "documentation/licenses/.</p>",
            "</body></html>",
            "",
        ]
    )


def _finish(path: Path, system: SystemDescription, step_size: float, work: Path) -> None:
    """Make the toolbox's FMU at path one to hand on (see the module docstring)."""
    import shutil as _shutil
    import subprocess
    import zipfile
    from xml.etree import ElementTree as ET

    from towfmu.fmu.build import LICENSES

    identifier = path.stem
    binary = f"binaries/linux64/{identifier}.so"
    front, _why = _front(work)
    with zipfile.ZipFile(path) as z:
        members = {i.filename: (i, z.read(i.filename)) for i in z.infolist()}
    root = ET.fromstring(members["modelDescription.xml"][1])
    from importlib.metadata import version

    root.set("author", AUTHOR)
    root.set("license", "MIT (towfmu, pythonfmu); the container runtime: BSD 2-Clause (fmu-manipulation-toolbox)")
    root.set("copyright", "towfmu developers; pythonfmu: NTNU, Safran SA; fmu-manipulation-toolbox: Renault SAS")
    root.set("version", __version__)
    root.set(
        "generationTool",
        f"towfmu {__version__} export-pair (fmu-manipulation-toolbox {version('fmu_manipulation_toolbox')})",
    )
    root.set("description", f"The towing pair of towfmu (4 FMUs in one), internal step {step_size:g} s")
    cosim = root.find("CoSimulation")
    cosim.set("canHandleVariableCommunicationStepSize", "false")
    units = {}
    for exposed, ports in pair_parameters(system).items():
        inst, var = ports[0]
        units[exposed] = (_spec(system, inst, var).unit, repr(float(system.components[inst].parameters[var])))
    for exposed, (inst, var) in pair_outputs(system).items():
        units[exposed] = (_spec(system, inst, var).unit, None)
    by_fmu = {c.fmu.lower(): inst for inst, c in system.components.items()}
    for sv in root.find("ModelVariables"):
        real = sv.find("Real")
        name = sv.get("name")
        if real is None or name == "time":
            continue
        unit, start = units.get(name, (None, None))
        if unit is None and "." in name:  # a local: <fmu identifier, lower case>.<variable>
            fmu, var = name.split(".", 1)
            if fmu in by_fmu:
                unit = _spec(system, by_fmu[fmu], var).unit
        if unit is not None:
            real.set("unit", unit)
        if start is not None and sv.get("causality") == "parameter":
            real.set("start", start)
    used = {r.get("unit") for r in root.iter("Real") if r.get("unit")}
    definitions = ET.Element("UnitDefinitions")
    for unit, exponents in UNIT_DEFINITIONS.items():
        if unit in used:
            element = ET.SubElement(definitions, "Unit", {"name": unit})
            ET.SubElement(element, "BaseUnit", {k: str(v) for k, v in exponents.items()})
    root.insert(list(root).index(cosim) + 1, definitions)
    extra = {
        "documentation/index.html": _pair_documentation(system, step_size, identifier, front is not None).encode(),
        "documentation/licenses/fmu-manipulation-toolbox-LICENSE.txt": _toolbox_license(),
        **{member: source.read_bytes() for member, source in LICENSES.items()},
    }
    runtime = members[binary][1]
    if _shutil.which("strip"):
        raw = work / "container.so"
        raw.write_bytes(runtime)
        if subprocess.run(["strip", "--strip-unneeded", str(raw)], capture_output=True).returncode == 0:
            runtime = raw.read_bytes()
    if front is not None:
        extra[f"binaries/linux64/{identifier}{CONTAINER_SUFFIX}"] = runtime
        runtime = front.read_bytes()
    tmp = path.with_suffix(".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
        for filename, (info, data) in members.items():
            if filename == "modelDescription.xml":
                data = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
            elif filename == binary:
                data = runtime
            dst.writestr(info, data)
        for filename, data in extra.items():
            info = zipfile.ZipInfo(filename, date_time=(2000, 1, 1, 0, 0, 0))
            info.external_attr = (0o755 if filename.endswith(".so") else 0o644) << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            dst.writestr(info, data)
    tmp.replace(path)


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
        _finish(work / out.name, system, step_size, work)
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
        inputs = [
            Path(path),
            Path(__file__),
            FRONT_SOURCE,
            *(fmu_path(c.fmu, fmu_dir) for c in system.components.values()),
        ]
        if out.exists() and all(out.stat().st_mtime >= p.stat().st_mtime for p in inputs):
            results.append((out, False))
            continue
        write_pair_fmu(system, scenario.simulation.step_size, out, fmu_dir)
        results.append((out, True))
    return results

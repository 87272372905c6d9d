"""The whole tow as one FMU: the system's FMUs inside towfmu's own container runtime.

:func:`write_pair_fmu` turns a :class:`~towfmu.system.SystemDescription` (for a scenario:
``system.towing_pair``; any system of towfmu's FMUs: N instances, any connections) into one
FMI 2.0 co-simulation FMU with no inputs:

- ``resources/<FMU>/``: each component FMU, unzipped (one copy per FMU however many instances);
- ``binaries/linux64/<id>.so``: towfmu's container runtime (towfmu/fmu/sources/towfmu_container.c,
  written for towfmu from the FMI 2.0 headers), compiled by :mod:`towfmu.fmu.toolchain` (zig for
  glibc 2.17, else this machine's cc), stripped, exporting the fmi2 functions only. It dlopens each
  component's linux64 binary and steps them;
- ``resources/towfmu_container.txt``: what it steps (:func:`container_plan`): the instances, the
  connections as value references, every parameter of every instance, the exposed parameters
  fanned out to the (instance, parameter) pairs they set, the exposed outputs, the exchange order;
- a model description of its own: the exposed parameters (:data:`PAIR_PARAMETERS` for the towing
  pair: tension, length, attachments, gains, rudder limit, initial offsets, the scenario's values
  as start values; ``<instance>.<parameter>`` for every parameter of another system) and outputs
  (the recorded signals y1, y2, psi1, psi2, v1, v2, r1, r2, delta, gamma and the guards' variables),
  with the component FMUs' units; author, licence, ``documentation/index.html``, the licences.

How it steps: as towfmu's master ``Jacobi(initial_propagation=True)``, from the same exchange plan
(:class:`towfmu.master.coupling.Coupling`, built here on the model descriptions alone). At
fmi2ExitInitializationMode the initial exchange: the dynamic instances' outputs are read, the
feedthrough ones (towline, controller) evaluated in topological order, the dynamic ones' inputs
set; then every internal step of dt: all instances step, all outputs are read, all inputs set. Its
samples are towfmu's ``Jacobi(initial_propagation=True)`` samples, bit for bit
(tests/test_pair_fmu.py). A communication step h of the host is n whole internal steps and, if h
is not a whole number of them, one last step of the remainder, so the outputs are right at every
communication point the host chooses (``canHandleVariableCommunicationStepSize="true"``; the
DefaultExperiment stepSize is dt). A doStep at a time other than the container's is refused.

FMU state: the container's state is each instance's own state and what the container holds (its
time, the outputs and inputs of the last exchange, the parameters); it can be got, set and
serialized (the GUID inside: a state of another FMU is refused) when every FMU inside can.

Every native part needs glibc 2.17 at most (manylinux2014, tests/test_fmu_portability.py).
"""

from __future__ import annotations

import hashlib
import html
import shutil
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Tuple
from xml.dom import minidom
from xml.etree import ElementTree as ET

from towfmu._version import __version__
from towfmu.errors import TowfmuError
from towfmu.fmu.catalog import SOURCES_DIR, fmu_path
from towfmu.physics.descriptions import UNIT_DEFINITIONS
from towfmu.system import PAIR_INSTANCES, SystemDescription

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
CONTAINER_SOURCE = SOURCES_DIR / "towfmu_container.c"
FMI_HEADERS = SOURCES_DIR.parent / "native" / "fmi"
DATA_MEMBER = "resources/towfmu_container.txt"
AUTHOR = "towfmu developers"


class PairFmuError(TowfmuError):
    """The whole-tow FMU cannot be made (an FMU missing, no C compiler, a system it cannot express)."""


def pair_outputs(system: SystemDescription) -> Dict[str, tuple]:
    """The container's outputs: exposed name -> (instance, variable): the recorded
    signals, then the guards' variables (named instance.variable)."""
    outputs = dict(system.signals)
    for g in system.guards:
        outputs.setdefault(f"{g.instance}.{g.variable}", (g.instance, g.variable))
    return outputs


def _has(system: SystemDescription, port: Tuple[str, str]) -> bool:
    return port[0] in system.components and port[1] in system.components[port[0]].parameters


def pair_parameters(system: SystemDescription) -> Dict[str, Tuple[Tuple[str, str], ...]]:
    """The container's parameters for system: exposed name -> the (instance, parameter) pairs it
    sets: :data:`PAIR_PARAMETERS` for the towing pair, every ``<instance>.<parameter>`` otherwise."""
    if not set(PAIR_INSTANCES) <= set(system.components):
        return {f"{inst}.{p}": ((inst, p),) for inst, comp in system.components.items() for p in comp.parameters}
    return {
        name: tuple(p for p in ports if _has(system, p))
        for name, ports in PAIR_PARAMETERS.items()
        if any(_has(system, p) for p in ports)
    }


class _Described:
    """An FMU known by its model description only, as the exchange plan
    (:class:`towfmu.master.coupling.Coupling`) reads an instance: variables, info(), port()."""

    def __init__(self, md) -> None:
        from towfmu.master.fmu_instance import VariableInfo

        deps = {
            u.variable.name: None
            if u.dependencies is None
            else tuple(v.name for v in u.dependencies if v.causality == "input")
            for u in md.outputs
        }
        rate_of = {v.derivative.name: v.name for v in md.modelVariables if v.derivative is not None}
        self.md = md
        self.variables = {
            v.name: VariableInfo(v.name, v.valueReference, v.type, v.causality, deps.get(v.name), rate_of.get(v.name))
            for v in md.modelVariables
        }
        self.units = {v.name: v.unit for v in md.modelVariables}
        self.descriptions = {v.name: v.description or "" for v in md.modelVariables}

    def info(self, name: str):
        if name not in self.variables:
            raise PairFmuError(f"{self.md.modelName} has no variable {name!r}")
        return self.variables[name]

    def port(self, names):
        from towfmu.master.fmu_instance import Port

        return Port(names, [self.info(n).value_reference for n in names])


@dataclass(frozen=True)
class ContainerPlan:
    """What the container runs: text (resources/towfmu_container.txt), guid, the component FMU
    files by folder, the exposed parameters [(name, unit, start, ports, description)] and outputs
    [(name, unit, (instance, variable), description)]."""

    text: str
    guid: str
    folders: Mapping[str, Path]
    parameters: List[tuple]
    outputs: List[tuple]
    instances: int
    #: whether every FMU inside can get and set (serialize) its state: then the container can
    states: bool = False
    serialize: bool = False


def _token(what: str, value: str) -> str:
    if not value or any(c.isspace() for c in value):
        raise PairFmuError(f"{what} {value!r}: the container needs names without spaces")
    return value


def container_plan(system: SystemDescription, step_size: float, fmu_dir: Optional[Path] = None) -> ContainerPlan:
    """The container's plan for system (its FMUs in fmu_dir, default towfmu's fmus/), stepping with
    step_size [the FMUs' time unit: s, or L/U for the thesis' form] inside: the data file its runtime
    reads (see towfmu_container.c)."""
    from fmpy import read_model_description

    from towfmu.master.coupling import Coupling

    try:
        system.validate()
    except ValueError as exc:
        raise PairFmuError(str(exc)) from None
    if not step_size > 0:
        raise PairFmuError(f"step_size: must be > 0, not {step_size}")
    folders: Dict[str, Path] = {}
    described: Dict[str, _Described] = {}
    by_fmu: Dict[str, _Described] = {}
    for inst, comp in system.components.items():
        source = fmu_path(comp.fmu, fmu_dir)
        if not source.exists():
            raise PairFmuError(f"no {source.name} in {source.parent}: run python build_fmus.py")
        if comp.fmu not in by_fmu:
            by_fmu[comp.fmu] = _Described(read_model_description(str(source)))
            folders[_token("FMU", comp.fmu)] = source
        described[_token("instance", inst)] = by_fmu[comp.fmu]
    plan = Coupling(system, described)  # the master's: what is read, the feedthrough order
    index = {inst: i for i, inst in enumerate(system.components)}
    lib = {fmu: k for k, fmu in enumerate(folders)}
    lines = ["step " + repr(float(step_size))]
    lines += [f"fmu {k} {by_fmu[fmu].md.coSimulation.modelIdentifier} {fmu}" for fmu, k in lib.items()]
    for inst, comp in system.components.items():
        d = described[inst]
        lines.append(f"instance {index[inst]} {inst} {lib[comp.fmu]} {_token('GUID', d.md.guid)}")
        for name, value in comp.parameters.items():
            lines.append(f"start {index[inst]} {d.info(name).value_reference} {float(value)!r}")
        for name in plan.nodes[inst].outputs.names:
            lines.append(f"read {index[inst]} {d.info(name).value_reference}")
    for c in system.connections:  # grouped by target in connection order, as the master's input ports
        (s_inst, s_var), (t_inst, t_var) = c.source, c.target
        slot = plan.nodes[s_inst].outputs.names.index(s_var)
        lines.append(f"link {index[t_inst]} {described[t_inst].info(t_var).value_reference} {index[s_inst]} {slot}")
    lines += [f"dynamic {index[n.name]}" for n in plan.dynamic]
    lines += [f"feedthrough {index[n.name]}" for n in plan.feedthrough]
    parameters, outputs = [], []
    for cvr, (name, ports) in enumerate(pair_parameters(system).items()):
        inst, var = ports[0]
        value = float(system.components[inst].parameters[var])
        fan = " ".join(f"{index[i]} {described[i].info(v).value_reference}" for i, v in ports)
        lines.append(f"parameter {cvr} {value!r} {len(ports)} {fan}")
        d = described[inst]
        parameters.append((_token("parameter", name), d.units.get(var), value, ports, d.descriptions.get(var, "")))
    for cvr, (name, (inst, var)) in enumerate(pair_outputs(system).items(), start=len(parameters)):
        lines.append(f"output {cvr} {index[inst]} {plan.nodes[inst].outputs.names.index(var)}")
        d = described[inst]
        outputs.append((_token("output", name), d.units.get(var), (inst, var), d.descriptions.get(var, "")))
    body = "\n".join(lines)
    guid = "{" + str(uuid.UUID(bytes=hashlib.sha256(body.encode()).digest()[:16], version=4)) + "}"
    text = f"towfmu-container 1\nguid {guid}\n{body}\nend\n"
    cosim = [d.md.coSimulation for d in by_fmu.values()]
    states = all(c.canGetAndSetFMUstate for c in cosim)
    serialize = states and all(c.canSerializeFMUstate for c in cosim)
    return ContainerPlan(text, guid, folders, parameters, outputs, len(system.components), states, serialize)


def compile_runtime(out: Path) -> Path:
    """The container runtime compiled to out (towfmu.fmu.toolchain: zig for glibc 2.17, else cc)."""
    from towfmu.fmu.toolchain import toolchain

    chain = toolchain()
    if chain is None or not chain.cc:
        raise PairFmuError(
            "no C compiler for the container runtime: pip install ziglang (towfmu[build]), or install cc"
        )
    code, messages = chain.compile("c", [CONTAINER_SOURCE], out, [f"-I{FMI_HEADERS}", "-lm"])
    if code != 0:
        raise PairFmuError(f"compiling the container runtime failed ({chain.name}): {messages}")
    return out


def _model_description(plan: ContainerPlan, system: SystemDescription, step_size: float, identifier: str,
                       stop_time: Optional[float]) -> bytes:  # fmt: skip
    """The container's modelDescription.xml: parameters then outputs, with units."""
    from towfmu.fmu.build import generation_tool

    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": identifier,
            "guid": plan.guid,
            "description": f"{system.name}: {plan.instances} FMUs of towfmu in one (towfmu's container, internal "
            f"step {step_size:g} s)",
            "author": AUTHOR,
            "version": __version__,
            "copyright": "towfmu developers; pythonfmu: NTNU, Safran SA",
            "license": "MIT (towfmu, pythonfmu): documentation/licenses/",
            "generationTool": f"{generation_tool()} export-pair (towfmu's container runtime)",
            "variableNamingConvention": "flat",
            "numberOfEventIndicators": "0",
        },
    )
    ET.SubElement(
        root,
        "CoSimulation",
        {
            "modelIdentifier": identifier,
            "needsExecutionTool": "true",  # the FMUs inside run Python (each loads it; see their documentation)
            "canHandleVariableCommunicationStepSize": "true",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canGetAndSetFMUstate": str(plan.states).lower(),
            "canSerializeFMUstate": str(plan.serialize).lower(),
            "providesDirectionalDerivative": "false",
        },
    )
    used = [u for u in dict.fromkeys(p[1] for p in plan.parameters + plan.outputs) if u]
    missing = [u for u in used if u not in UNIT_DEFINITIONS]
    if missing:
        raise PairFmuError(f"units {missing} are not in towfmu's unit definitions")
    if used:
        units = ET.SubElement(root, "UnitDefinitions")
        for unit in used:
            element = ET.SubElement(units, "Unit", {"name": unit})
            ET.SubElement(element, "BaseUnit", {k: str(v) for k, v in UNIT_DEFINITIONS[unit].items()})
    experiment = {"startTime": "0", "stepSize": str(step_size)}
    if stop_time is not None:
        experiment["stopTime"] = repr(float(stop_time))
    ET.SubElement(root, "DefaultExperiment", experiment)
    variables = ET.SubElement(root, "ModelVariables")
    vr = 0
    for name, unit, start, ports, text in plan.parameters:
        sets = ", ".join(f"{i}.{v}" for i, v in ports)
        sv = ET.SubElement(
            variables,
            "ScalarVariable",
            {"name": name, "valueReference": str(vr), "description": f"{text} (sets {sets})".strip(),
             "causality": "parameter", "variability": "fixed", "initial": "exact"},
        )  # fmt: skip
        ET.SubElement(sv, "Real", {**({"unit": unit} if unit else {}), "start": repr(float(start))})
        vr += 1
    first_output = vr
    for name, unit, (inst, var), text in plan.outputs:
        sv = ET.SubElement(
            variables,
            "ScalarVariable",
            {"name": name, "valueReference": str(vr), "description": f"{text} ({inst}.{var})".strip(),
             "causality": "output", "variability": "continuous", "initial": "calculated"},
        )  # fmt: skip
        ET.SubElement(sv, "Real", {"unit": unit} if unit else {})
        vr += 1
    structure = ET.SubElement(root, "ModelStructure")
    if plan.outputs:
        outs = ET.SubElement(structure, "Outputs")
        init = ET.SubElement(structure, "InitialUnknowns")
        for k in range(len(plan.outputs)):
            index = str(first_output + k + 1)  # 1-based
            ET.SubElement(outs, "Unknown", {"index": index, "dependencies": ""})  # no inputs
            ET.SubElement(init, "Unknown", {"index": index})
    text = ET.tostring(root, encoding="unicode")
    return minidom.parseString(text).toprettyxml(indent="  ", encoding="UTF-8")


def _documentation(plan: ContainerPlan, system: SystemDescription, step_size: float, name: str) -> str:
    """documentation/index.html: what it is, its parameters and outputs with units, how it steps."""

    def table(header, rows):
        head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
        body = "\n".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows)
        return f"<table>\n<tr>{head}</tr>\n{body}\n</table>"

    params = [
        (n, unit or "", repr(float(start)), ", ".join(f"{i}.{v}" for i, v in ports), text)
        for n, unit, start, ports, text in plan.parameters
    ]
    outputs = [(n, unit or "", f"{i}.{v}", text) for n, unit, (i, v), text in plan.outputs]
    instances = ", ".join(f"{inst} ({comp.fmu})" for inst, comp in system.components.items())
    return "\n".join(
        [
            "<!DOCTYPE html>",
            '<html lang="en"><head><meta charset="utf-8">',
            f"<title>{html.escape(name)} (towfmu)</title>",
            "<style>body{font-family:sans-serif;max-width:60em;margin:1em auto}"
            "table{border-collapse:collapse}td,th{border:1px solid #999;padding:2px 6px;text-align:left}</style>",
            "</head><body>",
            f"<h1>{html.escape(name)}</h1>",
            f"<p>The whole tow of towfmu's scenario {html.escape(system.name)} as one FMI 2.0 co-simulation FMU: "
            f"{plan.instances} instances of towfmu's FMUs ({html.escape(instances)}), inside under resources/ with "
            "their own documentation, connected as in the scenario's .ssp and run by towfmu's container runtime. "
            "It has no inputs.</p>",
            "<h2>Stepping</h2>",
            f"<p>Inside, the FMUs step with an internal step of {step_size:g} s (the DefaultExperiment stepSize) as "
            "towfmu's master Jacobi with the initial exchange: every FMU steps on the outputs the others gave after "
            "the previous internal step; with that communication step the samples are towfmu's "
            "Jacobi(initial_propagation=True) ones, bit for bit. A communication step of any other length is made "
            "of whole internal steps and one last step of the remainder, so the outputs are right at every "
            "communication point (canHandleVariableCommunicationStepSize is true). A doStep must start where the "
            "previous one ended. An FMU inside that cannot complete a step (the towline past 90 degrees: "
            "fmi2Discard) makes the container's step fail with that status, the instance named in the log. "
            "The container's state (every FMU's inside, and its own) can be got, set and serialized when every "
            "FMU inside can.</p>",
            "<h2>Parameters</h2>",
            "<p>Set them before fmi2ExitInitializationMode. Units are SI as declared; the start values are the "
            "scenario's.</p>",
            table(["name", "unit", "start", "sets", "meaning"], params),
            "<h2>Outputs</h2>",
            table(["name", "unit", "from", "meaning"], outputs),
            "<h2>Host requirements</h2>",
            "<p>Linux x86-64 with glibc 2.17 or later (manylinux2014: RHEL 7 and later, Ubuntu 14.04 and later): "
            "the container runtime (binaries/linux64) and the FMUs inside need no newer symbol version; and a "
            "shared CPython 3.10 or later, which each FMU inside loads itself (see its documentation). The "
            "container has a linux64 binary only: on Windows run the scenario's .ssp of the FMUs instead.</p>",
            "<h2>Licences</h2>",
            "<p>towfmu (MIT; the container runtime is towfmu's) and pythonfmu (MIT): documentation/licenses/.</p>",
            "</body></html>",
            "",
        ]
    )


def _member(name: str, data: bytes, executable: bool = False) -> Tuple[zipfile.ZipInfo, bytes]:
    info = zipfile.ZipInfo(name, date_time=(2000, 1, 1, 0, 0, 0))
    info.external_attr = (0o755 if executable else 0o644) << 16
    info.compress_type = zipfile.ZIP_DEFLATED
    return info, data


def write_pair_fmu(
    system: SystemDescription,
    step_size: float,
    out: Path,
    fmu_dir: Optional[Path] = None,
    stop_time: Optional[float] = None,
) -> Path:
    """Write the whole-tow FMU of system to out (a path ending in .fmu), from the FMUs in
    fmu_dir (default: towfmu's fmus/); the container's internal step is step_size [the FMUs' time
    unit: s, or L/U for the thesis' form]; stop_time, if given, goes into its DefaultExperiment."""
    from towfmu.fmu.build import LICENSES

    out = Path(out)
    if out.suffix != ".fmu":
        raise PairFmuError(f"out: {out} does not end in .fmu")
    identifier = out.stem
    if not identifier.isidentifier():
        raise PairFmuError(f"out: {out.name}: the model identifier {identifier!r} must be a C identifier")
    plan = container_plan(system, step_size, fmu_dir)
    with tempfile.TemporaryDirectory(prefix="towfmu_pair_") as tmp:
        work = Path(tmp)
        runtime = compile_runtime(work / f"{identifier}.so").read_bytes()
        members = [
            _member("modelDescription.xml", _model_description(plan, system, step_size, identifier, stop_time)),
            _member(f"binaries/linux64/{identifier}.so", runtime, executable=True),
            _member(DATA_MEMBER, plan.text.encode()),
            _member("documentation/index.html", _documentation(plan, system, step_size, identifier).encode()),
            *(_member(m, p.read_bytes()) for m, p in LICENSES.items()),
        ]
        for folder, source in plan.folders.items():
            with zipfile.ZipFile(source) as z:
                for item in z.infolist():
                    if item.is_dir():
                        continue
                    executable = item.filename.endswith((".so", ".dll")) or bool((item.external_attr >> 16) & 0o111)
                    members.append(_member(f"resources/{folder}/{item.filename}", z.read(item), executable))
        tmp_out = work / out.name
        with zipfile.ZipFile(tmp_out, "w", zipfile.ZIP_DEFLATED) as dst:
            for info, data in members:
                dst.writestr(info, data)
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(str(tmp_out), out)
    return out


def tow_fmu_suffix(n_ships: int) -> str:
    """The file name ending of a scenario's whole-tow FMU: ``_pair.fmu`` for a pair, ``_tow.fmu`` for a chain."""
    return "_pair.fmu" if n_ships == 2 else "_tow.fmu"


def write_scenario_pair_fmus(scenarios: List[Path], fmu_dir: Path, out_dir: Path) -> List[tuple]:
    """<out_dir>/<scenario>_pair.fmu (a chain: _tow.fmu) for each scenario file, unless it is newer
    than the scenario, the FMUs inside, the container runtime and this module; [(path, written)]."""
    from towfmu.scenario import load_scenario
    from towfmu.system import towing_chain

    results = []
    for path in scenarios:
        scenario = load_scenario(path)
        system = towing_chain(scenario)  # the pair's four-FMU system for N = 2
        out = Path(out_dir) / f"{scenario.name}{tow_fmu_suffix(scenario.n_ships)}"
        inputs = [
            Path(path),
            Path(__file__),
            CONTAINER_SOURCE,
            *(fmu_path(c.fmu, fmu_dir) for c in system.components.values()),
        ]
        if out.exists() and all(out.stat().st_mtime >= p.stat().st_mtime for p in inputs):
            results.append((out, False))
            continue
        write_pair_fmu(system, scenario.simulation.step_size, out, fmu_dir, scenario.simulation.stop_time)
        results.append((out, True))
    return results

"""Build the four FMUs from towfmu/fmu_sources with pythonfmu.

Each FMU bundles a copy of towfmu/physics under its own package name, so that
four FMUs (or FMUs from different builds) never share a module in one Python
process. After pythonfmu writes the FMU, its modelDescription.xml is
completed: units, the default experiment, and the true dependency structure
(pythonfmu declares every output dependent on every input).

Each FMU also gets documentation/index.html (towfmu.fmu.docs) and, on Linux,
towfmu's loader in place of PythonFMU's binary, so that hosts that are not
Python load it (towfmu.fmu.loader).

Behind the loader, the binary that runs the Python slave is towfmu's own C wrapper
(towfmu/fmu/native, derived from pythonfmu's): it lets the FMUs answer fmi2Error /
fmi2Discard, keeps a Python thread state per host thread, does not leak per
instantiation, and costs less per call. It is compiled once per source/interpreter
(a C++17 compiler: $CXX or g++). Without one, or with TOWFMU_NATIVE=0, pythonfmu's
own binary stays (with a warning): the FMUs then work but can only answer fmi2OK,
fmi2Discard (doStep) or fmi2Fatal. resources/towfmu_wrapper.txt says which it is.

An FMU is rebuilt only when its sources (script, physics, this file,
pythonfmu's version, the loader, the C wrapper) changed; the hash is kept in resources/towfmu_build.txt.
"""

from __future__ import annotations

import hashlib
import shutil
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, Iterable, List, Optional
from xml.dom import minidom
from xml.etree import ElementTree as ET

from towfmu._version import __version__
from towfmu.errors import TowfmuError
from towfmu.fmu import native
from towfmu.fmu.catalog import FMUS, PHYSICS_DIR, FmuSpec, default_fmu_dir
from towfmu.fmu.docs import DOCUMENTATION_MEMBER, fmu_documentation
from towfmu.fmu.loader import PYTHON_MEMBER, PYTHONFMU_SUFFIX, Loader, compile_loader
from towfmu.fmu.toolchain import toolchain
from towfmu.physics.descriptions import UNIT_DEFINITIONS


class BuildError(TowfmuError):
    """An FMU could not be built (a tool missing, a script failing)."""


HASH_MEMBER = "resources/towfmu_build.txt"
IDENTITY_MEMBER = "resources/towfmu_identity.txt"  # model identifier, version, build hash
#: The licences shipped in each FMU: towfmu's (MIT) and pythonfmu's (MIT, which asks for its notice).
LICENSES = {
    "documentation/licenses/towfmu-LICENSE.txt": native.HERE / "LICENSE-towfmu",
    "documentation/licenses/pythonfmu-LICENSE.txt": native.HERE / "LICENSE-pythonfmu",
}
WRAPPER_MEMBER = "resources/towfmu_wrapper.txt"  # which C wrapper runs the Python slave
DEFAULT_EXPERIMENT = {"startTime": "0", "stopTime": "200", "stepSize": "0.01"}
FMU_OPTIONS = {
    "canGetAndSetFMUstate": True,
    "canSerializeFMUstate": True,
    "canHandleVariableCommunicationStepSize": True,
    # A pythonfmu FMU runs inside a Python interpreter: the importer must provide one.
    "needsExecutionTool": True,
}


@dataclass(frozen=True)
class BuildOutcome:
    identifier: str
    path: Path
    built: bool  # False: up to date, skipped
    loader: str = ""  # why the FMU has no loader ("" if it has one or was skipped)


def _pythonfmu():
    try:
        import pythonfmu
        from pythonfmu.builder import FmuBuilder
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise BuildError(f"pythonfmu is not installed ({exc}); run: pip install -e .") from None
    if not FmuBuilder.has_binary():
        raise BuildError("pythonfmu has no FMU binary for this platform; see pythonfmu's documentation")
    return pythonfmu, FmuBuilder


def _source_files(spec: FmuSpec) -> List[Path]:
    import towfmu.fmu.docs as docs
    import towfmu.fmu.loader as loader
    import towfmu.system as system

    documented = [Path(docs.__file__), Path(loader.__file__), Path(system.__file__)]  # documentation/index.html
    return [spec.script, Path(__file__), *documented, *LICENSES.values(), *sorted(PHYSICS_DIR.glob("*.py"))]


def source_hash(spec: FmuSpec, loader: Optional[Loader] = None, wrapper: str = "") -> str:
    """Hash of everything that goes into the FMU (with the loader, if given; wrapper: the
    C wrapper's hash, or '' for pythonfmu's binary)."""
    pythonfmu, _ = _pythonfmu()
    h = hashlib.sha256(f"{pythonfmu.__version__}|{__version__}|{spec.physics_package}".encode())
    if loader is not None:
        h.update(loader.key.encode())
    h.update(f"|wrapper {wrapper}".encode())
    for path in _source_files(spec):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def built_hash(path: Path) -> Optional[str]:
    """The source hash recorded in a built FMU, or None."""
    try:
        with zipfile.ZipFile(path) as z:
            return z.read(HASH_MEMBER).decode().strip()
    except (OSError, KeyError, zipfile.BadZipFile):
        return None


def states(spec: FmuSpec) -> List[str]:
    """The FMU's continuous states: the variables some output is declared the derivative of."""
    return [v.derivative_of for v in spec.component().variables() if v.derivative_of]


def dependencies(spec: FmuSpec, name: str) -> List[str]:
    """The knowns output `name` depends on (FMI 2.0 ModelStructure): the inputs it feeds through from
    (VariableSpec.depends_on) and the states: a state output depends on itself, a state's derivative
    on every state (and its inputs), any other output on no state."""
    variables = {v.name: v for v in spec.component().variables()}
    x = states(spec)
    v = variables[name]
    if name in x:
        return [name]
    return [*v.depends_on, *(x if v.derivative_of else [])]


def generation_tool() -> str:
    """The modelDescription's generationTool: towfmu, and the pythonfmu it builds on."""
    pythonfmu, _ = _pythonfmu()
    return f"towfmu {__version__} (pythonfmu {pythonfmu.__version__})"


def _complete_model_description(xml_bytes: bytes, spec: FmuSpec) -> bytes:
    """Add units, default experiment, the true ModelStructure and the generation tool."""
    root = ET.fromstring(xml_bytes)
    root.set("generationTool", generation_tool())
    root.set("version", __version__)  # the towfmu release that built it (the scripts' own may lag)
    specs = {v.name: v for v in spec.component().variables()}
    variables = root.find("ModelVariables")
    scalars = variables.findall("ScalarVariable")
    index = {sv.get("name"): i for i, sv in enumerate(scalars, start=1)}  # name -> 1-based index
    for sv in scalars:
        name = sv.get("name")
        real = sv.find("Real")
        if real is not None and name in specs:
            real.set("unit", specs[name].unit)
            if specs[name].unit not in UNIT_DEFINITIONS:
                raise BuildError(f"{spec.model_identifier}.{name}: unit {specs[name].unit!r} is not defined")
        if real is not None and name in specs and specs[name].derivative_of:
            # FMI 2.0: derivative = the 1-based index of the variable this one is the derivative of
            real.set("derivative", str(index[specs[name].derivative_of]))
        if sv.get("causality") == "output" and sv.get("initial") == "exact":
            # pythonfmu declares these (the states, the towline's tension) initial="exact"
            # with start 0, but their initial values are computed from parameters (y_start,
            # tension_parameter, ...): they are "calculated" and have no start value.
            sv.set("initial", "calculated")
            for typed in sv:
                typed.attrib.pop("start", None)

    units = ET.Element("UnitDefinitions")
    for unit, exponents in UNIT_DEFINITIONS.items():
        element = ET.SubElement(units, "Unit", {"name": unit})
        ET.SubElement(element, "BaseUnit", {k: str(v) for k, v in exponents.items()})
    pos = list(root).index(root.find("CoSimulation")) + 1
    if root.find("LogCategories") is not None:
        pos = list(root).index(root.find("LogCategories"))
    root.insert(pos, units)
    old_exp = root.find("DefaultExperiment")
    if old_exp is not None:
        root.remove(old_exp)
    root.insert(list(root).index(variables), ET.Element("DefaultExperiment", DEFAULT_EXPERIMENT))

    root.remove(root.find("ModelStructure"))
    structure = ET.SubElement(root, "ModelStructure")
    outputs = [v for v in specs.values() if v.causality == "output"]
    if outputs:
        node = ET.SubElement(structure, "Outputs")
        for v in outputs:
            deps = " ".join(str(index[d]) for d in dependencies(spec, v.name))
            ET.SubElement(node, "Unknown", {"index": str(index[v.name]), "dependencies": deps})
        rates = [v for v in outputs if v.derivative_of]
        if rates:
            # The states' derivatives (FMI 2.0, 2.2.8), listed for co-simulation too so that a master
            # can find them, with the states and inputs they depend on.
            node = ET.SubElement(structure, "Derivatives")
            for v in rates:
                deps = " ".join(str(index[d]) for d in dependencies(spec, v.name))
                ET.SubElement(node, "Unknown", {"index": str(index[v.name]), "dependencies": deps})
        # Every output is calculated during initialisation, from inputs and parameters; with no
        # dependencies attribute an initial unknown depends on all of them (FMI 2.0, 3.4.8).
        node = ET.SubElement(structure, "InitialUnknowns")
        for v in outputs:
            ET.SubElement(node, "Unknown", {"index": str(index[v.name])})
    for el in root.iter():  # drop pythonfmu's whitespace so that the pretty print has no blank lines
        if el.text is not None and not el.text.strip():
            el.text = None
        if el.tail is not None and not el.tail.strip():
            el.tail = None
    text = ET.tostring(root, encoding="unicode")
    return minidom.parseString(text).toprettyxml(indent="  ", encoding="UTF-8")


def _rewrite_members(path: Path, transforms: Dict[str, Callable[[bytes], bytes]], extra: Dict[str, bytes]) -> None:
    tmp = path.with_suffix(".tmp")
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename in transforms:
                data = transforms[item.filename](data)
            dst.writestr(item, data)
        for name, data in extra.items():
            info = zipfile.ZipInfo(name, date_time=(2000, 1, 1, 0, 0, 0))
            info.external_attr = (0o755 if name.endswith((".so", ".dll")) else 0o644) << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            dst.writestr(info, data)
    tmp.replace(path)


def build_fmu(spec: FmuSpec, out_dir: Path, force: bool = False, loader: Optional[Loader] = None) -> BuildOutcome:
    """Build one FMU into out_dir unless it is up to date; with a compiled loader
    (towfmu.fmu.loader.compile_loader) its Linux binary loads Python itself where the host is not Python."""
    _, FmuBuilder = _pythonfmu()
    target = out_dir / f"{spec.model_identifier}.fmu"
    loader = loader if loader is not None else Loader(None, "not requested", None)
    wrapper = native.library()
    digest = source_hash(spec, loader, native.source_hash() if wrapper else "")
    if not force and target.exists() and built_hash(target) == digest:
        return BuildOutcome(spec.model_identifier, target, False)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="towfmu_build_") as tmp:
        stage = Path(tmp) / "src"
        package = stage / spec.physics_package
        shutil.copytree(PHYSICS_DIR, package, ignore=shutil.ignore_patterns("__pycache__"))
        script = stage / spec.script.name
        shutil.copy2(spec.script, script)
        try:
            built = FmuBuilder.build_FMU(script, dest=Path(tmp) / "out", project_files=[package], **FMU_OPTIONS)
        except Exception as exc:
            raise BuildError(f"building {spec.model_identifier} from {spec.script.name} failed: {exc}") from exc
        finally:
            # pythonfmu imports the script to describe it: leave no trace in this process.
            if str(stage) in sys.path:
                sys.path.remove(str(stage))
            for name in [m for m in sys.modules if m == script.stem or m.split(".")[0] == spec.physics_package]:
                del sys.modules[name]
        transforms: Dict[str, Callable[[bytes], bytes]] = {
            "modelDescription.xml": lambda data: _complete_model_description(data, spec)
        }
        extra = {HASH_MEMBER: digest.encode(), DOCUMENTATION_MEMBER: fmu_documentation(spec, loader).encode()}
        extra.update({member: source.read_bytes() for member, source in LICENSES.items()})
        # what an FMU state is checked against (towfmu.physics.fmi_variables.fmu_identity)
        extra[IDENTITY_MEMBER] = f"{spec.model_identifier} {__version__} {digest}\n".encode()
        if loader.path is not None and loader.python_file():
            extra[PYTHON_MEMBER] = loader.python_file().encode()
        binary = f"binaries/linux64/{spec.model_identifier}.so"
        with zipfile.ZipFile(built) as z:
            slave_binary = z.read(binary)  # PythonFMU's
        if wrapper is not None:
            slave_binary = wrapper.read_bytes()
            chain = toolchain()
            extra[WRAPPER_MEMBER] = (
                f"towfmu native wrapper {native.source_hash()} (CPython stable ABI 3.10+; {chain.name})\n".encode()
            )
        else:
            extra[WRAPPER_MEMBER] = b"pythonfmu\n"
        if loader.path is not None:
            # The slave's binary keeps its code under a new name; the loader takes its place.
            extra[f"binaries/linux64/{spec.model_identifier}{PYTHONFMU_SUFFIX}"] = slave_binary
            code = loader.path.read_bytes()
            transforms[binary] = lambda _data: code
        elif wrapper is not None:
            transforms[binary] = lambda _data: slave_binary
        _rewrite_members(built, transforms, extra)
        shutil.move(str(built), target)
    return BuildOutcome(spec.model_identifier, target, True, loader.reason)


def build_all(
    out_dir: Optional[Path] = None, names: Iterable[str] = tuple(FMUS), force: bool = False, loader: bool = True
) -> List[BuildOutcome]:
    """Build the named FMUs (all four by default); loader=False keeps PythonFMU's
    binary as it is (the FMUs then need LD_PRELOAD in non-Python hosts)."""
    out = Path(out_dir or default_fmu_dir())
    with tempfile.TemporaryDirectory(prefix="towfmu_loader_") as tmp:
        compiled = compile_loader(Path(tmp)) if loader else Loader(None, "left out on request (--no-loader)", None)
        return [build_fmu(FMUS[name], out, force, compiled) for name in names]

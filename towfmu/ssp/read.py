"""Read an SSP package of the towing pair back into a SystemDescription (and its experiment)."""

from __future__ import annotations

import atexit
import shutil
import zipfile
from pathlib import Path
from typing import Dict, List, Optional, Tuple
from xml.etree import ElementTree as ET

from towfmu.archives import ArchiveError, check_archive, extract_archive
from towfmu.ssp.common import ANNOTATION_TYPE, SSD_NAME, SspError, _q
from towfmu.ssp.scenario_packages import _EXTRACTED
from towfmu.system import Component, Connection, Guard, SystemDescription


def _cleanup() -> None:
    for d in _EXTRACTED:
        shutil.rmtree(d, ignore_errors=True)
    _EXTRACTED.clear()


atexit.register(_cleanup)


def _parse(data: bytes, what: str) -> ET.Element:
    try:
        return ET.fromstring(data)
    except ET.ParseError as exc:
        raise SspError(f"{what}: not valid XML ({exc})") from None


def _attr(el: ET.Element, name: str, what: str) -> str:
    value = el.get(name)
    if value is None:
        raise SspError(f"{what}: <{el.tag.split('}')[-1]}> has no attribute {name!r}")
    return value


def _read_parameter_set(root: ET.Element, what: str) -> Dict[str, float]:
    if root.tag != _q("ssv:ParameterSet"):
        raise SspError(f"{what}: the root element is not ssv:ParameterSet")
    params: Dict[str, float] = {}
    plist = root.find(_q("ssv:Parameters"))
    for p in plist if plist is not None else ():
        name = _attr(p, "name", what)
        real = p.find(_q("ssv:Real"))
        if real is None:
            raise SspError(f"{what}: parameter {name!r} is not Real (towfmu's FMUs have Real parameters only)")
        params[name] = float(_attr(real, "value", what))
    return params


def _ssd_experiment(root: ET.Element) -> Dict[str, float]:
    """startTime, stopTime and (libcosim's) baseStepSize of the SSD's DefaultExperiment, where given."""
    out: Dict[str, float] = {}
    exp = root.find(_q("ssd:DefaultExperiment"))
    if exp is None:
        return out
    for key in ("startTime", "stopTime"):
        if exp.get(key) is not None:
            out[key] = float(exp.get(key))
    fixed = exp.find(
        f"{_q('ssd:Annotations')}/{_q('ssc:Annotation')}/{_q('osp:Algorithm')}/{_q('osp:FixedStepAlgorithm')}"
    )
    if fixed is not None and fixed.get("baseStepSize") is not None:
        out["stepSize"] = float(fixed.get("baseStepSize"))
    return out


def read_ssp_experiment(path: Path) -> Dict[str, float]:
    """The default experiment of an .ssp: startTime, stopTime, stepSize [L/U] where given."""
    try:
        check_archive(path)
        with zipfile.ZipFile(path) as z:
            return _ssd_experiment(_parse(z.read(SSD_NAME), f"{path}:{SSD_NAME}"))
    except ArchiveError as exc:
        raise SspError(str(exc)) from None
    except (KeyError, zipfile.BadZipFile) as exc:
        raise SspError(f"{path}: {exc}") from None


def read_ssp(path: Path, extract_dir: Optional[Path] = None) -> Tuple[SystemDescription, Path]:
    """(SystemDescription, FMU folder) of an .ssp (a zip) or of an unpacked SSP folder.

    A zip is checked against the archive limits (towfmu.archives: itself and the FMUs in it)
    and extracted to extract_dir (default: a temporary folder removed at exit);
    the FMU folder is where the components' FMUs are, so that
    ``simulate(system, ..., fmu_dir=fmu_dir)`` runs the package. Components must
    reference FMUs as ``<folder>/<model identifier>.fmu``, all in one folder."""
    path = Path(path)
    if path.is_dir():
        root_dir = path
    else:
        try:  # within the archive limits; a failed extraction leaves no folder behind
            check_archive(path, nested=True)
            root_dir = extract_archive(path, extract_dir, prefix="towfmu_ssp_")
        except ArchiveError as exc:
            raise SspError(str(exc) if exc.member else f"{path}: not an SSP archive ({exc.reason})") from None
        if extract_dir is None:
            _EXTRACTED.append(str(root_dir))
    ssd_file = root_dir / SSD_NAME
    if not ssd_file.exists():
        raise SspError(f"{path}: no {SSD_NAME}")
    what = f"{path}:{SSD_NAME}"
    root = _parse(ssd_file.read_bytes(), what)
    if root.tag != _q("ssd:SystemStructureDescription") or root.get("version") != "1.0":
        raise SspError(f"{what}: not an SSP 1.0 SystemStructureDescription")
    sys_el = root.find(_q("ssd:System"))
    if sys_el is None:
        raise SspError(f"{what}: no ssd:System")

    components: Dict[str, Component] = {}
    outputs: List[Tuple[str, str]] = []
    kinds: Dict[str, Dict[str, str]] = {}  # component -> connector -> kind
    fmu_dirs = set()
    elements = sys_el.find(_q("ssd:Elements"))
    for c_el in elements if elements is not None else ():
        if c_el.tag != _q("ssd:Component"):
            continue
        name = _attr(c_el, "name", what)
        source = Path(_attr(c_el, "source", what))
        if source.suffix != ".fmu":
            raise SspError(f"{what}: component {name!r}: source {source} is not an FMU")
        fmu_dirs.add((root_dir / source.parent).resolve())
        params: Dict[str, float] = {}
        for binding in c_el.iterfind(f"{_q('ssd:ParameterBindings')}/{_q('ssd:ParameterBinding')}"):
            if binding.get("source"):
                ssv = root_dir / binding.get("source")
                if not ssv.exists():
                    raise SspError(f"{what}: component {name!r}: parameter file {binding.get('source')} is missing")
                params.update(_read_parameter_set(_parse(ssv.read_bytes(), str(ssv)), str(ssv)))
            else:
                inline = binding.find(f"{_q('ssd:ParameterValues')}/{_q('ssv:ParameterSet')}")
                if inline is not None:
                    params.update(_read_parameter_set(inline, f"{what}: component {name!r}"))
        for con in c_el.iterfind(f"{_q('ssd:Connectors')}/{_q('ssd:Connector')}"):
            kinds.setdefault(name, {})[_attr(con, "name", what)] = con.get("kind", "")
            if con.get("kind") == "output":
                outputs.append((name, _attr(con, "name", what)))
        components[name] = Component(source.stem, params)
    if not components:
        raise SspError(f"{what}: no components")
    if len(fmu_dirs) > 1:
        raise SspError(f"{what}: the FMUs are in more than one folder: {sorted(map(str, fmu_dirs))}")

    connections = []
    conn_el = sys_el.find(_q("ssd:Connections"))
    for c in conn_el if conn_el is not None else ():
        if c.tag != _q("ssd:Connection"):
            continue
        if c.find(_q("ssc:LinearTransformation")) is not None:
            raise SspError(f"{what}: connections with a linear transformation are not supported")
        connections.append(
            Connection(
                (_attr(c, "startElement", what), _attr(c, "startConnector", what)),
                (_attr(c, "endElement", what), _attr(c, "endConnector", what)),
            )
        )

    ann = None
    for a in sys_el.iterfind(f"{_q('ssd:Annotations')}/{_q('ssc:Annotation')}"):
        if a.get("type") == ANNOTATION_TYPE:
            ann = a
    if ann is not None:
        ann = ann.find(_q("towfmu:System"))
    if ann is not None:
        signals = {
            _attr(s, "name", what): (_attr(s, "element", what), _attr(s, "connector", what))
            for s in ann.iterfind(f"{_q('towfmu:Signals')}/{_q('towfmu:Signal')}")
        }
        guards = tuple(
            Guard(
                _attr(g, "element", what),
                _attr(g, "connector", what),
                float(_attr(g, "limit", what)),
                g.get("message", ""),
            )
            for g in ann.iterfind(f"{_q('towfmu:Guards')}/{_q('towfmu:Guard')}")
        )
    else:  # not written by towfmu: record every output connector, no guards
        signals = {f"{inst}.{var}": (inst, var) for inst, var in outputs}
        guards = ()
    system = SystemDescription(
        components,
        tuple(connections),
        signals,
        guards,
        name=sys_el.get("name") or root.get("name") or "system",
    )
    try:
        system.validate()
    except ValueError as exc:
        raise SspError(f"{what}: {exc}") from None
    fmu_dir = fmu_dirs.pop()
    _check_components(system, fmu_dir, kinds)
    return system, fmu_dir


def _check_components(system: SystemDescription, fmu_dir: Path, kinds: Dict[str, Dict[str, str]]) -> None:
    """Each component's FMU is what the SSD says it is (towfmu.master.fmu_instance.check_slot: model
    identifier, GUID, version, the variables the connections, parameters and signals use, and the
    connectors' kinds as causalities); raises FmuMismatchError (exit 1), prints a note for a foreign FMU."""
    from dataclasses import replace

    from towfmu.fmu.catalog import fmu_path
    from towfmu.master.fmu_instance import check_slot, load_fmu, print_note

    guids: Dict[str, str] = {}
    for name in system.components:
        slot = system.slot(name)
        variables = dict(slot.variables)
        for connector, kind in kinds.get(name, {}).items():
            if kind in ("input", "output", "parameter") and not variables.get(connector):
                variables[connector] = (kind,)
        slot = replace(slot, variables=variables)
        path = fmu_path(system.components[name].fmu, fmu_dir)
        directory, md = load_fmu(path)
        note = check_slot(slot, path, directory, md, guids)
        if note is not None:
            print_note(path, note)

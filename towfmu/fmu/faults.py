"""FMUs with a fault added, built from the real scripts: for the fault-containment tests.

Each faulty FMU is the real one (same script, same bundled physics, same model
identifier and variables) with a few lines appended to its script that change one
instance's behaviour from t >= `at` (the time at the start of the failing doStep):

- ``"raise"``: the component's step raises RuntimeError; the FMU's guard turns it
  into fmi2Error with the message logged (what any Python bug in a model does);
- ``"fatal"``: the exception is raised straight out of the slave's do_step, past the
  guard, as an unguarded pythonfmu FMU would: the C wrapper answers fmi2Fatal
  (pythonfmu's own wrapper then crashes on any later call but freeing; towfmu's
  refuses them without touching Python);
- ``"nan"``: fmi2GetReal returns NaN for one output (`output`, by default y, y,
  gamma, delta) with status fmi2OK, as a careless FMU would;
- ``"hang"``: the doStep never returns (a busy loop).

The faulty script gets its own module and physics package names
(``towfmu_<fmu>_fault_<kind>``), so that it never shares Python modules with the
real FMU loaded in the same process; its FMU file keeps the real name
(``LeadingHull.fmu``...), so a system description finds it unchanged.

    from towfmu.fmu.faults import build_fault_set
    fmu_dir = build_fault_set("Towline", "raise", tmp_path)   # four FMUs, the Towline faulty
    Execution(towing_pair(scenario), fmu_dir=fmu_dir)
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path
from typing import Optional

from towfmu.fmu.build import build_all, build_fmu
from towfmu.fmu.catalog import FMUS, FmuSpec
from towfmu.fmu.loader import compile_loader

KINDS = ("raise", "fatal", "nan", "hang")
DEFAULT_OUTPUT = {"LeadingHull": "y", "TrailingHull": "y", "MiddleHull": "y", "Towline": "gamma", "Controller": "delta"}

_INJECTION = """

# --- fault injected by towfmu.fmu.faults: {kind!r} at t >= {at!r} (output {output!r}) ---
def _towfmu_inject_fault(slave, kind={kind!r}, at={at!r}, output={output!r}):
    core = slave.fmi_core
    if kind in ("raise", "hang"):
        step = core._step

        def faulty_step(h):
            t = core.time  # the start of this step
            if t >= at:
                if kind == "raise":
                    raise RuntimeError(f"injected fault: {{type(slave).__name__}} raises at t = {{t:g}}")
                while True:
                    pass
            return step(h)

        core._step = faulty_step
    elif kind == "fatal":
        do_step = slave.do_step

        def unguarded_do_step(t, h):
            if t >= at:
                raise RuntimeError(f"injected fault: an exception out of {{type(slave).__name__}}.do_step at t = {{t:g}}")
            return do_step(t, h)

        slave.do_step = unguarded_do_step
    elif kind == "nan":
        get_real = slave.get_real
        target = next(vr for vr, spec in core.by_vr.items() if spec.name == output)

        def nan_get_real(vrs):
            values = get_real(vrs)
            if core.time >= at and isinstance(values, list):
                values = [float("nan") if vr == target else x for vr, x in zip(vrs, values)]
            return values

        slave.get_real = nan_get_real


_towfmu_original_init = {cls}.__init__


def _towfmu_faulty_init(self, **kwargs):
    _towfmu_original_init(self, **kwargs)
    _towfmu_inject_fault(self)


{cls}.__init__ = _towfmu_faulty_init
"""


def faulty_spec(name: str, kind: str, source_dir: Path, at: float = 5.0, output: Optional[str] = None) -> FmuSpec:
    """Write the faulty script of FMU `name` into source_dir; return its FmuSpec."""
    if name not in FMUS:
        raise ValueError(f"unknown FMU {name!r}; one of {', '.join(FMUS)}")
    if kind not in KINDS:
        raise ValueError(f"unknown fault {kind!r}; one of {', '.join(KINDS)}")
    spec = FMUS[name]
    output = output or DEFAULT_OUTPUT[name]
    if output not in {v.name for v in spec.component().variables() if v.causality == "output"}:
        raise ValueError(f"{name} has no output {output!r}")
    module = f"{spec.script.stem}_fault_{kind}"
    package = f"{module}_physics"
    text = spec.script.read_text()
    text = re.sub(rf"\b{re.escape(spec.physics_package)}\b", package, text)
    text += _INJECTION.format(kind=kind, at=float(at), output=output, cls=name)
    source_dir.mkdir(parents=True, exist_ok=True)
    script = source_dir / f"{module}.py"
    script.write_text(text)
    return FmuSpec(spec.model_identifier, script, package, spec.component)


def build_faulty_fmu(
    name: str, kind: str, out_dir: Path, at: float = 5.0, output: Optional[str] = None, force: bool = False
) -> Path:
    """Build FMU `name` with fault `kind` from t >= at into out_dir/<name>.fmu; returns its path.
    Rebuilt only when its sources changed (as build_all)."""
    out_dir = Path(out_dir)
    spec = faulty_spec(name, kind, out_dir / "fault_sources", at, output)
    with tempfile.TemporaryDirectory(prefix="towfmu_loader_") as tmp:  # as build_all: hosts without Python too
        return build_fmu(spec, out_dir, force=force, loader=compile_loader(Path(tmp))).path


def build_fault_set(faulty: str, kind: str, out_dir: Path, at: float = 5.0, output: Optional[str] = None) -> Path:
    """out_dir with all four FMUs, `faulty` with fault `kind`, the others the real ones.
    Pass it as fmu_dir to towfmu.master.Execution (or as $TOWFMU_FMU_DIR to a run)."""
    out_dir = Path(out_dir)
    build_all(out_dir, names=[n for n in FMUS if n != faulty])
    build_faulty_fmu(faulty, kind, out_dir, at, output)
    return out_dir

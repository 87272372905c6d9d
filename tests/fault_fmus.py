"""FMUs with a fault injected, built from the real scripts in towfmu/fmu/sources.

``build_fault_dir(out_dir, identifier, fault, at)`` writes the four FMUs into ``out_dir``: the
three others copied from the built ones, ``identifier`` rebuilt from its real script with a
fault patched into the start of its ``do_step``:

- ``raise``: a Python exception once ``current_time >= at`` (pythonfmu: fmi2Fatal, or fmi2Error
  once the FMUs answer like FMI 2.0 says);
- ``nan``: from ``at`` on the FMU's outputs are NaN (the Towline's length is set to NaN, the
  Controller's gains, a hull's state y);
- ``hang``: a step that never ends once ``current_time >= at``;
- ``sleep``: a step that sleeps for an hour once ``current_time >= at`` (``time.sleep``: a hung
  FMU that waits, as on a lock or a socket, rather than computes);
- ``stubborn``: as ``sleep``, but the step catches every exception and sleeps on (what a step
  stuck in native code looks like to the watchdog);
- ``fail``: ``do_step`` returns False (fmi2Discard/fmi2Error with a log message) from ``at`` on;
- ``error``: a fault the FMU answers with fmi2Error (towfmu.fmu.faults' guarded "raise"),
  else ``fail``.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

from towfmu.fmu.build import build_fmu
from towfmu.fmu.catalog import FMUS

FAULTS = ("raise", "nan", "hang", "sleep", "stubborn", "fail")

_NAN_LINES = {
    "Towline": "self.model.length = float('nan')",
    "Controller": "self.model.k_psi = self.model.k_v = self.model.k_r = self.model.k_y = float('nan')",
    "LeadingHull": "self.model.y = float('nan')",
    "TrailingHull": "self.model.y = float('nan')",
    "MiddleHull": "self.model.y = float('nan')",
}


def _fault_lines(identifier: str, fault: str, at: float) -> list[str]:
    cond = f"if current_time >= {at!r}:"
    if fault == "raise":
        body = [f"raise RuntimeError('injected fault in {identifier} at t = %g' % current_time)"]
    elif fault == "nan":
        body = [_NAN_LINES[identifier]]
    elif fault == "hang":
        body = ["while True:", "    pass"]
    elif fault == "fail":
        body = [f"self.log('injected failure in {identifier} at t = %g' % current_time)", "return False"]
    else:
        raise ValueError(f"unknown fault {fault!r}; known: {FAULTS}")
    return [cond] + [f"    {line}" for line in body]


#: "sleep": the FMU's step (its FmiCore's, which the slave's do_step calls) sleeps from t >= at.
_SLEEP_INJECTION = """

# --- fault injected by tests/fault_fmus.py: a step that sleeps an hour from t >= {at!r} ---
_towfmu_real_init = {cls}.__init__


def _towfmu_sleepy_init(self, **kwargs):
    _towfmu_real_init(self, **kwargs)
    core = self.fmi_core
    step = core._step

    def sleepy_step(h):
        if core.time >= {at!r}:
            import time

            while True:
                try:
                    time.sleep(3600.0)
                except Exception:
                    if not {stubborn!r}:
                        raise
        return step(h)

    core._step = sleepy_step


{cls}.__init__ = _towfmu_sleepy_init
"""


def patched_script(identifier: str, fault: str, at: float) -> str:
    """The text of the FMU's real script with the fault at the start of do_step ("sleep": in the
    step its do_step runs)."""
    text = FMUS[identifier].script.read_text(encoding="utf-8")
    if fault in ("sleep", "stubborn"):
        return text + _SLEEP_INJECTION.format(at=float(at), cls=identifier, stubborn=fault == "stubborn")
    marker = "    def do_step(self, current_time, step_size):\n"
    if marker not in text:
        raise RuntimeError(f"{identifier}: no do_step to patch")
    lines = "".join(f"        {line}\n" for line in _fault_lines(identifier, fault, at))
    return text.replace(marker, marker + lines, 1)


def build_fault_dir(out_dir: Path, good_dir: Path, identifier: str, fault: str, at: float = 5.0) -> Path:
    """``out_dir`` with the four FMUs, ``identifier`` carrying ``fault`` from t = ``at``.

    Where the package has its own builder (towfmu.fmu.faults, with the FMI-correct FMUs),
    "raise", "nan" and "hang" come from it ("raise" as its unguarded "fatal": an exception out
    of do_step); "fail" is always patched here."""
    try:
        from towfmu.fmu import faults
    except ImportError:
        faults = None
    kind = {"raise": "fatal", "nan": "nan", "hang": "hang", "error": "raise"}.get(fault)
    if faults is not None and kind in getattr(faults, "KINDS", ()):
        return faults.build_fault_set(identifier, kind, Path(out_dir), at=at)
    if fault == "error":  # today's FMUs: a step that fails (fmi2Discard) stands for it
        fault = "fail"
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for name in FMUS:
        if name != identifier:
            shutil.copy2(Path(good_dir) / f"{name}.fmu", out_dir / f"{name}.fmu")
    src = out_dir / "src"
    src.mkdir(exist_ok=True)
    spec = FMUS[identifier]
    # A module name of its own: pythonfmu imports the script by its file name into the host's
    # interpreter, where the fault-free script of the same name may be imported already.
    tag = f"{fault}_{str(at).replace('.', 'p').replace('-', 'm')}"
    script = src / f"{spec.script.stem}_fault_{tag}.py"
    script.write_text(patched_script(identifier, fault, at), encoding="utf-8")
    build_fmu(dataclasses.replace(spec, script=script), out_dir, force=True)
    shutil.rmtree(src)
    return out_dir

"""The scenarios and study specs shipped with towfmu, and what a scenario name means.

They are package data, in one place: ``towfmu/data/scenarios/*.json`` (scenarios) and
``towfmu/data/scenarios/studies/*.json`` (study specs). In a checkout the top-level
``scenarios/`` is a symbolic link to that folder, so ``scenarios/unstable.json`` and the bundled
scenario ``unstable`` are the same file, installed or not.

Wherever a scenario file is expected, a bare name (no folder, no suffix: ``unstable``) that is not
an existing file means the bundled scenario of that name; likewise a study spec's name
(``appendix_i``) means the bundled spec.
"""

from __future__ import annotations

from pathlib import Path

from towfmu.errors import ScenarioError

__all__ = [
    "BUNDLED_SCENARIOS_DIR",
    "BUNDLED_DESIGNS_DIR",
    "BUNDLED_SPECS_DIR",
    "bundled_designs",
    "bundled_scenarios",
    "bundled_specs",
    "resolve_scenario_path",
    "resolve_design_path",
    "resolve_spec_path",
]

#: The bundled scenarios (package data).
BUNDLED_SCENARIOS_DIR = Path(__file__).resolve().parents[1] / "data" / "scenarios"
#: The bundled study specs (package data).
BUNDLED_SPECS_DIR = BUNDLED_SCENARIOS_DIR / "studies"
#: The bundled autopilot design specs (package data).
BUNDLED_DESIGNS_DIR = BUNDLED_SCENARIOS_DIR / "design"


def bundled_scenarios() -> dict[str, Path]:
    """The bundled scenarios, name -> file, sorted by name."""
    return {p.stem: p for p in sorted(BUNDLED_SCENARIOS_DIR.glob("*.json"))}


def bundled_specs() -> dict[str, Path]:
    """The bundled study specs (sweeps, regions), name -> file, sorted by name."""
    return {p.stem: p for p in sorted(BUNDLED_SPECS_DIR.glob("*.json"))}


def bundled_designs() -> dict[str, Path]:
    """The bundled autopilot design specs, name -> file, sorted by name."""
    return {p.stem: p for p in sorted(BUNDLED_DESIGNS_DIR.glob("*.json"))}


def _is_bare_name(ref: str) -> bool:
    return bool(ref) and Path(ref).name == ref and not Path(ref).suffix and ref not in (".", "..")


def _resolve(ref: str | Path, bundled: dict[str, Path], what: str) -> Path:
    path = Path(ref)
    if isinstance(ref, Path) or path.is_file() or not _is_bare_name(str(ref)):
        return path
    if str(ref) in bundled:
        return bundled[str(ref)]
    names = ", ".join(bundled) or "none"
    raise ScenarioError(str(ref), f"no such file, nor a bundled {what} of that name (bundled: {names})")


def resolve_scenario_path(ref: str | Path) -> Path:
    """The file a scenario reference names: an existing file or any path as given (the reader
    reports a missing one), else a bare name (``"unstable"``) of a bundled scenario.

    A :class:`~pathlib.Path` is always taken as a path. Raises :class:`ScenarioError` for a bare
    name that is neither a file nor a bundled scenario, listing the bundled ones.
    """
    return _resolve(ref, bundled_scenarios(), "scenario")


def resolve_spec_path(ref: str | Path) -> Path:
    """As :func:`resolve_scenario_path`, for study specs (``"appendix_i"`` -> the bundled spec)."""
    return _resolve(ref, bundled_specs(), "study spec")


def resolve_design_path(ref: str | Path) -> Path:
    """As :func:`resolve_scenario_path`, for design specs (``"unstable_tc12"`` -> the bundled spec)."""
    return _resolve(ref, bundled_designs(), "design spec")

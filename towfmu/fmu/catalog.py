"""The FMUs (the pair's four and a chain's middle hull): which script builds each, and where the built files live.

This is the one list of the FMUs; build.py, the system description and the
tests all read it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, Optional

from towfmu._version import __version__
from towfmu.physics import components

PACKAGE_DIR = Path(__file__).resolve().parents[1]  # towfmu/
SOURCES_DIR = Path(__file__).resolve().parent / "sources"
PHYSICS_DIR = PACKAGE_DIR / "physics"


@dataclass(frozen=True)
class FmuSpec:
    """model_identifier: the FMU's name (and file stem); script: its pythonfmu
    script in fmu/sources/; physics_package: the name its bundled copy of
    towfmu/physics has inside the FMU; component: makes the plain-Python
    component whose variables the FMU exposes."""

    model_identifier: str
    script: Path
    physics_package: str
    component: Callable[[], object]


def _spec(identifier: str, module: str, component: Callable[[], object]) -> FmuSpec:
    return FmuSpec(identifier, SOURCES_DIR / f"{module}.py", f"{module}_physics", component)


FMUS: Dict[str, FmuSpec] = {
    "TrailingHull": _spec("TrailingHull", "towfmu_trailing_hull", components.trailing_hull),
    "LeadingHull": _spec("LeadingHull", "towfmu_leading_hull", components.leading_hull),
    "Towline": _spec("Towline", "towfmu_towline", components.Towline),
    "Controller": _spec("Controller", "towfmu_controller", components.Controller),
    # A chain's towed ship that tows the next (issue 20); the pair uses the four above only.
    "MiddleHull": _spec("MiddleHull", "towfmu_middle_hull", components.middle_hull),
}


def checkout_root() -> Optional[Path]:
    """The repository when towfmu runs from a checkout (``build_fmus.py`` and ``pyproject.toml``
    beside the package, as with ``PYTHONPATH=.`` or an editable install), else None (installed)."""
    root = PACKAGE_DIR.parent
    if (root / "build_fmus.py").is_file() and (root / "pyproject.toml").is_file():
        return root
    return None


def user_fmu_dir() -> Path:
    """The user's cache folder for this version's FMUs, for an installed towfmu: on Linux
    ``$XDG_CACHE_HOME/towfmu/fmus/<version>`` (default ``~/.cache/...``), on macOS
    ``~/Library/Caches/towfmu/...``, on Windows ``%LOCALAPPDATA%\\towfmu\\Cache\\...``."""
    from platformdirs import user_cache_path

    return user_cache_path("towfmu", appauthor=False) / "fmus" / __version__


def default_fmu_dir() -> Path:
    """Where the FMUs are built and looked for: ``$TOWFMU_FMU_DIR`` if set, else the repository's
    ``fmus/`` when running from a checkout, else :func:`user_fmu_dir`."""
    env = os.environ.get("TOWFMU_FMU_DIR")
    if env:
        return Path(env)
    root = checkout_root()
    if root is not None:
        return root / "fmus"
    return user_fmu_dir()


def build_command() -> str:
    """The command that builds the FMUs here: ``python build_fmus.py`` in a checkout, else
    ``towfmu build`` (for the hints of "FMU not found" errors)."""
    return "python build_fmus.py" if checkout_root() is not None else "towfmu build"


def fmu_path(identifier: str, fmu_dir: Optional[Path] = None) -> Path:
    """Path of the built FMU file."""
    return Path(fmu_dir or default_fmu_dir()) / f"{identifier}.fmu"

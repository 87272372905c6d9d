"""Quantities with units in study and design specs whose base scenario is SI.

A dimensional value of a sweep, region or design spec may be written ``"120 kN"``, ``"150 m"``,
``"14 s"``, ``"35 deg"`` when the spec's base is an SI scenario; :func:`read_quantities` turns each
into the plain SI number it stands for (the unit of the parameter's kind,
:data:`towfmu.physics.units.PARAMETER_KINDS`) before the spec's reader sees it, so a string and the
plain number give the same study. With a nondimensional base a unit is refused (one line naming the
field). Prime ship coefficients take plain numbers. The design envelope's ``speed`` of an SI base
is the tow's speed in m/s (``"5 kn"`` accepted; towfmu.studies.design_spec converts it to the
ships' u = speed / U).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, Optional

from towfmu.errors import ScenarioError
from towfmu.physics.units import PARAMETER_KINDS
from towfmu.scenario.quantities import quantity_tree
from towfmu.studies.parameters import parameter

__all__ = ["base_is_si", "read_quantities"]

#: Parameters whose SI value a spec may write with a unit (the others take plain numbers).
_WITH_UNITS = ("tension", "length", "xp1", "xp2", "tc")
#: The design spec's envelope entries and effort limits, by kind.
_ENVELOPE_KINDS = {"tension": "force", "length": "length", "attachment_leading": "length",
                   "attachment_trailing": "length", "speed": "speed"}  # fmt: skip
_EFFORT_KINDS = {"pole_placement_time_constant": "time", "angle": "angle"}


def base_is_si(data: Mapping[str, Any], base_dir: Optional[Path]) -> bool:
    """True if the spec's ``base`` is an SI scenario (False if it cannot be read: the spec's reader
    reports that)."""
    from towfmu.studies.spec import base_scenario_dict  # spec.py calls read_quantities: import on use

    try:
        d, _ = base_scenario_dict(data.get("base"), base_dir)
    except ScenarioError:
        return False
    return isinstance(d, Mapping) and d.get("units") == "SI"


def _kind(name: Any) -> Optional[str]:
    try:
        p = parameter(name)
    except ScenarioError:
        return None  # the spec's reader names the unknown parameter
    return PARAMETER_KINDS[p.name] if p.name in _WITH_UNITS else None


def read_quantities(data: Any, base_dir: Optional[Path] = None) -> Any:
    """The spec with its strings with units read into plain SI numbers (a copy; ``data`` unchanged).
    Raises ScenarioError naming the field (a wrong dimension, a unit with a nondimensional base)."""
    if not isinstance(data, Mapping):
        return data
    if not _has_strings(data):
        return data
    si = base_is_si(data, base_dir)
    out = type(data)(data)
    if hasattr(data, "duplicates"):
        out.duplicates = data.duplicates  # type: ignore[attr-defined]
    for key in ("vary", "x", "y"):
        axis = data.get(key)
        if isinstance(axis, Mapping) and "parameter" in axis:
            out[key] = quantity_tree(axis, _kind(axis["parameter"]), key, si=si)
    for key in ("family", "series", "fixed"):
        block = data.get(key)
        if isinstance(block, Mapping):
            out[key] = type(block)({k: quantity_tree(v, _kind(k), f"{key}.{k}", si=si) for k, v in block.items()})
    env = data.get("envelope")
    if isinstance(env, Mapping):
        out["envelope"] = type(env)({
            k: quantity_tree(v, _ENVELOPE_KINDS.get(k), f"envelope.{k}", si=si) if k != "uncertainty" else v
            for k, v in env.items()
        })  # fmt: skip
    effort = data.get("effort")
    if isinstance(effort, Mapping):
        out["effort"] = type(effort)(
            {k: quantity_tree(v, _EFFORT_KINDS.get(k), f"effort.{k}", si=si) for k, v in effort.items()}
        )
    return out


def _has_strings(value: Any, depth: int = 0) -> bool:
    if isinstance(value, str):
        return True
    if depth > 4:
        return False
    if isinstance(value, Mapping):
        return any(_has_strings(v, depth + 1) for k, v in value.items() if k not in ("base", "name", "description",
                                                                                       "study", "method", "root", "solver", "parameter", "uncertainty", "extraction"))  # fmt: skip
    if isinstance(value, list):
        return any(_has_strings(v, depth + 1) for v in value)
    return False

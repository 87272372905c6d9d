"""Scenario packages: a scenario's towing pair as an .ssp, and the bundled scenarios' packages."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import List, Optional, Sequence

from towfmu.fmu.catalog import default_fmu_dir
from towfmu.ssp.write import ssp_bytes


@dataclass(frozen=True)
class SspOutcome:
    """One package written (or found up to date) by :func:`write_scenario_packages`."""

    name: str
    path: Path
    written: bool  # False: the file already held exactly these bytes


def scenario_ssp_bytes(scenario, fmu_dir: Optional[Path] = None) -> bytes:
    """The .ssp of a scenario: its towing pair or chain (:func:`towfmu.system.towing_chain`), stop
    time and step size."""
    from towfmu.system import towing_chain

    sim = scenario.simulation
    return ssp_bytes(
        towing_chain(scenario),
        fmu_dir,
        0.0,
        sim.stop_time,
        sim.step_size,
        description=scenario.description,
    )


def write_scenario_packages(
    scenario_files: Sequence[Path],
    out_dir: Optional[Path] = None,
    fmu_dir: Optional[Path] = None,
) -> List[SspOutcome]:
    """Write ``<out_dir>/<scenario name>.ssp`` for each scenario file (out_dir and fmu_dir
    default to the FMU folder), skipping those whose file already holds the same bytes."""
    from towfmu.scenario import load_scenario

    fmu_dir = Path(fmu_dir or default_fmu_dir())
    out_dir = Path(out_dir or fmu_dir)
    outcomes = []
    for file in scenario_files:
        scenario = load_scenario(file)
        data = scenario_ssp_bytes(scenario, fmu_dir)
        target = out_dir / f"{scenario.name}.ssp"
        if target.exists() and target.read_bytes() == data:
            outcomes.append(SspOutcome(scenario.name, target, False))
            continue
        out_dir.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(target.name + ".tmp")
        tmp.write_bytes(data)
        tmp.replace(target)
        outcomes.append(SspOutcome(scenario.name, target, True))
    return outcomes


# -- reading ----------------------------------------------------------------------------------------
_EXTRACTED: List[str] = []

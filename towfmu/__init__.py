"""towfmu: will two ships in close-proximity towing hold a straight course, and why not?

The sway and yaw of a leading ship with a rudder and a full-state feedback autopilot, a trailing
ship and the towline between them, as four FMI 2.0 co-simulation FMUs, with a co-simulation master,
a linearised-model extractor, the thesis' closed form, stability regions and the nonlinear analysis.

The API (each name is imported when first used, so ``import towfmu`` stays fast)::

    import towfmu

    run = towfmu.simulate("unstable", stop_time=50)             # time series; run["y1"], run.to_pandas()
    lin = towfmu.linearize("unstable", loop="open")             # A, B, C, D; lin.to_control()
    region = towfmu.stability_region("appendix_l")              # a bundled study spec by name

Every result says its ``units``, has ``to_json_dict()``, ``to_pandas()``, a short repr, an HTML
table in a notebook and (where natural) ``plot()``. The state orders: see :mod:`towfmu.api`.

Layout (lower layers never import higher ones; checked by import-linter):

- ``physics/``   ship data and the nonlinear equations, standard library only, bundled into the FMUs
- ``control/``   the leading ship's linear plant and the autopilot gains (pole placement)
- ``scenario/``  the scenario format and its validation
- ``fmu/``, ``system.py``  the FMU catalog, build and sources; the coupled system as data
- ``master/``    the co-simulation master on fmpy (algorithms, coupling, observers, execution)
- ``engines/``, ``ssp/``, ``linear/``, ``studies/``, ``nonlinear/``, ``output/``  the analyses
- ``api.py``     these functions; ``cli/`` the ``towfmu`` command line
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from towfmu._version import __version__

if TYPE_CHECKING:  # the names, for type checkers (at run time each is imported when first used)
    from towfmu.api import (
        Session,
        build_fmus,
        clarke_coefficients,
        design_autopilot,
        export_ssp,
        hopf_points,
        limit_cycle,
        linearize,
        load_scenario,
        load_study,
        simulate,
        stability_region,
        stability_report,
        sweep,
        uncertainty,
    )
    from towfmu.errors import (
        FieldError,
        FmuMissingError,
        ParameterError,
        ScenarioError,
        SimulationError,
        TowfmuError,
    )
    from towfmu.linear.eigen import EigenAnalysis
    from towfmu.linear.extract import LinearModel
    from towfmu.linear.stability import StabilityReport
    from towfmu.master.execution import SimulationResult
    from towfmu.names import GAIN_NAMES, MASTER_NAMES, SIGNAL_NAMES, STATE_NAMES, STATE_ORDER
    from towfmu.nonlinear.cycle import LimitCycleResult
    from towfmu.nonlinear.normal_form import HopfPoint, HopfPoints
    from towfmu.physics.clarke import CLARKE_SCATTER
    from towfmu.physics.ships import SHIPS, ShipData
    from towfmu.physics.units import Scale, Units
    from towfmu.scenario import Scenario
    from towfmu.studies.clarke_trust import clarke_probability
    from towfmu.studies.design import DesignResult
    from towfmu.studies.region import RegionResult
    from towfmu.studies.sweep import SweepResult
    from towfmu.studies.uncertainty import UncertaintyResult

#: public name -> module it lives in
_EXPORTS = {
    # the API (towfmu.api)
    **{
        name: "towfmu.api"
        for name in (
            "load_scenario",
            "simulate",
            "linearize",
            "stability_report",
            "load_study",
            "sweep",
            "stability_region",
            "design_autopilot",
            "limit_cycle",
            "hopf_points",
            "build_fmus",
            "export_ssp",
            "clarke_coefficients",
            "uncertainty",
            "Session",
        )
    },
    # data and results
    "Scenario": "towfmu.scenario",
    "ShipData": "towfmu.physics.ships",
    "SHIPS": "towfmu.physics.ships",
    "SimulationResult": "towfmu.master.execution",
    "LinearModel": "towfmu.linear.extract",
    "EigenAnalysis": "towfmu.linear.eigen",
    "StabilityReport": "towfmu.linear.stability",
    "SweepResult": "towfmu.studies.sweep",
    "DesignResult": "towfmu.studies.design",
    "RegionResult": "towfmu.studies.region",
    "LimitCycleResult": "towfmu.nonlinear.cycle",
    "HopfPoint": "towfmu.nonlinear.normal_form",
    "HopfPoints": "towfmu.nonlinear.normal_form",
    "UncertaintyResult": "towfmu.studies.uncertainty",
    "Units": "towfmu.physics.units",
    "Scale": "towfmu.physics.units",
    "CLARKE_SCATTER": "towfmu.physics.clarke",
    "clarke_probability": "towfmu.studies.clarke_trust",
    # names shared by every layer
    "STATE_ORDER": "towfmu.names",
    "STATE_NAMES": "towfmu.names",
    "SIGNAL_NAMES": "towfmu.names",
    "GAIN_NAMES": "towfmu.names",
    "MASTER_NAMES": "towfmu.names",
    # errors
    "TowfmuError": "towfmu.errors",
    "FieldError": "towfmu.errors",
    "ScenarioError": "towfmu.errors",
    "ParameterError": "towfmu.errors",
    "SimulationError": "towfmu.errors",
    "FmuMissingError": "towfmu.errors",
}

__all__ = [
    "__version__",
    "CLARKE_SCATTER",
    "DesignResult",
    "EigenAnalysis",
    "FieldError",
    "FmuMissingError",
    "GAIN_NAMES",
    "HopfPoint",
    "HopfPoints",
    "LimitCycleResult",
    "LinearModel",
    "MASTER_NAMES",
    "ParameterError",
    "RegionResult",
    "SHIPS",
    "SIGNAL_NAMES",
    "STATE_NAMES",
    "STATE_ORDER",
    "Scale",
    "Scenario",
    "ScenarioError",
    "Session",
    "ShipData",
    "SimulationError",
    "SimulationResult",
    "StabilityReport",
    "SweepResult",
    "TowfmuError",
    "UncertaintyResult",
    "Units",
    "build_fmus",
    "clarke_coefficients",
    "clarke_probability",
    "design_autopilot",
    "export_ssp",
    "hopf_points",
    "limit_cycle",
    "linearize",
    "load_scenario",
    "load_study",
    "simulate",
    "stability_region",
    "stability_report",
    "sweep",
    "uncertainty",
]
assert sorted(__all__[1:]) == sorted(_EXPORTS), "__all__ and _EXPORTS name the same things"


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'towfmu' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # next time without __getattr__
    return value


def __dir__() -> list[str]:
    return sorted(__all__)

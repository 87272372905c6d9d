"""towfmu: will two ships in close-proximity towing hold a straight course, and why not?

The sway and yaw of a leading ship with a rudder and a full-state feedback autopilot, a trailing
ship and the towline between them, as four FMI 2.0 co-simulation FMUs, with a co-simulation master,
a linearised-model extractor, the thesis' closed form, stability regions and the nonlinear analysis.

The API (each name is imported when first used, so ``import towfmu`` stays fast)::

    import towfmu

    run = towfmu.simulate("scenarios/unstable.json", stop_time=50)      # time series
    lin = towfmu.linearize("scenarios/unstable.json", method="cosim")  # 8x8 Jacobian, eigenvalues
    region = towfmu.stability_region("scenarios/studies/appendix_l.json")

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
from typing import Any

from towfmu._version import __version__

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

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'towfmu' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # next time without __getattr__
    return value


def __dir__() -> list[str]:
    return sorted(__all__)

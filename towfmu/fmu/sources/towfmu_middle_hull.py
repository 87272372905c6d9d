"""FMU MiddleHull: sway and yaw of a towed ship in the middle of a chain (Kaimalino by default), under the line ahead and the line astern.

Bundled with it is a copy of towfmu/physics, as the package towfmu_middle_hull_physics;
this script only connects towfmu_middle_hull_physics.components.Hull to pythonfmu
through fmi_variables.attach (which answers every FMI call as FMI 2.0 says).
"""

from pythonfmu import Fmi2Slave
from towfmu_middle_hull_physics.components import middle_hull
from towfmu_middle_hull_physics.fmi_variables import attach, state_from_bytes, state_to_bytes


class MiddleHull(Fmi2Slave):
    author = "towfmu developers"
    description = "A chain's middle ship, towed and towing: nonlinear sway and yaw under the lines ahead and astern (thesis eqs. 2, 3, 8, 9)"
    license = "MIT"
    version = "0.1.0"

    def __init__(self, **kwargs):
        fmi_status = kwargs.pop("fmi_status", False)  # passed by towfmu's C wrapper: statuses as integers
        super().__init__(**kwargs)
        self.model = model = middle_hull()
        attach(self, model, fmi_status=fmi_status)

    # attach() binds every FMI entry point pythonfmu calls (do_step, get/set_*, setup_experiment,
    # enter/exit_initialization_mode, terminate, get/set FMU state) on the instance to an FmiCore:
    # the FMI 2.0 state machine, the checks, and no exception ever out of the FMU.
    # do_step is here only because pythonfmu's Fmi2Slave declares it abstract.
    def do_step(self, current_time, step_size):
        return self.fmi_core.do_step(current_time, step_size)

    _fmu_state_to_bytes = state_to_bytes
    _fmu_state_from_bytes = state_from_bytes

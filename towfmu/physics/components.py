"""The four co-simulation components as plain Python objects.

Each class holds one FMU's parameters, held inputs and states, and knows how
to initialise, step, and save/restore itself; ``variables()`` lists its FMI
interface as plain data (name, causality, variability, description, unit,
and for outputs the inputs they feed through from). The FMU scripts in
``towfmu/fmu/sources`` only register these variables with pythonfmu and
forward the FMI calls, so the physics stays in this package.

Units: every variable is SI (m, s, rad, N); the hull coefficients are prime
(nondimensional) and the hull's L, U, rho give their scale. A hull integrates
the nondimensional equations underneath: its step converts through
:mod:`towfmu.physics.units` (factors exactly 1 for L = 1, U = 1, rho = 2).
The towline and controller equations are dimensionally homogeneous: they
need no scale.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from operator import itemgetter
from typing import List, Optional, Sequence, Tuple

from .descriptions import HULL_COEFFICIENTS, HULL_SCALE, HULL_STATES, RATE_UNITS, RUDDER_COEFFICIENTS
from .equations import LEADING, MIDDLE, TRAILING, hull_coefficients, rudder_command, towline_sin_gamma
from .integration import advance_hull, advance_middle_hull, hull_rates, middle_hull_rates, substep_count
from .ships import KAIMALINO, SLICE, ShipData
from .units import Scale

MAX_SUBSTEPS = 20_000  # a doStep needing more RK4 substeps is refused (fmi2Discard) before any work


#: The hull's rate outputs, in the order Hull.rates() returns them.
_RATE_OUTPUTS = tuple(f"{s}_dot" for s in HULL_STATES)


class StepRefused(Exception):
    """A communication step the component will not take as asked (fmi2Discard): nothing changed."""


@dataclass(frozen=True)
class VariableSpec:
    """One FMI variable: causality in {parameter, input, output};
    variability in {fixed, tunable, continuous, discrete}; type 'Real',
    'Integer' or 'Boolean'; depends_on lists, for an output, the inputs it
    depends on directly (feedthrough), () for none; derivative_of names the
    variable this one is the time derivative of ("" for none: the model
    description's ``derivative`` attribute, which a master may use to
    extrapolate that variable across a step)."""

    name: str
    causality: str
    description: str
    unit: str = "1"
    variability: str = "continuous"
    type: str = "Real"
    depends_on: Tuple[str, ...] = ()
    derivative_of: str = ""


def _param(name: str, description: str, unit: str = "1") -> VariableSpec:
    return VariableSpec(name, "parameter", description, unit, "fixed")


class Hull:
    """One hull: states (v, r, psi, y); inputs tension, gamma (and delta with a rudder).

    role: LEADING (towline attached `attachment` = xp1 aft of amidships, rudder)
    or TRAILING (towline attached `attachment` = xp2 forward of amidships), or MIDDLE
    (a chain's towed ship that tows the next: the line ahead on tension, gamma at `attachment`
    forward of amidships, the line astern on tension_astern, gamma_astern at
    `attachment_astern` aft of amidships; no rudder).
    """

    def __init__(self, role: str, ship: ShipData) -> None:
        if role not in (LEADING, TRAILING, MIDDLE):
            raise ValueError(f"role must be {LEADING!r}, {TRAILING!r} or {MIDDLE!r}")
        self.role = role
        self.has_rudder = role == LEADING
        for name in HULL_COEFFICIENTS:
            setattr(self, name, getattr(ship, name))
        if self.has_rudder:
            self.Ydelta, self.Ndelta = ship.Ydelta, ship.Ndelta
        # The scale of the prime coefficients; the defaults are the thesis' nondimensional case.
        self.L, self.U, self.rho = 1.0, 1.0, 2.0
        self.attachment = 0.5  # [m]
        self.max_substep = 0.01  # [s]
        self._stepping = False  # True once initialisation is over
        self.v_start = self.r_start = self.psi_start = self.y_start = 0.0
        self.tension = 0.0
        self.gamma = 0.0
        self.delta = 0.0
        if role == MIDDLE:
            self.attachment_astern = 0.5  # [m]
            self.tension_astern = 0.0
            self.gamma_astern = 0.0
        self.v = self.r = self.psi = self.y = 0.0
        self._c = None
        self._f: Tuple[float, ...] = ()
        self._unit = True
        self._last_step = (math.nan, 0)  # (step size, substeps) of the last step

    # Until stepping starts, a start value is also the state: the outputs an importer
    # reads in initialisation mode follow the *_start parameters it has just set.
    def _start_property(state: str):  # noqa: N805 - a property factory used in the class body
        def get(self) -> float:
            return self.__dict__[f"_{state}_start"]

        def set(self, value: float) -> None:
            self.__dict__[f"_{state}_start"] = value
            if not self.__dict__.get("_stepping", False):
                setattr(self, state, value)

        return property(get, set)

    v_start = _start_property("v")
    r_start = _start_property("r")
    psi_start = _start_property("psi")
    y_start = _start_property("y")
    del _start_property

    def variables(self) -> List[VariableSpec]:
        where = "aft" if self.role == LEADING else "forward"
        middle = self.role == MIDDLE
        ahead = " of the line ahead" if middle else ""
        specs = [_param(n, d, u) for n, (d, u) in HULL_SCALE.items()]
        specs += [_param(n, d, u) for n, (d, u) in HULL_COEFFICIENTS.items()]
        if self.has_rudder:
            specs += [_param(n, d, u) for n, (d, u) in RUDDER_COEFFICIENTS.items()]
        specs.append(_param("attachment", f"Towline attachment point{ahead}, {where} of amidships", "m"))
        if middle:
            specs.append(_param("attachment_astern", "Attachment point of the line astern, aft of amidships", "m"))
        specs.append(_param("max_substep", "Longest internal RK4 substep within a communication step", "s"))
        specs += [_param(f"{s}_start", f"Initial {d[0].lower()}{d[1:]}", u) for s, (d, u) in HULL_STATES.items()]
        specs.append(VariableSpec("tension", "input", f"Towline tension T{ahead}, held across a step", "N"))
        specs.append(VariableSpec("gamma", "input", f"Towline angle{ahead} to the x axis, held across a step", "rad"))
        inputs: Tuple[str, ...] = ("tension", "gamma")
        if middle:
            specs.append(VariableSpec("tension_astern", "input", "Tension of the line astern, held across a step", "N"))
            specs.append(
                VariableSpec(
                    "gamma_astern", "input", "Angle of the line astern to the x axis, held across a step", "rad"
                )
            )
            inputs += ("tension_astern", "gamma_astern")
        if self.has_rudder:
            specs.append(VariableSpec("delta", "input", "Rudder angle, held across a step", "rad"))
            inputs += ("delta",)
        specs += [VariableSpec(s, "output", d, u) for s, (d, u) in HULL_STATES.items()]
        # The derivatives feed through from the inputs: the extractor reads them.
        specs += [
            VariableSpec(
                rate,
                "output",
                f"Time derivative of {s} at the current state and inputs",
                RATE_UNITS[s],
                depends_on=inputs,
                derivative_of=s,
            )
            for s, rate in zip(HULL_STATES, _RATE_OUTPUTS, strict=True)
        ]
        return specs

    def real_reader(self, names: Sequence[str]):
        """A function model -> values of these outputs that evaluates the rates once, when every
        name is a rate output (``v_dot``, ...: fmi2GetReal of all four would call rates() four
        times through the properties); None for any other group."""
        try:
            picks = [_RATE_OUTPUTS.index(n) for n in names]
        except ValueError:
            return None
        pick = itemgetter(*picks)
        if len(picks) == 1:
            return lambda model: [pick(model.rates())]
        return lambda model: list(pick(model.rates()))

    def _coefficients(self):
        return hull_coefficients(
            self.m,
            self.Iz,
            self.Yv,
            self.Yr,
            self.Nv,
            self.Nr,
            self.Yvdot,
            self.Yrdot,
            self.Nvdot,
            self.Nrdot,
            self.u,
        )

    def _rudder_load(self) -> Tuple[float, float]:
        if self.has_rudder:
            return self.Ydelta * self.delta, self.Ndelta * self.delta
        return 0.0, 0.0

    def _factors(self) -> Tuple[float, ...]:
        """SI per prime value of (length, time, v, r, force, v', r', psi', y'), from L, U, rho."""
        scale = Scale(self.L, self.U, self.rho)
        return tuple(scale.factor(u) for u in ("m", "s", "m/s", "rad/s", "N", "m/s2", "rad/s2", "rad/s", "m/s"))

    def initialize(self) -> None:
        """Called on leaving initialisation mode: fix the coefficients and scale, set the states.
        (An fmi2Reset makes a new component, so stepping never has to be undone.)"""
        c = self._coefficients()
        if not all(math.isfinite(x) for x in c):
            raise ValueError(f"the {self.role} hull's coefficients are not finite (a singular mass matrix?): {c}")
        self._c = c
        self._f = self._factors()
        self._unit = Scale(self.L, self.U, self.rho).is_unit
        self.v, self.r, self.psi, self.y = self.v_start, self.r_start, self.psi_start, self.y_start
        self._stepping = True
        self._last_step = (math.nan, 0)

    def validate(self, name: str, value: float) -> Optional[str]:
        """Why `value` cannot be parameter `name` (it is finite), or None."""
        if name == "max_substep" and not value > 0.0:
            return "the longest substep must be positive"
        if name in ("L", "U", "rho") and not value > 0.0:
            return f"the scale {name} must be positive"
        return None

    def rates(self) -> Tuple[float, float, float, float]:
        """(dv/dt [m/s2], dr/dt [rad/s2], dpsi/dt [rad/s], dy/dt [m/s]) at the current state and inputs."""
        if self.role == MIDDLE:
            return self._middle_rates()
        if self._unit and self._c is not None:  # every factor is 1 (the thesis' case): nothing to convert
            rY, rN = self._rudder_load()
            return hull_rates(
                self._c, self.role, self.attachment, self.tension, self.gamma, rY, rN, self.v, self.r, self.psi
            )
        c = self._c or self._coefficients()
        fl, _ft, fv, fr, fF, fdv, fdr, fdpsi, fdy = self._f if self._c else self._factors()
        rY, rN = self._rudder_load()
        dv, dr, dpsi, dy = hull_rates(
            c,
            self.role,
            self.attachment / fl,
            self.tension / fF,
            self.gamma,
            rY,
            rN,
            self.v / fv,
            self.r / fr,
            self.psi,
        )
        return dv * fdv, dr * fdr, dpsi * fdpsi, dy * fdy

    def _middle_rates(self) -> Tuple[float, float, float, float]:
        c = self._c or self._coefficients()
        fl, _ft, fv, fr, fF, fdv, fdr, fdpsi, fdy = self._f if self._c else self._factors()
        dv, dr, dpsi, dy = middle_hull_rates(
            c, self.attachment / fl, self.tension / fF, self.gamma,
            self.attachment_astern / fl, self.tension_astern / fF, self.gamma_astern,
            self.v / fv, self.r / fr, self.psi,
        )  # fmt: skip
        return dv * fdv, dr * fdr, dpsi * fdpsi, dy * fdy

    @property
    def v_dot(self) -> float:
        return self.rates()[0]

    @property
    def r_dot(self) -> float:
        return self.rates()[1]

    @property
    def psi_dot(self) -> float:
        return self.rates()[2]

    @property
    def y_dot(self) -> float:
        return self.rates()[3]

    def step(self, step_size: float) -> Optional[str]:
        """Advance one communication step [s]; returns an error message or None.
        Raises StepRefused, before any work, if it would take more than MAX_SUBSTEPS substeps.

        The nondimensional equations are integrated: the state, inputs and step are
        converted to prime values and back (no conversion at all when L = U = rho/2 = 1)."""
        h_last, n = self._last_step
        if step_size != h_last:
            n = substep_count(step_size, self.max_substep)
            if n > MAX_SUBSTEPS:
                raise StepRefused(
                    f"a step of {step_size:.6g} would take {n} substeps of at most max_substep = "
                    f"{self.max_substep:.6g} (the limit is {MAX_SUBSTEPS}): take shorter steps"
                )
            self._last_step = (step_size, n)
        if self.role == MIDDLE:
            return self._middle_step(step_size, n)
        if self.has_rudder:
            rY, rN = self.Ydelta * self.delta, self.Ndelta * self.delta
        else:
            rY = rN = 0.0
        if self._unit:  # the thesis' nondimensional case: every factor is 1, nothing to convert
            v, r, psi, y = advance_hull(
                self._c, self.role, self.attachment, self.tension, self.gamma, rY, rN,
                (self.v, self.r, self.psi, self.y), step_size, n,
            )  # fmt: skip
        else:
            fl, ft, fv, fr, fF = self._f[:5]
            v, r, psi, y = advance_hull(
                self._c, self.role, self.attachment / fl, self.tension / fF, self.gamma, rY, rN,
                (self.v / fv, self.r / fr, self.psi, self.y / fl), step_size / ft, n,
            )  # fmt: skip
            v, r, y = v * fv, r * fr, y * fl
        if not math.isfinite(v + r + psi + y) and not all(math.isfinite(x) for x in (v, r, psi, y)):
            return f"the {self.role} hull's state is no longer finite: v, r, psi, y = {v!r}, {r!r}, {psi!r}, {y!r}"
        self.v, self.r, self.psi, self.y = v, r, psi, y
        return None

    def _middle_step(self, step_size: float, n: int) -> Optional[str]:
        if self._unit:  # the thesis' nondimensional case: nothing to convert
            v, r, psi, y = advance_middle_hull(
                self._c, self.attachment, self.tension, self.gamma,
                self.attachment_astern, self.tension_astern, self.gamma_astern,
                (self.v, self.r, self.psi, self.y), step_size, n,
            )  # fmt: skip
        else:
            fl, ft, fv, fr, fF = self._f[:5]
            v, r, psi, y = advance_middle_hull(
                self._c, self.attachment / fl, self.tension / fF, self.gamma,
                self.attachment_astern / fl, self.tension_astern / fF, self.gamma_astern,
                (self.v / fv, self.r / fr, self.psi, self.y / fl), step_size / ft, n,
            )  # fmt: skip
            v, r, y = v * fv, r * fr, y * fl
        if not all(math.isfinite(x) for x in (v, r, psi, y)):
            return f"the {self.role} hull's state is no longer finite: v, r, psi, y = {v!r}, {r!r}, {psi!r}, {y!r}"
        self.v, self.r, self.psi, self.y = v, r, psi, y
        return None

    def get_state(self) -> list:
        """The states and held inputs: all that a rollback needs."""
        state = [self.v, self.r, self.psi, self.y, self.tension, self.gamma, self.delta]
        if self.role == MIDDLE:
            state += [self.tension_astern, self.gamma_astern]
        return state

    def set_state(self, state: Sequence[float]) -> None:
        self.v, self.r, self.psi, self.y, self.tension, self.gamma, self.delta = state[:7]
        if self.role == MIDDLE:
            self.tension_astern, self.gamma_astern = state[7:]


class Towline:
    """Towline geometry: gamma from the two hulls' offsets and headings (feedthrough)."""

    def __init__(self) -> None:
        self.length = 1.0
        self.xp1 = 0.5
        self.xp2 = 0.5
        self.tension_parameter = 0.005
        self.y1 = self.psi1 = self.y2 = self.psi2 = 0.0

    def variables(self) -> List[VariableSpec]:
        geometry = ("y1", "psi1", "y2", "psi2")
        return [
            _param("length", "Towline length l", "m"),
            _param("xp1", "Attachment on the leading ship, aft of amidships", "m"),
            _param("xp2", "Attachment on the trailing ship, forward of amidships", "m"),
            _param("tension_parameter", "Towline tension T (constant: the trailing ship's resistance)", "N"),
            VariableSpec("y1", "input", "Lateral offset of the leading ship", "m"),
            VariableSpec("psi1", "input", "Heading of the leading ship", "rad"),
            VariableSpec("y2", "input", "Lateral offset of the trailing ship", "m"),
            VariableSpec("psi2", "input", "Heading of the trailing ship", "rad"),
            VariableSpec(
                "gamma", "output", "Towline angle to the x axis, clamped to +-pi/2", "rad", depends_on=geometry
            ),
            VariableSpec(
                "sin_gamma",
                "output",
                "sin(gamma) from the geometry; |sin_gamma| >= 1 is past 90 degrees",
                depends_on=geometry,
            ),
            VariableSpec("tension", "output", "Towline tension T", "N"),
            VariableSpec(
                "past_limit",
                "output",
                "True when the towline is at or past 90 degrees",
                type="Boolean",
                variability="discrete",
                depends_on=geometry,
            ),
        ]

    def validate(self, name: str, value: float) -> Optional[str]:
        """Why `value` cannot be parameter `name` (it is finite), or None."""
        if name == "length" and not value > 0.0:
            return "the towline length must be positive"
        return None

    @property
    def sin_gamma(self) -> float:
        return towline_sin_gamma(self.y1, self.psi1, self.y2, self.psi2, self.length, self.xp1, self.xp2)

    @property
    def gamma(self) -> float:
        s = self.sin_gamma
        return math.asin(s) if -1.0 < s < 1.0 else math.copysign(0.5 * math.pi, s)

    @property
    def tension(self) -> float:
        return self.tension_parameter

    @property
    def past_limit(self) -> bool:
        return not abs(self.sin_gamma) < 1.0

    def step(self, step_size: float) -> Optional[str]:
        """A communication step (nothing to integrate). Raises StepRefused (fmi2Discard: the step cannot
        be completed for a physical reason, the instance is fine) past the towline's limit (check())."""
        reason = self.check()
        if reason is not None:
            raise StepRefused(reason)
        return None

    def check(self) -> Optional[str]:
        """An error message if the geometry is past the towline's limit, else None."""
        if self.past_limit:
            return f"towline angle past 90 degrees: |sin gamma| = {abs(self.sin_gamma):.6g} >= 1"
        return None

    def get_state(self) -> list:
        return [self.y1, self.psi1, self.y2, self.psi2]

    def set_state(self, state: Sequence[float]) -> None:
        self.y1, self.psi1, self.y2, self.psi2 = state


class Controller:
    """Full-state feedback autopilot of the leading ship, saturated (feedthrough)."""

    def __init__(self) -> None:
        self.k_psi = self.k_v = self.k_r = self.k_y = 0.0
        self.rudder_limit = 0.4
        self.psi1 = self.v1 = self.r1 = self.y1 = 0.0

    def variables(self) -> List[VariableSpec]:
        state = ("psi1", "v1", "r1", "y1")
        return [
            _param("k_psi", "Gain on the heading psi1 [rad of rudder per rad]", "1"),
            _param("k_v", "Gain on the sway velocity v1 [rad of rudder per m/s]", "rad.s/m"),
            _param("k_r", "Gain on the yaw rate r1 [rad of rudder per rad/s]", "s"),
            _param("k_y", "Gain on the lateral offset y1 [rad of rudder per m]", "rad/m"),
            _param("rudder_limit", "Rudder saturation limit", "rad"),
            VariableSpec("psi1", "input", "Heading of the leading ship", "rad"),
            VariableSpec("v1", "input", "Sway velocity of the leading ship", "m/s"),
            VariableSpec("r1", "input", "Yaw rate of the leading ship", "rad/s"),
            VariableSpec("y1", "input", "Lateral offset of the leading ship", "m"),
            VariableSpec(
                "delta",
                "output",
                "Rudder angle -(k_psi psi1 + k_v v1 + k_r r1 + k_y y1), saturated",
                "rad",
                depends_on=state,
            ),
            VariableSpec("delta_demand", "output", "Rudder angle before saturation", "rad", depends_on=state),
        ]

    def validate(self, name: str, value: float) -> Optional[str]:
        """Why `value` cannot be parameter `name` (it is finite), or None."""
        if name == "rudder_limit" and not value >= 0.0:
            return "the rudder limit cannot be negative"
        return None

    @property
    def delta(self) -> float:
        return rudder_command(
            self.psi1, self.v1, self.r1, self.y1, self.k_psi, self.k_v, self.k_r, self.k_y, self.rudder_limit
        )

    def step(self, step_size: float) -> Optional[str]:
        """A communication step: nothing to integrate (the outputs follow the inputs)."""
        return None

    @property
    def delta_demand(self) -> float:
        return rudder_command(self.psi1, self.v1, self.r1, self.y1, self.k_psi, self.k_v, self.k_r, self.k_y, math.inf)

    def get_state(self) -> list:
        return [self.psi1, self.v1, self.r1, self.y1]

    def set_state(self, state: Sequence[float]) -> None:
        self.psi1, self.v1, self.r1, self.y1 = state


def leading_hull() -> Hull:
    """The leading hull with SLICE's data (FMU defaults)."""
    return Hull(LEADING, SLICE)


def trailing_hull() -> Hull:
    """The trailing hull with Kaimalino's data (FMU defaults)."""
    return Hull(TRAILING, KAIMALINO)


def middle_hull() -> Hull:
    """A chain's middle hull (towed and towing) with Kaimalino's data (FMU defaults)."""
    return Hull(MIDDLE, KAIMALINO)

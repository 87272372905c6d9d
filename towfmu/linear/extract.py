"""The linearised model, extracted from the coupled co-simulation itself.

FMI 2 does not let a master write an FMU's states, so every perturbed state
is set the way the FMUs allow: fmi2Reset, the hulls' initial-state
parameters (v_start, r_start, psi_start, y_start), re-initialisation.

Two constructions, both through the master and the four FMUs:

``step-map`` (default): the step map Phi(h) = dx(h)/dx(0) of ONE macro step
  of the master (second-order coupling by default), by central differences
  over the eight hull states, at step sizes h, h/2 and h/4. A_h = logm(Phi(h))/h
  differs from the Jacobian J by the coupling error, O(h^2) for the
  second-order coupling; Richardson extrapolation (4 A_{h/2} - A_h)/3 removes
  that term. With h = 1e-3 the remaining error is O(h^3), ~1e-10 to 1e-8
  relative. The result is the extrapolation from h/2 and h/4; its distance from
  the one from h and h/2 is reported as the error estimate.
``derivatives``: no time passes; at each perturbed state the master runs the
  Gauss-Seidel exchange (hulls -> towline -> controller -> hulls) and reads
  the hulls' derivative outputs v_dot, r_dot, psi_dot, y_dot. Central
  differences of those give J with no coupling error at all.

Each construction is repeated with a second perturbation size (4x larger); a
relative disagreement above ``check_tolerance`` is reported in ``warnings``
(e.g. a rudder at its saturation limit, where the model is not smooth).

State order: the thesis' [v2, r2, v1, r1, y2, y1, psi2, psi1] for the pair; for a chain of N
ships (:func:`towfmu.system.towing_chain`, instances hull1 .. hullN) the chain's
:func:`towfmu.names.chain_state_order` (psi1, v1, r1, y1, ..., yN): 4N states.

Units: the FMUs speak SI; the extractor works on the nondimensional model
underneath (states, perturbations, step sizes and the Jacobian in prime
units, per L/U), converting through :mod:`towfmu.physics.units` with the
scale (L, U, rho) of the system's hulls: no conversion at all for the thesis'
scenarios (L = 1 m, U = 1 m/s, rho = 2 kg/m^3).
"""

from __future__ import annotations

import ctypes
import time as _time
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Dict, List, Mapping, Optional, Tuple

import numpy as np
from scipy.linalg import logm, matrix_balance

import towfmu.interrupts as interrupts
from towfmu.errors import SimulationError
from towfmu.linear.eigen import EigenAnalysis, eigen_analysis
from towfmu.master import Execution
from towfmu.master.algorithms import make_algorithm
from towfmu.master.hotloop import algorithm_key, compile_program, unavailable_reason
from towfmu.names import STATE_ORDER, chain_state_order
from towfmu.physics.units import NONDIMENSIONAL_UNITS, RATE_UNITS, STATE_UNITS, Scale, Units
from towfmu.presentation.result_view import ResultView
from towfmu.system import SystemDescription, towing_chain

if TYPE_CHECKING:
    import control
    import pandas
    from matplotlib.figure import Figure

#: state name -> (instance, output variable, start parameter), the pair's
_STATE_VARS = {
    name: ("leading" if name.endswith("1") else "trailing", name[:-1], f"{name[:-1]}_start") for name in STATE_ORDER
}


def hull_instances(system: SystemDescription) -> tuple:
    """The hull instances of a system, leading first: the pair's ("leading", "trailing") or a
    chain's ("hull1", ..., "hullN")."""
    comps = system.components
    if "leading" in comps and "trailing" in comps:
        return ("leading", "trailing")
    n = 0
    while f"hull{n + 1}" in comps:
        n += 1
    if n < 2:
        raise ValueError(
            "the system has neither the pair's hulls (leading, trailing) nor a chain's (hull1, hull2, ...)"
        )
    return tuple(f"hull{k}" for k in range(1, n + 1))


def state_layout(system: SystemDescription) -> tuple:
    """(state order, {state: (instance, output variable, start parameter)}) of a system's hulls:
    the pair's :data:`STATE_ORDER` or a chain's :func:`towfmu.names.chain_state_order`."""
    hulls = hull_instances(system)
    if hulls == ("leading", "trailing"):
        return STATE_ORDER, dict(_STATE_VARS)
    order = chain_state_order(len(hulls))
    return order, {n: (f"hull{n.lstrip('psivry')}", n.rstrip("0123456789"), f"{n.rstrip('0123456789')}_start")
                   for n in order}  # fmt: skip


METHODS = ("step-map", "derivatives")
#: Initialised FMU states kept per Linearizer for reuse by later points (least recently used evicted).
STATE_CACHE_SIZE = 256


def log_near_identity(phi: np.ndarray) -> np.ndarray:
    """The principal matrix logarithm of a step map phi (n, n), real.

    A step map of a small step is close to the identity. X = phi - I is first
    balanced, D^-1 X D with D a diagonal of powers of two (exact in floating
    point; log(D^-1 phi D) = D^-1 log(phi) D), and where the balanced
    ||X||_1 <= 0.25 the Mercator series log(I + X) = X - X^2/2 + X^3/3 - ... is
    summed until a term no longer changes the sum (about 8 terms at h = 1e-3):
    ~1000x faster than scipy's logm (Schur form, inverse scaling and squaring)
    and as accurate (tests/test_extract.py compares them). Farther from the
    identity scipy.linalg.logm is used."""
    x = phi - np.eye(phi.shape[0])
    balanced, (scale, _perm) = matrix_balance(x, permute=False, separate=True)
    norm = float(np.abs(balanced).sum(axis=0).max())
    if not norm <= 0.25:
        return logm(phi).real
    out = balanced.copy()
    term = balanced
    for k in range(2, 200):
        term = term @ balanced
        add = term / k if k % 2 else -term / k
        out += add
        if float(np.abs(add).sum(axis=0).max()) <= 1e-17 * max(float(np.abs(out).sum(axis=0).max()), 1e-300):
            break
    return out * scale[:, None] / scale[None, :]


def system_scale(system: SystemDescription) -> Scale:
    """The prime scale (L, U, rho) of the towing pair's (or a chain's) hulls (the FMU defaults 1, 1, 2
    if unset); ValueError if two hulls disagree."""
    scales = []
    for inst in hull_instances(system):
        p = system.components[inst].parameters
        scales.append(Scale(float(p.get("L", 1.0)), float(p.get("U", 1.0)), float(p.get("rho", 2.0))))
    for other in scales[1:]:
        if other != scales[0]:
            raise ValueError(f"the hulls' scales differ ({scales[0]} and {other}): one reference length and speed")
    return scales[0]


@dataclass
class StepMap:
    """The discrete step map of one macro step: x(t+h) = matrix @ x(t) (linearised).
    eigenvalues: its eigenvalues mu; continuous_eigenvalues: log(mu)/h."""

    matrix: np.ndarray
    step_size: float
    algorithm: str
    eigenvalues: np.ndarray
    continuous_eigenvalues: np.ndarray


@dataclass(eq=False, repr=False)
class LinearModel(ResultView):
    """The linearised towing pair about straight-line towing: dx/dt = A x + B u, y = C x + D u.

    Attributes
    ----------
    jacobian : ndarray, shape (8, 8) (a chain of N ships: (4N, 4N))
        The continuous-time Jacobian A [per L/U, the model's units] in ``state_order``
        (:data:`towfmu.names.STATE_ORDER`, the thesis' order; a chain's
        :func:`towfmu.names.chain_state_order`): with the autopilot's loop closed
        (``loop == "closed"``), or with the rudder as the input (``loop == "open"``: gains zero).
    analysis : EigenAnalysis
        Its eigenvalues (sorted by real part), modes and verdict.
    input_matrix : ndarray, shape (8, m) (a chain: (4N, m))
        B: dx/dt per unit input, one column per ``input_names`` (the rudder angle delta [rad] for
        ``loop="open"``; no column, m = 0, for the closed loop).
    loop : {"closed", "open"}
        Whether the autopilot's feedback delta = -(k_psi psi1 + k_v v1 + k_r r1 + k_y y1) is in A.
    error_estimate : float
        Estimated absolute error of the entries (Frobenius; 0 for the closed form).
    perturbation_disagreement : float
        Relative Frobenius difference of the Jacobians from two perturbation sizes.
    warnings : list of str
        Failed accuracy checks.
    user_units : Units
        The scenario's units, in which :meth:`to_json_dict` adds the eigenvalues per second.

    Examples
    --------
    >>> lin = towfmu.linearize("unstable", method="analytic", loop="open")
    >>> lin.A.shape, lin.B.shape, lin.input_names, lin.state_order[:2]
    ((8, 8), (8, 1), ('delta',), ('v2', 'r2'))
    """

    jacobian: np.ndarray
    analysis: EigenAnalysis
    method: str
    operating_point: Dict[str, float]
    perturbation: float
    error_estimate: float
    perturbation_disagreement: float
    warnings: List[str] = field(default_factory=list)
    step_map: Optional[StepMap] = None
    wall_time: float = 0.0
    state_order: Tuple[str, ...] = STATE_ORDER
    input_matrix: Optional[np.ndarray] = None
    input_names: Tuple[str, ...] = ()
    loop: str = "closed"
    user_units: Units = NONDIMENSIONAL_UNITS

    @property
    def eigenvalues(self) -> np.ndarray:
        """The eigenvalues of A (n,) complex [per L/U], largest real part first."""
        return self.analysis.eigenvalues

    @property
    def degree_of_stability(self) -> float:
        """The largest real part of the eigenvalues [per L/U]; > 0 unstable."""
        return self.analysis.degree_of_stability

    @property
    def stable(self) -> bool:
        """Whether the degree of stability is below minus the tolerance."""
        return self.analysis.stable

    @property
    def A(self) -> np.ndarray:
        """The state matrix (n, n): :attr:`jacobian`."""
        return self.jacobian

    @property
    def B(self) -> np.ndarray:
        """The input matrix (n, m): :attr:`input_matrix` (m = 0 columns for the closed loop)."""
        n = self.jacobian.shape[0]
        return np.zeros((n, 0)) if self.input_matrix is None else self.input_matrix.reshape(n, -1)

    @property
    def C(self) -> np.ndarray:
        """The output matrix: the identity (n, n), every state measured."""
        return np.eye(self.jacobian.shape[0])

    @property
    def D(self) -> np.ndarray:
        """The feedthrough matrix: zeros (n, m)."""
        return np.zeros((self.jacobian.shape[0], self.B.shape[1]))

    def to_control(self) -> control.StateSpace:
        """The model as a :class:`control.StateSpace` (python-control, the optional extra
        ``control``) with its states, inputs and outputs named (the outputs are the states), in the
        model's units (time in L/U)."""
        try:
            import control
        except ImportError:  # pragma: no cover - an optional extra
            raise ImportError("to_control() needs python-control: pip install 'towfmu[control]'") from None
        states = list(self.state_order)
        return control.ss(self.A, self.B, self.C, self.D, states=states, inputs=list(self.input_names),
                          outputs=states, name=f"towfmu_{self.loop}_loop")  # fmt: skip

    # -- the result protocol ---------------------------------------------------------------
    def _unit_kinds(self) -> Dict[str, str]:
        return {"jacobian": "model:rate", "eigenvalues": "model:rate", "degree_of_stability": "model:rate",
                "critical_eigenvalue": "model:rate",
                "degree_of_stability_user": "rate", "wall_time": "literal:s"}  # fmt: skip

    def _summary(self) -> Dict[str, object]:
        u = self.user_units
        out: Dict[str, object] = {
            "method": self.method,
            "loop": self.loop,
            "shape": f"{self.jacobian.shape[0]} states, {self.B.shape[1]} inputs",
            "degree_of_stability": self.degree_of_stability,
            "verdict": self.analysis.verdict,
            "critical_eigenvalue": complex(self.eigenvalues[0]),
        }
        if u.si:
            out["degree_of_stability_user"] = self.degree_of_stability * u.factor("rate")
        out["error_estimate"] = self.error_estimate
        if self.warnings:
            out["warnings"] = len(self.warnings)
        return out

    def to_json_dict(self) -> Dict[str, object]:
        """A, B, the eigenvalues ([re, im], per L/U; for an SI scenario also per second), the verdict,
        the modes and the extraction's record, as plain JSON types."""
        u = self.user_units
        out: Dict[str, object] = {
            "method": self.method,
            "loop": self.loop,
            "state_order": list(self.state_order),
            "input_names": list(self.input_names),
            "jacobian": self.jacobian.tolist(),
            "input_matrix": self.B.tolist(),
            **{k: v for k, v in self.analysis.to_json_dict().items() if k != "state_order"},
            "error_estimate": float(self.error_estimate),
            "perturbation": float(self.perturbation),
            "perturbation_disagreement": float(self.perturbation_disagreement),
            "warnings": list(self.warnings),
            "wall_time_s": float(self.wall_time),
        }
        if u.si:
            r = u.factor("rate")
            out["eigenvalues_per_second"] = [[float(z.real) * r, float(z.imag) * r] for z in self.eigenvalues]
            out["degree_of_stability_per_second"] = float(self.degree_of_stability) * r
        out["units"] = self.units
        return out

    def to_pandas(self) -> pandas.DataFrame:
        """One row per eigenvalue: ``real``, ``imag`` [per L/U], damping ratio, damped frequency,
        and the leading ship's share of the mode."""
        from towfmu.presentation.result_view import modes_frame

        return modes_frame(self.analysis.modes)

    def plot(self) -> Figure:
        """The eigenvalues in the complex plane [per L/U] (a matplotlib Figure)."""
        from towfmu.presentation.figures import eigenvalue_figure

        return eigenvalue_figure(self.eigenvalues, f"{self.method}, {self.loop} loop")


class Linearizer:
    """Owns one Execution of a system and linearises it about operating points.

    Loading the FMUs costs far more than a linearisation; keep one Linearizer
    per process for many points and pass parameter changes as ``overrides``
    ({instance: {parameter: value}})."""

    def __init__(
        self, system: SystemDescription, fmu_dir: Optional[Path] = None, compiled: Optional[bool] = None
    ) -> None:
        """compiled: run each flow (restore, exchange, macro step, read) as one call of the compiled
        hot loop (towfmu.master.hotloop; the same numbers bit for bit); None: when available."""
        self.system = system
        self.compiled = compiled
        self._flow_programs: Dict[tuple, object] = {}
        self.hulls = hull_instances(system)
        self.state_order, self._vars = state_layout(system)
        self.execution = Execution(system, fmu_dir)
        missing = [f"{i}.{v}" for i, v, _ in self._vars.values() if v not in self.execution.instances[i].variables]
        if missing:
            self.execution.close()
            raise ValueError(f"the system has no hull states {missing}: it is not the towing pair or a chain")
        self.scale = system_scale(system)
        # SI per prime value of each state and of its rate, in the state order.
        base = [n.rstrip("0123456789") for n in self.state_order]
        self._f_state = np.array([self.scale.factor(STATE_UNITS[b]) for b in base])
        self._f_rate = np.array([self.scale.factor(RATE_UNITS[b]) for b in base])
        # (instance name, its parameters) -> FMU state just after initialisation with them. An
        # instance's initialised state depends on its own parameters only, so a later point whose
        # hulls (say) have the same parameters reuses their perturbed states: a region map over the
        # towline length and the controller re-initialises only the towline and the controller.
        # The FMUs' states hold the states and held inputs, not the parameters: a saved state is
        # restored into an instance initialised with the same parameters (start values aside,
        # which matter only at initialisation). _live: instance -> its present parameters.
        self._states: OrderedDict = OrderedDict()
        self._live: Dict[str, tuple] = {}
        self._initialised = False
        self._ports: Dict[tuple, Dict[str, float]] = {}
        self._port_objs = {}
        for inst_name in self.hulls:
            for suffix in ("", "_dot"):
                names = [f"{v}{suffix}" for v in ("v", "r", "psi", "y")]
                port = self.execution.instances[inst_name].port(names)
                self._port_objs[(inst_name, suffix)] = (port, ("v", "r", "psi", "y"))

    def __enter__(self) -> Linearizer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._free_prepared()
        self.execution.close()

    # -- perturbed states ------------------------------------------------------------
    def _prepare(self, x0: np.ndarray, eps_list, overrides) -> Dict[tuple, Dict[str, object]]:
        """FMU states for x0 and every x0 +- eps e_j: {key: {instance: FMU state}}.

        A perturbation changes one hull's state only, so each perturbed hull is
        reset and initialised once (the FMI way of setting a state) and saved;
        every other instance reuses its saved state at x0. Rolling back with
        fmi2SetFMUstate is then all a run costs. Saved states are kept for
        later points with the same instance parameters (see ``_states``)."""
        ex = self.execution
        if not self._initialised:
            self._initialize_at(x0, overrides)  # instantiated, never set up: initialise all once
            self._initialised = True
        base = {name: self._initialised_state(name, x0, overrides) for name in ex.instances}
        prepared: Dict[tuple, Dict[str, object]] = {("base",): base}
        for eps in eps_list:
            for j, name in enumerate(self.state_order):
                inst_name = self._vars[name][0]
                for sign in (1.0, -1.0):
                    x = x0.copy()
                    x[j] += sign * eps
                    prepared[(eps, j, sign)] = {**base, inst_name: self._initialised_state(inst_name, x, overrides)}
        for name in ex.instances:  # the saved states go into instances with these parameters
            params = self._parameters(name, x0, overrides)
            if self._live.get(name) != self._key(name, params, starts=False):
                self._reinitialise(name, params)
        self._evict(keep={id(st) for states in prepared.values() for st in states.values()})
        return prepared

    def _parameters(self, inst_name: str, x: np.ndarray, overrides) -> Dict[str, float]:
        params = {**self.system.components[inst_name].parameters, **overrides.get(inst_name, {})}
        params.update(self._starts(x, inst_name))
        return params

    def _key(self, inst_name: str, params: Mapping[str, float], starts: bool = True) -> tuple:
        skip = () if starts else {s for i, _v, s in self._vars.values() if i == inst_name}
        return (inst_name, tuple(sorted((k, float(v)) for k, v in params.items() if k not in skip)))

    def _reinitialise(self, inst_name: str, params: Mapping[str, float]) -> None:
        inst = self.execution.instances[inst_name]
        inst.reset()
        inst.setup(0.0, params)
        inst.exit_initialization()
        self._live[inst_name] = self._key(inst_name, params, starts=False)

    def _initialised_state(self, inst_name: str, x: np.ndarray, overrides) -> object:
        """The FMU state of `inst_name` initialised with its parameters, the overrides and
        (hulls) the start values from x; made once per distinct parameter set."""
        params = self._parameters(inst_name, x, overrides)
        key = self._key(inst_name, params)
        state = self._states.get(key)
        if state is not None:
            self._states.move_to_end(key)
            return state
        self._reinitialise(inst_name, params)
        state = self.execution.instances[inst_name].get_state()
        self._states[key] = state
        return state

    def _evict(self, keep) -> None:
        """Free the least recently used saved states beyond STATE_CACHE_SIZE (never those in `keep`)."""
        for key in list(self._states):
            if len(self._states) <= STATE_CACHE_SIZE:
                break
            if id(self._states[key]) not in keep:
                self.execution.instances[key[0]].free_state(self._states.pop(key))

    def _starts(self, x: np.ndarray, instance: str) -> Dict[str, float]:
        """The start parameters [SI] of one hull for the prime state vector x."""
        return {
            self._vars[n][2]: float(v) * float(f)
            for v, n, f in zip(x, self.state_order, self._f_state, strict=False)
            if self._vars[n][0] == instance
        }

    def _initialize_at(self, x: np.ndarray, overrides: Mapping[str, Mapping[str, float]]) -> None:
        changes: Dict[str, Dict[str, float]] = {k: dict(v) for k, v in overrides.items()}
        for inst in self.hulls:
            changes.setdefault(inst, {}).update(self._starts(x, inst))
        self.execution.initialize(0.0, changes)

    def _free_prepared(self) -> None:
        """Free every saved FMU state, each by the instance that made it."""
        states = getattr(self, "_states", None) or {}
        for (inst_name, _params), state in states.items():
            self.execution.instances[inst_name].free_state(state)
        states.clear()
        getattr(self, "_live", {}).clear()

    def _restore(self, states: Mapping[str, object]) -> None:
        for name, inst in self.execution.instances.items():
            inst.set_state(states[name])

    def _state_vector(self, suffix: str = "") -> np.ndarray:
        """The prime states (suffix "") or their prime rates ("_dot") from the FMUs' SI outputs."""
        out = []
        for name in self.state_order:
            inst_name, var, _ = self._vars[name]
            out.append(self._ports[(inst_name, suffix)][var])
        return np.array(out) / (self._f_rate if suffix else self._f_state)

    def _read(self, suffix: str) -> None:
        for inst_name in self.hulls:
            port, names = self._port_objs[(inst_name, suffix)]
            self.execution.instances[inst_name].read(port)
            self._ports[(inst_name, suffix)] = dict(zip(names, port.values, strict=False))

    def _flow(self, states, h: float, algorithm) -> np.ndarray:
        """The prime hull states after one macro step of size h [L/U] from the given FMU states."""
        interrupts.check("linearisation")
        compiled = self._flow_program(algorithm)
        if compiled is not None:
            program, slots = compiled
            for name, slot in slots.items():
                slot.value = states[name].value
            program.run_once(0.0, self.scale.to_si(h, "s"))  # a failed call raises FmuCallError, as below
            for inst_name in self.hulls:
                port, names = self._port_objs[(inst_name, "")]
                self._ports[(inst_name, "")] = dict(zip(names, port.values, strict=False))
            return self._state_vector("")
        self._restore(states)
        c = self.execution.coupling
        algorithm.start(c)
        algorithm.step(c, 0.0, self.scale.to_si(h, "s"))
        self._read("")
        return self._state_vector("")

    def _flow_program(self, algorithm):
        """(compiled program of restore + start + step + read, {instance: state slot}) or None."""
        if self.compiled is False:
            return None
        key = algorithm_key(algorithm)
        if key in self._flow_programs:
            return self._flow_programs[key]
        c = self.execution.coupling
        slots = {name: ctypes.c_void_p() for name in self.execution.instances}

        def before(b) -> None:
            for node in c.all:  # the order of _restore
                b.set_state(node, slots[node.name])
            algorithm.start_program(b, c)

        def after(b) -> None:
            for inst_name in self.hulls:
                b.read_port(self.execution.instances[inst_name], self._port_objs[(inst_name, "")][0])

        program = compile_program(c, algorithm, before, after)
        if program is None and self.compiled:
            raise SimulationError(f"the compiled loop is unavailable: {unavailable_reason()}")
        result = None if program is None else (program, slots)
        self._flow_programs[key] = result
        return result

    def _rates(self, states) -> np.ndarray:
        """dx/dt from the hulls' derivative outputs after a Gauss-Seidel exchange."""
        interrupts.check("linearisation")
        self._restore(states)
        self.execution.coupling.exchange()
        self._read("_dot")
        return self._state_vector("_dot")

    def _central(self, fn, prepared, eps: float) -> np.ndarray:
        return np.column_stack(
            [
                (fn(prepared[(eps, j, 1.0)]) - fn(prepared[(eps, j, -1.0)])) / (2 * eps)
                for j in range(len(self.state_order))
            ]
        )

    # -- public ----------------------------------------------------------------------
    def step_map(
        self,
        operating_point=None,
        step_size: float = 0.01,
        algorithm: str = "second-order",
        eps: float = 1e-6,
        overrides=None,
    ) -> StepMap:
        """The linearised discrete map of one macro step of `algorithm` at `step_size`."""
        x0 = _operating_vector(operating_point, self.state_order)
        try:
            prepared = self._prepare(x0, [eps], overrides or {})
            algo = make_algorithm(algorithm)
            phi = self._central(lambda st: self._flow(st, step_size, algo), prepared, eps)
        except BaseException:
            self._free_prepared()
            raise
        mu = np.linalg.eigvals(phi)
        return StepMap(phi, step_size, algorithm, mu, np.log(mu.astype(complex)) / step_size)

    def input_column(
        self,
        operating_point: Optional[Mapping[str, float]] = None,
        eps: float = 1e-6,
        overrides: Optional[Mapping[str, Mapping[str, float]]] = None,
    ) -> np.ndarray:
        """B: d(dx/dt)/d(delta) (n,) in the state order [prime rates per rad of rudder], by central
        differences of the hulls' derivative outputs with the leading hull's rudder input ``delta``
        set to delta0 +- eps after a Gauss-Seidel exchange (no time passes: no coupling error)."""
        x0 = _operating_vector(operating_point, self.state_order)
        lead = self.execution.instances[self.hulls[0]]  # the leading hull has the rudder input
        port = lead.port(["delta"])
        try:
            base = self._prepare(x0, [], overrides or {})[("base",)]
            rates = []
            for sign in (1.0, -1.0):
                interrupts.check("linearisation")
                self._restore(base)
                self.execution.coupling.exchange()
                lead.read(port)
                port.values[0] = port.values[0] + sign * eps
                lead.write(port)
                self._read("_dot")
                rates.append(self._state_vector("_dot"))
        except BaseException:
            self._free_prepared()
            raise
        return (rates[0] - rates[1]) / (2 * eps)

    def linearize(
        self,
        operating_point: Optional[Mapping[str, float]] = None,
        method: str = "step-map",
        eps: float = 1e-6,
        step_size: float = 1e-3,
        algorithm: str = "second-order",
        overrides: Optional[Mapping[str, Mapping[str, float]]] = None,
        check_tolerance: float = 1e-7,
        with_step_map: Optional[float] = None,
        tol: float = 1e-9,
    ) -> LinearModel:
        """The 8x8 (a chain: 4N x 4N) Jacobian at `operating_point` ({state: value}, default
        straight-line towing: all zero). with_step_map: also return the step map at that step size."""
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, not {method!r}")
        wall0 = _time.perf_counter()
        x0 = _operating_vector(operating_point, self.state_order)
        overrides = overrides or {}
        algo = make_algorithm(algorithm)
        big = 4 * eps
        try:
            prepared = self._prepare(x0, [eps, big], overrides)
            if method == "derivatives":
                J = self._central(self._rates, prepared, eps)
                J_check = self._central(self._rates, prepared, big)
                err = 0.0
            else:

                def flow_log(e: float, h: float) -> np.ndarray:
                    return log_near_identity(self._central(lambda st: self._flow(st, h, algo), prepared, e)) / h

                a_h, a_h2, a_h4 = (flow_log(eps, step_size / k) for k in (1, 2, 4))
                coarse, J = (4 * a_h2 - a_h) / 3, (4 * a_h4 - a_h2) / 3
                # The finer extrapolation is kept; its difference from the coarser one
                # bounds its error (the remaining terms shrink at least 4x per halving).
                err = float(np.linalg.norm(J - coarse))
                J_check = flow_log(big, step_size)
                # Compare like with like: the check has no extrapolation, so compare with a_h.
                J_check = J + (J_check - a_h)
        except BaseException:
            self._free_prepared()  # a failed run may leave the instances anywhere: start afresh
            raise
        scale = max(float(np.linalg.norm(J)), 1e-300)
        disagreement = float(np.linalg.norm(J - J_check) / scale)
        warnings = []
        if disagreement > check_tolerance:
            warnings.append(
                f"perturbations {eps:g} and {big:g} disagree by {disagreement:.2e} (relative) > "
                f"{check_tolerance:g}: the model is not smooth here (rudder saturated?) or eps is too large"
            )
        if err / scale > 1e-6:
            warnings.append(f"step-size extrapolation error estimate {err / scale:.2e} (relative) exceeds 1e-6")
        sm = self.step_map(operating_point, with_step_map, algorithm, eps, overrides) if with_step_map else None
        return LinearModel(
            jacobian=J,
            analysis=eigen_analysis(J, self.state_order, tol),
            method=method,
            operating_point=dict(zip(self.state_order, map(float, x0), strict=False)),
            perturbation=eps,
            error_estimate=err,
            perturbation_disagreement=disagreement,
            warnings=warnings,
            step_map=sm,
            wall_time=_time.perf_counter() - wall0,
            state_order=tuple(self.state_order),
        )


def _operating_vector(point: Optional[Mapping[str, float]], order: tuple = STATE_ORDER) -> np.ndarray:
    point = dict(point or {})
    unknown = set(point) - set(order)
    if unknown:
        raise ValueError(f"operating point: unknown states {sorted(unknown)}; states are {', '.join(order)}")
    return np.array([float(point.get(n, 0.0)) for n in order])


def linearize_scenario(scenario, fmu_dir: Optional[Path] = None, **kwargs) -> LinearModel:
    """Linearise a scenario's coupled FMUs, a pair or a chain (loads and frees the FMUs; for many
    points use a Linearizer)."""
    with Linearizer(towing_chain(scenario), fmu_dir) as lin:
        return lin.linearize(**kwargs)

"""How a macro step is taken. Each algorithm works on a prebuilt Coupling.

Contract: ``start(c)`` runs once after initialisation; ``step(c, t, h)``
advances every instance from t to t + h and leaves the coupling's cached
values at t + h (what observers record and guards check). ``program(b, c)``
describes the same step, op for op, to a hotloop.ProgramBuilder: the compiled
hot loop runs that (same calls, same order, same numbers bit for bit); an
algorithm without ``program`` runs in the Python loop.

- GaussSeidel: exchange in feedthrough order, then step all (first order in h).
- Jacobi: step all, then exchange what was read (values one step late), as
  libcosim and ecos do; ``initial_propagation`` chooses whether the initial
  outputs are propagated through the connections before the first step
  (libcosim) or the inputs keep their start values (ecos).
- SecondOrder (default): extrapolation with the FMUs' own derivatives. At t the
  dynamic instances' connected outputs are moved to t + h along their time
  derivatives (the variables the model description declares as their
  ``derivative``, read with the inputs at t: explicit Euler, O(h^2)), the
  feedthrough instances are evaluated there, and each dynamic instance takes ONE
  step holding the mean of the start and predicted end inputs (a trapezoidal
  hold: second order in h). No rollback: every instance steps once, as in
  Gauss-Seidel, at the cost of one more fmi2GetReal per dynamic instance and
  one more feedthrough evaluation.
- PredictorCorrector: the same trapezoidal hold for FMUs that declare no
  derivatives but can get and set their state: the dynamic instances are saved
  (fmi2GetFMUstate), stepped with the inputs of the start of the step, the
  feedthrough instances evaluated at the predicted end, then the dynamic
  instances are rolled back and stepped again with the mean inputs
  (``corrections`` times). Twice the hull steps of the others.
"""

from __future__ import annotations

from typing import Dict, Type

from towfmu.master.coupling import Coupling
from towfmu.names import MASTER_NAMES


class Algorithm:
    """How one macro step is taken; subclasses are registered by name in :data:`ALGORITHMS`.

    Contract: :meth:`requirements` raises if the coupled system cannot be run this way;
    :meth:`start` runs once after initialisation (by default one exchange of every connection);
    :meth:`step` advances every instance from t to t + h [nondimensional time] and leaves the
    coupling's cached values at t + h. An algorithm holds no results: observers record them.
    """

    #: The name a scenario's ``simulation.master`` gives (one of :data:`towfmu.names.MASTER_NAMES`).
    name = "abstract"

    def start(self, c: Coupling) -> None:
        c.exchange()

    def start_program(self, b, c: Coupling) -> None:
        """The ops of start()."""
        b.exchange()

    def step(self, c: Coupling, t: float, h: float) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def requirements(self, c: Coupling) -> None:
        """Raise if the system cannot be run with this algorithm."""


class GaussSeidel(Algorithm):
    name = "gauss-seidel"

    def step(self, c: Coupling, t: float, h: float) -> None:
        for node in c.all:
            node.instance.do_step(t, h)
        c.exchange()

    def program(self, b, c: Coupling) -> None:
        for node in c.all:
            b.step(node)
        b.exchange()


class Jacobi(Algorithm):
    name = "jacobi"

    def __init__(self, initial_propagation: bool = True) -> None:
        self.initial_propagation = initial_propagation

    def start(self, c: Coupling) -> None:
        if self.initial_propagation:
            c.exchange()
        else:
            c.read_all()

    def start_program(self, b, c: Coupling) -> None:
        if self.initial_propagation:
            b.exchange()
        else:
            b.read_all()

    def step(self, c: Coupling, t: float, h: float) -> None:
        for node in c.all:
            node.instance.do_step(t, h)
        c.read_all()
        c.write_all()

    def program(self, b, c: Coupling) -> None:
        for node in c.all:
            b.step(node)
        b.read_all()
        b.write_all()


class SecondOrder(Algorithm):
    """Second order in h with one step of each instance: the predictor extrapolates the dynamic
    instances' connected outputs with their declared time derivatives (see the module docstring)."""

    name = "second-order"

    def requirements(self, c: Coupling) -> None:
        from towfmu.errors import SimulationError
        from towfmu.fmu.catalog import build_command

        for node in c.dynamic:
            if node.missing_rates:
                raise SimulationError(
                    f"the second-order coupling extrapolates {node.name}'s outputs "
                    f"{', '.join(node.missing_rates)} with their time derivatives, but its FMU declares none "
                    "(no derivative attribute in its model description; towfmu's own FMUs from an earlier build "
                    f"declared none: rebuild them with {build_command()}); or use master 'predictor-corrector' "
                    "(the FMU must get/set its state) or 'gauss-seidel'"
                )

    def step(self, c: Coupling, t: float, h: float) -> None:
        # The feedthrough instances step first, with their inputs at t (FMI: inputs set before
        # doStep hold at the start of the step); the predictor then evaluates them at t + h.
        for node in c.feedthrough:
            node.instance.do_step(t, h)
        predicted = [node for node in c.dynamic if node.rates is not None]
        start_inputs = [list(node.inputs.values) for node in c.dynamic]  # u(t), set at the last exchange
        for node in predicted:
            node.instance.read(node.rates)  # at x(t) and u(t)
            node.extrapolate(h)
        c.propagate()
        for node, u0 in zip(c.dynamic, start_inputs, strict=True):
            node.pull()
            vals = node.inputs.values
            for i, a in enumerate(u0):
                vals[i] = 0.5 * (a + vals[i])
            node.instance.write(node.inputs)
            node.instance.do_step(t, h)
        c.exchange()

    def program(self, b, c: Coupling) -> None:
        for node in c.feedthrough:
            b.step(node)
        predicted = [node for node in c.dynamic if node.rates is not None]
        start_inputs = [b.save_inputs(node) for node in c.dynamic]
        for node in predicted:
            b.read_port(node.instance, node.rates)
            b.extrapolate(node)
        b.propagate()
        for node, u0 in zip(c.dynamic, start_inputs, strict=True):
            b.pull(node)
            b.mean_inputs(node, u0)
            b.write(node)
            b.step(node)
        b.exchange()


class PredictorCorrector(Algorithm):
    """The trapezoidal hold by rollback, for FMUs without derivatives (see the module docstring)."""

    name = "predictor-corrector"

    def __init__(self, corrections: int = 1) -> None:
        if corrections < 1:
            raise ValueError("corrections must be at least 1")
        self.corrections = corrections

    def requirements(self, c: Coupling) -> None:
        from towfmu.errors import SimulationError

        for node in c.dynamic:
            if not node.instance.can_get_set_state:
                raise SimulationError(
                    f"the predictor-corrector coupling rolls {node.name} back, but its FMU cannot get/set its "
                    "state; use master 'second-order' (with FMUs that declare derivatives) or 'gauss-seidel'"
                )

    def step(self, c: Coupling, t: float, h: float) -> None:
        dynamic = c.dynamic
        # The feedthrough instances step first, with their inputs at t (FMI: inputs
        # set before doStep hold at the start of the step); the predictor then
        # evaluates them at t + h, where they now are.
        for node in c.feedthrough:
            node.instance.do_step(t, h)
        start_inputs = [list(node.inputs.values) for node in dynamic]
        states = [node.instance.get_state() for node in dynamic]
        try:
            for node in dynamic:
                node.instance.do_step(t, h)
            for _ in range(self.corrections):
                c.read_dynamic()
                c.propagate()
                for node, u0, state in zip(dynamic, start_inputs, states, strict=False):
                    node.pull()
                    vals = node.inputs.values
                    for i, a in enumerate(u0):
                        vals[i] = 0.5 * (a + vals[i])
                    node.instance.set_state(state)
                    node.instance.write(node.inputs)
                    node.instance.do_step(t, h)
        finally:
            for node, state in zip(dynamic, states, strict=False):
                node.instance.free_state(state)
        c.exchange()

    def program(self, b, c: Coupling) -> None:
        """The ops of step(); the FMU states are freed by the compiled loop's failure path too."""
        dynamic = c.dynamic
        for node in c.feedthrough:
            b.step(node)
        start_inputs = [b.save_inputs(node) for node in dynamic]
        states = [b.get_state(node) for node in dynamic]
        for node in dynamic:
            b.step(node)
        for _ in range(self.corrections):
            b.read_dynamic()
            b.propagate()
            for node, u0, state in zip(dynamic, start_inputs, states, strict=False):
                b.pull(node)
                b.mean_inputs(node, u0)
                b.set_state(node, state)
                b.write(node)
                b.step(node)
        for node, state in zip(dynamic, states, strict=False):
            b.free_state(node, state)
        b.exchange()


ALGORITHMS: Dict[str, Type[Algorithm]] = {
    GaussSeidel.name: GaussSeidel,
    Jacobi.name: Jacobi,
    SecondOrder.name: SecondOrder,
    PredictorCorrector.name: PredictorCorrector,
}


def make_algorithm(name: str) -> Algorithm:
    """A new instance of the algorithm registered as ``name`` (a :data:`MASTER_NAMES` entry).

    Raises ValueError naming the known algorithms for any other name.
    """
    try:
        return ALGORITHMS[name]()
    except KeyError:
        raise ValueError(f"unknown master algorithm {name!r}; known: {', '.join(ALGORITHMS)}") from None


assert tuple(sorted(ALGORITHMS)) == tuple(sorted(MASTER_NAMES)), "towfmu.names.MASTER_NAMES is out of date"

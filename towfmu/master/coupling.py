"""The data flow between FMU instances, derived from the connections.

An instance is *feedthrough* when an output the master reads from it depends
directly on its inputs (the model description's dependencies): the towline
and the controller. Its outputs are valid only after its inputs are set, so at
every exchange the master
  1. reads the outputs of the other (*dynamic*) instances, the hulls;
  2. walks the feedthrough instances in topological order: set inputs, read outputs;
  3. sets the dynamic instances' inputs.
That is the Gauss-Seidel order: the towline and rudder angles used across a
step are those computed from the hull outputs at the start of that step. A
cycle among feedthrough instances is an algebraic loop and is refused.

Everything the hot loop touches is prebuilt here: ports (ctypes arrays) and
"links" (input slot <- source array, source slot).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

from towfmu.errors import SimulationError
from towfmu.master.fmu_instance import FmuInstance, Port
from towfmu.system import SystemDescription

Link = Tuple[int, object, int]  # (input slot, source values array, source slot)


@dataclass
class Node:
    """One instance with its prebuilt ports and links."""

    name: str
    instance: FmuInstance
    outputs: Port  # every output the master reads from it
    inputs: Port  # every connected input
    links: List[Link]
    feedthrough: bool
    #: The time derivatives of the outputs other instances read (their ``derivative`` variables),
    #: or None when an FMU declares no derivative for one of them (see ``missing_rates``).
    rates: Optional[Port] = None
    #: (output slot, rate slot): output += h * rate extrapolates it across a step of h.
    extrapolated: List[Tuple[int, int]] = field(default_factory=list)
    #: The connected outputs whose FMU declares no time derivative.
    missing_rates: Tuple[str, ...] = ()

    def pull(self) -> None:
        """Copy the connected sources' cached values into this node's input array."""
        vals = self.inputs.values
        for i, src, j in self.links:
            vals[i] = src[j]

    def extrapolate(self, h: float) -> None:
        """Move the cached connected outputs from t to t + h along the rates read at t
        (explicit Euler: O(h^2), enough for a trapezoidal hold of the inputs they feed)."""
        out, rate = self.outputs.values, self.rates.values
        for i, j in self.extrapolated:
            out[i] = out[i] + h * rate[j]


def _depends_on_inputs(instance: FmuInstance, output: str) -> bool:
    deps = instance.info(output).dependencies
    has_inputs = any(v.causality == "input" for v in instance.variables.values())
    return has_inputs if deps is None else bool(deps)


def _topological(names: Sequence[str], edges: Mapping[str, set]) -> List[str]:
    """Order names so that every edge a -> b has a before b; raise on a cycle."""
    order: List[str] = []
    state: Dict[str, int] = {}

    def visit(n: str, path: Tuple[str, ...]) -> None:
        if state.get(n) == 2:
            return
        if state.get(n) == 1:
            loop = " -> ".join(path[path.index(n) :] + (n,))
            raise SimulationError(f"algebraic loop among feedthrough instances: {loop}")
        state[n] = 1
        for m in sorted(edges.get(n, ())):
            visit(m, path + (n,))
        state[n] = 2
        order.append(n)

    for n in names:
        visit(n, ())
    return order[::-1]


class Coupling:
    """The prebuilt exchange plan of a system over its instances."""

    def __init__(self, system: SystemDescription, instances: Mapping[str, FmuInstance]) -> None:
        system.validate()
        self.system = system
        read: Dict[str, List[str]] = {n: [] for n in system.components}
        for c in system.connections:
            if c.source[1] not in read[c.source[0]]:
                read[c.source[0]].append(c.source[1])
        extra = list(system.signals.values()) + [(g.instance, g.variable) for g in system.guards]
        for inst, var in extra:
            if var not in read[inst]:
                read[inst].append(var)
        fed: Dict[str, List[Tuple[str, Tuple[str, str]]]] = {n: [] for n in system.components}
        for c in system.connections:
            fed[c.target[0]].append((c.target[1], c.source))

        self.nodes: Dict[str, Node] = {}
        for name, inst in instances.items():
            outputs = inst.port(read[name])
            inputs = inst.port([var for var, _ in fed[name]])
            ft = any(_depends_on_inputs(inst, o) for o in read[name] if inst.info(o).causality == "output")
            self.nodes[name] = Node(name, inst, outputs, inputs, [], ft)
        for name, node in self.nodes.items():
            for slot, (_var, (s_inst, s_var)) in enumerate(fed[name]):
                src = self.nodes[s_inst].outputs
                node.links.append((slot, src.values, src.names.index(s_var)))

        edges: Dict[str, set] = {}
        for c in system.connections:
            s, t = c.source[0], c.target[0]
            if self.nodes[s].feedthrough and _depends_on_inputs(instances[s], c.source[1]):
                edges.setdefault(s, set()).add(t)
        ft_names = [n for n, node in self.nodes.items() if node.feedthrough]
        ft_edges = {a: {b for b in bs if self.nodes[b].feedthrough} for a, bs in edges.items()}
        self.feedthrough: List[Node] = [self.nodes[n] for n in _topological(ft_names, ft_edges)]
        self.dynamic: List[Node] = [node for node in self.nodes.values() if not node.feedthrough]
        sources = {c.source for c in system.connections}
        for node in self.dynamic:
            self._plan_rates(node, [o for o in node.outputs.names if (node.name, o) in sources])
        self.all: List[Node] = list(self.nodes.values())
        self.guards = [
            (
                self.nodes[g.instance].outputs.values,
                self.nodes[g.instance].outputs.names.index(g.variable),
                g.limit,
                g.message,
            )
            for g in system.guards
        ]
        self.signal_names = tuple(system.signals)
        self.signal_slots = [
            (self.nodes[i].outputs.values, self.nodes[i].outputs.names.index(v)) for i, v in system.signals.values()
        ]

    @staticmethod
    def _plan_rates(node: Node, connected: Sequence[str]) -> None:
        """The rate port of a dynamic node's connected outputs, from the FMU's derivative variables."""
        rates = [node.instance.info(o).derivative for o in connected]
        node.missing_rates = tuple(o for o, d in zip(connected, rates, strict=True) if d is None)
        if node.missing_rates or not connected:
            return
        node.rates = node.instance.port(rates)
        node.extrapolated = [(node.outputs.names.index(o), j) for j, o in enumerate(connected)]

    @property
    def order(self) -> List[str]:
        """The exchange order: dynamic instances' outputs, then feedthrough ones in order."""
        return [n.name for n in self.dynamic] + [n.name for n in self.feedthrough]

    # -- the exchange steps (hot loop) ---------------------------------------------
    def read_dynamic(self) -> None:
        for node in self.dynamic:
            node.instance.read(node.outputs)

    def propagate(self) -> None:
        """Evaluate the feedthrough instances in order from the cached outputs."""
        for node in self.feedthrough:
            node.pull()
            node.instance.write(node.inputs)
            node.instance.read(node.outputs)

    def pull_dynamic(self) -> None:
        for node in self.dynamic:
            node.pull()

    def write_dynamic(self) -> None:
        for node in self.dynamic:
            node.instance.write(node.inputs)

    def exchange(self) -> None:
        """Gauss-Seidel exchange at the current time: outputs, feedthrough, inputs."""
        self.read_dynamic()
        self.propagate()
        for node in self.dynamic:
            node.pull()
            node.instance.write(node.inputs)

    def read_all(self) -> None:
        for node in self.all:
            node.instance.read(node.outputs)

    def write_all(self) -> None:
        for node in self.all:
            node.pull()
            node.instance.write(node.inputs)

    def violated_guard(self):
        """The message of the first guard violated at the cached values, or None."""
        for values, slot, limit, message in self.guards:
            if not abs(values[slot]) < limit:  # also catches NaN
                return f"{message}, value {values[slot]:.6g}"
        return None

    def nonfinite_output(self):
        """``"instance.variable = value"`` of the first cached output that is NaN or infinite, or None."""
        for node in self.all:
            for name, value in zip(node.outputs.names, node.outputs.values, strict=True):
                if not math.isfinite(value):
                    return f"{node.name}.{name} = {value}"
        return None

    def sample(self) -> List[float]:
        """The recorded signals at the cached values."""
        return [values[i] for values, i in self.signal_slots]

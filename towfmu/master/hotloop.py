"""The compiled hot loop: the master's macro steps run in C (``_hotloop.c``), the pure-Python loop as fallback.

Python's own cost per foreign call (ctypes argument conversion, fmpy's status-checking wrapper)
is about 0.3-0.5 us, and a Gauss-Seidel macro step of the towing pair makes 12 FMI calls; the
compiled loop makes them from C instead, with the same arrays, in the same order, and checks
every status, so the results are those of the Python loop bit for bit (tests/test_master.py).

The C source is a C extension module, ``towfmu.master._hotloop``, compiled when the package is
installed (setup.py; ``pip install -e .`` builds it in place) and imported like any other module
from the package's own folder: nothing is compiled at run time, no shared object is cached or
loaded from anywhere else (docs/faults.md). The module exports the addresses of its two entry
points, called through ``ctypes.PYFUNCTYPE`` (the interpreter lock stays held: the pythonfmu
FMUs re-enter Python from the same thread at no cost). Without the module (an install without a
C compiler), or with ``TOWFMU_HOTLOOP=0``, :func:`library` is None and the master runs its
Python loop, with the same numbers.

A :class:`Program` is built from a :class:`~towfmu.master.coupling.Coupling` by an algorithm's
``program(builder, coupling)`` (see algorithms.py), the op-for-op twin of its ``step``.
"""

from __future__ import annotations

import ctypes
import os
from typing import Dict, List, Optional, Tuple

from towfmu.master.coupling import Coupling, Node
from towfmu.master.fmu_instance import FMICallException, FmuInstance

OP_GET, OP_SET, OP_STEP, OP_COPY, OP_SAVE, OP_MEAN, OP_GETSTATE, OP_SETSTATE, OP_FREESTATE, OP_EXTRAPOLATE = range(10)
RUN_DONE, RUN_FMI_FAILED, RUN_GUARD, RUN_STOPPED = range(4)
_FMI_NAMES = {
    OP_GET: "fmi2GetReal",
    OP_SET: "fmi2SetReal",
    OP_STEP: "fmi2DoStep",
    OP_GETSTATE: "fmi2GetFMUstate",
    OP_SETSTATE: "fmi2SetFMUstate",
    OP_FREESTATE: "fmi2FreeFMUstate",
}


class TfInstance(ctypes.Structure):
    _fields_ = [
        ("component", ctypes.c_void_p),
        ("get_real", ctypes.c_void_p),
        ("set_real", ctypes.c_void_p),
        ("do_step", ctypes.c_void_p),
        ("get_state", ctypes.c_void_p),
        ("set_state", ctypes.c_void_p),
        ("free_state", ctypes.c_void_p),
    ]


class TfOp(ctypes.Structure):
    _fields_ = [
        ("op", ctypes.c_longlong),
        ("inst", ctypes.c_longlong),
        ("n", ctypes.c_longlong),
        ("p1", ctypes.c_void_p),
        ("p2", ctypes.c_void_p),
    ]


_LIBRARY: Dict[str, object] = {}
#: The entry points' C signatures (``towfmu_run``, ``towfmu_run_once`` in _hotloop.c).
_RUN = ctypes.PYFUNCTYPE(
    ctypes.c_longlong,
    ctypes.POINTER(TfInstance),
    ctypes.POINTER(TfOp),
    ctypes.c_longlong,
    ctypes.c_void_p,
    ctypes.c_void_p,
    ctypes.c_longlong,
    ctypes.c_double,
    ctypes.c_double,
    ctypes.c_longlong,
    ctypes.c_longlong,
    ctypes.c_void_p,
    ctypes.c_void_p,
    ctypes.POINTER(ctypes.c_longlong),
)
_RUN_ONCE = ctypes.PYFUNCTYPE(
    ctypes.c_longlong,
    ctypes.POINTER(TfInstance),
    ctypes.POINTER(TfOp),
    ctypes.c_longlong,
    ctypes.c_double,
    ctypes.c_double,
    ctypes.POINTER(ctypes.c_int),
)
#: The module's interface version this file calls (its ``abi``).
_ABI = 2


class _Library:
    """The compiled module's two entry points, typed."""

    def __init__(self, module) -> None:
        self.module = module
        self.towfmu_run = _RUN(module.run_address)
        self.towfmu_run_once = _RUN_ONCE(module.run_once_address)


def library():
    """The compiled loop (towfmu.master._hotloop, built at install time), or None (not built,
    TOWFMU_HOTLOOP=0); see unavailable_reason(). Never compiles, never raises."""
    if "lib" in _LIBRARY:
        return _LIBRARY["lib"]
    lib, reason = None, None
    if os.environ.get("TOWFMU_HOTLOOP", "1") == "0":
        reason = "disabled by TOWFMU_HOTLOOP=0"
    else:
        try:
            from towfmu.master import _hotloop  # type: ignore[attr-defined]
        except ImportError as exc:
            reason = f"towfmu.master._hotloop was not built at install time ({exc})"
        else:
            if getattr(_hotloop, "abi", None) != _ABI:
                reason = f"{_hotloop.__file__} is an older build (reinstall towfmu: pip install -e .)"
            else:
                lib = _Library(_hotloop)
    _LIBRARY["lib"], _LIBRARY["reason"] = lib, reason
    return lib


def unavailable_reason() -> Optional[str]:
    """Why the compiled loop is not used (None when it is)."""
    library()
    return _LIBRARY["reason"]  # type: ignore[return-value]


def _usable(inst: FmuInstance) -> bool:
    """Whether the master may still call the instance (instantiated, not failed)."""
    usable = getattr(inst, "usable", None)
    return bool(usable) if usable is not None else bool(getattr(inst, "_instantiated", True))


def _address(fn) -> int:
    return ctypes.cast(fn, ctypes.c_void_p).value


class ProgramBuilder:
    """Collects the ops of one macro step; the methods mirror Coupling's and FmuInstance's."""

    def __init__(self, c: Coupling) -> None:
        self.coupling = c
        self.instances: List[FmuInstance] = [node.instance for node in c.all]
        self._index = {id(inst): i for i, inst in enumerate(self.instances)}
        self.ops: List[Tuple[int, int, int, int, int]] = []
        self.keep: List[object] = []  # every buffer an op points to
        self.state_slots: List[Tuple[int, object]] = []  # (instance index, void* slot)
        self._copies: Dict[str, Tuple[int, int, int]] = {}

    def _op(self, op: int, inst: FmuInstance, n: int = 0, p1: int = 0, p2: int = 0) -> None:
        self.ops.append((op, self._index[id(inst)], n, p1, p2))

    # Coupling's exchange steps, op for op
    def read(self, node: Node) -> None:
        port = node.outputs
        self._op(OP_GET, node.instance, port.n, ctypes.addressof(port.vr), ctypes.addressof(port.values))

    def write(self, node: Node) -> None:
        port = node.inputs
        self._op(OP_SET, node.instance, port.n, ctypes.addressof(port.vr), ctypes.addressof(port.values))

    def _pointers(self, pairs) -> Tuple[int, int]:
        """Two arrays of double* from ((dst array, slot), (src array, slot)) pairs: their addresses."""
        n = len(pairs)
        dst = (ctypes.c_void_p * n)()
        src = (ctypes.c_void_p * n)()
        size = ctypes.sizeof(ctypes.c_double)
        for k, ((d, i), (s, j)) in enumerate(pairs):
            dst[k] = ctypes.addressof(d) + i * size
            src[k] = ctypes.addressof(s) + j * size
        self.keep += [dst, src]
        return ctypes.addressof(dst), ctypes.addressof(src)

    def pull(self, node: Node) -> None:
        if not node.links:
            return
        vals = node.inputs.values
        dst, src = self._pointers([((vals, i), (source, j)) for i, source, j in node.links])
        self._op(OP_COPY, node.instance, len(node.links), dst, src)

    def extrapolate(self, node: Node) -> None:
        """Node.extrapolate(h): output += h * rate for each extrapolated output."""
        out, rate = node.outputs.values, node.rates.values
        dst, src = self._pointers([((out, i), (rate, j)) for i, j in node.extrapolated])
        self._op(OP_EXTRAPOLATE, node.instance, len(node.extrapolated), dst, src)

    def read_port(self, instance: FmuInstance, port) -> None:
        """fmi2GetReal of any prebuilt port of an instance of the coupling."""
        self._op(OP_GET, instance, port.n, ctypes.addressof(port.vr), ctypes.addressof(port.values))

    def step(self, node: Node) -> None:
        self._op(OP_STEP, node.instance)

    def read_dynamic(self) -> None:
        for node in self.coupling.dynamic:
            self.read(node)

    def propagate(self) -> None:
        for node in self.coupling.feedthrough:
            self.pull(node)
            self.write(node)
            self.read(node)

    def exchange(self) -> None:
        self.read_dynamic()
        self.propagate()
        for node in self.coupling.dynamic:
            self.pull(node)
            self.write(node)

    def read_all(self) -> None:
        for node in self.coupling.all:
            self.read(node)

    def write_all(self) -> None:
        for node in self.coupling.all:
            self.pull(node)
            self.write(node)

    # second-order and predictor-corrector helpers
    def save_inputs(self, node: Node):
        """Copy the node's input values into a new buffer (returned)."""
        buf = (ctypes.c_double * node.inputs.n)()
        self.keep.append(buf)
        self._op(OP_SAVE, node.instance, node.inputs.n, ctypes.addressof(node.inputs.values), ctypes.addressof(buf))
        return buf

    def mean_inputs(self, node: Node, saved) -> None:
        """inputs[i] = 0.5 * (saved[i] + inputs[i])."""
        self._op(OP_MEAN, node.instance, node.inputs.n, ctypes.addressof(node.inputs.values), ctypes.addressof(saved))

    def get_state(self, node: Node):
        slot = ctypes.c_void_p()
        self.keep.append(slot)
        self.state_slots.append((self._index[id(node.instance)], slot))
        self._op(OP_GETSTATE, node.instance, 0, ctypes.addressof(slot))
        return slot

    def set_state(self, node: Node, slot) -> None:
        self._op(OP_SETSTATE, node.instance, 0, ctypes.addressof(slot))

    def free_state(self, node: Node, slot) -> None:
        self._op(OP_FREESTATE, node.instance, 0, ctypes.addressof(slot))


class Program:
    """The compiled ops of one macro step of an algorithm over a coupling, with its guards."""

    def __init__(self, lib, builder: ProgramBuilder) -> None:
        self.lib = lib
        c = builder.coupling
        self.instance_list = builder.instances
        self.instances = (TfInstance * len(builder.instances))()
        for k, inst in enumerate(builder.instances):
            dll = inst.fmu.dll
            self.instances[k] = TfInstance(
                inst.component,
                _address(dll.fmi2GetReal),
                _address(dll.fmi2SetReal),
                _address(dll.fmi2DoStep),
                _address(dll.fmi2GetFMUstate),
                _address(dll.fmi2SetFMUstate),
                _address(dll.fmi2FreeFMUstate),
            )
        self.op_list = builder.ops
        self.nops = len(builder.ops)
        self.ops = (TfOp * max(1, self.nops))(*[TfOp(*o) for o in builder.ops])
        self.keep = builder.keep
        self.state_slots = builder.state_slots
        size = ctypes.sizeof(ctypes.c_double)
        self.nguards = len(c.guards)
        self.guard_value = (ctypes.c_void_p * max(1, self.nguards))(
            *[ctypes.addressof(values) + slot * size for values, slot, _limit, _msg in c.guards]
        )
        self.guard_limit = (ctypes.c_double * max(1, self.nguards))(*[limit for _v, _s, limit, _m in c.guards])
        self.out = (ctypes.c_longlong * 5)()
        self.status = ctypes.c_int()

    def _bind(self) -> None:
        """Refresh the components (an instance may have been re-instantiated) and refuse to run
        on an instance that may not be called any more (freed, failed)."""
        for k, inst in enumerate(self.instance_list):
            if not _usable(inst):
                refuse = getattr(inst, "_refuse", None)
                raise refuse("fmi2DoStep") if refuse is not None else FMICallException("fmi2DoStep", 3)
            self.instances[k].component = inst.component

    def run(self, t0: float, h: float, k0: int, k1: int, stop_flag=None, progress=None) -> Tuple[int, int, int]:
        """Macro steps k0+1 .. k1: (last step completed, RUN_* reason, guard index); ``progress``
        (a ctypes.c_longlong, e.g. towfmu.interrupts.PROGRESS) gets each completed step's number.
        Raises the instance's FmuCallError for a failed FMI call, after freeing the FMU states
        the step still held (not on an instance that may no longer be called)."""
        out = self.out
        out[0] = k0
        self._bind()
        stop = ctypes.addressof(stop_flag) if stop_flag is not None else None
        self.lib.towfmu_run(
            self.instances,
            self.ops,
            self.nops,
            ctypes.addressof(self.guard_value),
            ctypes.addressof(self.guard_limit),
            self.nguards,
            t0,
            h,
            k0,
            k1,
            stop,
            ctypes.addressof(progress) if progress is not None else None,
            out,
        )
        if out[1] == RUN_FMI_FAILED:
            raise self._failure(out[2], out[3])
        return out[0], out[1], out[4]

    def run_once(self, t: float, h: float) -> None:
        """The ops once at time t (no guards, no stop flag); raises FmuCallError as run()."""
        self._bind()
        failed = self.lib.towfmu_run_once(self.instances, self.ops, self.nops, t, h, ctypes.byref(self.status))
        if failed >= 0:
            raise self._failure(failed, self.status.value)

    def _failure(self, index: int, status: int):
        """The error of a failed op: the instance records it (FmuInstance._failed: its FMI state
        machine, the FmuCallError naming instance, call, status and log), then the FMU states the
        step still held are freed, as the Python loop's `finally` does (free_state skips an
        instance that may no longer be called)."""
        op, inst_index = self.op_list[index][0], self.op_list[index][1]
        failed = self.instance_list[inst_index]
        exc = FMICallException(_FMI_NAMES.get(op, "fmi2"), status)
        recorded = getattr(failed, "_failed", None)
        error = recorded(exc) if recorded is not None else exc
        for k, slot in self.state_slots:
            if slot.value:
                self.instance_list[k].free_state(slot)
                slot.value = None
        return error


def algorithm_key(algorithm) -> tuple:
    """A key equal for algorithms that take the same steps (class and settings)."""
    return (type(algorithm).__qualname__, tuple(sorted(vars(algorithm).items())))


def compile_program(c: Coupling, algorithm, before=None, after=None) -> Optional[Program]:
    """The compiled program of `algorithm` on `c`, or None (no compiled loop, or the algorithm has none).
    before/after(builder): ops to add around the step's (the extractor restores states and reads)."""
    lib = library()
    build = getattr(algorithm, "program", None)
    if lib is None or build is None:
        return None
    builder = ProgramBuilder(c)
    if before is not None:
        before(builder)
    build(builder, c)
    if after is not None:
        after(builder)
    return Program(lib, builder)

"""A host with fmpy and without towfmu, run by tests/test_fmu_portability.py in each CPython found.

python portable_host.py FMU_DIR prints one JSON object: the Python's version, whether towfmu is
importable (it must not be), and for each of the four FMUs the outputs after 1 s of steps
of 0.01 with fixed inputs, then a state round trip (serialized after 0.5 s, deserialized into a
fresh instance, stepped on to 1 s). Floats are written with repr: the same digits, the same bits.
"""

import importlib.util
import json
import sys
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

INPUTS = {  # constant inputs (and the controller's gains) that move every FMU
    "LeadingHull": {"tension": 0.005, "gamma": 0.05, "delta": 0.1},
    "TrailingHull": {"tension": 0.005, "gamma": 0.05},
    "MiddleHull": {"tension": 0.005, "gamma": 0.05, "tension_astern": 0.003, "gamma_astern": -0.04},
    "Towline": {"y1": 0.01, "psi1": 0.02, "y2": -0.03, "psi2": 0.01},
    "Controller": {"k_psi": 1.5, "k_r": 4.0, "psi1": 0.02, "v1": 0.001, "r1": -0.003, "y1": 0.01},
}
H, N = 0.01, 100


def open_fmu(path: Path, name: str):
    md = read_model_description(str(path))
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(path)),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [v.name for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
    return fmu, vr, outputs


def start(fmu, vr, inputs):
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr[k] for k in inputs], list(inputs.values()))
    fmu.exitInitializationMode()


def steps(fmu, k0: int, k1: int) -> None:
    for k in range(k0, k1):
        fmu.doStep(k * H, H)


def run(fmu_dir: Path, name: str) -> dict:
    inputs = INPUTS[name]
    fmu, vr, outputs = open_fmu(fmu_dir / f"{name}.fmu", name)
    start(fmu, vr, inputs)
    steps(fmu, 0, N // 2)
    state = fmu.serializeFMUstate(fmu.getFMUstate())
    steps(fmu, N // 2, N)
    values = fmu.getReal([vr[o] for o in outputs])
    fmu.terminate()
    fmu.freeInstance()
    # The saved state into a fresh instance of the same FMU (default inputs: the state holds them).
    other, _, _ = open_fmu(fmu_dir / f"{name}.fmu", name + "_restored")
    other.instantiate()
    other.setFMUstate(other.deSerializeFMUstate(state))
    steps(other, N // 2, N)
    restored = other.getReal([vr[o] for o in outputs])
    other.terminate()
    other.freeInstance()
    return {
        "outputs": dict(zip(outputs, map(repr, values), strict=True)),
        "restored": dict(zip(outputs, map(repr, restored), strict=True)),
        "state_bytes": len(bytes(state)),
    }


def main() -> None:
    fmu_dir = Path(sys.argv[1])
    result = {
        "python": ".".join(map(str, sys.version_info[:3])),
        "towfmu_importable": importlib.util.find_spec("towfmu") is not None,
        "fmus": {name: run(fmu_dir, name) for name in INPUTS},
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()

"""The co-simulation master on fmpy.

- fmu_instance.py  one FMU instance: fmpy's FMI 2 calls with prebuilt ctypes arrays
- coupling.py      the data flow between instances, derived from the connections
                   and the feedthrough structure (Gauss-Seidel order, algebraic loops)
- algorithms.py    how a macro step is taken: Gauss-Seidel, Jacobi, second-order
                   (derivative extrapolation), predictor-corrector (rollback)
- hotloop.py       the same steps compiled (_hotloop.c), the Python loop as fallback
- observers.py     what is recorded during a run
- execution.py     a system set up once and run: initialise, step, stop, clean up
"""

from towfmu.master.algorithms import (
    ALGORITHMS,
    Algorithm,
    GaussSeidel,
    Jacobi,
    PredictorCorrector,
    SecondOrder,
    make_algorithm,
)
from towfmu.master.execution import Execution, SimulationResult, simulate

__all__ = [
    "ALGORITHMS",
    "Algorithm",
    "Execution",
    "GaussSeidel",
    "Jacobi",
    "PredictorCorrector",
    "SecondOrder",
    "SimulationResult",
    "make_algorithm",
    "simulate",
]

"""The closed-form linear model of the towing pair, an independent check of the FMUs.

- :mod:`.closed_form`  Appendix H's 8x8 closed-loop matrix and Appendix D's 7x7 uncontrolled one,
  batched over any leading shape; degree of stability. It does not import
  :mod:`towfmu.physics.equations`: it transcribes the thesis' listings afresh.
- :mod:`.gains`        pole-placement gains (Appendix G) by Ackermann's formula, batched.
- :mod:`.eigen`        the eigen-analysis of one matrix: verdict, modes, table, JSON.
- :mod:`.zero_eigenvalue`  the zero eigenvalue of the uncontrolled pair, numerically and with
  sympy (Appendix E); imported on demand (it needs sympy).
- :mod:`.chain`        a chain of N ships (the pair is N = 2): the 4N x 4N closed-loop, open-loop
  and uncontrolled matrices, batched, in the order (psi1, v1, r1, y1, ..., yN).
- :mod:`.chain_eigen`  the modes of a chain matrix with each ship's share (which ship moves most).
- :mod:`.chain_criteria`  the classical criteria for each towed ship of a chain.
- :mod:`.chain_zero_eigenvalue`  the zero eigenvalue of the uncontrolled chain (sympy for N = 3).

State order of the 8x8 matrix: (v2, r2, v1, r1, y2, y1, psi2, psi1); gains (k_psi, k_v, k_r, k_y).
"""

from towfmu.control.gains import (
    Gains,
    gains_for,
    plant_matrices,
    pole_placement_gains,
    poles_for_time_constant,
)
from towfmu.linear.chain import chain_matrix, chain_matrix_tc, chain_open_loop, chain_uncontrolled_matrix
from towfmu.linear.chain_eigen import ChainEigenAnalysis, chain_eigen_analysis
from towfmu.linear.closed_form import (
    GAIN_ORDER,
    STATE_ORDER,
    UNCONTROLLED_STATE_ORDER,
    ParameterError,
    coupled_matrix,
    coupled_matrix_tc,
    degree_of_stability,
    open_loop_matrix,
    ship_arrays,
    uncontrolled_matrix,
)
from towfmu.linear.eigen import EigenAnalysis, Mode, eigen_analysis, format_table

__all__ = [
    "GAIN_ORDER",
    "STATE_ORDER",
    "UNCONTROLLED_STATE_ORDER",
    "ChainEigenAnalysis",
    "EigenAnalysis",
    "Gains",
    "Mode",
    "ParameterError",
    "chain_eigen_analysis",
    "chain_matrix",
    "chain_matrix_tc",
    "chain_open_loop",
    "chain_uncontrolled_matrix",
    "coupled_matrix",
    "coupled_matrix_tc",
    "degree_of_stability",
    "eigen_analysis",
    "format_table",
    "gains_for",
    "open_loop_matrix",
    "plant_matrices",
    "pole_placement_gains",
    "poles_for_time_constant",
    "ship_arrays",
    "uncontrolled_matrix",
]

"""The towing pair, or a chain of N ships, as a state-space model with the rudder as its input
(for control design).

dx/dt = A_open x + b delta, with x in :data:`towfmu.names.STATE_ORDER` (a chain:
:func:`towfmu.names.chain_state_order`, psi1, v1, r1, y1, psi2, ...) and the autopilot's
delta = -k x; closing the loop gives A_open - b k, the closed-loop 8x8 (thesis Appendix H) that
:func:`towfmu.linear.closed_form.coupled_matrix` writes directly (a chain's 4N x 4N:
:func:`towfmu.linear.chain.chain_matrix`). Model units (per L/U, rad).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from towfmu.linear.closed_form import open_loop_matrix, rudder_arrays
from towfmu.names import STATE_ORDER
from towfmu.scenario import Scenario

__all__ = ["INPUT_NAMES", "feedback_row", "open_loop"]

#: The input of the open-loop pair: the leading ship's rudder angle [rad].
INPUT_NAMES = ("delta",)
#: Which state each gain multiplies (delta = -(k_psi psi1 + k_v v1 + k_r r1 + k_y y1)).
_GAIN_STATES = {"k_psi": "psi1", "k_v": "v1", "k_r": "r1", "k_y": "y1"}


def open_loop(scenario: Scenario) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The closed form's (A (8, 8), B (8, 1)) of the scenario's pair with the rudder as the input;
    a chain's (A (4N, 4N), B (4N, 1)) in its state order."""
    if scenario.is_chain:
        from towfmu.linear.chain import chain_open_loop
        from towfmu.linear.chain_stability import chain_line_arrays

        A, B = chain_open_loop(scenario.ships, *chain_line_arrays(scenario))
        return np.asarray(A, dtype=float), np.asarray(B, dtype=float)
    tow = scenario.towline
    a = open_loop_matrix(scenario.leading, scenario.trailing, tow.tension, tow.length,
                         tow.attachment_leading, tow.attachment_trailing)  # fmt: skip
    c1v, c1r = rudder_arrays(scenario.leading)
    b = np.zeros((8, 1))
    b[STATE_ORDER.index("v1"), 0] = float(c1v)
    b[STATE_ORDER.index("r1"), 0] = float(c1r)
    return a, b


def feedback_row(scenario: Scenario) -> NDArray[np.float64]:
    """The scenario's gains as the row k (1, 8) in STATE_ORDER with delta = -k x [model units];
    a chain's (1, 4N) in its state order (the gains on ship 1's states)."""
    if scenario.is_chain:
        from towfmu.linear.chain import chain_gain_row

        return chain_gain_row(scenario.controller.resolved_gains(scenario.leading), scenario.n_ships)
    gains = dict(zip(_GAIN_STATES, scenario.controller.resolved_gains(scenario.leading), strict=True))
    k = np.zeros((1, 8))
    for name, state in _GAIN_STATES.items():
        k[0, STATE_ORDER.index(state)] = float(gains[name])
    return k

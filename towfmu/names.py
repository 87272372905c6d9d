"""The names every layer shares, written once: state orders, signals, gains, master algorithms.

Subscript 1 is the leading (towing) ship, 2 the trailing (towed) one. The physics package does not
import this module (it is bundled, standard library only, into the FMUs); its FMU variables are the
per-hull names ``v, r, psi, y``.

The state orders (this is the one statement; every other docstring refers here):

- :data:`STATE_NAMES` = (y1, y2, psi1, psi2, v1, v2, r1, r2): the states as a user gives and reads
  them, for time series and initial conditions (a scenario's ``initial`` block, a simulation's
  ``signals`` and ``run["y1"]``, the CSV columns);
- :data:`STATE_ORDER` = (v2, r2, v1, r1, y2, y1, psi2, psi1): the rows and columns of the pair's 8x8
  matrix, the thesis' (Appendix H; the extractor's Jacobian, ``LinearModel.A``/``B``,
  ``to_control()``'s states, the monolithic reference ODE);
- :func:`chain_state_order` = (psi1, v1, r1, y1, psi2, ..., yN): a chain of N ships, ship by ship
  (:func:`chain_to_pair_permutation` maps it to :data:`STATE_ORDER` for N = 2).
"""

from __future__ import annotations

import re

__all__ = [
    "GAIN_NAMES",
    "KEEP_ROWS",
    "MASTER_NAMES",
    "MAX_NAME_LENGTH",
    "name_problem",
    "SIGNAL_NAMES",
    "STATE_NAMES",
    "STATE_ORDER",
    "UNCONTROLLED_STATE_ORDER",
]

#: The thesis' state order of the 8x8 linear model (Appendix H), of the extractor's Jacobian and of
#: the monolithic reference ODE.
STATE_ORDER = ("v2", "r2", "v1", "r1", "y2", "y1", "psi2", "psi1")
#: The 7x7 uncontrolled model's state order (Appendix D), ``y = y2 - y1``.
UNCONTROLLED_STATE_ORDER = ("v2", "r2", "v1", "r1", "y", "psi2", "psi1")
#: The eight hull states as a user gives and reads them: the scenario's ``initial`` block, the CSV.
STATE_NAMES = ("y1", "y2", "psi1", "psi2", "v1", "v2", "r1", "r2")
#: Everything a run records: the states, the rudder angle and the towline angle [rad].
SIGNAL_NAMES = (*STATE_NAMES, "delta", "gamma")
#: The full-state feedback gains: delta = -(k_psi psi1 + k_v v1 + k_r r1 + k_y y1).
GAIN_NAMES = ("k_psi", "k_v", "k_r", "k_y")
#: The co-simulation master algorithms (:mod:`towfmu.master.algorithms`); the first is the default.
MASTER_NAMES = ("second-order", "gauss-seidel", "jacobi", "predictor-corrector")
#: Output rows a run keeps in memory for its result (the command line's plots and summary, the API's
#: ``towfmu.simulate(keep=...)``); beyond that the rows are thinned evenly (TimeSeriesRecorder); the
#: CSV a command writes has every row.
KEEP_ROWS = 20_000
#: The longest name of a scenario or a study: it names an output folder (file names stop at 255 bytes).
MAX_NAME_LENGTH = 100
_NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")


def name_problem(name: object) -> str | None:
    """Why ``name`` cannot name a scenario or a study (and so an output folder), or None: it must be
    a string of letters, digits, '.', '_' or '-', the first a letter or digit, matched in full (no
    trailing newline), at most MAX_NAME_LENGTH characters."""
    if not isinstance(name, str) or not _NAME_RE.fullmatch(name):
        return f"{name!r} must be letters, digits, '.', '_' or '-' (it names the output directory)"
    if len(name) > MAX_NAME_LENGTH:
        return f"{len(name)} characters is too long (at most {MAX_NAME_LENGTH}: it names the output directory)"
    return None


# --- Chains of N ships (ship 1 leads; a pair is the chain of 2) -----------------------------------

__all__ += ["CHAIN_SHIP_STATES", "chain_state_order", "chain_to_pair_permutation", "chain_towline_angle_names"]

#: The four states of one ship in a chain's state vector, in their order.
CHAIN_SHIP_STATES = ("psi", "v", "r", "y")


def chain_state_order(n_ships: int) -> tuple[str, ...]:
    """The chain's state order: (psi1, v1, r1, y1, psi2, ..., yN), ship 1 (the leading one) first.

    Ship k (1-based) owns indices 4(k-1) .. 4(k-1)+3. For n_ships = 2 the names are those of
    :data:`STATE_ORDER`, in another order (see :func:`chain_to_pair_permutation`).
    """
    if int(n_ships) != n_ships or n_ships < 1:
        raise ValueError(f"n_ships must be an integer >= 1, not {n_ships!r}")
    return tuple(f"{s}{k}" for k in range(1, int(n_ships) + 1) for s in CHAIN_SHIP_STATES)


def chain_to_pair_permutation() -> tuple[int, ...]:
    """Indices p with x_pair = x_chain[p] (N = 2): (5, 6, 1, 2, 7, 3, 4, 0).

    A chain matrix A of two ships becomes the pair's :data:`STATE_ORDER` matrix as A[p][:, p].
    """
    order = chain_state_order(2)
    return tuple(order.index(name) for name in STATE_ORDER)


def chain_towline_angle_names(n_ships: int) -> tuple[str, ...]:
    """The towline angles a chain run records: gamma1 .. gamma{N-1}; for N = 2 the pair's ``gamma``."""
    if int(n_ships) != n_ships or n_ships < 2:
        raise ValueError(f"a chain has at least 2 ships, not {n_ships!r}")
    return ("gamma",) if n_ships == 2 else tuple(f"gamma{j}" for j in range(1, int(n_ships)))


# --- A chain's names as a user gives and reads them (the scenario's ``initial``, the CSV) ---------

__all__ += ["chain_signal_names", "chain_state_names"]


def chain_state_names(n_ships: int) -> tuple[str, ...]:
    """The 4N hull states as a user gives and reads them: y1 .. yN, psi1 .., v1 .., r1 .. (1 leads);
    for n_ships = 2 exactly :data:`STATE_NAMES`."""
    if int(n_ships) != n_ships or n_ships < 2:
        raise ValueError(f"a chain has at least 2 ships, not {n_ships!r}")
    return tuple(f"{s}{k}" for s in ("y", "psi", "v", "r") for k in range(1, int(n_ships) + 1))


def chain_signal_names(n_ships: int) -> tuple[str, ...]:
    """Everything a chain's run records: the states, ``delta`` and the towline angles
    (:func:`chain_towline_angle_names`); for n_ships = 2 exactly :data:`SIGNAL_NAMES`."""
    return (*chain_state_names(n_ships), "delta", *chain_towline_angle_names(n_ships))

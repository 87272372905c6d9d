"""The names every layer shares, written once: state orders, signals, gains, master algorithms.

Subscript 1 is the leading (towing) ship, 2 the trailing (towed) one. The physics package does not
import this module (it is bundled, standard library only, into the FMUs); its FMU variables are the
per-hull names ``v, r, psi, y``.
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

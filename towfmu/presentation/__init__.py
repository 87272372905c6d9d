"""The one presentation layer: numbers of the analyses (nondimensional, with their kinds) turned into
the scenario's units, labels and sentences (terminal text, JSON, CSV, plot axes, the report).

Analyses (:mod:`towfmu.linear`, :mod:`towfmu.nonlinear`, :mod:`towfmu.studies`) compute in the
model's nondimensional units and return numbers; every number a user reads goes through
:class:`towfmu.physics.units.Units` here, by its kind (:data:`towfmu.physics.units.KINDS`). A
nondimensional scenario reads exactly as the thesis' (lengths in L, times in L/U); an SI one in
metres, seconds, newtons and 1/s.

* :mod:`towfmu.presentation.quantities`: one value with its unit, parameter labels and symbols.
* :mod:`towfmu.presentation.analyses`: margins, sensitivities and the stability verdict (text, JSON).
"""

from __future__ import annotations

from towfmu.presentation.quantities import (
    axis_label,
    degree_label,
    number,
    parameter_value_text,
    quantity,
    rate_text,
    time_text,
    unit_suffix,
    units_description,
    user_parameter,
    user_value,
)

__all__ = [
    "axis_label",
    "degree_label",
    "number",
    "parameter_value_text",
    "quantity",
    "rate_text",
    "time_text",
    "unit_suffix",
    "units_description",
    "user_parameter",
    "user_value",
]

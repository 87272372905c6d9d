"""Scenarios: the JSON format, its validation, and the Scenario data classes.

- :mod:`.schema`      the Scenario and the JSON reader (validated before anything runs)
- :mod:`.dimensional` the reader of SI scenarios (``"units": "SI"``), used by ``schema``
- :mod:`.sections`    the sections both readers share (towline, controller, simulation, a ship)
- :mod:`.validation`  primitives shared with the study specs (one field, one reason)
- :mod:`.bundled`     the scenarios and study specs shipped as package data; a bare name
                      (``unstable``) means the bundled file
"""

from towfmu.scenario import bundled as _bundled
from towfmu.scenario import schema as _schema
from towfmu.scenario.bundled import *  # noqa: F403
from towfmu.scenario.schema import *  # noqa: F403

__all__ = [*_schema.__all__, *_bundled.__all__]

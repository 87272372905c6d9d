"""Exceptions of towfmu.

Every error towfmu raises on purpose derives from :class:`TowfmuError`, so a
caller (the command line, a test) can tell an expected failure from a bug.
"""

from __future__ import annotations

__all__ = ["FmuMissingError", "ScenarioError", "SimulationError", "TowfmuError"]


class TowfmuError(Exception):
    """Base class of the errors towfmu raises on purpose."""


class ScenarioError(TowfmuError, ValueError):
    """A scenario (file, dict or command-line override) is invalid.

    ``field`` is the dotted path of the offending entry (``towline.length``,
    ``ships.leading.Yv``, ``simulation``), ``reason`` says what is wrong with
    it; ``str(error)`` is ``"<field>: <reason>"``.
    """

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(field, reason)
        self.field = field
        self.reason = reason

    def __str__(self) -> str:
        return f"{self.field}: {self.reason}"


class FmuMissingError(TowfmuError):
    """An FMU is not there or cannot be loaded (typically: not built yet)."""


class SimulationError(TowfmuError):
    """The co-simulation failed (an FMU refused a step, the master broke down, ...)."""

"""A run's summary in the scenario's units: the tow in words and the lines ``towfmu run`` prints.

The summary's numbers (:class:`towfmu.output.results.Summary`) are in the run's own units: the
FMUs speak SI, so an SI run's offsets are in m and its times in s; a nondimensional run's in ship
lengths and L/U. Only the labels are written here.
"""

from __future__ import annotations

from typing import Any

from towfmu.names import GAIN_NAMES
from towfmu.physics.units import GAIN_KINDS, KNOT

__all__ = ["summary_text", "tow_text"]

_TREND_TEXT = {
    "decays": "decays (the offsets' envelope shrinks: stable)",
    "grows": "grows (the offsets' envelope widens: unstable)",
    "steady": "steady (the offsets' envelope neither shrinks nor widens by 10%)",
    "too short": "too short a run to tell",
}


def tow_text(scenario: Any) -> str:
    """An SI scenario's tow in words: ships [m], speed [knots], tension [kN], towline [m]."""
    u, tow = scenario.user_units, scenario.towline
    L1, L2 = scenario.ship_lengths
    sc = scenario.scale
    return (
        f"{scenario.leading.name} ({L1:g} m) towing {scenario.trailing.name} ({L2:g} m) at "
        f"{sc.speed / KNOT:.3g} knots ({sc.speed:.4g} m/s); tension {u.to_user(tow.tension, 'force') / 1000:.4g} kN, "
        f"towline {u.to_user(tow.length, 'length'):.4g} m"
    )


def _periods_note(s: Any) -> str:
    if s.mode_period is None or not s.mode_period > 0.0:
        return ""
    n = s.t_end / s.mode_period
    need = "" if s.trend != "too short" else ", needs 4"
    unit = " s" if s.si else ""
    return f" ({n:.3g} periods of the least-damped mode, period {s.mode_period:.4g}{unit}{need})"


def _gain_unit(name: str, si: bool) -> str:
    if not si:
        return ""
    from towfmu.physics.units import KINDS

    unit = KINDS[GAIN_KINDS[name]].si_unit
    return " rad/rad" if unit == "1" else f" {unit}"


def summary_text(s: Any) -> str:
    """The summary as a few lines of text for the terminal."""
    t = " s" if s.si else ""
    offset = "m" if s.si else "ship lengths"
    lines = [f"scenario     {s.name}"]
    if s.tow:
        lines.append(f"tow          {s.tow}")
    lines.append(f"master       {s.algorithm}, step {s.step_size:g}{t}, to t = {s.stop_time:g}{t}")
    if s.gains is not None:
        lines.append(
            "gains        "
            + ", ".join(f"{n} = {k:.6g}{_gain_unit(n, s.si)}" for n, k in zip(GAIN_NAMES, s.gains, strict=True))
        )
    if s.completed:
        lines.append(f"run          completed to t = {s.t_end:g}{t}")
    else:
        lines.append(f"run          STOPPED EARLY at t = {s.t_end:g}{t}: {s.message}")
    sat = f" (saturated at the {s.rudder_limit_deg:.3g} deg limit)" if s.rudder_saturated else ""
    lines += [
        f"|y1|         final {s.final_y1:.4g}, peak {s.peak_y1:.4g} {offset}",
        f"|y2|         final {s.final_y2:.4g}, peak {s.peak_y2:.4g} {offset}",
        f"|delta|      peak {s.peak_delta_deg:.4g} deg{sat}",
        f"|gamma|      peak {s.peak_gamma_deg:.4g} deg",
        f"motion       {_TREND_TEXT.get(s.trend, s.trend)}" + _periods_note(s),
        f"wall time    {s.wall_time:.3g} s",
    ]
    return "\n".join(lines)

"""Sweeps, regions and designs in the scenario's units: the lines their commands print.

The results (:mod:`towfmu.studies`) are in the model's units; the base scenario's
:class:`~towfmu.physics.units.Units` turns each number into its units here.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["design_text", "region_text", "sweep_text"]


def _unit(units: Any, name: str) -> str:
    """`` m``: the unit of a parameter after its value in text (none in the thesis' form)."""
    return f" {units.parameter_unit(name)}" if units.si else ""


def region_text(result: Any) -> str:
    """A few lines for the terminal."""
    s = result.spec
    units = s.base.user_units
    counts = {st: int(np.sum(result.status == st)) for st in ("stable throughout", "unstable throughout")}
    fam = ", ".join(f"{a.name} in {np.array2string(a.values * units.parameter_factor(a.name), separator=', ')}"
                    + _unit(units, a.name) for a in s.family)  # fmt: skip
    fy = units.parameter_factor(result.y_name)
    lines = [
        f"region {s.name}: {result.y_name} crossings over {s.x.name} ({len(s.x)} values)"
        + (f" for {fam}" if fam else "")
        + f"; {result.method}, root {result.root}, {result.elapsed:.2f} s on {result.executor}",
        f"  {len(result.outer_values)} points, {result.value.size} crossings; {counts['stable throughout']} stable "
        f"throughout, {counts['unstable throughout']} unstable throughout the {result.y_name} range "
        f"[{result.y[0] * fy:g}, {result.y[-1] * fy:g}]{_unit(units, result.y_name)}",
    ]
    diff = result.classical_differs()
    if diff:
        chain = s.base.n_ships > 2
        who, what = ("each towed ship between its lines", "chain") if chain else ("trailing ship alone", "pair")
        lines.append(
            f"  classical criteria ({who}) say stable where the coupled {what} is unstable at "
            f"{diff['classical_misses']} of {diff['points']} grid points; unstable where it is stable at "
            f"{diff['classical_pessimistic']}"
        )
    return "\n".join(lines)


def sweep_text(result: Any) -> str:
    """A few lines for the terminal: per curve, the range of the degree and its zero crossings."""
    s = result.spec
    units = s.base.user_units
    fx, fr = units.parameter_factor(s.vary.name), units.factor("rate")
    deg = f" {units.unit('rate')}" if units.si else ""
    lines = [f"sweep {s.name}: degree of stability against {s.vary.name} ({len(s.vary)} values, "
             f"{len(result.combinations)} curve(s)); {result.method}, {result.elapsed:.2f} s on {result.executor}"]  # fmt: skip
    for combo, zc, d in zip(result.combinations, result.zero_crossings(), result.degree, strict=False):
        label = (
            ", ".join(f"{k} = {v * units.parameter_factor(k):g}{_unit(units, k)}" for k, v in combo.items()) or "base"
        )
        cross = "; ".join(
            f"{c['direction']} at {s.vary.name} = {c['value'] * fx:.5g}{_unit(units, s.vary.name)}" for c in zc
        ) or (  # fmt: skip
            "stable throughout" if np.all(d < 0) else "unstable throughout" if np.all(d > 0) else "no sign change"
        )
        lines.append(f"  {label}: degree in [{d.min() * fr:.4g}, {d.max() * fr:.4g}]{deg}; {cross}")
    return "\n".join(lines)


def design_text(d: dict, seconds: float) -> str:
    """Three lines of a design.json ``d`` (in its base's units, named in its ``units``): the design,
    pole placement, the best single pole placement; ``seconds`` the design's wall time."""
    units = d.get("units")

    def gains(block: dict) -> str:
        u = units["gains"] if units else {}
        return ", ".join(f"{k} = {v:.6g}" + (f" {u[k]}" if u and u[k] != "1" else "") for k, v in block.items())

    def worst(r: dict) -> str:
        if units:
            return f"{r['worst_degree_of_stability_per_second']:+.6g} 1/s"
        return f"{r['worst_degree_of_stability']:+.6f}"

    def at(point: dict) -> str:
        u = units["envelope"] if units else {}
        return ", ".join(f"{k} = {v:g}" + (f" {u[k]}" if k in u else "") for k, v in point.items())

    tc_unit = " s" if units else ""
    verdict = "stable everywhere" if d["stable_everywhere"] else "NOT stable everywhere"
    lines = [f"design: {gains(d['controller']['gains'])}", f"  worst degree of stability {worst(d)} ({verdict}) at "
             + at(d["worst_at"])
             + f"; effort {d['effort']:.4f} rad (limit {d['effort_limit']:.4f}, {d['effort_limit_from']})"]  # fmt: skip
    for key, label in (("pole_placement", "pole placement"), ("best_pole_placement", "best pole placement")):
        r = d[key]
        if r is not None:
            lines.append(f"{label} TC = {r['time_constant']:.6g}{tc_unit}: worst {worst(r)}, "
                         f"effort {r['effort']:.4f} rad")  # fmt: skip
    lines.append(f"{d['plants']} plants, {seconds:.1f} s")
    return "\n".join(lines)

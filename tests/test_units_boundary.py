"""Real units through every answer: the same physical tow written three ways gives the same answers.

(a) the thesis' nondimensional form (SLICE towing Kaimalino, unstable.json's tow), (b) SI with
L = 60 m at 5 knots, (c) SI with L = 150 m at 12 knots and the trailing ship's coefficients on its
own length (120 m, not the leading ship's). Every command in :data:`COMMANDS` runs on each, and
every number of every file it writes must equal the others after conversion (to 1e-9 relative for
JSON and CSV; to the printed digits for the report's text). The conversions here are the test's
own (the SNAME prime system written out), not towfmu's table; every numeric field of every output
must have a kind in :data:`FIELD_KINDS` (or be declared a non-quantity), so a field or a command
added later fails until it converts. Plus: the design's gains hold when pasted into the SI
scenario, and the report's map puts the scenario's point on the side of its verdict.
"""

from __future__ import annotations

import copy
import csv
import json
import math
import re
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from towfmu.physics.ships import HULL_COEFFICIENT_NAMES, KAIMALINO, SLICE

ROOT = Path(__file__).resolve().parents[1]
RHO = 1025.0
KNOT = 1852.0 / 3600.0
#: A coefficient's dimensional value is c' * rho/2 * U^a * L^n: (a, n), written out independently.
DIMENSIONS = {
    "m": (0, 3), "Iz": (0, 5), "Yvdot": (0, 3), "Yrdot": (0, 4), "Nvdot": (0, 4), "Nrdot": (0, 5),
    "Yv": (1, 2), "Yr": (1, 3), "Nv": (1, 3), "Nr": (1, 4), "Ydelta": (2, 2), "Ndelta": (2, 3), "u": (1, 0),
}  # fmt: skip

# The nondimensional tow: unstable.json's (T 0.005, l 1.2, xp 0.5, TC 1.2), run for 6 time units.
TOW = {"tension": 0.005, "length": 1.2, "xp1": 0.5, "xp2": 0.5, "tc": 1.2, "y1": 0.01}
STEP, STOP, EVERY = 0.01, 6.0, 0.1


@dataclass(frozen=True)
class Variant:
    """One way of writing the tow: reference length L [m] and speed U [m/s] (None: nondimensional),
    the trailing ship's own length L2 [m]."""

    name: str
    L: float | None = None
    U: float | None = None
    L2: float | None = None
    own: tuple = ()  # a chain's: every ship's own length [m] (ships[0] first); () for the pair

    @property
    def n_ships(self) -> int:
        return max(2, len(self.own))

    @property
    def si(self) -> bool:
        return self.L is not None

    def factor(self, kind: str) -> float:
        """User value per nondimensional value of a quantity of ``kind`` (the test's own table)."""
        if "/" in kind and kind.startswith("rate/"):  # a derivative dD/dp
            return self.factor("rate") / self.factor(kind[5:])
        if not self.si or kind in ("model", "dimensionless", "angle", "gain.k_psi"):
            return 1.0
        L, U, q = self.L, self.U, 0.5 * RHO
        if kind.startswith("coef."):  # prime on the ship's own length: c_own = c_L (L / L_own)^n
            _, ship, name = kind.split(".")
            if ship.startswith("ships["):  # a chain's ship by index
                own = self.own[int(ship[6:-1])]
            else:
                own = (self.own[1] if self.own else self.L2) if ship == "trailing" else L
            return (L / own) ** DIMENSIONS[name][1]
        return {
            "length": L, "time": L / U, "rate": U / L, "speed": U, "force": q * U**2 * L**2,
            "yaw_rate": U / L, "gain.k_v": 1.0 / U, "gain.k_r": L / U, "gain.k_y": 1.0 / L,
            "deg": 180.0 / math.pi, "deg_rate": 180.0 / math.pi * U / L, "density": q,
            "acceleration": U**2 / L, "angular_acceleration": U**2 / L**2,
        }[kind]  # fmt: skip


ND = Variant("nondimensional")
SI_60 = Variant("SI_60m_5kn", 60.0, 5.0 * KNOT, 60.0)
SI_150 = Variant("SI_150m_12kn", 150.0, 12.0 * KNOT, 120.0)
VARIANTS = (ND, SI_60, SI_150)


def scenario_dict(v: Variant, name: str = "tow") -> dict:
    """The tow written in ``v``'s units."""
    if not v.si:
        return {
            "name": name, "ships": {"leading": "SLICE", "trailing": "Kaimalino"},
            "towline": {"tension": TOW["tension"], "length": TOW["length"], "attachment_leading": TOW["xp1"],
                        "attachment_trailing": TOW["xp2"]},
            "controller": {"time_constant": TOW["tc"], "rudder_limit": 0.4},
            "initial": {"y1": TOW["y1"]},
            "simulation": {"stop_time": STOP, "step_size": STEP, "output_interval": EVERY},
        }  # fmt: skip
    L, U, L2 = v.L, v.U, v.L2
    lead = {k: getattr(SLICE, k) for k in HULL_COEFFICIENT_NAMES}
    trail = {k: getattr(KAIMALINO, k) * (L / L2) ** DIMENSIONS[k][1] for k in HULL_COEFFICIENT_NAMES}
    t = L / U
    return {
        "name": name, "units": "SI", "speed": U, "water_density": RHO,
        "ships": {"leading": {"name": "SLICE", "length": L, "coefficients": lead,
                              "rudder": {"Ydelta": SLICE.Ydelta, "Ndelta": SLICE.Ndelta}},
                  "trailing": {"name": "Kaimalino", "length": L2, "coefficients": trail}},
        "towline": {"tension": TOW["tension"] * 0.5 * RHO * U**2 * L**2, "length": TOW["length"] * L,
                    "attachment_leading": TOW["xp1"] * L, "attachment_trailing": TOW["xp2"] * L},
        "controller": {"time_constant": TOW["tc"] * t, "rudder_limit": 0.4},
        "initial": {"y1": TOW["y1"] * L},
        "simulation": {"stop_time": STOP * t, "step_size": STEP * t, "output_interval": EVERY * t},
    }  # fmt: skip


# --------------------------------------------------------------------------- reading outputs


def flatten(doc, path: str = "") -> dict[str, float]:
    """Every numeric leaf of a JSON document, by its dotted path (list items by index)."""
    out: dict[str, float] = {}
    if isinstance(doc, bool) or doc is None or isinstance(doc, str):
        return out
    if isinstance(doc, (int, float)):
        out[path] = float(doc)
    elif isinstance(doc, dict):
        for k, v in doc.items():
            out.update(flatten(v, f"{path}.{k}" if path else str(k)))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out.update(flatten(v, f"{path}[{i}]"))
    return out


def _keyed_sensitivities(doc: dict) -> dict:
    """linear.json with its ranked sensitivities keyed by parameter (the ranking is compared apart)."""
    doc = copy.deepcopy(doc)
    s = doc.get("sensitivities")
    if s:
        s["order"] = [r["parameter"] for r in s["ranked"]]
        s["ranked"] = {r["parameter"]: r for r in s.pop("ranked")}
    return doc


def _param_kind(name: str) -> str:
    if name.startswith(("leading.", "trailing.", "ships[")):
        return "coef." + name
    m = re.fullmatch(r"towlines\[\d+\]\.(\w+)", name)
    if m:  # a chain's line
        return {"tension": "force", "length": "length", "attachment_leading": "length",
                "attachment_trailing": "length"}[m.group(1)]  # fmt: skip
    if name.startswith("gain."):
        return name
    return {"tension": "force", "length": "length", "tc": "time", "xp1": "length", "xp2": "length",
            "speed": "speed"}[name]  # fmt: skip


#: Non-quantities: metadata, wall times, counts, indices, the scale itself (compared nowhere).
SKIP = re.compile(
    r"(^|\.)(elapsed_s|wall_time_s|wall_time|seconds|executor|evaluations|best_start|starts|points|plants|"
    r"samples|unstable|crossings|seed|n|grid|reference_length_m|speed_m_s|water_density_kg_m3|spec|base|"
    r"status_counts|classical_vs_coupled|perturbation|error_estimate|perturbation_disagreement)(\.|\[|$)"
)

#: (regex on the dotted path, kind): the first match wins. Kind "param:<group>" takes the parameter
#: named by that regex group; "rate/param:<group>" its derivative.
FIELD_KINDS: dict[str, list[tuple[str, str]]] = {
    "linear.json": [
        (r"^(jacobian|analytic_jacobian|eigenvalues|modes|max_abs_difference)\b", "model"),
        (r"^degree_of_stability$", "model"),
        (r"^(eigenvalues_per_second|degree_of_stability_per_second|max_eigenvalue_difference_per_second)\b", "rate"),
        (r"^classical_criteria\.(xp2|nv_over_yv)$", "length"),
        (r"^classical_criteria\.critical_tension$", "force"),
        (r"^classical_criteria\.(alpha1|alpha2)$", "model"),
        (r"^margins\.degree_of_stability$", "rate"),
        (
            r"^margins\.parameters\.([\w.\[\]]+?)\.(value|range\[\d\]|below\.value|above\.value|crossings\[\d+\]\.value)$",
            "param:1",
        ),
        (r"^margins\.parameters\.[\w.\[\]]+?\.(below|above|crossings\[\d+\])\.frequency$", "rate"),
        (r"^margins\.parameters\.[\w.\[\]]+?\.(below|above|crossings\[\d+\])\.relative_change$", "model"),
        (r"^margins\.least_damped_mode\.eigenvalue\[\d\]$", "rate"),
        (r"^margins\.least_damped_mode\.(period|time_constant|min_run_for_envelope)$", "time"),
        (r"^margins\.least_damped_mode\.(damping_ratio|share\.[\w ]+)$", "model"),
        (r"^margins\.hopf\.(tc|period)$", "time"),
        (r"^margins\.hopf\.l1$", "model"),
        (r"^margins\.hopf\.(basin_edge\.y\d+|basin_edge_y1)$", "length"),
        (r"^margins\.hopf\.basin_edge\.(psi\d+|delta|gamma\d*)$", "angle"),
        (r"^sensitivities\.(degree_of_stability|critical_eigenvalue\[\d\])$", "rate"),
        (r"^sensitivities\.ranked\.([\w.\[\]]+)\.value$", "param:1"),
        (
            r"^sensitivities\.ranked\.([\w.\[\]]+)\.(d_degree_d_parameter|d_eigenvalue_d_parameter\[\d\])$",
            "rate/param:1",
        ),
        (r"^sensitivities\.ranked\.[\w.\[\]]+\.elasticity$", "model"),
        # a chain's (issue 20): per-ship modes, each towed ship's criteria
        (r"^(n_ships|critical_mode)\b", "model"),
        (r"^classical_criteria\[\d+\]\.(ship|hurwitz)$", "model"),
        (r"^classical_criteria\[\d+\]\.critical_tension_ahead$", "force"),
        (r"^extraction\.", "skip"),
        # The sanity checks of an SI tow (Froude number, tension against the towed ship's resistance):
        # they judge the real ship at its real speed, which (b) and (c) do not share (dynamically
        # similar tows of different size and speed); the nondimensional form has none.
        (r"^warnings\[\d+\]\.", "skip"),
    ],
    "sweep.json": [
        (r"^curves\[\d+\]\.series\.([\w.\[\]]+)$", "param:1"),
        (r"^curves\[\d+\]\.zero_crossings\[\d+\]\.value$", "param:vary"),
        (r"^curves\[\d+\]\.(max_degree|min_degree)$", "rate"),
    ],
    "region.json": [(r"^xtol$", "param:vary")],
    "design.json": [
        (r"^(|pole_placement\.|best_pole_placement\.)controller\.gains\.(\w+)$", "gain:2"),
        (r"^(|pole_placement\.|best_pole_placement\.)worst_degree_of_stability$", "model"),
        (r"^(|pole_placement\.|best_pole_placement\.)worst_degree_of_stability_per_second$", "rate"),
        (r"^(|pole_placement\.|best_pole_placement\.)worst_at\.(tension)$", "force"),
        (
            r"^(|pole_placement\.|best_pole_placement\.)worst_at\.(length|attachment_leading|attachment_trailing)$",
            "length",
        ),
        (r"^(|pole_placement\.|best_pole_placement\.)worst_at\.speed$", "speed"),
        (r"^(|pole_placement\.|best_pole_placement\.)worst_at\.sample$", "model"),
        (r"^(|pole_placement\.|best_pole_placement\.)time_constant$", "time"),
        (r"^(|pole_placement\.|best_pole_placement\.)(effort|effort_limit)$", "angle"),
        (
            r"^(|pole_placement\.|best_pole_placement\.)effort_detail\.(peak_rudder_angle|per_initial_condition\.\w+)$",
            "angle",
        ),
        (r"^(|pole_placement\.|best_pole_placement\.)effort_detail\.peak_time\.\w+$", "time"),
        (r"^(|pole_placement\.|best_pole_placement\.)effort_detail\.leading_ship_abscissa$", "rate"),
        (r"^envelope\.tension\[\d+\]$", "force"),
        (r"^envelope\.(length|attachment_leading|attachment_trailing)\[\d+\]$", "length"),
        (r"^envelope\.speed\[\d+\]$", "speed"),
        (r"^solver\.", "skip"),
    ],
    "motion.json": [
        (r"^(tc|step_size|segments\[\d+\])$", "time"),
        (r"^initial\.y\d$", "length"),
        (r"^verdict\.(stop_time|divergence_time|period|first_saturation|check_time)$", "time"),
        (r"^verdict\.(growth_rate|early_rate|late_rate)$", "rate"),
        (
            r"^verdict\.(tolerance|period_change|change_per_period|saturated_fraction|perturbation_ratio|n_peaks)$",
            "model",
        ),
        (r"^verdict\.(amplitude|offset|peak)\.y\d$", "length"),
        (r"^verdict\.(amplitude|offset|peak)\.(psi\d|delta|gamma\d*)$", "angle"),
        (r"^verdict\.(final_amplitude|extrapolated_amplitude)$", "length"),
        (r"^verdict\.(rudder_limit|max_gamma)$", "angle"),
        (r"^linear\.(eigenvalue\[\d\]|degree_of_stability)$", "rate"),
        (r"^(linear\.period|hopf\.tc_crit|hopf\.period)$", "time"),
        (r"^hopf\.l1$", "model"),
    ],
    "uncertainty.json": [
        (r"^nominal_degree_of_stability$", "rate"),
        (r"^(probability_of_instability|wilson_95\[\d\]|clopper_pearson_95\[\d\])$", "model"),
        (r"^(valid_samples|failed_samples\.count|failed_samples\.reasons\.\w+|critical_tc\.failed_samples)$", "model"),
        (r"^degree_of_stability\.(mean|std|min|max|median|p\d+|histogram\.edges\[\d+\])$", "rate"),
        (r"^degree_of_stability\.histogram\.(counts\[\d+\]|below|above)$", "model"),
        (r"^critical_tc\.(nominal_tc|mean|std|min|max|median|p\d+|histogram\.edges\[\d+\])$", "time"),
        (r"^critical_tc\.(none_in_range|below_nominal|histogram\.(counts\[\d+\]|below|above))$", "model"),
        (r"^region\.x\[\d+\]$", "length"),
        (r"^region\.tc\[\d+\]$", "time"),
        (r"^region\.operating_point\[0\]$", "length"),
        (r"^region\.operating_point\[1\]$", "time"),
        (r"^region\.nominal_degree\[\d+\]\[\d+\]$", "rate"),
        (r"^region\.probability\[\d+\]\[\d+\]$", "model"),
    ],
}
#: The sensitivities dD/dp are difference quotients of the closed-form matrix (a 4th-order stencil at a
#: relative step of 1e-3): the same tow's inputs, equal to the last bit or two after conversion, move
#: them by ~1e-9 of their value (round-off / step); they and the elasticities are compared to 1e-8.
DIFFERENCE_RTOL = 1e-8
#: A path present only in the SI outputs, and its nondimensional counterpart.
SI_ONLY = {
    r"^eigenvalues_per_second(.*)$": r"eigenvalues\1",
    r"^degree_of_stability_per_second$": "degree_of_stability",
    r"^(|pole_placement\.|best_pole_placement\.)worst_degree_of_stability_per_second$": r"\1worst_degree_of_stability",
}


def field_kind(file: str, path: str, context: dict) -> str | None:
    """The kind of a numeric field, "skip" for a non-quantity; None: not declared (the test fails)."""
    if SKIP.search(path):
        return "skip"
    for pattern, kind in FIELD_KINDS[file]:
        m = re.search(pattern, path)
        if m:
            if kind.startswith(("param:", "rate/param:")):
                prefix, ref = kind.split("param:")
                name = context["vary"] if ref == "vary" else m.group(int(ref))
                return prefix + _param_kind(name)
            if kind.startswith("gain:"):
                return "gain." + m.group(int(kind[5:]))
            return kind
    return None


def compare_numbers(file: str, docs: dict[Variant, dict[str, float]], context: dict, rtol: float = 1e-9) -> None:
    """Every variant's numbers, converted to the model's units, equal the nondimensional ones."""
    ref = next(iter(docs.values()))  # the row set's nondimensional variant comes first
    undeclared = []
    for v, nums in docs.items():
        missing = set(ref) - set(nums)
        assert not missing, (file, v.name, sorted(missing)[:5])
        for path, x in nums.items():
            nd_path = path
            if path not in ref:
                for pat, repl in SI_ONLY.items():
                    if re.search(pat, path):
                        nd_path = re.sub(pat, repl, path)
                        break
                else:
                    kind = field_kind(file, path, context)
                    if kind == "skip":
                        continue
                    raise AssertionError(f"{file}: {path} only in {v.name}")
            kind = field_kind(file, path, context)
            if kind is None:
                undeclared.append(path)
                continue
            if kind == "skip":
                continue
            model = x / v.factor(kind)
            want = ref[nd_path] / ND.factor(kind)
            if math.isinf(want) or math.isinf(model):  # e.g. a critical tension that does not exist
                assert want == model, (file, v.name, path, x, want)
                continue
            derived = path.startswith("sensitivities.ranked.") and not path.endswith(".value")
            tol = DIFFERENCE_RTOL if derived else rtol
            group = re.sub(r"\[\d+\]", "", nd_path)
            scale = max(abs(ref[p]) for p in ref if re.sub(r"\[\d+\]", "", p) == group)
            assert abs(model - want) <= tol * max(abs(want), abs(model)) + 1e-12 * scale, (
                file, v.name, path, kind, x, model, want
            )  # fmt: skip
    assert not undeclared, f"{file}: numeric fields without a kind (declare them): {undeclared[:8]}"


def read_csv(path: Path) -> tuple[list[str], list[list[str]]]:
    with path.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


#: CSV column -> kind (an SI timeseries column's suffix names its unit).
CSV_KINDS = {
    "time": "time", "time_s": "time", "delta": "angle", "gamma": "angle",
    **{f"{s}{k}": kind for k in range(1, 4) for s, kind in (("y", "length"), ("psi", "angle"), ("v", "speed"),
                                                            ("r", "yaw_rate"))},
    "gamma1": "angle", "gamma2": "angle",
    "degree_of_stability": "rate", "critical_frequency": "rate", "degree_design": "rate",
    "degree_pole_placement": "rate", "degree_best_pole_placement": "rate", "n_crossings": "model",
    # hopf.csv
    "y1_start": "length", "degree": "rate", "linear_period": "time", "stop_time": "time", "divergence_time": "time",
    "period": "time", "change_per_period": "model", "A_y1": "length", "A_y2": "length", "A_psi1": "angle",
    "A_psi2": "angle", "A_delta": "angle", "A_gamma": "angle", "peak_y2": "length", "peak_delta": "angle",
    "saturated_fraction": "model", "first_saturation": "time", "max_gamma_deg": "model",
    "normal_form_A_y2": "length", "normal_form_A_delta": "angle", "wall_time_s": "skip",
    # a chain's hopf.csv: every ship's and line's amplitudes, the last ship's peak and normal form
    **{f"{c}y3": "length" for c in ("A_", "peak_", "normal_form_A_")}, "A_psi3": "angle", "A_gamma1": "angle",
    "A_gamma2": "angle",
}  # fmt: skip


def csv_kind(column: str, si: bool) -> str | None:
    if column in CSV_KINDS:
        return CSV_KINDS[column]
    base = column.split("_")[0]
    if si and column.endswith("_deg"):
        return "deg"
    if si and column.endswith("_deg_s"):
        return "deg_rate"
    if si and column[:-2] in CSV_KINDS and column.endswith(("_m", "_s")):
        return CSV_KINDS[column[: column.rindex("_")]]
    if si and column.endswith("_m_s"):
        return CSV_KINDS[base]
    if column.endswith("_crit"):
        return _param_kind(column[:-5])
    try:
        return _param_kind(column)
    except KeyError:
        return None


def compare_csv(file: str, paths: dict[Variant, Path], rtol: float = 1e-9) -> None:
    """Same rows, same text columns, every numeric column equal after conversion (relative to the
    column's largest magnitude for a time series)."""
    ref_head, ref_rows = read_csv(next(iter(paths.values())))
    for v, p in paths.items():
        head, rows = read_csv(p)
        assert len(head) == len(ref_head) and len(rows) == len(ref_rows), (file, v.name)
        for j, (col, ref_col) in enumerate(zip(head, ref_head, strict=True)):
            kind = csv_kind(col, v.si)
            ref_kind = csv_kind(ref_col, False)
            texts = [r[j] for r in rows]
            ref_texts = [r[j] for r in ref_rows]
            try:
                ref_x = np.array([float(t) if t else np.nan for t in ref_texts])
            except ValueError:  # a text column (direction, status, verdict)
                assert texts == ref_texts, (file, v.name, col)
                continue
            assert kind is not None and ref_kind is not None, f"{file}: column {col!r} has no kind"
            if kind == "skip":
                continue
            x = np.array([float(t) if t else np.nan for t in texts]) / v.factor(kind)
            ref_x = ref_x / ND.factor("deg" if ref_kind == "deg" else ref_kind)
            if kind in ("deg", "deg_rate"):
                ref_x = ref_x  # the nondimensional CSV is in radians
            assert np.array_equal(np.isnan(x), np.isnan(ref_x)), (file, v.name, col)
            ok = ~np.isnan(ref_x)
            scale = np.max(np.abs(ref_x[ok])) if ok.any() else 0.0
            err = np.abs(x[ok] - ref_x[ok])
            assert np.all(err <= rtol * np.maximum(np.abs(ref_x[ok]), 1e-3 * scale) + 1e-13 * scale), (
                file, v.name, col, float(err.max())
            )  # fmt: skip


# --------------------------------------------------------------------------- the report's text


def _cells(html: str, table: str) -> list[list[str]]:
    m = re.search(rf'<table id="{table}">(.*?)</table>', html, re.S)
    assert m, table
    rows = re.findall(r"<tr>(.*?)</tr>", m.group(1), re.S)
    return [[re.sub(r"<[^>]+>", "", c).strip() for c in re.findall(r"<td[^>]*>(.*?)</td>", r, re.S)] for r in rows
            if "<td" in r]  # fmt: skip


def _first_number(text: str) -> tuple[float, int] | None:
    m = re.search(r"[-+]?\d+(?:\.\d*)?(?:e[-+]?\d+)?", text)
    if not m:
        return None
    digits = len(re.sub(r"[^0-9]", "", m.group(0).split("e")[0]).lstrip("0")) or 1
    return float(m.group(0)), digits


def report_numbers(html: str) -> dict[str, tuple[float, int, str]]:
    """(value, significant digits printed, kind) of the report's tables' numbers."""
    out: dict[str, tuple[float, int, str]] = {}
    for row in _cells(html, "margins"):
        name = row[0].split(" ")[0]
        for col, text in zip(("value", "below", "above"), row[1:4], strict=True):
            n = _first_number(text)
            if n is not None and not text.startswith("none"):
                out[f"margins.{name}.{col}"] = (*n, _param_kind(name))
    for i, row in enumerate(_cells(html, "eigenvalues")):
        for col, text, kind in (("re", row[1], "rate"), ("im", row[2], "rate"), ("zeta", row[3], "model"),
                                ("period", row[4], "time")):  # fmt: skip
            n = _first_number(text)
            if n is not None:
                out[f"eigen.{i}.{col}"] = (*n, kind)
    for row in _cells(html, "sensitivities"):
        name = row[1].split(" ")[0]
        for col, text, kind in (("value", row[2], _param_kind(name)), ("derivative", row[3], "rate/" + _param_kind(name)),
                                ("elasticity", row[4], "model")):  # fmt: skip
            n = _first_number(text)
            if n is not None:
                out[f"sens.{name}.{col}"] = (*n, kind)
    return out


def compare_report(paths: dict[Variant, Path]) -> None:
    ref = report_numbers(next(iter(paths.values())).read_text(encoding="utf-8"))
    assert len(ref) > 40
    for v, p in paths.items():
        html = p.read_text(encoding="utf-8")
        assert ("Units: SI" in html) == v.si and ("Units: nondimensional" in html) == (not v.si)
        nums = report_numbers(html)
        assert set(nums) == set(ref), (v.name, set(nums) ^ set(ref))
        for key, (x, digits, kind) in nums.items():
            want = ref[key][0] * v.factor(kind)
            tol = 10.0 ** (1 - min(digits, ref[key][1])) * max(abs(want), abs(x))
            assert abs(x - want) <= tol + 1e-300, (v.name, key, x, want)


# --------------------------------------------------------------------------- the commands


def _sweep_spec(v: Variant, base: Path) -> dict:
    ft, ff = v.factor("time"), v.factor("force")
    return {"study": "sweep", "name": "tc_sweep", "base": str(base),
            "vary": {"parameter": "tc", "values": [x * ft for x in (0.6, 0.8, 1.0, 1.1, 1.2, 1.4)]},
            "series": {"tension": [x * ff for x in (0.005, 0.01)]}}  # fmt: skip


def _region_spec(v: Variant, base: Path) -> dict:
    fl, ft = v.factor("length"), v.factor("time")
    return {"study": "region", "name": "l_tc", "base": str(base),
            "x": {"parameter": "length", "values": [x * fl for x in (0.4, 0.8, 1.2, 1.6)]},
            "y": {"parameter": "tc", "values": [x * ft for x in np.linspace(0.2, 2.0, 10)]}}  # fmt: skip


def _design_spec(v: Variant, base: Path) -> dict:
    fl, ff, ft = v.factor("length"), v.factor("force"), v.factor("time")
    return {"name": "design", "base": str(base),
            "envelope": {"tension": [0.005 * ff, 0.01 * ff], "length": [1.0 * fl, 1.4 * fl]},
            "effort": {"pole_placement_time_constant": 1.2 * ft}, "grid": 2, "starts": 1, "candidates": 2}  # fmt: skip


@dataclass(frozen=True)
class Command:
    """A command of towfmu: how to run it on a scenario file (returns argv, after writing any spec it
    needs into the folder), and the files it writes that must agree."""

    argv: Callable[[Variant, Path, Path], list[str]]
    json: tuple[str, ...] = ()
    csv: tuple[str, ...] = ()
    report: bool = False
    context: Callable[[], dict] = dict
    compare: Callable[[dict[Variant, Path]], None] | None = None  # the command's own output, compared whole


def _spec_argv(command: str, make: Callable[[Variant, Path], dict]) -> Callable[[Variant, Path, Path], list[str]]:
    def argv(v: Variant, scenario: Path, out: Path) -> list[str]:
        spec = out.parent / f"{command}_{v.name}.json"
        spec.write_text(json.dumps(make(v, scenario)))
        workers = ["--workers", "1"] if command != "design" else []
        return [command, str(spec), "--out", str(out), "--quiet", "--no-plot", *workers]

    return argv


#: Every command of ``towfmu`` that reads a scenario and writes answers, with the outputs compared.
COMMANDS: dict[str, Command] = {
    "run": Command(
        lambda v, s, o: [
            "run",
            str(s),
            "--out",
            str(o),
            "--quiet",
            "--no-plots",
            "--linearize",
            "analytic",
            "--report",
        ],
        json=("linear.json",),
        csv=("timeseries.csv",),
        report=True,
    ),  # fmt: skip
    "sweep": Command(
        _spec_argv("sweep", _sweep_spec), json=("sweep.json",), csv=("sweep.csv",), context=lambda: {"vary": "tc"}
    ),  # fmt: skip
    "region": Command(
        _spec_argv("region", _region_spec),
        json=("region.json",),
        csv=("region.csv", "map.csv"),
        context=lambda: {"vary": "tc"},
    ),  # fmt: skip
    "design": Command(_spec_argv("design", _design_spec), json=("design.json",), csv=("margin_map.csv",)),
    "uncertainty": Command(
        lambda v, s, o: [
            "uncertainty",
            str(s),
            "--out",
            str(o),
            "--quiet",
            "--no-plot",
            "--samples",
            "100",
            "--spread",
            "5%",
            "--sobol",
            "0",
            "--tc-samples",
            "16",
            "--region",
            "length",
            "--region-samples",
            "4",
            "--workers",
            "1",
        ],
        json=("uncertainty.json",),
    ),  # fmt: skip
    "limit-cycle": Command(
        lambda v, s, o: [
            "limit-cycle",
            str(s),
            "--engine",
            "reference",
            "--stop-time",
            repr(300 * v.factor("time")),
            "--out",
            str(o),
            "--quiet",
        ],
        json=("motion.json",),
    ),
    "limit-cycle:diagram": Command(
        lambda v, s, o: [
            "limit-cycle",
            str(s),
            "--engine",
            "reference",
            "--tc",
            f"{1.0 * v.factor('time')!r}:{1.3 * v.factor('time')!r}:2",
            "--starts",
            repr(0.01 * v.factor("length")),
            "--stop-time",
            repr(200 * v.factor("time")),
            "--workers",
            "1",
            "--out",
            str(o),
            "--quiet",
            "--no-plot",
        ],
        csv=("hopf.csv",),
    ),  # fmt: skip
    "export-ssp": Command(
        lambda v, s, o: ["export-ssp", str(s), "--out", str(o / "tow.ssp")],
        compare=lambda outs: compare_ssp({v: o / "tow.ssp" for v, o in outs.items()}),
    ),
    "export-tow": Command(
        lambda v, s, o: ["export-tow", str(s), "--out", str(o / "tow_pair.fmu")],
        compare=lambda outs: compare_pair_fmus({v: o / "tow_pair.fmu" for v, o in outs.items()}),
    ),
}


def _ssp_numbers(path: Path) -> dict[str, tuple[float, str]]:
    """(value, unit) of every parameter of an SSP package's parameter sets, and its stop time and step."""
    out: dict[str, tuple[float, str]] = {}
    with zipfile.ZipFile(path) as z:
        for name in z.namelist():
            if name.endswith(".ssv"):
                root = ET.fromstring(z.read(name))
                for p in root.iter():
                    if p.tag.endswith("}Parameter"):
                        real = next(e for e in p if e.tag.endswith("}Real"))
                        out[f"{Path(name).stem}.{p.get('name')}"] = (float(real.get("value")), real.get("unit", "1"))
        ssd = ET.fromstring(z.read("SystemStructure.ssd"))
        for e in ssd.iter():
            if e.tag.endswith("}DefaultExperiment") and e.get("stopTime") is not None:
                out["stopTime"] = (float(e.get("stopTime")), "s")
            if e.tag.endswith("}Annotation") or e.tag.endswith("}SimulationInformation"):
                for sub in e.iter():
                    for attr in ("stepSize", "fixedStepSize"):
                        if sub.get(attr) is not None:
                            out[f"step.{attr}"] = (float(sub.get(attr)), "s")
    return out


#: An FMU parameter's unit (as the FMUs declare it) -> kind.
UNIT_KINDS = {"1": "model", "1/rad": "model", "rad": "angle", "m": "length", "s": "time", "m/s": "speed",
              "rad/s": "yaw_rate", "N": "force", "kg/m3": "density", "rad.s/m": "gain.k_v", "rad/m": "gain.k_y",
              "m/s2": "acceleration", "rad/s2": "angular_acceleration"}  # fmt: skip


def compare_ssp(paths: dict[Variant, Path]) -> None:
    """The packages' parameters, each converted by its declared unit, equal the nondimensional ones."""
    ref = _ssp_numbers(next(iter(paths.values())))  # the row set's nondimensional variant
    assert len(ref) > 30 and "stopTime" in ref
    for v, p in paths.items():
        nums = _ssp_numbers(p)
        assert set(nums) == set(ref), (v.name, set(nums) ^ set(ref))
        for key, (x, unit) in nums.items():
            assert unit == ref[key][1], (key, unit, ref[key][1])
            kind = "gain.k_r" if key.endswith(".k_r") else UNIT_KINDS[unit]
            want = ref[key][0] * v.factor(kind)
            assert abs(x - want) <= 1e-12 * max(abs(x), abs(want)) + 1e-300, (v.name, key, x, want)


def compare_pair_fmus(paths: dict[Variant, Path]) -> None:
    """Each variant's pair FMU, simulated by fmpy for 3 time units, gives the same motion in its units."""
    from fmpy import simulate_fmu

    runs = {}
    for v, p in paths.items():
        t = v.factor("time")
        runs[v] = simulate_fmu(str(p), stop_time=3.0 * t, output_interval=STEP * t, step_size=STEP * t)
    ref = next(iter(runs.values()))  # the row set's nondimensional variant
    state = {"y": "length", "psi": "angle", "v": "speed", "r": "yaw_rate"}

    def kind_of(name: str) -> str | None:  # a pair's or a chain's output (y3, gamma2, towline2.sin_gamma)
        m = re.fullmatch(r"(y|psi|v|r)\d+", name)
        if m:
            return state[m.group(1)]
        if name == "time":
            return "time"
        if name == "delta" or re.fullmatch(r"gamma\d*", name):
            return "angle"
        return "model" if name.endswith(".sin_gamma") else None

    kinds = {n: kind_of(n) for n in ref.dtype.names}
    assert None not in kinds.values(), kinds
    assert {"y1", "y2", "delta"} <= set(kinds)
    for v, r in runs.items():
        assert r.size == ref.size and r.size > 100
        for name, kind in kinds.items():
            x, want = r[name] / v.factor(kind), ref[name]
            scale = np.max(np.abs(want))
            assert np.max(np.abs(x - want)) <= 1e-9 * scale + 1e-300, (v.name, name)


#: Commands that write no answer about a tow in its units (each with the reason).
NOT_ABOUT_A_TOW = {
    "build": "builds the FMUs",
    "ship": "one ship's coefficients from its particulars (always SI in, prime out)",
    "rudder": "a rudder's coefficients from a turning test",
}
#: Commands whose answers are an interactive page, not files: compared across the three units by
#: their own test (named).
COMPARED_ELSEWHERE = {
    "explore": "tests/test_explore.py::test_the_same_tow_in_three_units_gives_the_same_page",
}


def test_every_command_is_in_the_table() -> None:
    """A command added to towfmu fails here until it is in COMMANDS (its outputs converted) or
    declared to speak about no tow."""
    from towfmu.cli.main import COMMANDS as CLI

    pending: set[str] = set()
    seen: set[str] = set()
    aliases = {name for name, (module, _) in CLI.items() if module in seen or seen.add(module)}  # same module
    assert aliases == {"export-pair"}
    assert (
        set(CLI) - aliases
        == {c.split(":")[0] for c in COMMANDS} | set(NOT_ABOUT_A_TOW) | set(COMPARED_ELSEWHERE) | pending
    )
    assert not pending, f"commands not yet compared across units: {sorted(pending)}"


@pytest.fixture(scope="module")
def scenario_files(tmp_path_factory) -> dict[Variant, Path]:
    d = tmp_path_factory.mktemp("tow")
    out = {}
    for v in VARIANTS:
        p = d / f"{v.name}.json"
        p.write_text(json.dumps(scenario_dict(v)))
        out[v] = p
    return out


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_the_same_tow_in_three_units_gives_the_same_answers(command, scenario_files, tmp_path, fmu_dir,
                                                            monkeypatch) -> None:  # fmt: skip
    monkeypatch.setenv("TOWFMU_FMU_DIR", str(fmu_dir))
    _compare_command(command, COMMANDS[command], VARIANTS, scenario_files, tmp_path)


def _compare_command(command: str, c: Command, variants: tuple, files: dict, tmp_path: Path) -> None:
    """Run ``c`` on every variant of a row set (the nondimensional one first) and compare its outputs."""
    from towfmu.cli.main import main

    outs = {}
    for v in variants:
        out = tmp_path / v.name
        out.mkdir()
        assert main(c.argv(v, files[v], out)) == 0, (command, v.name)
        outs[v] = out
    if c.compare is not None:
        c.compare(outs)
    ctx = c.context()
    for name in c.json:
        docs = {}
        for v, out in outs.items():
            doc = json.loads((out / name).read_text())
            if name == "linear.json":
                doc = _keyed_sensitivities(doc)
                docs.setdefault("order", []).append(doc["sensitivities"].pop("order"))
            docs[v] = flatten(doc)
        orders = docs.pop("order", None)
        if orders:  # the ranking by elasticity is the same, and the tow's speed is one parameter
            assert orders[0] == orders[1] == orders[2]
            assert "speed" in orders[0] and not any(o.endswith(".u") for o in orders[0])
        if command == "run":  # the towed ship's own length bounds its attachment's scan ([0, L_own])
            for v in variants:
                for key in [k for k in docs[v] if re.fullmatch(r"margins\.parameters\.(xp2|towlines\[\d+\]"
                                                                 r"\.attachment_\w+)\.range\[1\]", k)]:  # fmt: skip
                    top = docs[v].pop(key)
                    if v.si and key == "margins.parameters.xp2.range[1]" and not v.own:
                        assert top == pytest.approx(v.L2, rel=1e-12)
        compare_numbers(name, docs, ctx)
    for name in c.csv:
        compare_csv(name, {v: out / name for v, out in outs.items()})
    if c.report:
        compare_report({v: out / "report.html" for v, out in outs.items()})


# --------------------------------------------------------------------------- chains as a row set (issue 20)

# A chain of three (scenarios/chain3.json's tow): SLICE towing Kaimalino towing Kaimalino.
CHAIN = {"tensions": (0.02, 0.01), "length": 1.5, "xa": 0.3, "xf": 0.5, "tc": 1.0, "y1": 0.01}
CHAIN_ND = Variant("chain_nondimensional", own=(1.0, 1.0, 1.0))
CHAIN_SI_60 = Variant("chain_SI_60m_5kn", 60.0, 5.0 * KNOT, own=(60.0, 60.0, 60.0))
CHAIN_SI_150 = Variant("chain_SI_150m_12kn_own_lengths", 150.0, 12.0 * KNOT, own=(150.0, 120.0, 90.0))
CHAIN_VARIANTS = (CHAIN_ND, CHAIN_SI_60, CHAIN_SI_150)


def chain_scenario_dict(v: Variant, name: str = "chain") -> dict:
    """The chain written in ``v``'s units (every towed ship's coefficients on its own length in SI)."""
    lines = [{"tension": t, "length": CHAIN["length"], "attachment_leading": CHAIN["xa"],
              "attachment_trailing": CHAIN["xf"]} for t in CHAIN["tensions"]]  # fmt: skip
    sim = {"stop_time": STOP, "step_size": STEP, "output_interval": EVERY}
    if not v.si:
        return {"name": name, "ships": ["SLICE", "Kaimalino", "Kaimalino"], "towlines": lines,
                "controller": {"time_constant": CHAIN["tc"], "rudder_limit": 0.4}, "initial": {"y1": CHAIN["y1"]},
                "simulation": sim}  # fmt: skip
    L, U = v.L, v.U
    t, q = L / U, 0.5 * RHO
    ships = [{"name": "SLICE", "length": L, "coefficients": {k: getattr(SLICE, k) for k in HULL_COEFFICIENT_NAMES},
              "rudder": {"Ydelta": SLICE.Ydelta, "Ndelta": SLICE.Ndelta}}]  # fmt: skip
    for own in v.own[1:]:
        ships.append({"name": "Kaimalino", "length": own,
                      "coefficients": {k: getattr(KAIMALINO, k) * (L / own) ** DIMENSIONS[k][1]
                                       for k in HULL_COEFFICIENT_NAMES}})  # fmt: skip
    return {
        "name": name, "units": "SI", "speed": U, "water_density": RHO, "ships": ships,
        "towlines": [{"tension": x["tension"] * q * U**2 * L**2, "length": x["length"] * L,
                      "attachment_leading": x["attachment_leading"] * L,
                      "attachment_trailing": x["attachment_trailing"] * L} for x in lines],
        "controller": {"time_constant": CHAIN["tc"] * t, "rudder_limit": 0.4},
        "initial": {"y1": CHAIN["y1"] * L},
        "simulation": {k: x * t for k, x in sim.items()},
    }  # fmt: skip


def _chain_sweep_spec(v: Variant, base: Path) -> dict:
    ft, ff = v.factor("time"), v.factor("force")
    return {"study": "sweep", "name": "tc_sweep", "base": str(base),
            "vary": {"parameter": "tc", "values": [x * ft for x in (0.6, 0.8, 1.0, 1.2, 1.4)]},
            "series": {"towlines[1].tension": [x * ff for x in (0.005, 0.01)]}}  # fmt: skip


def _chain_region_spec(v: Variant, base: Path) -> dict:
    fl, ft = v.factor("length"), v.factor("time")
    return {"study": "region", "name": "l2_tc", "base": str(base),
            "x": {"parameter": "towlines[1].length", "values": [x * fl for x in (0.8, 1.2, 1.6)]},
            "y": {"parameter": "tc", "values": [x * ft for x in np.linspace(0.4, 2.0, 9)]}}  # fmt: skip


def _chain_design_spec(v: Variant, base: Path) -> dict:
    fl, ff, ft = v.factor("length"), v.factor("force"), v.factor("time")
    return {"name": "design", "base": str(base),
            "envelope": {"tension": [0.015 * ff, 0.025 * ff], "length": [1.2 * fl, 1.8 * fl]},
            "effort": {"pole_placement_time_constant": 1.0 * ft}, "grid": 2, "starts": 1, "candidates": 2}  # fmt: skip


#: The commands that take a chain, with the outputs compared (export-pair: a pair's).
CHAIN_COMMANDS: dict[str, Command] = {
    "run": COMMANDS["run"],
    "sweep": Command(
        _spec_argv("sweep", _chain_sweep_spec), json=("sweep.json",), csv=("sweep.csv",), context=lambda: {"vary": "tc"}
    ),  # fmt: skip
    "region": Command(
        _spec_argv("region", _chain_region_spec),
        json=("region.json",),
        csv=("region.csv", "map.csv"),
        context=lambda: {"vary": "tc"},
    ),  # fmt: skip
    "design": Command(_spec_argv("design", _chain_design_spec), json=("design.json",), csv=("margin_map.csv",)),
    "uncertainty": COMMANDS["uncertainty"],
    "export-ssp": COMMANDS["export-ssp"],
    "export-tow": COMMANDS["export-tow"],
    # a short run: the stable chain's motion decays, and the reference's atol must stay far below it
    "limit-cycle": Command(
        lambda v, s, o: [
            "limit-cycle",
            str(s),
            "--engine",
            "reference",
            "--stop-time",
            repr(40 * v.factor("time")),
            "--out",
            str(o),
            "--quiet",
        ],
        json=("motion.json",),
    ),  # fmt: skip
    # the Hopf diagram: two TCs around the chain's TC_crit, the small start, short runs
    "limit-cycle:diagram": Command(
        lambda v, s, o: [
            "limit-cycle",
            str(s),
            "--engine",
            "reference",
            "--tc",
            f"{1.1 * v.factor('time')!r}:{1.4 * v.factor('time')!r}:2",
            "--starts",
            repr(0.01 * v.factor("length")),
            "--stop-time",
            repr(40 * v.factor("time")),
            "--workers",
            "1",
            "--out",
            str(o),
            "--quiet",
            "--no-plot",
        ],
        csv=("hopf.csv",),
    ),  # fmt: skip
}


@pytest.fixture(scope="module")
def chain_files(tmp_path_factory) -> dict[Variant, Path]:
    d = tmp_path_factory.mktemp("chain")
    out = {}
    for v in CHAIN_VARIANTS:
        p = d / f"{v.name}.json"
        p.write_text(json.dumps(chain_scenario_dict(v)))
        out[v] = p
    return out


@pytest.mark.parametrize("command", sorted(CHAIN_COMMANDS))
def test_the_same_chain_in_three_units_gives_the_same_answers(command, chain_files, tmp_path, fmu_dir,
                                                              monkeypatch) -> None:  # fmt: skip
    monkeypatch.setenv("TOWFMU_FMU_DIR", str(fmu_dir))
    _compare_command(command, CHAIN_COMMANDS[command], CHAIN_VARIANTS, chain_files, tmp_path)


def test_report_map_puts_the_point_on_the_verdicts_side() -> None:
    """The map is evaluated in the model's units and drawn in the scenario's: at the scenario's own
    (l, TC) its degree is the verdict's, in the scenario's units (mariner_tow, tug_barge: SI)."""
    from towfmu.linear.stability import analytic_jacobian
    from towfmu.report.figures import region_map
    from towfmu.scenario import load_scenario, parse_scenario

    cases = [load_scenario(n) for n in ("mariner_tow", "tug_barge", "unstable", "stable")]
    cases += [parse_scenario(scenario_dict(v)) for v in VARIANTS]
    for sc in cases:
        m = region_map(sc)
        d = float(np.linalg.eigvals(analytic_jacobian(sc)).real.max()) * sc.user_units.factor("rate")
        i = int(np.argmin(np.abs(m["length"] - m["length0"])))
        j = int(np.argmin(np.abs(m["tc"] - m["tc0"])))
        assert m["length"][i] == pytest.approx(m["length0"], rel=1e-12) and m["tc"][j] == pytest.approx(m["tc0"])
        assert m["degree"][i, j] == pytest.approx(d, rel=1e-9), sc.name
        assert np.sign(m["degree"][i, j]) == (1 if d > 0 else -1)
        if sc.is_si:
            assert m["length0"] == pytest.approx(sc.source["towline"]["length"], rel=1e-12)
            assert m["tc0"] == pytest.approx(sc.source["controller"]["time_constant"], rel=1e-12)


# --------------------------------------------------------------------------- design gains pasted


def test_design_gains_hold_when_pasted_into_the_si_scenario(tmp_path, fmu_dir, monkeypatch) -> None:
    """design.json's controller block, pasted into the SI scenario at its worst corner: the degree
    of stability in 1/s is the design's worst there to 1e-9, and the co-simulated motion decays."""
    from towfmu.cli.main import main
    from towfmu.output.results import read_timeseries_csv

    monkeypatch.setenv("TOWFMU_FMU_DIR", str(fmu_dir))
    base = ROOT / "scenarios" / "mariner_tow.json"
    spec = {"name": "mariner", "base": str(base), "envelope": {"tension": [50000, 70000], "length": [180, 220]},
            "effort": {"pole_placement_time_constant": 40}, "grid": 3, "starts": 2, "candidates": 6}  # fmt: skip
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    assert main(["design", str(tmp_path / "spec.json"), "--out", str(tmp_path / "d"), "--quiet", "--no-plot"]) == 0
    d = json.loads((tmp_path / "d" / "design.json").read_text())
    assert d["stable_everywhere"] and d["units"]["gains"] == {"k_psi": "1", "k_v": "rad.s/m", "k_r": "s",
                                                              "k_y": "rad/m"}  # fmt: skip
    sc = json.loads(base.read_text())
    sc["controller"] = {**d["controller"], "rudder_limit_deg": sc["controller"]["rudder_limit_deg"]}
    sc["towline"] = {**sc["towline"], "tension": d["worst_at"]["tension"], "length": d["worst_at"]["length"]}
    sc["simulation"] = {"stop_time": 7200, "step_size": 0.5, "output_interval": 10}
    (tmp_path / "pasted.json").write_text(json.dumps(sc))
    out = tmp_path / "run"
    assert main(["run", str(tmp_path / "pasted.json"), "--out", str(out), "--quiet", "--no-plots",
                 "--linearize", "analytic"]) == 0  # fmt: skip
    lin = json.loads((out / "linear.json").read_text())
    assert lin["degree_of_stability_per_second"] == pytest.approx(d["worst_degree_of_stability_per_second"], rel=1e-9)
    assert lin["degree_of_stability_per_second"] < 0.0
    ts = read_timeseries_csv(out / "timeseries.csv")
    y = np.abs(np.asarray(ts["y2_m"]))
    n = y.size
    assert y[-n // 4 :].max() < 0.1 * y.max()  # the towed ship's swing has died down to a tenth


# --------------------------------------------------------------------------- what the issue saw


def test_speed_sensitivity_is_the_tows_speed_in_si() -> None:
    """dD/dU of an SI scenario (1/s per m/s) is the difference of its degree [1/s] re-read at other
    speeds with the same tension [N], lengths [m], TC [s] and coefficients (an independent reference)."""
    from towfmu.linear.stability import analytic_jacobian
    from towfmu.scenario import load_scenario, parse_scenario
    from towfmu.studies.sensitivity import sensitivities

    for name in ("mariner_tow", "tug_barge"):
        sc = load_scenario(name)
        row = {r["parameter"]: r for r in sensitivities(sc).to_json_dict()["ranked"]}["speed"]
        U = sc.scale.speed
        assert row["value"] == pytest.approx(U, rel=1e-15) and row["unit"] == "m/s"

        def degree(speed: float, sc=sc) -> float:
            d = json.loads(json.dumps(sc.source))
            d.pop("speed_knots", None)
            d["speed"] = speed
            s = parse_scenario(d)
            return float(np.linalg.eigvals(analytic_jacobian(s)).real.max()) * speed / s.scale.length

        h = 1e-3 * U
        fd = (degree(U - 2 * h) - 8 * degree(U - h) + 8 * degree(U + h) - degree(U + 2 * h)) / (12 * h)
        assert row["d_degree_d_parameter"] == pytest.approx(fd, rel=1e-6), name


def test_mariner_in_si_reads_in_si(tmp_path) -> None:
    """The issue's run: no lengths in L nor periods in T; margins scanned over the ship's length in m;
    the Hopf point found in seconds; linear.json's margins with SI units; the summary's periods."""
    import contextlib
    import io

    from towfmu.cli.main import main
    from towfmu.nonlinear.margins import compute_margins
    from towfmu.scenario import load_scenario
    from towfmu.scenario.schema import nondimensional_twin

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["run", "mariner_tow", "--stop-time", "600", "--linearize", "analytic", "--no-plots", "--quiet",
                     "--out", str(tmp_path)]) == 0  # fmt: skip
    text = buf.getvalue()
    assert not re.search(r"\b(l|xp1|xp2) = [-+0-9.e]+ L\b", text) and not re.search(r"period [-+0-9.e]+ T\b", text)
    assert "xp1 = 80.47 m: below 42.83049619 m" in text and "none in [80.47, 160.9] m" in text
    assert "nearest Hopf point TC = 46.8175 s (subcritical" in text
    assert "(0.568 periods of the least-damped mode, period 1056 s, needs 4)" in text
    lin = json.loads((tmp_path / "linear.json").read_text())
    units = {k: p["unit"] for k, p in lin["margins"]["parameters"].items()}
    assert units == {"tc": "s", "tension": "N", "length": "m", "xp1": "m", "xp2": "m"}
    assert lin["margins"]["parameters"]["xp2"]["range"] == [0.0, pytest.approx(160.93, rel=1e-12)]
    sc = load_scenario("mariner_tow")
    nd = compute_margins(nondimensional_twin(sc))  # the same margins on the nondimensional twin
    assert lin["margins"]["hopf"]["tc"] == pytest.approx(nd.hopf.tc * sc.scale.time, rel=1e-9)
    assert lin["margins"]["least_damped_mode"]["period"] == pytest.approx(nd.mode.period * sc.scale.time, rel=1e-12)


def test_the_nondimensional_twin_is_the_same_model() -> None:
    """limit-cycle runs an SI scenario's twin at the unit scale: the same 8x8, the towed barge's bridle
    (45 m on a 32 m reference length: 1.41 L) kept, the simulation in L/U."""
    from towfmu.linear.stability import analytic_jacobian
    from towfmu.scenario import load_scenario
    from towfmu.scenario.schema import nondimensional_twin

    for name in ("tug_barge", "mariner_tow"):
        sc = load_scenario(name)
        twin = nondimensional_twin(sc)
        assert twin.user_units.factor("rate") == 1.0 and twin.user_units.factor("force") == 1.0
        assert np.array_equal(analytic_jacobian(twin), analytic_jacobian(sc)) or np.allclose(
            analytic_jacobian(twin), analytic_jacobian(sc), rtol=1e-14, atol=0.0
        )
        assert twin.towline.attachment_trailing == pytest.approx(sc.towline.attachment_trailing, rel=1e-15)
        assert twin.simulation.stop_time == pytest.approx(sc.simulation.stop_time / sc.scale.time, rel=1e-15)
    assert nondimensional_twin(load_scenario("tug_barge")).towline.attachment_trailing == pytest.approx(45 / 32)

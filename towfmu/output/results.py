"""Output of a run: the time-series CSV, the thesis' plots and a short summary.

The functions take any ``result`` with the attributes of the co-simulation
master's result: ``time`` (n,), ``signals`` (dict of (n,) arrays keyed by
:data:`SIGNAL_NAMES`, angles in radians), ``completed``, ``message``,
``stop_time_reached``, ``wall_time`` [s] and ``algorithm``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from towfmu.names import GAIN_NAMES, SIGNAL_NAMES
from towfmu.outdir import replacing, save_figure
from towfmu.physics.units import SIGNAL_UNITS
from towfmu.presentation.figures import PLOTS, draw_signals  # the thesis' plots: one table

if TYPE_CHECKING:
    from towfmu.scenario import Scenario

__all__ = [
    "MIN_PERIODS",
    "CSV_COLUMNS",
    "PLOTS",
    "SIGNAL_NAMES",
    "SI_CSV_COLUMNS",
    "Summary",
    "csv_header",
    "csv_row",
    "format_summary",
    "motion_trend",
    "summarize",
    "write_plots",
    "write_timeseries_csv",
]

#: A run must cover this many periods of the least-damped mode before its envelope can be judged
#: (each quarter of the run that :func:`motion_trend` compares then holds one full swing).
MIN_PERIODS = 4.0

#: Signals of a result: the states, the rudder angle delta and the towline angle gamma [rad].
#: Columns of ``timeseries.csv``, in order.
CSV_COLUMNS = ("time", *SIGNAL_NAMES)
#: SI columns (an SI scenario's ``timeseries.csv``): column -> (signal, SI unit, unit of the column).
SI_CSV_COLUMNS: dict[str, tuple[str, str, str]] = {
    "time_s": ("time", "s", "s"),
    **{f"{n}_{SIGNAL_UNITS[n].replace('rad', 'deg').replace('/', '_')}": (n, SIGNAL_UNITS[n],
       SIGNAL_UNITS[n].replace("rad", "deg")) for n in SIGNAL_NAMES},
}  # fmt: skip


def signal_unit(name: str) -> str:
    """The SI unit of a recorded signal, a pair's (:data:`SIGNAL_UNITS`) or a chain's (``y3``, ``gamma2``)."""
    if name in SIGNAL_UNITS:
        return SIGNAL_UNITS[name]
    base = name.rstrip("0123456789")
    return SIGNAL_UNITS["gamma" if base == "gamma" else f"{base}1"]


def si_csv_columns(names: Sequence[str] = SIGNAL_NAMES) -> dict[str, tuple[str, str, str]]:
    """:data:`SI_CSV_COLUMNS` for any signals (a chain's :func:`towfmu.names.chain_signal_names`)."""
    if tuple(names) == SIGNAL_NAMES:
        return SI_CSV_COLUMNS
    out = {"time_s": ("time", "s", "s")}
    for n in names:
        u = signal_unit(n)
        out[f"{n}_{u.replace('rad', 'deg').replace('/', '_')}"] = (n, u, u.replace("rad", "deg"))
    return out


def _signals(result: Any, names: Sequence[str] = SIGNAL_NAMES) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    time = np.asarray(result.time, dtype=float).reshape(-1)
    out = {}
    for name in names:
        if name not in result.signals:
            raise KeyError(f"the result has no signal {name!r}")
        arr = np.asarray(result.signals[name], dtype=float).reshape(-1)
        if arr.shape != time.shape:
            raise ValueError(f"signal {name!r} has {arr.size} samples, time has {time.size}")
        out[name] = arr
    return time, out


# --------------------------------------------------------------------------- CSV


def csv_header(si: bool = False, names: Sequence[str] = SIGNAL_NAMES) -> list[str]:
    """The columns of ``timeseries.csv``: :data:`CSV_COLUMNS`, or :data:`SI_CSV_COLUMNS` for an SI run
    (``names``: a chain's signals instead of the pair's)."""
    return list(si_csv_columns(names)) if si else ["time", *names]


def csv_row(time: float, values: Any, si: bool = False, names: Sequence[str] = SIGNAL_NAMES) -> str:
    """One line of ``timeseries.csv`` (with its newline): ``time`` and ``values[name]`` for each signal
    (:data:`SIGNAL_NAMES`, SI or nondimensional, angles in rad), angles written in degrees for an SI
    run, every number in the shortest form that reads back exactly (Python's float repr)."""
    if si:
        cells = [float(time)] + [
            math.degrees(float(values[n])) if unit.startswith("rad") else float(values[n])
            for n, unit, _ in list(si_csv_columns(names).values())[1:]
        ]
    else:
        cells = [float(time)] + [float(values[n]) for n in names]
    return ",".join(map(repr, cells)) + "\n"


def write_timeseries_csv(result: Any, path: str | Path, si: bool = False, names: Sequence[str] = SIGNAL_NAMES) -> Path:
    """Write ``time`` and every signal to a CSV file, each number in the shortest form that
    reads back exactly.

    Columns: :data:`CSV_COLUMNS` (angles in radians) or, with ``si`` (an SI scenario's run,
    whose signals are SI), :data:`SI_CSV_COLUMNS` (``time_s, y1_m, psi1_deg, v1_m_s,
    r1_deg_s, delta_deg, ...``: angles in degrees); one row per output time (:func:`csv_row`);
    returns the path.
    """
    path = Path(path)
    time, signals = _signals(result, names)
    lists = {n: signals[n].tolist() for n in names}
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path, "w", encoding="utf-8", newline="") as fh:  # a link at path is replaced, not followed
        fh.write(",".join(csv_header(si, names)) + "\n")
        for i, t in enumerate(time.tolist()):
            fh.write(csv_row(t, {n: lists[n][i] for n in names}, si, names))
    return path


def read_timeseries_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a CSV written by :func:`write_timeseries_csv` back as {column: array}."""
    with open(path, encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.size == 0:
        data = np.empty((0, len(header)))
    return {name: data[:, j] for j, name in enumerate(header)}


# --------------------------------------------------------------------------- plots


def write_plots(
    result: Any,
    out_dir: str | Path,
    title: str | None = None,
    si: bool = False,
    ship_names: tuple[str, str] = ("SLICE", "Kaimalino"),
    between: Callable[[], None] | None = None,
) -> list[Path]:
    """Write the thesis' five plots as PNGs into ``out_dir``; returns their paths.

    offsets.png (y1, y2 [ship lengths], or [m] with ``si``), rudder.png (delta
    [deg]), towline.png (gamma [deg]), heading_leading.png (psi1 [deg]),
    heading_trailing.png (psi2 [deg]), against nondimensional time (or time [s]).
    ``title`` (e.g. the scenario name) prefixes each plot's title; ``ship_names``
    (leading, trailing) label the curves. A run that stopped early is marked. ``between`` is
    called before each plot (it may raise to stop, e.g. on a signal; the plots written stay).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    time, signals = _signals(result)
    stopped_early = not getattr(result, "completed", True)
    paths = []
    for stem in PLOTS:
        if between is not None:
            between()
        fig = Figure(figsize=(7.0, 4.0), layout="constrained")
        FigureCanvasAgg(fig)  # no pyplot: no global state, no GUI backend
        draw_signals(fig.add_subplot(), stem, time, signals, si, title, ship_names, stopped_early)
        path = out_dir / f"{stem}.png"
        save_figure(fig, path, dpi=110)
        paths.append(path)
    return paths


# --------------------------------------------------------------------------- trend and summary


def motion_trend(
    time: Sequence[float] | np.ndarray, y: Any, tolerance: float = 0.1, min_span: float | None = None
) -> str:
    """Whether oscillations of ``y`` die out: "decays", "grows", "steady" or "too short".

    ``y`` is one signal (n,) or several (k, n) (then the envelope is over all
    of them). Compares the peak |y| over the last quarter of the time span
    with the peak over the second quarter (the first quarter holds the
    transient of the initial condition): a ratio below ``1 - tolerance`` is
    "decays", above ``1 + tolerance`` "grows", otherwise "steady". All zero
    is "steady"; fewer than 8 samples is "too short", and so is a time span
    shorter than ``min_span`` (e.g. 4 periods of the least-damped mode, so that
    each quarter holds a full swing of the slowest oscillation).
    """
    t = np.asarray(time, dtype=float).reshape(-1)
    a = np.abs(np.atleast_2d(np.asarray(y, dtype=float)))
    if a.shape[-1] != t.size:
        raise ValueError(f"y has {a.shape[-1]} samples, time has {t.size}")
    if t.size < 8 or not t[-1] > t[0]:
        return "too short"
    if min_span is not None and t[-1] - t[0] < min_span:
        return "too short"
    t0, span = t[0], t[-1] - t[0]
    second = (t >= t0 + 0.25 * span) & (t <= t0 + 0.5 * span)
    last = t >= t0 + 0.75 * span
    # An oscillating signal needs a full swing (two sign changes) in each window,
    # or its peak there says nothing about the envelope.
    signs = np.signbit(np.atleast_2d(np.asarray(y, dtype=float))[0])
    changes = signs[1:] != signs[:-1]
    if changes.any() and min(int(changes[w[1:]].sum()) for w in (second, last)) < 2:
        return "too short"
    early = float(a[:, second].max())
    late = float(a[:, last].max())
    if not (math.isfinite(early) and math.isfinite(late)):
        return "grows"
    if early == 0.0:
        return "steady" if late == 0.0 else "grows"
    ratio = late / early
    if ratio < 1.0 - tolerance:
        return "decays"
    if ratio > 1.0 + tolerance:
        return "grows"
    return "steady"


@dataclass(frozen=True)
class Summary:
    """Key numbers of a run. Offsets in ship lengths, angles in degrees, times
    nondimensional except ``wall_time`` [s]; for an SI scenario (``si``) offsets in m,
    times in s, and ``tow`` describes the speed [knots], tension [kN] and towline [m]."""

    name: str
    algorithm: str
    step_size: float
    stop_time: float
    t_end: float
    completed: bool
    message: str
    gains: tuple[float, float, float, float] | None
    final_y1: float
    final_y2: float
    peak_y1: float
    peak_y2: float
    peak_delta_deg: float
    peak_gamma_deg: float
    rudder_limit_deg: float
    rudder_saturated: bool
    trend: str
    wall_time: float
    n_samples: int
    mode_period: float | None = None
    si: bool = False
    tow: str = ""


def _peak(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if x.size else math.nan


def _final(x: np.ndarray) -> float:
    return float(abs(x[-1])) if x.size else math.nan


def summarize(
    result: Any,
    scenario: Scenario,
    gains: tuple[float, float, float, float] | None = None,
    mode_period: float | None = None,
) -> Summary:
    """The key numbers of ``result``, a run of ``scenario`` (``gains``: the resolved gains, if known).

    ``mode_period``: the period of the least-damped mode of the linearisation [time units]; the
    envelope trend is "too short" until the run covers :data:`MIN_PERIODS` (4) of them.
    """

    time, s = _signals(result)
    # Exact peaks over every row even when the result kept a thinned buffer (extras["peaks"]).
    exact = dict(getattr(result, "extras", None) or {}).get("peaks") or {}

    def peak(name: str) -> float:
        return float(exact[name]) if name in exact else _peak(s[name])

    limit_deg = math.degrees(scenario.controller.rudder_limit)
    peak_delta = math.degrees(peak("delta"))
    t_end = float(getattr(result, "stop_time_reached", time[-1] if time.size else 0.0))
    return Summary(
        name=scenario.name,
        algorithm=str(getattr(result, "algorithm", scenario.simulation.master)),
        step_size=scenario.simulation.step_size,
        stop_time=scenario.simulation.stop_time,
        t_end=t_end,
        completed=bool(result.completed),
        message=str(getattr(result, "message", "")),
        gains=_si_gains(scenario, gains if gains is not None else scenario.controller.gains),
        final_y1=_final(s["y1"]),
        final_y2=_final(s["y2"]),
        peak_y1=peak("y1"),
        peak_y2=peak("y2"),
        peak_delta_deg=peak_delta,
        peak_gamma_deg=math.degrees(peak("gamma")),
        rudder_limit_deg=limit_deg,
        rudder_saturated=bool(peak_delta >= limit_deg * (1.0 - 1e-9)),
        trend=motion_trend(
            time, np.vstack([s["y1"], s["y2"]]), min_span=None if mode_period is None else MIN_PERIODS * mode_period
        )
        if time.size
        else "too short",
        wall_time=float(getattr(result, "wall_time", math.nan)),
        n_samples=int(time.size),
        mode_period=mode_period,
        si=scenario.is_si,
        tow=_tow_text(scenario) if scenario.is_si else "",
    )


def _si_gains(scenario: Scenario, gains: tuple[float, float, float, float] | None):
    """The gains as given (nondimensional), or in SI for an SI scenario (the kinds' table)."""
    if gains is None or not scenario.is_si:
        return gains
    from towfmu.physics.units import GAIN_KINDS

    u = scenario.user_units
    k = tuple(u.to_user(float(g), GAIN_KINDS[n]) for g, n in zip(gains, GAIN_NAMES, strict=True))
    return (k[0], k[1], k[2], k[3])


def _tow_text(scenario: Scenario) -> str:
    """An SI scenario's tow in words (:func:`towfmu.presentation.run.tow_text`)."""
    from towfmu.presentation.run import tow_text

    return tow_text(scenario)


def format_summary(summary: Summary) -> str:
    """The summary as a few lines of text for the terminal (:func:`towfmu.presentation.run.summary_text`)."""
    from towfmu.presentation.run import summary_text

    return summary_text(summary)

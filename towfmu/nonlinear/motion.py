"""The motion of a long run: the envelope of a signal and the verdict (decays, limit cycle, grows,
diverges, undecided) with the cycle's amplitudes and period."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from towfmu.errors import ScenarioError
from towfmu.master.execution import SimulationResult
from towfmu.physics.units import NONDIMENSIONAL_UNITS, Units

#: Default shortest envelope fit window [time units].
DEFAULT_MIN_WINDOW = 100.0

#: The envelope fit window spans at least this fraction of the run (slow convergence near a Hopf
#: point shows over long windows only).
WINDOW_FRACTION = 0.3

#: Relative envelope change per period below which a cycle counts as converged to round-off.
FLAT = 1e-6

#: Relative perturbation of the final state in the stability check of a cycle.
PERTURBATION = 2e-3

#: Default number of periods of the envelope fit window.
DEFAULT_WINDOW = 8

#: Default tolerance: relative change of the envelope per period below which it counts as flat.
DEFAULT_TOLERANCE = 1e-3

#: The signals whose amplitude is reported on a cycle.
CYCLE_SIGNALS = ("y1", "y2", "psi1", "psi2", "delta", "gamma")

# --------------------------------------------------------------------------- the envelope


def _extrema(t: NDArray, x: NDArray) -> tuple[NDArray, NDArray]:
    """Times and values of the strict local extrema of x(t), refined by a parabola through the
    three samples around each."""
    if x.size < 3:
        return np.zeros(0), np.zeros(0)
    s = np.sign(np.diff(x))
    nz = np.nonzero(s)[0]
    if nz.size == 0:
        return np.zeros(0), np.zeros(0)
    # carry the last non-zero slope sign over flat stretches
    idx = np.maximum.accumulate(np.where(s != 0, np.arange(s.size), 0))
    s = s[idx]
    s[: nz[0]] = s[nz[0]]
    k = np.nonzero(s[:-1] * s[1:] < 0)[0] + 1
    y0, y1, y2 = x[k - 1], x[k], x[k + 1]
    den = y0 - 2.0 * y1 + y2
    with np.errstate(divide="ignore", invalid="ignore"):
        off = np.where(den != 0.0, 0.5 * (y0 - y2) / den, 0.0)
    off = np.clip(off, -1.0, 1.0)
    dt = 0.5 * (t[k + 1] - t[k - 1])
    return t[k] + off * dt, y1 - 0.25 * (y0 - y2) * off


def _drop_wiggles(te: NDArray, xe: NDArray, fraction: float = 0.02) -> tuple[NDArray, NDArray]:
    """Remove pairs of extrema whose swing is below ``fraction`` of the swings next to it (a fast
    mode's ripple on the slow one, or round-off), smallest first."""
    te, xe = list(te), list(xe)
    while len(xe) >= 4:
        sw = np.abs(np.diff(xe))
        nb = np.maximum(np.r_[sw[1:], 0.0], np.r_[0.0, sw[:-1]])
        small = np.nonzero(sw < fraction * nb)[0]
        if small.size == 0:
            break
        j = int(small[np.argmin(sw[small])])
        # remove the two extrema of the swing j (j, j+1), keeping the alternation max/min
        del te[j : j + 2], xe[j : j + 2]
    return np.asarray(te), np.asarray(xe)


def envelope(time: ArrayLike, signal: ArrayLike) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """The envelope of an oscillating signal.

    Returns (tA, A, tP, P): the half-swing amplitudes A_k = |x_{k+1} - x_k| / 2 between successive
    extrema at the midpoint times tA [signal units], and the periods P_k = t_{k+2} - t_k between
    every other extremum at their midpoints tP [time units].
    """
    t = np.asarray(time, dtype=float)
    x = np.asarray(signal, dtype=float)
    te, xe = _drop_wiggles(*_extrema(t, x))
    if te.size < 2:
        return np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0)
    A = 0.5 * np.abs(np.diff(xe))
    tA = 0.5 * (te[1:] + te[:-1])
    P = te[2:] - te[:-2]
    tP = 0.5 * (te[2:] + te[:-2])
    return tA, A, tP, P


def _log_slope(t: NDArray, A: NDArray) -> float:
    """Least-squares slope of log A against t [1/time unit]."""
    if t.size < 2:
        return float("nan")
    return float(np.polyfit(t - t.mean(), np.log(A), 1)[0])


# --------------------------------------------------------------------------- the verdict


@dataclass
class MotionVerdict:
    """What a long run does (:func:`classify_motion`).

    verdict: one of :data:`VERDICTS`; settled: the verdict is decided within the tolerance (False:
    "grows" or "undecided", or a "decays" only by its trend, at the end of the time run);
    signal: the classified signal; tolerance: the relative envelope change per period counted as
    flat; stop_time [time units]: where the run ended; divergence_time: when the towline passed
    90 degrees ("diverges"), else None.
    period [time units]: the median of the last window's periods (None without oscillation);
    period_change: the relative change of the period across the window; early_rate / late_rate
    [1/time unit]: the slopes of log(envelope) over the window's first and second halves (a
    converging cycle has |late| << |early|; an exponential decay or growth has late ~ early);
    growth_rate = late_rate, the current rate; change_per_period = growth_rate * period;
    extrapolated_amplitude:
    Aitken's extrapolation of the envelope (the amplitude it converges to), when it converges.
    amplitude / offset / peak: half the swing (max - min) / 2, the centre (max + min) / 2 and the
    largest magnitude of every signal of :data:`CYCLE_SIGNALS` over the last period [ship lengths,
    rad] (before a divergence the rudder may sit at its limit: amplitude 0, peak the limit); final_amplitude: the
    classified signal's last envelope value; n_peaks: extrema found; rudder_limit [rad];
    saturated: the rudder reaches its limit over the last period; saturated_fraction: the share of
    that period it spends there; ever_saturated: anywhere in the run, first_saturation [time units]
    when it first reaches its limit (None: never); max_gamma [rad]: the largest
    towline angle of the run; evidence: the reasoning, in words; message: the run's message.
    stability: for a cycle checked by :func:`limit_cycle`, "stable", "unstable" or
    "inconclusive" (None: not checked); perturbation_ratio: how much the gap between a run from
    the final state scaled by 1 +- :data:`PERTURBATION` and one from the final state itself changed
    over check_time [time units], the larger of the two (< 1: they close in on the cycle; > 1: they
    leave it; the log over check_time is the Floquet exponent).
    """

    verdict: str
    settled: bool
    signal: str
    tolerance: float
    stop_time: float
    divergence_time: Optional[float]
    period: Optional[float]
    period_change: Optional[float]
    growth_rate: Optional[float]
    change_per_period: Optional[float]
    early_rate: Optional[float]
    late_rate: Optional[float]
    extrapolated_amplitude: Optional[float]
    amplitude: dict[str, float]
    offset: dict[str, float]
    peak: dict[str, float]
    final_amplitude: float
    n_peaks: int
    rudder_limit: Optional[float]
    saturated: Optional[bool]
    saturated_fraction: Optional[float]
    ever_saturated: Optional[bool]
    first_saturation: Optional[float]
    max_gamma: Optional[float]
    evidence: str
    message: str
    stability: Optional[str] = None
    perturbation_ratio: Optional[float] = None
    check_time: Optional[float] = None

    @property
    def is_cycle(self) -> bool:
        """The verdict is a limit cycle."""
        return self.verdict == "limit cycle"

    def describe(self, units: Units = NONDIMENSIONAL_UNITS) -> str:
        """A few lines for a terminal (:func:`towfmu.presentation.nonlinear.motion_text`)."""
        from towfmu.presentation.nonlinear import motion_text

        return motion_text(self, units, PERTURBATION)

    def to_json_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (nan becomes None)."""
        out: dict[str, Any] = {}
        for k, v in self.__dict__.items():
            if isinstance(v, float) and not math.isfinite(v):
                v = None
            elif isinstance(v, dict):
                v = {a: (float(b) if math.isfinite(b) else None) for a, b in v.items()}
            out[k] = v
        return out


def _pct(x: Optional[float]) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{100 * x:+.3g}%"


def _cycle_signals(signals: Any) -> list[str]:
    """:data:`CYCLE_SIGNALS` present in a run; a chain's: every y_k, psi_k, delta and every gamma_j."""
    if "gamma" in signals or "y3" not in signals:
        return [n for n in CYCLE_SIGNALS if n in signals]
    return [n for n in signals if re.fullmatch(r"(y|psi|gamma)\d+|delta", n)]


def _last_period_stats(
    result: SimulationResult, start: float
) -> tuple[dict[str, float], dict[str, float], dict[str, float]]:
    t = result.time
    m = t >= start
    if m.sum() < 2:
        m = t >= t[max(0, t.size - 2)]
    amp, off, peak = {}, {}, {}
    for name in _cycle_signals(result.signals):
        x = np.asarray(result.signals[name], dtype=float)[m]
        hi, lo = float(np.max(x)), float(np.min(x))
        amp[name], off[name], peak[name] = 0.5 * (hi - lo), 0.5 * (hi + lo), max(abs(hi), abs(lo))
    return amp, off, peak


def classify_motion(
    result: SimulationResult,
    signal: str = "y2",
    tolerance: float = DEFAULT_TOLERANCE,
    window_periods: int = DEFAULT_WINDOW,
    zero_amplitude: float = 1e-9,
    rudder_limit: Optional[float] = None,
    linear_rate: Optional[float] = None,
    min_window: float = DEFAULT_MIN_WINDOW,
) -> MotionVerdict:
    """Classify a long run by the envelope of ``signal`` (see :class:`MotionVerdict`).

    The envelope (:func:`envelope`) is fitted over the last ``window_periods`` periods (at least
    ``min_window`` time units, so that a slow mode under a fast cycle is seen, and at least
    :data:`WINDOW_FRACTION` of the run): the slopes of its logarithm over the window's two halves
    (r1, r2 [1/time unit]); the current rate is r = r2. With q = r * period (the relative change
    per period) and ``tolerance`` tol:

    * the run stopped early: "diverges" (when, and why, from its message);
    * the envelope fell below ``zero_amplitude`` [signal units]: "decays";
    * |q| <= tol and either the rate is dying out (|r2| <= |r1| / 2: converging) or |q| <=
      :data:`FLAT` (converged to round-off), and the period changes by less than 10 tol across the
      window: "limit cycle". A flat envelope whose rate does not die out is *not* a cycle: near an
      unstable cycle (below a subcritical Hopf point) the motion lingers with a tiny, steady or
      growing rate before it leaves;
    * q < -tol (or q < 0 and r within 25% of ``linear_rate``, the linear decay rate, which
      tells a small-amplitude exponential decay), with r2 / r1 > 1/2 (not slowing): "decays",
      settled if r matches ``linear_rate`` (or none is given); but a shrinking envelope where the
      linear rate is positive is "undecided" (it approaches a cycle from above);
    * q > tol (or q > 0 and r within 25% of ``linear_rate``): "grows" (still growing at the end;
      not settled);
    * else "undecided" (approaching something, or drifting too slowly to tell).

    rudder_limit [rad]: to report saturation (default: none reported).
    """
    if signal not in result.signals:
        raise ScenarioError("signal", f"unknown signal {signal!r}; known: {', '.join(result.signals)}")
    t = np.asarray(result.time, dtype=float)
    x = np.asarray(result.signals[signal], dtype=float)
    stop = float(result.stop_time_reached) if t.size else 0.0
    tA, A, tP, P = envelope(t, x)
    n_peaks = int(A.size + 1) if A.size else 0
    gammas = [np.abs(np.asarray(v)) for k, v in result.signals.items() if re.fullmatch(r"gamma\d*", k) and len(v)]
    max_gamma = float(max(np.max(g) for g in gammas)) if gammas else None
    delta = result.signals.get("delta")
    ever_sat = first_sat = None
    if rudder_limit is not None and delta is not None and len(delta):
        at_limit = np.abs(np.asarray(delta, dtype=float)) >= rudder_limit * (1.0 - 1e-9)
        ever_sat = bool(at_limit.any())
        first_sat = float(t[np.argmax(at_limit)]) if ever_sat else None

    period = float(np.median(P[-min(P.size, 2 * window_periods) :])) if P.size >= 2 else None
    last_start = t[-1] - period if period is not None else t[-1] - 0.1 * (t[-1] - t[0] if t.size else 0.0)
    amp, off, peak = _last_period_stats(result, last_start) if t.size else ({}, {}, {})
    sat = frac = None
    if rudder_limit is not None and delta is not None and len(delta):
        m = t >= last_start
        d = np.abs(np.asarray(delta, dtype=float)[m])
        on = d >= rudder_limit * (1.0 - 1e-9)
        sat, frac = bool(on.any()), float(on.mean()) if d.size else 0.0
    final = float(A[-1]) if A.size else float(np.max(np.abs(x[-max(2, x.size // 10) :]))) if x.size else 0.0

    rate = early = late = q = pchange = extrap = None
    span = 0.0
    if period is not None:
        w = tA >= t[-1] - max(window_periods * period, min_window, WINDOW_FRACTION * (t[-1] - t[0]))
        if w.sum() < 6:
            w = np.zeros(A.size, dtype=bool)
            w[-min(A.size, 6) :] = True
        tw, Aw = tA[w], A[w]
        pos = Aw > 0
        if pos.sum() >= 4:
            tw, Aw = tw[pos], Aw[pos]
            span = float(tw[-1] - tw[0])
            half = tw.size // 2
            early, late = _log_slope(tw[: half + 1], Aw[: half + 1]), _log_slope(tw[half:], Aw[half:])
            rate = late  # the current rate: the window's second half
            q = rate * period
            pw = P[tP >= tw[0]]
            if pw.size >= 2:
                pchange = float((np.median(pw[-2:]) - np.median(pw[:2])) / np.median(pw))
            a1, a2, a3 = Aw[0], Aw[half], Aw[-1]
            den = a1 + a3 - 2.0 * a2
            if den != 0.0 and (a2 - a1) * (a3 - a2) > 0 and abs(a3 - a2) < abs(a2 - a1):
                extrap = float((a1 * a3 - a2 * a2) / den)

    def verdict(v: str, settled: bool, evidence: str) -> MotionVerdict:
        return MotionVerdict(
            verdict=v, settled=settled, signal=signal, tolerance=tolerance, stop_time=stop,
            divergence_time=stop if v == "diverges" else None, period=period, period_change=pchange,
            growth_rate=rate, change_per_period=q, early_rate=early, late_rate=late,
            extrapolated_amplitude=extrap, amplitude=amp, offset=off, peak=peak, final_amplitude=final,
            n_peaks=n_peaks, rudder_limit=rudder_limit, saturated=sat, saturated_fraction=frac,
            ever_saturated=ever_sat, first_saturation=first_sat, max_gamma=max_gamma, evidence=evidence,
            message=result.message,
        )  # fmt: skip

    if not result.completed:
        why = result.message or "the run stopped early"
        before = f"; last envelope of {signal} {final:.4g}" if A.size else ""
        return verdict("diverges", True, f"{why}{before}")
    if final < zero_amplitude:
        return verdict("decays", True, f"the envelope of {signal} fell to {final:.3g} < {zero_amplitude:g}")
    if q is None or rate is None or early is None or late is None or period is None:
        return verdict(
            "undecided", False, f"{n_peaks} extrema of {signal}: too few periods to fit an envelope; run longer"
        )
    ratio = late / early if early != 0.0 else (1.0 if late == 0.0 else math.inf)
    slowing = abs(late) <= 0.5 * abs(early)
    matches_linear = (
        linear_rate is not None and linear_rate != 0.0 and abs(rate - linear_rate) <= 0.25 * abs(linear_rate)
    )
    desc = (
        f"envelope change {_pct(q)} per period over the last {int(round(span / period))}"
        f" periods (tolerance {tolerance:g}); rate {rate:+.3g}/time unit, first half {early:+.3g}, "
        f"second half {late:+.3g}"
    )
    if linear_rate is not None:
        desc += f"; linear rate {linear_rate:+.3g}"
    pc_ok = pchange is None or abs(pchange) <= 10.0 * tolerance
    if abs(q) <= tolerance and (abs(q) <= FLAT or slowing) and pc_ok and not matches_linear:
        extra = f"; Aitken extrapolation {extrap:.5g}" if extrap is not None else ""
        return verdict(
            "limit cycle", True, f"{desc}: amplitude and period converged (period change {_pct(pchange)}){extra}"
        )
    if q < 0.0 and linear_rate is not None and linear_rate > 0.0:
        return verdict(
            "undecided", False, f"{desc}: shrinking although straight-line towing is linearly unstable: "
            "approaching a cycle from above?; run longer"
        )  # fmt: skip
    if (q < -tolerance or (q < 0.0 and matches_linear)) and ratio > 0.5:
        if matches_linear:
            return verdict("decays", True, f"{desc}: at the linear rate: an exponential decay to straight-line towing")
        if linear_rate is None:
            return verdict("decays", True, f"{desc}: not slowing down")
        return verdict(
            "decays", False, f"{desc}: not slowing down, but not yet at the linear rate (still nonlinear); run longer"
        )
    if (q > tolerance or (q > 0.0 and matches_linear)) and ratio > 0.5:
        why = "at the linear rate" if matches_linear else "not slowing down"
        return verdict("grows", False, f"{desc}: still growing at the end ({why})")
    if abs(q) > tolerance:
        return verdict("undecided", False, f"{desc}: the rate is dying out (approaching a cycle?); run longer")
    return verdict(
        "undecided",
        False,
        f"{desc}: below the tolerance but not converging: too close to the Hopf point to tell a slow "
        "decay or growth from a cycle in this time",
    )

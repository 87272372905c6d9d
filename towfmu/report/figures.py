"""The report's figures, drawn in memory (matplotlib, Agg) and returned as PNG data URIs.

Each function returns ``"data:image/png;base64,..."`` so that the page needs no other file and no
network. Axes in the scenario's units (:class:`~towfmu.physics.units.Units`: ship lengths L and
time units L/U, or SI); the analyses behind them run in the model's units.
"""

from __future__ import annotations

import base64
import io
from typing import Any, Optional

import numpy as np

from towfmu.physics.units import NONDIMENSIONAL_UNITS, Units
from towfmu.presentation import quantity

__all__ = [
    "data_uri",
    "degree_histogram",
    "probability_region_figure",
    "region_figure",
    "region_map",
    "sensitivity_figure",
    "sobol_figure",
    "tc_histogram",
    "timeseries_figure",
]


def _figure(width: float = 7.0, height: float = 4.0) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _log_axes(ax: Any) -> None:
    """Log-scaled x and y with plain numbers (0.3, 1, 2) rather than powers of ten."""
    from matplotlib.ticker import FormatStrFormatter

    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_formatter(FormatStrFormatter("%g"))
        axis.set_minor_formatter(FormatStrFormatter("%g"))
    ax.tick_params(which="minor", labelsize="x-small")


def data_uri(fig: Any, dpi: int = 96) -> str:
    """The figure as a PNG data URI."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def timeseries_figure(result: Any, title: str = "", units: Units = NONDIMENSIONAL_UNITS) -> str:
    """Offsets y1, y2 [L or m], rudder delta and towline angle gamma [deg] against time [L/U or s]
    (a run's signals are already in the scenario's units: the FMUs speak SI)."""
    t = np.asarray(result.time, dtype=float)
    s = result.signals
    fig = _figure(7.5, 6.0)
    axes = fig.subplots(3, 1, sharex=True)
    offsets = [k for k in s if k.startswith("y") and k[1:].isdigit()]
    pair = offsets == ["y1", "y2"]
    for k in offsets:
        axes[0].plot(t, s[k], label=f"{k} ({'leading' if k == 'y1' else 'trailing'})" if pair else k)
    axes[0].set_ylabel(f"offset [{units.unit('length')}]")
    axes[0].legend(loc="best", fontsize="small")
    axes[1].plot(t, np.degrees(s["delta"]), color="tab:green")
    axes[1].set_ylabel("rudder delta [deg]")
    for k in [k for k in s if k == "gamma" or (k.startswith("gamma") and k[5:].isdigit())]:
        axes[2].plot(t, np.degrees(s[k]), label=k)
    if "gamma" not in s:
        axes[2].legend(loc="best", fontsize="small")
    axes[2].set_ylabel("towline gamma [deg]")
    axes[2].set_xlabel(f"time t [{units.unit('time')}]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    if title:
        axes[0].set_title(title)
    return data_uri(fig)


def region_map(scenario: Any, nx: int = 41, ny: int = 41) -> Optional[dict[str, Any]]:
    """The report map's numbers in the scenario's units: ``length`` (nx,), ``tc`` (ny,), ``degree``
    (nx, ny) over [v/4, 4 v] geometric (the middle points are the scenario's), the operating point
    ``length0``, ``tc0``; evaluated on the model's units, converted after. None for fixed gains."""
    from towfmu.studies.parameters import AnalyticModel

    tc0 = scenario.controller.time_constant
    if tc0 is None:
        return None
    l0 = scenario.towlines[0].length  # a chain's map: its first line
    ls = np.geomspace(l0 / 4.0, l0 * 4.0, nx)
    tcs = np.geomspace(tc0 / 4.0, tc0 * 4.0, ny)
    D = AnalyticModel(scenario).degree({"length": ls[:, None], "tc": tcs[None, :]})
    units = scenario.user_units
    fl, ft, fr = units.factor("length"), units.factor("time"), units.factor("rate")
    return {"length": ls * fl, "tc": tcs * ft, "degree": D * fr, "length0": l0 * fl, "tc0": tc0 * ft}


def region_figure(scenario: Any, nx: int = 41, ny: int = 41) -> Optional[str]:
    """The degree-of-stability map over (l, TC) around the operating point (:func:`region_map`), its
    zero contour (the stability boundary) and the operating point marked; None for fixed gains."""
    data = region_map(scenario, nx, ny)
    if data is None:
        return None
    units = scenario.user_units
    ls, tcs, D, l0, tc0 = data["length"], data["tc"], data["degree"], data["length0"], data["tc0"]
    fig = _figure(6.5, 4.8)
    ax = fig.add_subplot()
    lim = float(np.quantile(np.abs(D), 0.8)) or 1.0  # the colours resolve the region near D = 0
    m = ax.pcolormesh(ls, tcs, D.T, cmap="coolwarm", vmin=-lim, vmax=lim, shading="auto")  # clipped beyond
    fig.colorbar(m, ax=ax, label="degree of stability [1/s]" if units.si else "degree of stability [1/(L/U)]")
    ax.contour(ls, tcs, D.T, levels=[0.0], colors="k", linewidths=1.5)
    ax.plot([l0], [tc0], marker="*", color="gold", markeredgecolor="k", markersize=16, linestyle="none",
            label="operating point")  # fmt: skip
    _log_axes(ax)
    ax.set_xlabel(f"towline length l [{units.unit('length')}]")
    ax.set_ylabel(f"control time constant TC [{units.unit('time')}]")
    t0 = scenario.towlines[0].tension
    tension = quantity(t0, "force", units, 6) if units.si else f"{t0:g}"
    if scenario.n_ships > 2:
        ax.set_xlabel(f"first towline's length towlines[0].length [{units.unit('length')}]")
    ax.set_title(f"stability region (T = {tension}): black line D = 0, red unstable")
    ax.legend(loc="best", fontsize="small")
    return data_uri(fig)


def sensitivity_figure(sens: Any, top: int = 15) -> str:
    """Horizontal bars of the ``top`` elasticities (% change of |D| per % change)."""
    rows = sens.ranked[:top][::-1]
    fig = _figure(7.0, 0.3 * len(rows) + 1.2)
    ax = fig.add_subplot()
    vals = [r.elasticity for r in rows]
    ax.barh([r.name for r in rows], vals, color=["tab:blue" if v > 0 else "tab:red" for v in vals])
    ax.axvline(0.0, color="k", linewidth=0.8)
    ax.set_xlabel("elasticity of |D|: % per % (blue: increasing it moves away from the boundary)")
    ax.grid(True, axis="x", alpha=0.3)
    return data_uri(fig)


def degree_histogram(unc: Any) -> str:
    """The histogram of the sampled degree of stability over its central 99 % (the tails' counts in
    the legend), zero and the nominal value marked."""
    fig = _figure(6.5, 3.8)
    ax = fig.add_subplot()
    units = getattr(unc, "user_units", NONDIMENSIONAL_UNITS)
    r = units.factor("rate")
    d = unc.degree[np.isfinite(unc.degree)] * r
    lo, hi = np.quantile(d, [0.005, 0.995])
    edges = np.linspace(lo, hi, 61)
    ax.hist(d[d <= 0.0], bins=edges, color="tab:blue", alpha=0.8, label="stable samples")
    ax.hist(d[d > 0.0], bins=edges, color="tab:red", alpha=0.8, label="unstable samples")
    ax.axvline(0.0, color="k", linewidth=1.0)
    ax.axvline(unc.nominal_degree * r, color="gold", linewidth=2.0, label="nominal")
    ax.plot([], [], " ", label=f"{int(np.sum(d < lo))} below, {int(np.sum(d > hi))} above the range")
    ax.set_xlabel("degree of stability D [1/s]" if units.si else "degree of stability D [1/(L/U)]")
    ax.set_ylabel("samples")
    ax.set_title(f"P(unstable) = {unc.probability:.3g}, 95 % [{unc.wilson[0]:.3g}, {unc.wilson[1]:.3g}]")
    ax.legend(loc="best", fontsize="small")
    return data_uri(fig)


def tc_histogram(unc: Any) -> Optional[str]:
    """The histogram of the critical TC of the samples, the scenario's TC marked."""
    if unc.tc_crit is None:
        return None
    units = getattr(unc, "user_units", NONDIMENSIONAL_UNITS)
    ft = units.factor("time")
    t = unc.tc_crit[np.isfinite(unc.tc_crit)] * ft
    if t.size == 0:
        return None
    fig = _figure(6.5, 3.8)
    ax = fig.add_subplot()
    ax.hist(t, bins=40, color="tab:gray")
    ax.axvline(unc.tc0 * ft, color="gold", linewidth=2.0, label=f"scenario TC = {unc.tc0 * ft:g}")
    ax.set_xlabel(f"critical TC [{units.unit('time')}]")
    ax.set_ylabel("samples")
    ax.legend(loc="best", fontsize="small")
    return data_uri(fig)


def sobol_figure(sobol: Optional[dict], what: str = "the degree of stability") -> Optional[str]:
    """First- and total-order Sobol indices, bars with the bootstrap 95 % intervals."""
    if not sobol:
        return None
    order = np.argsort(sobol["ST"])
    names = [sobol["names"][i] for i in order]
    y = np.arange(len(names))
    fig = _figure(7.0, 0.3 * len(names) + 1.2)
    ax = fig.add_subplot()
    ax.barh(y - 0.2, [sobol["ST"][i] for i in order], height=0.4, xerr=[sobol["ST_conf"][i] for i in order],
            label="total order ST", color="tab:orange")  # fmt: skip
    ax.barh(y + 0.2, [sobol["S1"][i] for i in order], height=0.4, xerr=[sobol["S1_conf"][i] for i in order],
            label="first order S1", color="tab:blue")  # fmt: skip
    ax.set_yticks(y, names)
    ax.set_xlabel(f"Sobol index of {what}")
    ax.legend(loc="best", fontsize="small")
    ax.grid(True, axis="x", alpha=0.3)
    return data_uri(fig)


def probability_region_figure(region: Any, units: Units = NONDIMENSIONAL_UNITS) -> str:
    """P(unstable) over (x, TC) with the 5 %, 50 % and 95 % contours, the nominal boundary (D = 0
    at the scenario's coefficients, dashed) and the operating point."""
    fig = _figure(6.5, 4.8)
    ax = fig.add_subplot()
    fx = units.factor("length" if region.x_name == "length" else "force")
    ft = units.factor("time")
    rx, rtc = region.x * fx, region.tc * ft
    m = ax.pcolormesh(rx, rtc, region.probability.T, cmap="Reds", vmin=0.0, vmax=1.0, shading="auto")
    fig.colorbar(m, ax=ax, label="probability of instability")
    if np.ptp(region.probability) > 0:
        cs = ax.contour(rx, rtc, region.probability.T, levels=[0.05, 0.5, 0.95], colors="k",
                        linewidths=[0.8, 1.6, 0.8])  # fmt: skip
        ax.clabel(cs, fmt={0.05: "5 %", 0.5: "50 %", 0.95: "95 %"}, fontsize="small")
    ax.contour(rx, rtc, region.nominal_degree.T, levels=[0.0], colors="tab:blue", linestyles="--")
    ax.plot([region.x0 * fx], [region.tc0 * ft], marker="*", color="gold", markeredgecolor="k", markersize=16,
            linestyle="none", label="operating point")  # fmt: skip
    _log_axes(ax)
    if region.x_name == "length":
        ax.set_xlabel(f"towline length l [{units.unit('length')}]")
    else:
        ax.set_xlabel("towline tension T [N]" if units.si else "towline tension T")
    ax.set_ylabel(f"control time constant TC [{units.unit('time')}]")
    ax.set_title("P(unstable): 5/50/95 % contours; dashed: nominal boundary")
    ax.legend(loc="best", fontsize="small")
    return data_uri(fig)

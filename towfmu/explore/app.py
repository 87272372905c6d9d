"""The explorer's page: a Bokeh document drawn from an :class:`~towfmu.explore.state.Explorer`.

One document per browser session (:func:`make_document`): the controls (a slider and a typed value
for each), the verdict (the element ``id="verdict"``), the eigenvalues with the stability
boundary and the least-damped mode's path, the stability map of two controls (click to set), the
margins and the least-damped mode, the simulation (button, progress bar, cancel, four plots), the
deep link (the URL's query follows the controls) and Export (the scenario JSON with the current
values, downloaded by the browser). Every script and style comes from the Bokeh server itself.
"""

from __future__ import annotations

import copy
import html
import re
from collections.abc import Callable
from functools import partial
from typing import Any, Optional

import numpy as np

from towfmu.errors import FieldError, ScenarioError
from towfmu.explore.state import MAP_POINTS, Explorer
from towfmu.presentation.quantities import SYMBOLS

__all__ = ["MARGINS_DELAY_MS", "make_document", "query_values"]

#: After a change, how long the controls must rest before the margins (~0.2 s) are recomputed [ms].
MARGINS_DELAY_MS = 120
#: The simulation's plots: title -> signals.
#: The simulation's plots: title -> (the pattern of the signals it shows, any number of ships, their kind).
SIM_PLOTS = {"offsets": (r"y\d+", "length"), "headings": (r"psi\d+", "angle"), "rudder": (r"delta", "angle"),
             "towline angle": (r"gamma\d*", "angle")}  # fmt: skip
_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b")
#: A hidden anchor in the page to download a text (the export) as a file.
_DOWNLOAD_JS = """
const text = src.data.text[0];
const blob = new Blob([text], {type: 'application/json'});
const a = document.createElement('a');
a.href = URL.createObjectURL(blob);
a.download = src.data.name[0];
document.body.appendChild(a);
a.click();
setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 1000);
"""
_URL_JS = "window.history.replaceState(null, '', window.location.pathname + '?' + src.data.query[0]);"


def query_values(arguments: dict[str, list[Any]]) -> dict[str, str]:
    """The URL query arguments (name -> [bytes or str, ...]) as name -> the last value's text."""
    out = {}
    for k, v in arguments.items():
        if v:
            x = v[-1]
            out[k] = x.decode() if isinstance(x, bytes) else str(x)
    return out


def _progress_html(fraction: float, text: str) -> str:
    pct = max(0.0, min(1.0, fraction)) * 100
    return (
        f'<div id="progress" data-fraction="{fraction:.4f}" style="width:260px;height:14px;border:1px solid #888">'
        f'<div style="width:{pct:.1f}%;height:100%;background:#4a90d9"></div></div>'
        f'<div id="sim-status">{html.escape(text)}</div>'
    )


def make_document(doc: Any, base: Explorer, fmu_dir: Optional[str] = None,
                  arguments: Optional[dict[str, str]] = None) -> None:  # fmt: skip
    """Fill the Bokeh document ``doc`` with the explorer of ``base`` (copied for this session);
    ``arguments``: the URL query (default the session's request arguments)."""
    from bokeh.events import Tap
    from bokeh.layouts import column, row
    from bokeh.models import (
        BoxAnnotation,
        Button,
        ColumnDataSource,
        CustomJS,
        Div,
        LinearColorMapper,
        Select,
        Slider,
        Span,
        TextInput,
    )
    from bokeh.palettes import RdBu11
    from bokeh.plotting import figure

    ex = copy.deepcopy(base)
    units = ex.units
    if arguments is None:
        ctx = getattr(doc, "session_context", None)
        request = getattr(ctx, "request", None) if ctx is not None else None
        arguments = query_values(getattr(request, "arguments", {}) or {}) if request is not None else {}
    notes: list[str] = []
    known = {k: v for k, v in arguments.items() if k not in ("map_x", "map_y")}
    try:
        ex.set_values(known)
    except FieldError as exc:  # set one by one: keep the good ones, say which was refused
        for k, v in known.items():
            try:
                ex.set_values({k: v})
            except FieldError as exc1:
                notes.append(f"error: {exc1}")
        if not notes:
            notes.append(f"error: {exc}")
    ex.last_moved = "tc" if "tc" in ex.controls else next(iter(ex.controls))
    names = ex.map_names()
    map_x = arguments.get("map_x", "tc" if "tc" in names else names[0])
    lengths = [n for n in names if n.endswith("length")]
    map_y = arguments.get("map_y", lengths[0] if lengths else names[1])
    if map_x not in names or map_y not in names or map_x == map_y:
        notes.append(f"error: map: choose two of {', '.join(names)}")
        map_x, map_y = names[0], names[1]
    state: dict[str, Any] = {"busy": False, "generation": 0, "run": None, "map": (map_x, map_y)}
    rate_unit = "1/s" if units.si else "per L/U"

    # ------------------------------------------------------------------ controls
    sliders: dict[str, Any] = {}
    inputs: dict[str, Any] = {}
    for name, c in ex.controls.items():
        step = (c.end - c.start) / 500.0
        v = ex.values[name]
        sliders[name] = Slider(start=min(c.start, v), end=max(c.end, v), value=v, step=step, title=c.label,
                               format="0[.]0000", width=300, name=f"slider-{name}", css_classes=[f"slider-{name}"])  # fmt: skip
        inputs[name] = TextInput(
            value=f"{ex.values[name]:.6g}", width=110, name=f"input-{name}", css_classes=[f"input-{name}"]
        )

    title = Div(text=f"<h2>towfmu explore: {html.escape(ex.original.name)}</h2>"
                f"<p>{html.escape(_units_line(ex))}</p>", width=900)  # fmt: skip
    status = Div(text=_notes_html(notes), width=420, name="status")

    # ------------------------------------------------------------------ verdict, margins, mode
    verdict_div = Div(text="", width=900, name="verdict")
    margins_div = Div(text="", width=520)
    mode_div = Div(text="", width=520)

    # ------------------------------------------------------------------ eigenvalues
    eig_src = ColumnDataSource({"re": [], "im": []})
    path_src = ColumnDataSource({"re": [], "im": [], "value": []})
    eig = figure(width=460, height=380, title="eigenvalues (closed form)", x_axis_label=f"Re λ [{rate_unit}]",
                 y_axis_label=f"Im λ [{rate_unit}]", tools="pan,wheel_zoom,box_zoom,reset,save")  # fmt: skip
    eig.add_layout(BoxAnnotation(left=0, fill_color="#d62728", fill_alpha=0.06))
    eig.add_layout(Span(location=0, dimension="height", line_color="#d62728", line_width=2))
    eig.line("re", "im", source=path_src, line_color="#888", line_width=2, legend_label="least-damped mode, swept")
    eig.scatter("re", "im", source=eig_src, size=9, color="#1f77b4", legend_label="eigenvalues")
    eig.legend.location = "top_left"
    eig.legend.label_text_font_size = "8pt"

    # ------------------------------------------------------------------ map
    img_src = ColumnDataSource({"image": [], "x": [], "y": [], "dw": [], "dh": []})
    zero_src = ColumnDataSource({"xs": [], "ys": []})
    hatch_miss = ColumnDataSource({"x": [], "y": [], "w": [], "h": []})
    hatch_pess = ColumnDataSource({"x": [], "y": [], "w": [], "h": []})
    point_src = ColumnDataSource({"x": [], "y": []}, name="map-point")
    mapper = LinearColorMapper(palette=RdBu11, low=-1, high=1)
    smap = figure(width=460, height=380, tools="tap,pan,wheel_zoom,reset,save", name="map", css_classes=["stability-map"],
                  title="stability map (blue stable, red unstable; click to set)")  # fmt: skip
    smap.image("image", "x", "y", "dw", "dh", source=img_src, color_mapper=mapper)
    smap.multi_line("xs", "ys", source=zero_src, line_color="black", line_width=2, legend_label="boundary")
    smap.rect("x", "y", "w", "h", source=hatch_miss, fill_alpha=0, line_alpha=0, hatch_pattern="/",
              hatch_color="#444", hatch_alpha=0.6, legend_label="classical: stable, coupled: unstable")  # fmt: skip
    smap.rect("x", "y", "w", "h", source=hatch_pess, fill_alpha=0, line_alpha=0, hatch_pattern="\\",
              hatch_color="#444", hatch_alpha=0.6, legend_label="classical: unstable, coupled: stable")  # fmt: skip
    smap.scatter("x", "y", source=point_src, size=12, marker="circle", fill_color="yellow", line_color="black")
    smap.legend.location = "top_right"
    smap.legend.label_text_font_size = "8pt"
    smap.legend.background_fill_alpha = 0.6
    sel_x = Select(title="map x", value=map_x, options=names, width=140)
    sel_y = Select(title="map y", value=map_y, options=names, width=140)

    # ------------------------------------------------------------------ simulation
    sim_button = Button(label="Simulate", button_type="primary", width=120, name="simulate", css_classes=["simulate"])
    cancel_button = Button(label="Cancel", width=100, disabled=True, name="cancel", css_classes=["cancel"])
    progress = Div(text=_progress_html(0.0, "not run yet"), width=300)
    sim_srcs: dict[str, Any] = {}
    sim_figs = []
    t_unit = "s" if units.si else "L/U"
    for label, (_pattern, kind) in SIM_PLOTS.items():
        f = figure(width=340, height=200, title=label, css_classes=["sim-plot"], x_axis_label=f"time [{t_unit}]",
                   y_axis_label=f"[{units.unit(kind)}]", tools="pan,wheel_zoom,box_zoom,reset,save")  # fmt: skip
        sim_srcs[label] = ColumnDataSource({"xs": [], "ys": [], "color": [], "label": []}, name=f"sim-{label}")
        f.multi_line("xs", "ys", source=sim_srcs[label], color="color", legend_field="label", line_width=1.5)
        f.legend.label_text_font_size = "8pt"
        f.legend.location = "top_left"
        sim_figs.append(f)

    # ------------------------------------------------------------------ deep link and export
    url_src = ColumnDataSource({"query": [""]})
    url_src.js_on_change("data", CustomJS(args={"src": url_src}, code=_URL_JS))
    export_src = ColumnDataSource({"text": [ex.export_json()], "name": [f"{ex.original.name}_explored.json"]})
    export_button = Button(label="Export scenario JSON", width=180, name="export", css_classes=["export"])
    # (url_src rides along so that it is in the document: a model no root reaches is not synchronised)
    export_button.js_on_click(CustomJS(args={"src": export_src, "url": url_src}, code=_DOWNLOAD_JS))

    # ------------------------------------------------------------------ redraws
    def draw_verdict(sentence: Optional[str]) -> None:
        v = ex.verdict()
        tail = sentence if sentence is not None else "(margins: computing ...)"
        verdict_div.text = (
            f'<div id="verdict" data-verdict="{v.verdict}" style="font-size:1.25em;font-weight:bold;color:'
            f'{"#1a7f37" if v.verdict == "stable" else "#b42318"}">{html.escape(v.text)}; {html.escape(tail)}</div>'
        )
        eig_src.data = {"re": v.eigenvalues.real.tolist(), "im": v.eigenvalues.imag.tolist()}

    def draw_path() -> None:
        name = ex.last_moved
        n = 24 if name == "speed" else None
        x, lam = ex.path(name, n) if n else ex.path(name)
        path_src.data = {"re": lam.real.tolist(), "im": lam.imag.tolist(), "value": x.tolist()}
        eig.title.text = f"eigenvalues; grey: least-damped mode along {SYMBOLS.get(name, name)}"

    def draw_map() -> None:
        xn, yn = state["map"]
        m = ex.stability_map(xn, yn, MAP_POINTS)
        dx, dy = m.x[1] - m.x[0], m.y[1] - m.y[0]
        d = np.asarray(m.degree)
        scale = float(np.percentile(np.abs(d), 95)) or 1.0
        shade = np.sign(d) * np.sqrt(np.minimum(np.abs(d) / scale, 1.0))  # colour by sign, then by size
        img_src.data = {"image": [shade], "x": [m.x[0] - dx / 2], "y": [m.y[0] - dy / 2],
                        "dw": [m.x[-1] - m.x[0] + dx], "dh": [m.y[-1] - m.y[0] + dy]}  # fmt: skip
        zero_src.data = _zero_contour(m.x, m.y, d)
        for src, mask in ((hatch_miss, None if m.classical is None else m.classical & (d > 0)),
                          (hatch_pess, None if m.classical is None else ~m.classical & (d < 0))):  # fmt: skip
            if mask is None:
                src.data = {"x": [], "y": [], "w": [], "h": []}
                continue
            iy, ix = np.nonzero(mask)
            src.data = {"x": m.x[ix].tolist(), "y": m.y[iy].tolist(), "w": [dx] * len(ix), "h": [dy] * len(ix)}
        smap.xaxis.axis_label = ex.controls[xn].label
        smap.yaxis.axis_label = ex.controls[yn].label
        draw_point()

    def draw_point() -> None:
        xn, yn = state["map"]
        point_src.data = {"x": [ex.values[xn]], "y": [ex.values[yn]]}

    def draw_margins() -> None:
        m = ex.margins()
        rows = "".join(
            f"<tr><td>{html.escape(ex.controls[k].label)}</td><td>{html.escape(g.describe(units))}</td></tr>"
            for k, g in m.margins.items()
        )
        margins_div.text = (
            f'<b>margins</b> (closed form; each control alone, the others held)<table id="margins" '
            f'style="font-size:0.85em">{rows}</table>'
        )
        mode_div.text = f'<b>least-damped mode</b><div id="mode">{html.escape(m.mode.describe(units))}</div>'
        sentence = m.sentence
        prefix = f"{m.verdict}; "
        draw_verdict(sentence[len(prefix) :] if sentence.startswith(prefix) else sentence)

    def publish() -> None:
        url_src.data = {"query": [_query(ex, state["map"])]}
        export_src.data = {"text": [ex.export_json()], "name": [f"{ex.original.name}_explored.json"]}

    def schedule_margins() -> None:
        state["generation"] += 1
        gen = state["generation"]

        def later() -> None:
            if gen == state["generation"]:
                draw_margins()

        doc.add_timeout_callback(later, MARGINS_DELAY_MS)

    def changed(redraw_map: bool) -> None:
        """After the values changed: the fast views now, the map next, the margins when at rest."""
        draw_verdict(None)
        draw_path()
        publish()
        if redraw_map:
            doc.add_next_tick_callback(draw_map)
        else:
            draw_point()
        schedule_margins()

    def sync_widgets(names: list[str]) -> None:
        state["busy"] = True
        try:
            for n in names:
                v = ex.values[n]
                s = sliders[n]
                if v < s.start:
                    s.start = v
                if v > s.end:
                    s.end = v
                s.value = v
                inputs[n].value = f"{v:.6g}"
        finally:
            state["busy"] = False

    def apply(values: dict[str, float]) -> None:
        try:
            ex.set_values(values)
        except FieldError as exc:
            status.text = _notes_html([f"error: {exc}"])
            sync_widgets(list(values))
            return
        status.text = ""
        sync_widgets(list(values))
        changed(redraw_map=not set(values) <= set(state["map"]))

    def on_slider(name: str, attr: str, old: Any, new: Any) -> None:
        if not state["busy"]:
            apply({name: float(new)})

    def on_input(name: str, attr: str, old: Any, new: Any) -> None:
        if state["busy"]:
            return
        try:
            x = float(new)
        except ValueError:
            status.text = _notes_html([f"error: {name}: expected a number, got {new!r}"])
            return
        apply({name: x})

    for name in ex.controls:
        sliders[name].on_change("value", partial(on_slider, name))
        inputs[name].on_change("value", partial(on_input, name))

    def on_tap(event: Any) -> None:
        xn, yn = state["map"]
        if event.x is None or event.y is None:
            return
        apply({xn: float(event.x), yn: float(event.y)})

    smap.on_event(Tap, on_tap)

    def on_axes(attr: str, old: Any, new: Any) -> None:
        if sel_x.value == sel_y.value:
            status.text = _notes_html(["error: map: choose two different controls"])
            return
        state["map"] = (sel_x.value, sel_y.value)
        publish()
        draw_map()

    sel_x.on_change("value", on_axes)
    sel_y.on_change("value", on_axes)

    # ------------------------------------------------------------------ simulate
    def on_loop(callback: Callable[[], None]) -> None:
        """Run ``callback`` on the document's loop (from the simulation's reader thread); a closed
        session cancels the run instead."""
        try:
            doc.add_next_tick_callback(callback)
        except Exception:  # noqa: BLE001 - the session has gone: nobody to show the run to
            run = state["run"]
            if run is not None:
                run.cancel()

    def sim_progress(fraction: float) -> None:
        on_loop(partial(_set, progress, _progress_html(fraction, f"running: {fraction:.0%}")))

    def sim_done(result: dict[str, Any]) -> None:
        on_loop(partial(show_result, result))

    def session_closed(context: Any) -> None:
        run = state["run"]
        if run is not None:
            run.cancel()

    if getattr(doc, "session_context", None) is not None:
        doc.on_session_destroyed(session_closed)

    def show_result(result: dict[str, Any]) -> None:
        state["run"] = None
        sim_button.disabled, cancel_button.disabled = False, True
        if "error" in result:
            progress.text = _progress_html(0.0, f"simulation failed: {result['error']}")
            return
        t = result["time"].tolist()
        for label, src in sim_srcs.items():
            names = sorted((n for n in result["signals"] if re.fullmatch(SIM_PLOTS[label][0], n)), key=_natural)
            src.data = {"xs": [t] * len(names), "ys": [result["signals"][n].tolist() for n in names],
                        "color": [_COLOURS[k % len(_COLOURS)] for k in range(len(names))], "label": names}  # fmt: skip
        f = 1.0 if result["completed"] else (len(t) and t[-1] / max(ex.scenario.simulation.stop_time, 1e-300))
        text = f"done: {result['message']}" if result["completed"] else f"stopped: {result['message']}"
        progress.text = _progress_html(float(f), text)

    def on_simulate() -> None:
        from towfmu.explore.simulation import SimulationRun

        if state["run"] is not None:
            return
        sim_button.disabled, cancel_button.disabled = True, False
        progress.text = _progress_html(0.0, "starting the co-simulation ...")
        state["run"] = SimulationRun(ex.export_json(), sim_progress, sim_done, fmu_dir)

    def on_cancel() -> None:
        run = state["run"]
        if run is not None:
            run.cancel()
            progress.text = _progress_html(0.0, "cancelling ...")

    sim_button.on_click(on_simulate)
    cancel_button.on_click(on_cancel)

    # ------------------------------------------------------------------ layout and first draw
    controls = column(
        *[row(sliders[n], inputs[n]) for n in ex.controls],
        row(sel_x, sel_y),
        row(sim_button, cancel_button),
        progress,
        export_button,
        status,
    )
    doc.add_root(
        column(
            title,
            verdict_div,
            row(controls, column(row(eig, smap), row(margins_div, mode_div))),
            row(*sim_figs),
        )
    )
    doc.title = f"towfmu explore: {ex.original.name}"
    draw_path()
    draw_map()
    draw_margins()
    publish()


def _natural(name: str) -> tuple[str, int]:
    """``y2`` before ``y10``."""
    m = re.fullmatch(r"(\D+)(\d*)", name)
    return (m.group(1), int(m.group(2) or 0)) if m else (name, 0)


def _set(div: Any, text: str) -> None:
    div.text = text


def _query(ex: Explorer, axes: tuple[str, str]) -> str:
    return f"{ex.query()}&map_x={axes[0]}&map_y={axes[1]}"


def _units_line(ex: Explorer) -> str:
    from towfmu.presentation.quantities import units_description

    return f"{ex.original.description} Units: {units_description(ex.units)}."


def _notes_html(notes: list[str]) -> str:
    return "".join(f'<div class="note" style="color:#b42318">{html.escape(n)}</div>' for n in notes)


def _zero_contour(x: np.ndarray, y: np.ndarray, d: np.ndarray) -> dict[str, list]:
    """The degree of stability's zero contour (the stability boundary) as multi_line data."""
    import contourpy

    gen = contourpy.contour_generator(x, y, d, line_type="Separate")
    lines = gen.lines(0.0)
    return {"xs": [ln[:, 0].tolist() for ln in lines], "ys": [ln[:, 1].tolist() for ln in lines]}


def application(base: Explorer, fmu_dir: Optional[str] = None) -> Callable[[Any], None]:
    """The Bokeh function handler's body: a new document for each browser session."""

    def modify(doc: Any) -> None:
        make_document(doc, base, fmu_dir)

    return modify


def check_scenario(base: Explorer) -> None:
    """Raise ScenarioError if the explorer has fewer than two controls (no map)."""
    if len(base.map_names()) < 2:
        raise ScenarioError("scenario", "the explorer needs at least two controls for its map")

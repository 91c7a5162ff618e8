"""The monitor's web page: one Bokeh document per browser session, fed from a MonitorState.

Top: the step, simulated time and live agents, and a status board with one ``.turbine`` cell per
turbine (plain HTML, so a browser test finds them; updated from ``/api/state``). Below, Bokeh
plots: the farm map coloured by C'_T, power or thrust (a selector), dropped agents as crosses and
frozen ones as squares; the fault events as they came; farm power against P_ref; ADMM iterations
and residuals per step; the verification gap; bus messages per second; the step's wall time
against the real-time budget. The page's JavaScript and Bokeh's come from this server only
(Bokeh serves BokehJS from its wheel): nothing is fetched from the internet.
"""

from __future__ import annotations

import math
from typing import Any

import jinja2
from bokeh.document import Document
from bokeh.layouts import column, gridplot, row
from bokeh.models import ColumnDataSource, HoverTool, LinearColorMapper
from bokeh.models.annotations import ColorBar, Span
from bokeh.models.widgets import DataTable, Div, Select, TableColumn
from bokeh.palettes import Viridis256
from bokeh.plotting import figure

from wfdmpc.monitor.state import SERIES_COLUMNS, MonitorState

UPDATE_MS = 500  # how often a session pulls new points from the state
QUANTITIES = {"ct": ("C'_T (applied)", 1.0, ""), "power_W": ("power", 1e-6, "MW"),
              "thrust_N": ("thrust", 1e-3, "kN")}
STATUS_STYLE = {"alive": ("circle", "#1f1f1f"), "frozen": ("square", "#1f77b4"),
                "dropped": ("x", "#d62728")}

TEMPLATE = jinja2.Template("""{% extends base %}
{% block preamble %}
<style>
 body { font-family: sans-serif; margin: 8px 16px; }
 #head { display: flex; gap: 24px; align-items: baseline; flex-wrap: wrap; }
 #head b { font-size: 1.3em; }
 #board { display: flex; flex-wrap: wrap; gap: 1px; max-width: 1100px; margin: 6px 0 10px; }
 .turbine { width: 10px; height: 10px; background: #2ca02c; }
 .turbine.down { background: #d62728; }
 .warn { color: #b00; }
</style>
{% endblock %}
{% block contents %}
<div id="head">
  <span>{{ title }}</span>
  <span>step <b id="step">–</b></span>
  <span>t = <b id="time">–</b> s</span>
  <span>live agents <b id="live">–</b> / {{ n_turbines }}</span>
  <span>farm power <b id="power">–</b> MW (P_ref <b id="pref">–</b> MW)</span>
  <span id="mode">{{ mode }}</span>
</div>
<div id="board" title="agents: green alive, red dropped or frozen"></div>
{{ super() }}
<script>
 (function () {
   const fmt = (v, s) => (v === null || v === undefined) ? "–" : (v * s).toFixed(2);
   async function refresh() {
     try {
       const r = await fetch("api/state", {cache: "no-store"});
       const s = await r.json();
       document.getElementById("step").textContent = s.step === null ? "–" : String(s.step);
       document.getElementById("time").textContent = fmt(s.time_s, 1);
       document.getElementById("live").textContent = String(s.live_agents.length);
       document.getElementById("power").textContent = fmt(s.farm_power_W, 1e-6);
       document.getElementById("pref").textContent = fmt(s.p_ref_W, 1e-6);
       const board = document.getElementById("board");
       while (board.children.length < s.turbines.length) {
         const d = document.createElement("div");
         d.className = "turbine";
         board.appendChild(d);
       }
       s.turbines.forEach((t, i) => {
         const el = board.children[i];
         el.className = t.alive ? "turbine" : "turbine down";
         el.dataset.turbine = String(t.turbine);
         el.title = "WT" + (t.turbine + 1) + (t.alive ? " alive" : " not in the ADMM");
       });
       document.body.dataset.step = s.step === null ? "" : String(s.step);
     } catch (e) { /* the run ended or the server went away: keep the last view */ }
   }
   function bokehReady() {
     if (window.Bokeh && Bokeh.documents && Bokeh.documents.length > 0) {
       document.body.dataset.bokeh = "ready";
     } else { setTimeout(bokehReady, 200); }
   }
   refresh(); setInterval(refresh, 1000); bokehReady();
 })();
</script>
{% endblock %}
""")


def _marker_size_px(n: int) -> float:
    """Readable from 9 to 1024+ turbines: the cells shrink with sqrt(N), never below 4 px."""
    return max(4.0, min(16.0, 220.0 / math.sqrt(max(n, 1))))


def build_document(doc: Document, state: MonitorState, mode: str) -> None:
    """Fill ``doc`` with the monitor's plots and a periodic update from ``state``."""
    layout = state.layout
    turb = ColumnDataSource(_turbine_data(state, "ct"))
    mapper = LinearColorMapper(palette=Viridis256, low=0.0, high=2.0)
    fmap = figure(title="farm map (flow left to right; × dropped, ■ frozen)", width=620, height=420,
                  match_aspect=True, x_axis_label="x (m)", y_axis_label="y (m)",
                  tools="pan,wheel_zoom,box_zoom,reset,save")
    size = _marker_size_px(layout.n)
    fmap.scatter("x_m", "y_m", source=turb, size=size, marker="marker",
                 fill_color={"field": "value", "transform": mapper}, line_color="line",
                 line_width=2 if layout.n <= 100 else 1)
    bar = ColorBar(color_mapper=mapper, title="C'_T (applied)", width=10)
    fmap.add_layout(bar, "right")
    fmap.add_tools(HoverTool(tooltips=[("turbine", "WT@label"), ("value", "@value"),
                                       ("status", "@status")]))
    options: list[str | tuple[Any, str]] = [
        (k, f"{label} {unit}".strip()) for k, (label, _, unit) in QUANTITIES.items()]
    select = Select(title="colour by", value="ct", options=options)

    events = ColumnDataSource({c: [] for c in SERIES_COLUMNS["events"]})
    table = DataTable(source=events, width=420, height=420, index_position=None, columns=[
        TableColumn(field="step", title="step", width=50),
        TableColumn(field="time_s", title="t (s)", width=60),
        TableColumn(field="text", title="fault event", width=300)])

    sources = {name: ColumnDataSource({c: [] for c in cols})
               for name, cols in SERIES_COLUMNS.items() if name != "events"}
    w, h = 560, 230
    p_power = figure(title="farm power vs P_ref", width=w, height=h, x_axis_label="t (s)",
                     y_axis_label="MW")
    p_power.line("time_s", "mw", source=sources["reference"], color="#d62728",
                 legend_label="P_ref", line_dash="dashed")
    p_power.line("time_s", "mw", source=sources["power"], color="#1f77b4",
                 legend_label="farm power")
    p_power.legend.location = "bottom_left"
    p_iter = figure(title="ADMM iterations per step", width=w, height=h, x_axis_label="step")
    p_iter.scatter("step", "iterations", source=sources["admm"], size=3)
    p_res = figure(title="ADMM residuals at the last iteration", width=w, height=h,
                   y_axis_type="log", x_axis_label="step")
    p_res.scatter("step", "primal_residual", source=sources["admm"], size=3,
                  legend_label="primal", color="#1f77b4")
    p_res.scatter("step", "dual_residual", source=sources["admm"], size=3,
                  legend_label="dual", color="#ff7f0e")
    p_gap = figure(title="verification: max |c − c_centralized|", width=w, height=h,
                   y_axis_type="log", x_axis_label="step")
    p_gap.scatter("step", "max_ct_gap", source=sources["gap"], size=3, color="#2ca02c")
    p_msg = figure(title="bus messages per second (seen by the monitor; live only)", width=w,
                   height=h, x_axis_label="wall s since the monitor started")
    p_msg.line("wall_s", "messages_per_s", source=sources["traffic"])
    p_wall = figure(title="wall time per step vs the real-time budget", width=w, height=h,
                    x_axis_label="step", y_axis_label="s")
    p_wall.line("step", "step_wall_s", source=sources["wall"], legend_label="control step")
    p_wall.scatter("step", "admm_wall_s", source=sources["admm_wall"], size=3,
                   color="#ff7f0e", legend_label="ADMM")
    p_wall.add_layout(Span(location=layout.budget_s, dimension="width", line_color="#d62728",
                           line_dash="dashed"))
    p_wall.legend.location = "top_left"

    header = Div(text=f"<b>{layout.n} turbines</b>, h = {layout.h_s:g} s; real-time budget "
                      f"{layout.budget_s:g} s per step (red dashed line)")
    doc.add_root(column(header, row(column(select, fmap), table),
                        gridplot([[p_power, p_wall], [p_iter, p_res], [p_gap, p_msg]]),
                        name="monitor"))
    doc.title = f"wfdmpc monitor: {layout.name}"
    doc.template = TEMPLATE
    doc.template_variables.update(title=doc.title, n_turbines=layout.n, mode=mode)

    cursors: dict[str, int] = {}

    def update() -> None:
        nonlocal cursors
        turb.data = _turbine_data(state, select.value)
        values = [v for v in turb.data["value"] if v == v]
        if values:
            lo, hi = min(values), max(values)
            mapper.low, mapper.high = lo, hi if hi > lo else lo + 1e-9
        label, _, unit = QUANTITIES[select.value]
        bar.title = f"{label} {unit}".strip()
        new, cursors = state.series_since(cursors)
        for name, fresh in new.items():
            cols: dict[str, Any] = dict(fresh)
            if name == "events":
                events.stream(cols)
                continue
            if "farm_power_W" in cols:
                cols["mw"] = [v * 1e-6 for v in cols["farm_power_W"]]
            if "p_ref_W" in cols:
                cols["mw"] = [v * 1e-6 for v in cols["p_ref_W"]]
            sources[name].stream(cols, rollover=20_000)

    for name in ("power", "reference"):
        sources[name].data = {**sources[name].data, "mw": []}
    update()
    doc.add_periodic_callback(update, UPDATE_MS)
    select.on_change("value", lambda attr, old, new: update())


def _turbine_data(state: MonitorState, quantity: str) -> dict[str, list]:
    cols = state.turbine_columns()
    scale = QUANTITIES[quantity][1]
    cols["value"] = [v * scale if v == v else float("nan") for v in cols[quantity]]
    cols["label"] = [i + 1 for i in cols["turbine"]]
    cols["marker"] = [STATUS_STYLE[s][0] for s in cols["status"]]
    cols["line"] = [STATUS_STYLE[s][1] for s in cols["status"]]
    return cols

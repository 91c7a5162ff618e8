"""Turn a sweep, compare or run directory into figures, ``report.md`` and ``report.html``."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wfdmpc.closedloop.flowfile import read_end_flow
from wfdmpc.io.run_summary import HEADLINE_KEYS, displayed_status
from wfdmpc.report import fig_loads, fig_series
from wfdmpc.report.data import (
    CompareData,
    ReportError,
    RunData,
    SweepData,
    directory_kind,
    load_compare,
    load_run,
    load_sweep,
)
from wfdmpc.report.document import (
    Block,
    Code,
    Figure,
    Heading,
    Paragraph,
    Table,
    to_html,
    to_markdown,
)
from wfdmpc.report.fig_flow import flow_field_figure
from wfdmpc.report.style import KN, MW, point_label
from wfdmpc.sweep.grid import S_FOR_W, W_FOR_S, format_weight

FIGURE_DIR = "figures"


@dataclass
class ReportResult:
    markdown: Path
    html: Path
    figures: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)  # figures that could not be made, and why


def _fmt(value: Any, scale: float = 1.0, digits: int = 4) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool) or not isinstance(value, int | float):
        return str(value)
    return f"{float(value) * scale:.{digits}g}"


class _Builder:
    """Collects blocks and figures; each ``figure`` call draws one PNG under figures/."""

    def __init__(self, report_dir: Path, flow: bool) -> None:
        self.report_dir = report_dir
        self.fig_dir = report_dir / FIGURE_DIR
        self.flow = flow
        self.blocks: list[Block] = []
        self.result = ReportResult(report_dir / "report.md", report_dir / "report.html")

    def add(self, *blocks: Block) -> None:
        self.blocks.extend(blocks)

    def figure(self, name: str, caption: str, draw) -> None:
        path = draw(self.fig_dir / f"{name}.png")
        self.result.figures.append(path)
        self.add(Figure(path, caption))

    def note(self, text: str) -> None:
        self.result.notes.append(text)
        self.add(Paragraph(f"*{text}*"))

    def flow_figure(self, stem: str, run: RunData) -> None:
        if not self.flow:
            return
        if run.scenario is None:
            self.note(f"No flow-field figure: {run.run_dir} has no scenario.toml to rebuild the "
                      "spun-up farm from.")
            return

        end = read_end_flow(run.run_dir)
        when = f"at the end of {run.label}" if end is not None else "after spin-up"
        self.figure(f"{stem}-flow", f"{run.scenario.name}: flow field {when}, turbines "
                    "numbered WT1… (cf. paper Fig. 4)",
                    lambda p: flow_field_figure(run.scenario, p, end))

    def signals_figure(self, stem: str, run: RunData, name: str) -> None:
        self.figure(f"{stem}-signals", f"{name}: inflow speed, power command and reference, "
                    "grid frequency (cf. paper Fig. 5)",
                    lambda p: fig_series.signals_figure(run, p, f"{name}: grid signals and "
                                                        "inflow"))

    def write(self, title: str) -> ReportResult:
        self.report_dir.mkdir(parents=True, exist_ok=True)
        blocks = [Heading(title, 1), *self.blocks]
        self.result.markdown.write_text(to_markdown(blocks, self.report_dir))
        self.result.html.write_text(to_html(blocks, title))
        return self.result


def _headline_table(runs: list[RunData]) -> Table:
    keys = [k for k in HEADLINE_KEYS if any(k in r.summary for r in runs)]
    def cell(r: RunData, k: str) -> str:
        # a 'running' summary whose writer is gone says so
        return displayed_status(r.summary) if k == "status" else _fmt(r.summary.get(k))

    return Table(["quantity", *[r.label for r in runs]],
                 [[k, *[cell(r, k) for r in runs]] for k in keys])


def _seed(run: RunData) -> int:
    """The run's sweep seed (0: the scenario as given; records before seeds have none)."""
    return int(run.record.get("seed") or 0)


def _sweep_table(runs: list[RunData]) -> Table:
    header = ["w", "s", "seed", "RMS tracking error (MW)", "dF (kN)", "eF (kN)", "dF / dF(w=0)",
              "eF / eF(w=0)", "DEL m=4 (kN)", "DEL m=10 (kN)", "steps", "wall (s)"]
    rows = []
    for r in runs:
        rec = r.record
        rows.append([format_weight(r.w), f"{r.s:g}", str(_seed(r)),
                     _fmt(rec.get("rms_tracking_error_W"), MW),
                     _fmt(rec.get("dF_N"), KN), _fmt(rec.get("eF_N"), KN),
                     _fmt(rec.get("dF_norm"), digits=3), _fmt(rec.get("eF_norm"), digits=3),
                     _fmt(rec.get("del_m4_N"), KN), _fmt(r.summary.get("del_m10_N"), KN),
                     _fmt(rec.get("steps")), _fmt(rec.get("wall_s"), digits=3)])
    return Table(header, rows)


def _series(runs: list[RunData]) -> tuple[list[RunData], list[RunData]]:
    """The w-series (s = 1, by w) and the s-series (w = 1e3, s from 1 down) of sweep seed 0.

    Only seed 0 holds every point of the grid; the extra seeds repeat the claim points only,
    and mixed into one series they would show as unlabelled repeats of a point (their means
    and spread are in ``paper-comparison.md``)."""
    first = [r for r in runs if _seed(r) == 0]
    w_series = sorted((r for r in first if r.s == S_FOR_W), key=lambda r: r.w)
    s_series = sorted((r for r in first if r.w == W_FOR_S), key=lambda r: -r.s)
    return w_series, s_series


def _sweep_scenario(b: _Builder, name: str, runs: list[RunData]) -> None:
    first = runs[0]
    stem = "".join(c if c.isalnum() or c in "-_." else "_" for c in name)
    sm = first.summary
    seeds = ("" if all(_seed(r) == 0 for r in runs) else
             " The figures show sweep seed 0 (every point of the grid); the other seeds repeat "
             "the claim points.")
    b.add(Heading(f"Scenario {name}"),
          Paragraph(f"{first.n_turbines} turbines, mean inflow {_fmt(sm.get('u_inf_mps'))} m/s, "
                    f"{first.time_s.size} controlled steps of {_fmt(sm.get('h_s'))} s, mode "
                    f"`{sm.get('mode')}`. dF and eF are the paper's eqs. 14–15 summed over the "
                    "turbines; normalised by the w = 0 run of this scenario and seed." + seeds),
          _sweep_table(runs))
    w_series, s_series = _series(runs)
    b.flow_figure(stem, first)
    b.signals_figure(stem, w_series[0] if w_series else first, name)
    groups = []
    if w_series:
        groups.append((f"(a) w-series at s = {S_FOR_W:g} (dynamic load only, Boersma et al.)",
                       w_series, [f"w = {format_weight(r.w)}" for r in w_series]))
    if s_series:
        groups.append((f"(b) s-series at w = {format_weight(W_FOR_S)} (with load equalisation)",
                       s_series, [f"s = {r.s:g}" for r in s_series]))
    b.figure(f"{stem}-tracking", f"{name}: farm power against P_ref with the RMS tracking "
             "error of each run (cf. paper Figs. 6, 10)",
             lambda p: fig_series.tracking_figure(groups, p, f"{name}: power tracking"))
    if any(r.w == 0 for r in runs):
        b.figure(f"{stem}-loads-normalised", f"{name}: farm dF and eF normalised by the w = 0 "
                 "run (cf. paper Figs. 7, 11)",
                 lambda p: fig_loads.normalised_loads_figure(groups, p, f"{name}: farm-level "
                                                             "fatigue indices"))
    else:
        b.note(f"{name}: no w = 0 run, so no normalised dF/eF and DEL figures.")
    if w_series:
        b.figure(f"{stem}-turbines-w", f"{name}: per-turbine dF_i and eF_i, w-series at "
                 "s = 1 (cf. paper Figs. 8, 12)",
                 lambda p: fig_loads.turbine_loads_figure(
                     w_series, [f"w = {format_weight(r.w)}" for r in w_series], p,
                     f"{name}: per-turbine loads, s = {S_FOR_W:g}"))
    if s_series:
        b.figure(f"{stem}-turbines-s", f"{name}: per-turbine dF_i and eF_i, s-series at "
                 "w = 1e3 (cf. paper Figs. 9, 13)",
                 lambda p: fig_loads.turbine_loads_figure(
                     s_series, [f"s = {r.s:g}" for r in s_series], p,
                     f"{name}: per-turbine loads, w = {format_weight(W_FOR_S)}"))
    if any(r.w == 0 for r in runs):
        ordered = w_series + [r for r in s_series if r not in w_series]
        b.figure(f"{stem}-del", f"{name}: rainflow damage-equivalent loads (Wöhler m = 4, 10) "
                 "beside dF, farm sums normalised by the w = 0 run",
                 lambda p: fig_loads.del_farm_figure(
                     ordered, [point_label(r.w, r.s) for r in ordered], p,
                     f"{name}: dF and damage-equivalent loads"))


def _sweep_report(b: _Builder, data: SweepData) -> str:
    cmd = data.meta.get("command")
    b.add(Paragraph(f"Sweep directory `{data.sweep_dir}`: {len(data.records)} completed run(s) "
                    f"over {len(data.runs)} scenario(s)."))
    if cmd:
        b.add(Paragraph("Made by:"), Code(cmd))
    for name, runs in data.runs.items():
        _sweep_scenario(b, name, runs)
    return "wfdmpc sweep report"


def _run_report(b: _Builder, run: RunData) -> str:
    name = run.summary.get("scenario", run.run_dir.name)
    label = f"{name} ({run.summary.get('mode')}, {point_label(run.w, run.s)})"
    b.add(Paragraph(f"Run directory `{run.run_dir}`: {label}, {run.time_s.size} steps."),
          _headline_table([run]))
    b.flow_figure("run", run)
    b.signals_figure("run", run, str(name))
    b.figure("run-tracking", "Farm power against P_ref and the tracking error",
             lambda p: fig_series.tracking_figure([("farm power vs P_ref", [run], [label])], p,
                                                  f"{name}: power tracking"))
    b.figure("run-turbines", "Per-turbine dF_i and eF_i",
             lambda p: fig_loads.turbine_loads_figure([run], [label], p,
                                                      f"{name}: per-turbine loads"))
    b.figure("run-del", "Per-turbine dF_i beside the damage-equivalent loads (m = 4, 10)",
             lambda p: fig_loads.del_turbine_figure([run], [label], p,
                                                    f"{name}: dF_i and DELs"))
    return f"wfdmpc run report: {name}"


def _flatten(data: dict[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out = []
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out += _flatten(value, name + ".")
        elif not isinstance(value, list):
            out.append((name, value))
    return out


def _compare_report(b: _Builder, data: CompareData) -> str:
    runs = data.runs
    name = runs[0].summary.get("scenario", data.compare_dir.name)
    b.add(Paragraph(f"Compare directory `{data.compare_dir}`: the same scenario run by "
                    f"{' and '.join(r.label for r in runs)}."))
    table_rows = data.compare.get("rows")
    if isinstance(table_rows, list) and all(isinstance(r, dict) for r in table_rows):
        # the layout 'wfdmpc compare' writes: one row per metric, both modes and their gap
        rows = []
        for r in table_rows:
            scale, unit = r.get("scale", 1.0) or 1.0, r.get("unit", "")
            rel = r.get("relative_difference")
            rows.append([f"{r.get('label', r.get('key'))}" + (f" ({unit})" if unit else ""),
                         _fmt(r.get("centralized"), scale), _fmt(r.get("distributed"), scale),
                         "—" if rel is None else f"{100 * rel:+.3f} %"])
        b.add(Heading("Centralized vs distributed"),
              Table(["metric", "centralized", "distributed", "difference"], rows))
    rows = [[k, _fmt(v)] for k, v in _flatten({k: v for k, v in data.compare.items()
                                               if k != "rows"})]
    if rows:
        b.add(Heading("compare.json"), Table(["key", "value"], rows))
    b.add(Heading("Runs"), _headline_table(runs))
    labels = [r.label for r in runs]
    b.flow_figure("compare", next((r for r in runs if r.scenario is not None), runs[0]))
    b.signals_figure("compare", runs[0], str(name))
    b.figure("compare-tracking", "Farm power against P_ref for each mode",
             lambda p: fig_series.tracking_figure([("farm power vs P_ref", runs, labels)], p,
                                                  f"{name}: power tracking by mode"))
    b.figure("compare-turbines", "Per-turbine dF_i and eF_i for each mode",
             lambda p: fig_loads.turbine_loads_figure(runs, labels, p,
                                                      f"{name}: per-turbine loads by mode"))
    b.figure("compare-del", "Per-turbine dF_i beside the DELs (m = 4, 10) for each mode",
             lambda p: fig_loads.del_turbine_figure(runs, labels, p,
                                                    f"{name}: dF_i and DELs by mode"))
    return f"wfdmpc compare report: {name}"


def build_report(path: Path, report_dir: Path | None = None, *, flow: bool = True) -> ReportResult:
    """Figures and report files for the sweep/compare/run directory ``path``.

    ``report_dir`` defaults to ``path/report``. ``flow=False`` skips the flow-field figure (which
    needs the spun-up farm: from the spin-up cache, or computed).
    """
    path = Path(path)
    kind = directory_kind(path)
    b = _Builder(Path(report_dir) if report_dir else path / "report", flow)
    if kind == "sweep":
        title = _sweep_report(b, load_sweep(path))
    elif kind == "compare":
        title = _compare_report(b, load_compare(path))
    else:
        title = _run_report(b, load_run(path))
    return b.write(title)


__all__ = ["ReportError", "ReportResult", "build_report"]

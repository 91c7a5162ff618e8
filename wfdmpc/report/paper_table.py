"""``results/paper-sweep.json`` and ``results/paper-comparison.md``: our sweep beside the paper.

The paper's headline (Zhong et al. §4.1–4.2, docs/design.md §7): at w = 1e3, going from s = 1 to
s = 0.75 / 0.5 changes eF by −33 % / −41 % at 9 m/s and −39 % / −50 % at 12 m/s, and dF by
+2 % / +5 % at both; w = 1e4 ruins the power tracking.
"""

from __future__ import annotations

import json
import math
import shlex
from pathlib import Path
from typing import Any

from wfdmpc.sweep.grid import W_FOR_S, format_weight

# u_inf (m/s) -> s -> (eF change %, dF change %) against w = 1e3, s = 1 (the paper's numbers)
PAPER_CHANGES_PCT: dict[float, dict[float, tuple[float, float]]] = {
    9.0: {0.75: (-33.0, 2.0), 0.5: (-41.0, 5.0)},
    12.0: {0.75: (-39.0, 2.0), 0.5: (-50.0, 5.0)},
}
PAPER_WINDOW_S = 900.0
TABLE_KEYS = ("scenario", "u_inf", "w", "s", "mode", "rms_tracking_error_W", "dF_N", "eF_N",
              "dF_norm", "eF_norm", "del_m4_N", "steps")
SWEEP_JSON = "paper-sweep.json"
COMPARISON_MD = "paper-comparison.md"


def _paper_changes(u_inf: float) -> dict[float, tuple[float, float]] | None:
    for u, changes in PAPER_CHANGES_PCT.items():
        if math.isclose(u, u_inf, rel_tol=0, abs_tol=1e-9):
            return changes
    return None


def _find(records: list[dict], scenario: str, mode: str, w: float, s: float) -> dict | None:
    return next((r for r in records if r["scenario"] == scenario and r["mode"] == mode
                 and r["w"] == w and r["s"] == s), None)


def _pct(value: float | None, base: float | None) -> float | None:
    if value is None or base is None or base == 0:
        return None
    return 100.0 * (float(value) / float(base) - 1.0)


def _fmt_pct(value: float | None) -> str:
    return "—" if value is None else f"{value:+.1f} %"


def _fmt(value: float | None, scale: float = 1.0, digits: int = 4) -> str:
    return "—" if value is None else f"{float(value) * scale:.{digits}g}"


def load_equalisation_rows(records: list[dict]) -> list[dict[str, Any]]:
    """Per scenario and s in {0.75, 0.5}: our eF and dF changes against (w = 1e3, s = 1)."""
    rows = []
    groups = list(dict.fromkeys((r["scenario"], r["mode"]) for r in records))
    for scenario, mode in groups:
        base = _find(records, scenario, mode, W_FOR_S, 1.0)
        if base is None:
            continue
        paper = _paper_changes(float(base["u_inf"]))
        for s in (0.75, 0.5):
            rec = _find(records, scenario, mode, W_FOR_S, s)
            if rec is None:
                continue
            rows.append({
                "scenario": scenario, "mode": mode, "u_inf": base["u_inf"], "s": s,
                "eF_change_pct": _pct(rec["eF_N"], base["eF_N"]),
                "dF_change_pct": _pct(rec["dF_N"], base["dF_N"]),
                "paper_eF_change_pct": paper[s][0] if paper else None,
                "paper_dF_change_pct": paper[s][1] if paper else None,
            })
    return rows


def comparison_markdown(records: list[dict], sweep_dir: Path, results_dir: Path,
                        sweep_command: str | None) -> str:
    """The Markdown text of ``paper-comparison.md`` (pure: from the records)."""
    report_cmd = shlex.join(["wfdmpc", "report", str(sweep_dir), "--paper-table",
                             str(results_dir)])
    lines = ["# wfdmpc against the paper (Zhong et al., load equalisation in waked farms)", ""]
    lines += ["Regenerate with:", "", "```"]
    if sweep_command:
        lines.append(sweep_command)
    lines += [report_cmd, "```", ""]
    steps = sorted({int(r.get("steps") or 0) for r in records})
    if any(st * 1.0 < PAPER_WINDOW_S for st in steps):
        lines += [f"**Note:** these runs have {', '.join(map(str, steps))} controlled steps; the "
                  f"paper's window is {PAPER_WINDOW_S:g} s. Short windows are smoke tests, not "
                  "the paper's experiment.", ""]
    lines += ["## Load equalisation at w = 1e3: changes against s = 1", "",
              "Paper: eF −33 % / −41 % at 9 m/s and −39 % / −50 % at 12 m/s for s = 0.75 / 0.5, "
              "while dF rises by only +2 % / +5 %.", "",
              "| scenario | mode | u_inf (m/s) | s | eF change (ours) | eF change (paper) | "
              "dF change (ours) | dF change (paper) |",
              "|---|---|---|---|---|---|---|---|"]
    for row in load_equalisation_rows(records):
        lines.append(
            f"| {row['scenario']} | {row['mode']} | {row['u_inf']:g} | {row['s']:g} | "
            f"{_fmt_pct(row['eF_change_pct'])} | {_fmt_pct(row['paper_eF_change_pct'])} | "
            f"{_fmt_pct(row['dF_change_pct'])} | {_fmt_pct(row['paper_dF_change_pct'])} |")
    lines += ["", "## RMS power-tracking error per run", "",
              "Paper: with s = 1, w ≤ 1e3 track alike and w = 1e4 gives a large tracking error; "
              "lowering s at w = 1e3 does not worsen tracking.", "",
              "| scenario | mode | w | s | RMS error (MW) | RMS / RMS(w = 1e3, s = 1) | "
              "dF / dF(w = 0) | eF / eF(w = 0) |", "|---|---|---|---|---|---|---|---|"]
    for r in records:
        base = _find(records, r["scenario"], r["mode"], W_FOR_S, 1.0)
        ratio = None
        if base and base.get("rms_tracking_error_W"):
            ratio = r["rms_tracking_error_W"] / base["rms_tracking_error_W"]
        lines.append(
            f"| {r['scenario']} | {r['mode']} | {format_weight(r['w'])} | {r['s']:g} | "
            f"{_fmt(r['rms_tracking_error_W'], 1e-6)} | {_fmt(ratio, digits=3)} | "
            f"{_fmt(r.get('dF_norm'), digits=3)} | {_fmt(r.get('eF_norm'), digits=3)} |")
    return "\n".join(lines) + "\n"


def write_paper_table(sweep_dir: Path, results_dir: Path) -> tuple[Path, Path]:
    """Write ``results_dir/paper-sweep.json`` and ``results_dir/paper-comparison.md``."""
    sweep_dir, results_dir = Path(sweep_dir), Path(results_dir)
    records = json.loads((sweep_dir / "sweep.json").read_text())
    meta_path = sweep_dir / "sweep-meta.json"
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    results_dir.mkdir(parents=True, exist_ok=True)
    table = [{k: r.get(k) for k in TABLE_KEYS} for r in records]
    json_path = results_dir / SWEEP_JSON
    json_path.write_text(json.dumps(table, indent=2) + "\n")
    md_path = results_dir / COMPARISON_MD
    md_path.write_text(comparison_markdown(records, sweep_dir, results_dir, meta.get("command")))
    return json_path, md_path

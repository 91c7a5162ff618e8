"""The metric table of a centralized and a distributed run of one scenario (``wfdmpc compare``).

Pure: two summary dicts in, one table dict (``compare.json``) or its Markdown out.
"""

from __future__ import annotations

# (summary key, label, unit scale, unit) — the rows of the table
ROWS = [
    ("rms_tracking_error_W", "RMS tracking error", 1e-6, "MW"),
    ("dF_N", "dF (dynamic load)", 1e-3, "kN"),
    ("eF_N", "eF (load spread)", 1e-3, "kN"),
    ("del_m4_N", "DEL, m = 4", 1e-3, "kN"),
    ("del_m10_N", "DEL, m = 10", 1e-3, "kN"),
    ("ct_bound_violations", "C'_T bound violations", 1, ""),
    ("ct_rate_violations", "C'_T rate violations", 1, ""),
    ("mpc_solve_s_median", "control time per step, median", 1e3, "ms"),
    ("wall_s", "wall time of the run", 1, "s"),
]
DISTRIBUTED_ONLY = ["agent_processes", "admm_iterations_mean", "admm_iterations_max",
                    "max_ct_gap_vs_centralized", "max_rel_objective_gap", "verified_steps",
                    "step_wall_s_median", "step_wall_s_max", "messages_total",
                    "rss_MB_per_agent"]


def compare_table(cent: dict, dist: dict) -> dict:
    """``compare.json``: one row per metric of both summaries, their relative difference, and the
    distributed-only numbers."""
    rows = []
    for key, label, scale, unit in ROWS:
        a, b = cent.get(key), dist.get(key)
        rel = (b - a) / abs(a) if isinstance(a, int | float) and isinstance(b, int | float) \
            and a else None
        rows.append({"key": key, "label": label, "unit": unit, "centralized": a,
                     "distributed": b, "relative_difference": rel, "scale": scale})
    return {"scenario": cent.get("scenario"), "rows": rows,
            "distributed_only": {k: dist.get(k) for k in DISTRIBUTED_ONLY}}


def compare_markdown(table: dict) -> str:
    """``compare.md``: the table of :func:`compare_table` in Markdown."""
    lines = [f"# Centralized vs distributed: {table['scenario']}", "",
             "| metric | centralized | distributed | difference |", "|---|---:|---:|---:|"]
    for r in table["rows"]:
        def fmt(v, r=r):
            return "–" if v is None else f"{v * r['scale']:.4g} {r['unit']}".strip()
        rel = r["relative_difference"]
        lines.append(f"| {r['label']} | {fmt(r['centralized'])} | {fmt(r['distributed'])} | "
                     f"{'–' if rel is None else f'{100 * rel:+.3f} %'} |")
    lines += ["", "| distributed only | value |", "|---|---:|"]
    for k, v in table["distributed_only"].items():
        lines.append(f"| {k} | {'–' if v is None else f'{v:.4g}'} |")
    return "\n".join(lines) + "\n"

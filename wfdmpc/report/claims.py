"""The paper's claims (issue 11) judged on a sweep's records: means and spread over seeds.

Pure functions on the records of ``sweep.json`` (:mod:`wfdmpc.sweep.records`). The claims, at
each wind speed:

- (a) at s = 1, dF falls as w rises from 0 to 1e3;
- (b) from s = 1 to s = 0.5 at w = 1e3, eF falls by 30–60 % while dF changes by at most ±10 %;
- (c) among the s = 1 runs, w = 1e4 has the largest RMS tracking error;
- (d) no turbine's wind-speed estimate is off by more than 0.2 m/s RMS, in any run.

Each is judged on the mean over the seeds of a point; the spread is the sample standard
deviation over seeds (and the per-seed range of the changes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import fmean, stdev
from typing import Any

from wfdmpc.sweep.grid import format_weight

U_ERROR_LIMIT_MPS = 0.2  # claim (d)
EF_FALL_PCT = (-60.0, -30.0)  # claim (b): eF change range
DF_BAND_PCT = 10.0  # claim (b): |dF change| at most this
METRICS = ("dF_N", "eF_N", "rms_tracking_error_W")


@dataclass(frozen=True)
class PointStats:
    """Mean and spread of one (scenario, mode, w, s) over its seeds."""

    scenario: str
    mode: str
    u_inf: float
    w: float
    s: float
    seeds: tuple[int, ...]
    mean: dict[str, float]
    std: dict[str, float]
    per_seed: dict[int, dict[str, float]]


def point_stats(records: list[dict]) -> list[PointStats]:
    """One :class:`PointStats` per (scenario, mode, w, s), in the records' order."""
    groups: dict[tuple, list[dict]] = {}
    for r in records:
        groups.setdefault((r["scenario"], r["mode"], r["w"], r["s"]), []).append(r)
    out = []
    for (scenario, mode, w, s), recs in groups.items():
        per_seed = {int(r.get("seed") or 0): {m: float(r[m]) for m in METRICS
                                              if r.get(m) is not None} for r in recs}
        mean, std = {}, {}
        for m in METRICS:
            vals = [v[m] for v in per_seed.values() if m in v]
            if vals:
                mean[m] = fmean(vals)
                std[m] = stdev(vals) if len(vals) > 1 else 0.0
        out.append(PointStats(scenario, mode, float(recs[0]["u_inf"]), w, s,
                              tuple(sorted(per_seed)), mean, std, per_seed))
    return out


def _get(stats: list[PointStats], scenario: str, mode: str, w: float,
         s: float) -> PointStats | None:
    return next((p for p in stats if (p.scenario, p.mode, p.w, p.s) == (scenario, mode, w, s)),
                None)


def _change_pct(a: PointStats, b: PointStats, metric: str) -> tuple[float, float, float]:
    """Change of the mean from a to b (%), and the range of the per-seed changes (%)."""
    mean = 100.0 * (b.mean[metric] / a.mean[metric] - 1.0)
    common = [k for k in a.per_seed if k in b.per_seed]
    each = [100.0 * (b.per_seed[k][metric] / a.per_seed[k][metric] - 1.0) for k in common]
    return mean, min(each, default=math.nan), max(each, default=math.nan)


def judge(records: list[dict]) -> list[dict[str, Any]]:
    """Claims (a)–(d) per (scenario, mode): values and whether each holds (None: not enough
    runs in the records to judge it)."""
    stats = point_stats(records)
    out = []
    for scenario, mode in dict.fromkeys((p.scenario, p.mode) for p in stats):
        g = {(p.w, p.s): p for p in stats if (p.scenario, p.mode) == (scenario, mode)}
        row: dict[str, Any] = {"scenario": scenario, "mode": mode,
                               "u_inf": next(iter(g.values())).u_inf}
        w0, base, half = g.get((0.0, 1.0)), g.get((1e3, 1.0)), g.get((1e3, 0.5))
        if w0 and base:
            row["a_dF_change_pct"] = _change_pct(w0, base, "dF_N")
            row["a_holds"] = row["a_dF_change_pct"][0] < 0
        if base and half:
            row["b_eF_change_pct"] = _change_pct(base, half, "eF_N")
            row["b_dF_change_pct"] = _change_pct(base, half, "dF_N")
            lo, hi = EF_FALL_PCT
            row["b_holds"] = (lo <= row["b_eF_change_pct"][0] <= hi
                              and abs(row["b_dF_change_pct"][0]) <= DF_BAND_PCT)
        s1 = {w: p.mean["rms_tracking_error_W"] for (w, s), p in g.items() if s == 1.0}
        if 1e4 in s1 and len(s1) > 1:
            row["c_rms_by_w"] = dict(sorted(s1.items()))
            row["c_holds"] = max(s1, key=lambda w: s1[w]) == 1e4
        errs = [r.get("u_estimate_rms_error_mps_max") for r in records
                if (r["scenario"], r["mode"]) == (scenario, mode)]
        known = [float(e) for e in errs if e is not None]
        if errs and len(known) == len(errs):
            row["d_worst_u_error_mps"] = max(known)
            row["d_holds"] = row["d_worst_u_error_mps"] <= U_ERROR_LIMIT_MPS
        out.append(row)
    return out


def _pct3(value: tuple[float, float, float] | None) -> str:
    if value is None:
        return "—"
    mean, lo, hi = value
    return f"{mean:+.1f} % [{lo:+.1f}, {hi:+.1f}]"


def _verdict(value: bool | None) -> str:
    return "—" if value is None else ("holds" if value else "**does not hold**")


def claims_markdown(records: list[dict]) -> list[str]:
    """Markdown lines: the claims table and the per-point means ± spread."""
    lines = ["## The paper's claims (means over seeds; [per-seed range])", "",
             "| scenario | mode | (a) dF w 0→1e3 at s = 1 | (b) eF s 1→0.5 at w = 1e3 | "
             "(b) dF s 1→0.5 | (c) RMS (MW) at s = 1 by w | (d) worst U error (m/s) |",
             "|---|---|---|---|---|---|---|"]
    for row in judge(records):
        rms = row.get("c_rms_by_w")
        rms_txt = "—" if rms is None else ", ".join(
            f"{format_weight(w)}: {v * 1e-6:.3f}" for w, v in rms.items())
        d = row.get("d_worst_u_error_mps")
        lines.append(
            f"| {row['scenario']} | {row['mode']} | {_pct3(row.get('a_dF_change_pct'))} "
            f"{_verdict(row.get('a_holds'))} | {_pct3(row.get('b_eF_change_pct'))} | "
            f"{_pct3(row.get('b_dF_change_pct'))} {_verdict(row.get('b_holds'))} | {rms_txt} "
            f"{_verdict(row.get('c_holds'))} | {'—' if d is None else f'{d:.3f}'} "
            f"{_verdict(row.get('d_holds'))} |")
    lines += ["", "Claims: (a) dF falls; (b) eF falls by 30–60 % while |dF change| ≤ 10 %; (c) "
              "w = 1e4 has the largest RMS among s = 1; (d) every turbine's U estimate within "
              "0.2 m/s RMS in every run.", "",
              "## Claim points: mean ± standard deviation over seeds", "",
              "| scenario | mode | w | s | seeds | dF (MN) | eF (MN) | RMS (MW) |",
              "|---|---|---|---|---|---|---|---|"]
    for p in point_stats(records):
        if len(p.seeds) < 2:
            continue

        def cell(m: str, scale: float, p: PointStats = p) -> str:
            return f"{p.mean[m] * scale:.4g} ± {p.std[m] * scale:.2g}" if m in p.mean else "—"

        lines.append(f"| {p.scenario} | {p.mode} | {format_weight(p.w)} | {p.s:g} | "
                     f"{len(p.seeds)} | {cell('dF_N', 1e-6)} | {cell('eF_N', 1e-6)} | "
                     f"{cell('rms_tracking_error_W', 1e-6)} |")
    return lines

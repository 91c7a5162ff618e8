"""Where a run's dF and eF come from: the controller's share, the wind's share, and when.

With the lag turbine's thrust F_i = κ_i C'_T,i U_d,i² (κ_i = ½ ρ A_i, fitted per turbine as the
median of F/(C'_T U_d²) over the run), a step's thrust change splits into the part the controller
moves and the part the wind moves (trapezoidal, so the two add up to first order):

- controller: ``κ ΔC'_T · ½(U_d²(t) + U_d²(t−1))``;
- wind: ``κ · ½(C'_T(t) + C'_T(t−1)) · Δ(U_d²)``.

Each part's farm dF (Σ_i RMS_t) is reported beside the run's dF; the two parts are
anticorrelated (tracking power, the controller lowers C'_T in a gust, P ∝ C'_T U³, so
F ∝ C'_T U² rises less than at fixed C'_T), hence their sum exceeds dF. Also: the column means
of C'_T and F along the flow (turbine i is column i % 8), and dF, eF, P_ref / P_available and
the share of C'_T commands on their upper bound in the window's thirds (neither the reference
nor the wind is stationary: the headroom left for moving load onto waked turbines changes
through the window).

``python -m wfdmpc.report.load_split SWEEP_DIR --out RESULTS_DIR`` writes ``load-split.md`` and
``load-split.json`` from the claim points' runs of every sweep seed.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import netCDF4
import numpy as np
from numpy.typing import NDArray

from wfdmpc.config import load_scenario
from wfdmpc.metrics.loads import dynamic_load_N, load_equalisation_N, step_change_rms_N
from wfdmpc.sweep.grid import CLAIM_POINTS, format_weight

COLUMNS = 8  # the paper's farm: 8 turbines per line along the flow
PARTS = 3  # the window's thirds
AT_MAX = 0.999  # a C'_T command at ≥ 99.9 % of C'_T,max sits on its bound (no room for load)


def thrust_split(F_N: NDArray[np.float64], U_disk_mps: NDArray[np.float64],
                 ct: NDArray[np.float64], columns: int = COLUMNS) -> dict[str, Any]:
    """dF (N) and its controller and wind parts, and the column means of C'_T and F (N).

    ``F_N``, ``U_disk_mps``, ``ct`` (applied C'_T): arrays (T, N), T ≥ 2.
    """
    F, U, c = (np.asarray(a, dtype=float) for a in (F_N, U_disk_mps, ct))
    if F.ndim != 2 or F.shape[0] < 2 or F.shape != U.shape or F.shape != c.shape:
        raise ValueError(f"thrust_split: F, U_disk and C'_T must be equal (T ≥ 2, N) arrays; "
                         f"got {F.shape}, {U.shape}, {c.shape}")
    kappa = np.median(F / (c * U ** 2), axis=0)  # ½ ρ A per turbine (kg/m)
    U2 = U ** 2
    by_ct = kappa * np.diff(c, axis=0) * 0.5 * (U2[1:] + U2[:-1])
    by_wind = kappa * 0.5 * (c[1:] + c[:-1]) * np.diff(U2, axis=0)
    col = np.arange(F.shape[1]) % columns
    return {"dF_N": dynamic_load_N(F)[0], "dF_controller_N": step_change_rms_N(by_ct)[0],
            "dF_wind_N": step_change_rms_N(by_wind)[0], "ct_mean": float(np.mean(c)),
            "ct_by_column": [float(np.mean(c[:, col == k])) for k in range(columns)],
            "F_by_column_N": [float(np.mean(F[:, col == k])) for k in range(columns)]}


def window_parts(F_N: NDArray[np.float64], ct_command: NDArray[np.float64],
                 p_ref_W: NDArray[np.float64],
                 available_W: float, ct_max: float, parts: int = PARTS) -> list[dict[str, float]]:
    """dF, eF (N), mean P_ref / P_available and the share of turbine-steps whose C'_T command
    sits on its upper bound (≥ :data:`AT_MAX` · ``ct_max``) in ``parts`` equal slices of the
    window.

    ``F_N``, ``ct_command`` (T, N), ``p_ref_W`` (T,); each slice needs ≥ 2 samples.
    """
    F, c = np.asarray(F_N, dtype=float), np.asarray(ct_command, dtype=float)
    p = np.asarray(p_ref_W, dtype=float)
    if (F.shape[0] < 2 * parts or p.shape != (F.shape[0],) or c.shape != F.shape
            or available_W <= 0 or ct_max <= 0):
        raise ValueError(f"window_parts: F and C'_T (T ≥ {2 * parts}, N), P_ref (T,), "
                         f"available power > 0 and C'_T,max > 0 needed; got {F.shape}, "
                         f"{c.shape}, {p.shape}, {available_W}, {ct_max}")
    out = []
    for idx in np.array_split(np.arange(F.shape[0]), parts):
        out.append({"start_step": int(idx[0]), "end_step": int(idx[-1]) + 1,
                    "dF_N": dynamic_load_N(F[idx])[0], "eF_N": load_equalisation_N(F[idx])[0],
                    "p_ref_over_available": float(np.mean(p[idx]) / available_W),
                    "ct_at_max_pct": float(100.0 * np.mean(c[idx] >= AT_MAX * ct_max))})
    return out


def run_split(run_dir: Path) -> dict[str, Any]:
    """:func:`thrust_split` and :func:`window_parts` of a run directory's time series."""
    run_dir = Path(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text())
    ct_max = load_scenario(run_dir / "scenario.toml").plant.turbines.ct_max
    with netCDF4.Dataset(run_dir / "timeseries.nc") as ds:
        F = np.asarray(ds["thrust_N"][:])
        U = np.asarray(ds["U_disk_mps"][:])
        c = np.asarray(ds["ct_applied"][:])
        cmd = np.asarray(ds["ct_command"][:])
        p = np.asarray(ds["p_ref_W"][:])
    return {**thrust_split(F, U, c),
            "parts": window_parts(F, cmd, p, float(summary["available_power_W"]), ct_max)}


def _change(a: float, b: float) -> str:
    return f"{100.0 * (b / a - 1.0):+.1f} %"


def split_markdown(splits: dict[str, dict[str, dict[str, Any]]]) -> str:
    """``splits``: case (scenario and sweep seed, e.g. ``paper-9ms seed1``) → point name
    (e.g. ``w1e3_s1``) → :func:`run_split`."""
    points = [f"w{format_weight(w)}_s{s:g}" for w, s in CLAIM_POINTS]
    lines = ["# Where dF and eF come from (the sweep's claim points, every seed)", "",
             "Generated by `python -m wfdmpc.report.load_split` (module doc: the method). "
             "dF (MN) split into the part the controller moves (ΔC'_T at the rotor's speed) "
             "and the part the wind moves (Δ(U_d²) at the applied C'_T); the two are "
             "anticorrelated, so they add up to more than dF. C'_T and F: means over the "
             "window, by column along the flow (col 0 upstream).", "",
             "| case | point | dF | controller part | wind part | mean C'_T | C'_T by column "
             "| F by column (kN) |", "|---|---|---|---|---|---|---|---|"]
    for scenario, runs in splits.items():
        for name in points:
            if (r := runs.get(name)) is None:
                continue
            lines.append(
                f"| {scenario} | {name} | {r['dF_N'] * 1e-6:.3f} | "
                f"{r['dF_controller_N'] * 1e-6:.3f} | {r['dF_wind_N'] * 1e-6:.3f} | "
                f"{r['ct_mean']:.3f} | " + " ".join(f"{v:.2f}" for v in r["ct_by_column"])
                + " | " + " ".join(f"{v * 1e-3:.0f}" for v in r["F_by_column_N"]) + " |")
    lines += ["", "## Through the window, by third: dF (MN) / eF (MN) / P_ref ÷ P_available / "
              "C'_T commands on C'_T,max (% of turbine-steps)", "",
              "| case | point | " + " | ".join(
                  f"steps {k + 1}/{PARTS}" for k in range(PARTS)) + " |",
              "|---|---|" + "---|" * PARTS]
    for scenario, runs in splits.items():
        for name in points:
            if (r := runs.get(name)) is None:
                continue
            lines.append(f"| {scenario} | {name} | " + " | ".join(
                f"{q['dF_N'] * 1e-6:.3f} / {q['eF_N'] * 1e-6:.2f} / "
                f"{q['p_ref_over_available']:.3f} / {q['ct_at_max_pct']:.0f} %"
                for q in r["parts"]) + " |")
    lines += ["", "## The claims' changes by third of the window", "",
              "(a) dF w 0 → 1e3 at s = 1; (b) eF and dF s 1 → 0.5 at w = 1e3.", "",
              "| case | third | (a) dF | (b) eF | (b) dF |", "|---|---|---|---|---|"]
    for scenario, runs in splits.items():
        w0, base, half = (runs.get(n) for n in ("w0_s1", "w1e3_s1", "w1e3_s0.5"))
        if w0 is None or base is None or half is None:
            continue
        for k in range(PARTS):
            a, b, h = w0["parts"][k], base["parts"][k], half["parts"][k]
            lines.append(f"| {scenario} | {k + 1}/{PARTS} | {_change(a['dF_N'], b['dF_N'])} | "
                         f"{_change(b['eF_N'], h['eF_N'])} | {_change(b['dF_N'], h['dF_N'])} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m wfdmpc.report.load_split", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweep", type=Path, help="a sweep directory (sweep.json)")
    p.add_argument("--out", type=Path, required=True, help="where load-split.md/.json go")
    args = p.parse_args(argv)
    records = json.loads((args.sweep / "sweep.json").read_text())
    claims = {(w, s) for w, s in CLAIM_POINTS}
    splits: dict[str, dict[str, dict[str, Any]]] = {}
    for r in records:
        if (r["w"], r["s"]) not in claims:
            continue
        name = f"w{format_weight(r['w'])}_s{r['s']:g}"
        case = f"{r['scenario']} seed{int(r.get('seed') or 0)}"
        splits.setdefault(case, {})[name] = run_split(args.sweep / r["run_dir"])
    if not splits:
        p.error(f"{args.sweep}/sweep.json: no run of the claim points")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "load-split.json").write_text(json.dumps(splits, indent=2) + "\n")
    (args.out / "load-split.md").write_text(split_markdown(splits))
    print(f"wrote {args.out / 'load-split.md'} and {args.out / 'load-split.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

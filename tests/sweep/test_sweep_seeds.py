"""Seeds of a sweep: the claim points re-run with other realisations, judged on their means."""

from __future__ import annotations

from pathlib import Path

import pytest

from wfdmpc.config import load_scenario
from wfdmpc.report.claims import judge, point_stats
from wfdmpc.sweep import FinishedRun, paper_grid, plan_sweep, sweep_records
from wfdmpc.sweep.grid import claim_grid


def test_seeds_add_the_claim_points_with_shifted_seeds(tmp_path: Path) -> None:
    base = load_scenario("paper-9ms")
    runs = plan_sweep([base], tmp_path, paper_grid(), seeds=3)
    assert len(runs) == 8 + 2 * 5
    extra = [r for r in runs if r.seed == 2]
    assert [(r.point.w, r.point.s) for r in extra] == [(p.w, p.s) for p in claim_grid()]
    sc = extra[0].scenario
    assert extra[0].rel_dir == "paper-9ms/seed2/w0_s1"
    assert sc.plant.site.turbulence_seed == base.plant.site.turbulence_seed + 2
    assert sc.reference.power_command.seed == base.reference.power_command.seed + 2
    assert sc.sensors.seed == base.sensors.seed + 2
    assert runs[0].scenario.plant.site.turbulence_seed == base.plant.site.turbulence_seed
    with pytest.raises(Exception, match="seeds"):
        plan_sweep([base], tmp_path, paper_grid(), seeds=0)


def _run(w: float, s: float, seed: int, dF: float, eF: float, rms: float,
         u_err: float = 0.1) -> FinishedRun:
    return FinishedRun("p", 9.0, w, s, "centralized", f"p/{seed}/{w}_{s}",
                       {"dF_N": dF, "eF_N": eF, "rms_tracking_error_W": rms,
                        "u_estimate_rms_error_mps_max": u_err}, seed)


def test_claims_are_judged_on_the_means_over_seeds() -> None:
    runs = []
    for seed, k in ((0, 1.0), (1, 1.2)):  # seed 1 scales every metric: ratios unchanged
        runs += [_run(0.0, 1.0, seed, 10 * k, 10 * k, 1 * k),
                 _run(1e3, 1.0, seed, 9 * k, 8 * k, 1.1 * k),
                 _run(1e3, 0.5, seed, 9.5 * k, 4 * k, 1.0 * k),
                 _run(1e4, 1.0, seed, 8 * k, 8 * k, 2.0 * k, u_err=0.25)]
    recs = sweep_records(runs)
    assert [r["dF_norm"] for r in recs[:4]] == [1.0, 0.9, 0.95, 0.8]
    assert recs[4]["dF_norm"] == pytest.approx(1.0)  # normalised by its own seed's w = 0
    stats = {(p.w, p.s): p for p in point_stats(recs)}
    assert stats[(0.0, 1.0)].mean["dF_N"] == pytest.approx(11.0)
    assert stats[(0.0, 1.0)].std["dF_N"] == pytest.approx(2 ** 0.5)
    (row,) = judge(recs)
    assert row["a_holds"] and row["a_dF_change_pct"][0] == pytest.approx(-10.0)
    assert row["b_eF_change_pct"][0] == pytest.approx(-50.0)
    assert row["b_dF_change_pct"][0] == pytest.approx(100 * (9.5 / 9 - 1))
    assert row["b_holds"] and row["c_holds"]
    assert row["d_worst_u_error_mps"] == 0.25 and not row["d_holds"]


def test_ablation_table_has_a_row_per_configuration_and_scenario() -> None:
    from wfdmpc.report.ablation import ablation_markdown, ablation_rows

    def recs(scale: float) -> list[dict]:
        return sweep_records([_run(0.0, 1.0, 0, 10, 10, 1), _run(1e3, 1.0, 0, 9 * scale, 8, 1),
                              _run(1e3, 0.5, 0, 9, 4 * scale, 1), _run(1e4, 1.0, 0, 8, 8, 2)])

    rows = ablation_rows(recs(1.0), {"inflow": recs(1.5)})
    assert [r["configuration"] for r in rows] == ["final", "inflow"]
    assert rows[0]["claims"]["a_dF_change_pct"][0] == pytest.approx(-10.0)
    assert rows[1]["claims"]["a_dF_change_pct"][0] == pytest.approx(35.0)
    text = ablation_markdown(rows, {"inflow": "plant.site.turbulence_model=inflow"}, {})
    assert "| p | final | -10.0 % |" in text and "| p | inflow | +35.0 % |" in text

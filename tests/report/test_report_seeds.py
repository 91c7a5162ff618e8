"""A sweep with seeds: the report's figures show one realisation per point (seed 0, the full
grid), and its table tells the seeds' rows apart."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wfdmpc.report.build import _series, _sweep_table
from wfdmpc.report.data import RunData


def _run(w: float, s: float, seed: int | None, rms_W: float) -> RunData:
    record = {"w": w, "s": s, "rms_tracking_error_W": rms_W, "steps": 3}
    if seed is not None:  # records written before sweeps had seeds carry none
        record["seed"] = seed
    series = {"time": np.arange(3.0), "power_W": np.ones((3, 2))}
    return RunData(Path(f"/x/{w}_{s}_{seed}"), f"w{w} s{s}", {}, series, None, record)


def _sweep() -> list[RunData]:
    runs = [_run(w, s, 0, 1e6 * (1 + w / 1e4)) for w, s in
            ((0.0, 1.0), (1e2, 1.0), (1e3, 1.0), (1e4, 1.0), (1e3, 0.75), (1e3, 0.5))]
    for seed in (1, 2):  # the claim points again, other realisations
        runs += [_run(w, s, seed, 2e6 * seed) for w, s in
                 ((0.0, 1.0), (1e3, 1.0), (1e3, 0.5), (1e4, 1.0), (1e3, 0.75))]
    return runs


def test_figure_series_hold_each_point_once_from_seed_0() -> None:
    w_series, s_series = _series(_sweep())
    assert [r.w for r in w_series] == [0.0, 1e2, 1e3, 1e4]
    assert [r.s for r in s_series] == [1.0, 0.75, 0.5]
    assert {r.record["seed"] for r in w_series + s_series} == {0}
    # and a sweep without seeds in its records is seed 0 throughout
    old = [_run(w, 1.0, None, 1e6) for w in (1e3, 0.0)]
    assert [r.w for r in _series(old)[0]] == [0.0, 1e3]


def test_sweep_table_names_each_rows_seed() -> None:
    runs = _sweep()
    table = _sweep_table(runs)
    col = table.header.index("seed")
    assert [row[col] for row in table.rows] == [str(r.record["seed"]) for r in runs]
    rms = table.header.index("RMS tracking error (MW)")
    assert table.rows[-1][rms] == "4"  # seed 2 at 4 MW, told apart from seed 0's row

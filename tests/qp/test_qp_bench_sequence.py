"""The ``bench mpc`` data sequence closes the loop through the C'_T filter, with feasible steps."""

from __future__ import annotations

import itertools

import numpy as np

from wfdmpc.bench.mpc import closed_loop_steps, run_benchmark
from wfdmpc.qp.instance import QPParameters


def test_sequence_feeds_back_first_command_and_filtered_ct() -> None:
    params = QPParameters(horizon=5)
    steps = closed_loop_steps(params, 9, 4, seed=2)
    a = params.lag_a
    for now, nxt in itertools.pairwise(steps):
        # c(0) applied at t becomes c(−1) at t+1, and ĉ(1) becomes ĉ(0)
        np.testing.assert_allclose(nxt.ct_filtered, a * now.ct_filtered + (1 - a) * nxt.ct_prev)
        assert np.all(np.abs(nxt.ct_prev - now.ct_prev) <= params.dct_max + 1e-7)
    U = np.stack([s.U_mps for s in steps])
    assert 5.5 < U.min() and U.max() < 10.0  # waked rotor speeds, as the bench documents


def test_benchmark_reports_every_method_and_agreement() -> None:
    out = run_benchmark(n_turbines=4, horizon=3, steps=4, skip=1,
                        methods=("centralized", "cvxpy"))
    assert out["turbines"] == 4 and out["horizon"] == 3
    assert set(out["methods"]) == {"centralized", "cvxpy"}
    assert out["solve_s_median"] == out["methods"]["centralized"]
    assert out["details"]["cvxpy"]["max_abs_ct_diff_vs_centralized"] < 1e-5

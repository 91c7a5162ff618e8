"""Every feasible instance within the allowed ranges is solved by every method to the same
optimum (relative objective within 1e-6): references far above and below the farm's power, near
calm and cut-out wind, the corners of the weight ranges; this grid is what the schema's and the
instance JSON's ranges were narrowed to. An infeasible instance names its constraint."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from robust_cases import N, compare_methods, robustness_grid

from wfdmpc.qp.instance import QPParameters, QPStepData, SolveStatus
from wfdmpc.qp.instance_json import instance_to_dict
from wfdmpc.qp.registry import make_solver

GRID = robustness_grid()


@pytest.mark.parametrize(("name", "params", "data"), GRID, ids=[g[0] for g in GRID])
def test_every_method_reaches_the_same_optimum(name, params, data):
    ok, detail = compare_methods(params, data)
    assert ok, f"{name}: {detail}"


def test_reference_far_above_the_farm_is_solved_by_the_centralized_path():
    # issue 12: p_ref = 1e12 W made Clarabel and cvxpy report "infeasible" (a feasible QP)
    params = QPParameters(horizon=5)
    data = QPStepData(U_mps=np.full(3, 9.0), ct_filtered=np.full(3, 1.5),
                      ct_prev=np.full(3, 1.5), p_ref_W=np.full(5, 1e12))
    sol = make_solver("centralized", params, 3).solve(data)
    assert sol.status is SolveStatus.OPTIMAL
    # the optimum pushes every command up as fast as the rate limit allows
    np.testing.assert_allclose(sol.ct[:, 0], 1.7, atol=1e-6)


def test_infeasible_instance_names_the_constraint(tmp_path):
    params = QPParameters(horizon=4)
    data = QPStepData(U_mps=np.full(N, 9.0), ct_filtered=np.full(N, 1.0),
                      ct_prev=np.r_[np.full(N - 1, 1.0), 3.0], p_ref_W=np.full(4, 2e7))
    for method in ("centralized", "cvxpy"):
        sol = make_solver(method, params, N).solve(data)
        assert sol.status is SolveStatus.INFEASIBLE
        assert "rate limit" in sol.info["infeasible_constraint"]
        assert f"WT{N}" in sol.info["infeasible_constraint"]
    path = tmp_path / "inst.json"
    obj = instance_to_dict(params, data)
    path.write_text(json.dumps(obj))
    proc = subprocess.run([sys.executable, "-m", "wfdmpc", "mpc", "solve", str(path)],
                          capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 1
    assert "infeasible" in proc.stdout and "rate limit with the C'_T box: WT9" in proc.stdout
    assert "J = None" not in proc.stdout

"""Instance JSON: round trip, refusals naming the key, and the ``mpc solve`` CLI end to end."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wfdmpc.qp.instance import QPParameters, QPStepData
from wfdmpc.qp.instance_json import (
    ALL_KEYS,
    InstanceError,
    instance_from_dict,
    instance_to_dict,
)
from wfdmpc.qp.prediction import constraint_violations, objective_SI


def _instance() -> dict:
    params = QPParameters(horizon=4, p_rated_W=5e6, w=1e3, s=0.5)
    data = QPStepData(U_mps=np.array([8.0, 6.5, 6.2]), ct_filtered=np.array([1.2, 1.6, 1.8]),
                      ct_prev=np.array([1.25, 1.55, 1.8]), p_ref_W=np.full(4, 9.5e6))
    return instance_to_dict(params, data)


def test_round_trip_keeps_every_key() -> None:
    obj = _instance()
    assert list(obj) == list(ALL_KEYS)
    params, data = instance_from_dict(json.loads(json.dumps(obj)))
    assert instance_to_dict(params, data) == obj
    assert params.p_rated_W == 5e6 and params.horizon == 4 and data.turbines == 3
    obj["p_rated_W"] = None
    assert instance_from_dict(obj)[0].p_rated_W is None


@pytest.mark.parametrize(("change", "message"), [
    (lambda o: o.update(extra=1), "unknown key(s) 'extra'"),
    (lambda o: o.pop("tau"), "missing key(s) 'tau'"),
    (lambda o: o.update(p_ref_W=[1e6] * 3), "'p_ref_W' has 3 entries, expected M = 4"),
    (lambda o: o.update(ct_prev=[1.0, 1.0]), "'ct_prev' has 2 entries, 'U' has 3"),
    (lambda o: o.update(ct_filtered=[1.0] * 4), "'ct_filtered' has 4 entries"),
    (lambda o: o.update(M=2.5), "'M' must be an integer"),
    (lambda o: o.update(M=True), "'M' must be an integer"),
    (lambda o: o.update(q="1"), "'q' must be a number"),
    (lambda o: o.update(w=float("inf")), "'w' must be finite"),
    (lambda o: o.update(U=[8.0, None, 6.0]), "'U[1]' must be a number"),
    (lambda o: o.update(U=[8.0, -1.0, 6.0]), "'U' must be ≥ 0"),
    (lambda o: o.update(U=[]), "'U' must be a non-empty list"),
    (lambda o: o.update(s=1.5), "s = 1.5 is out of range"),
    (lambda o: o.update(ct_max=0.05), "ct_max = 0.05 is out of range"),
    (lambda o: o.update(r=0), "r = 0.0 is out of range"),
    (lambda o: o.update(p_rated_W=-1), "p_rated_W = -1.0 is out of range"),
])
def test_bad_instances_are_refused_naming_the_key(change, message: str) -> None:
    obj = _instance()
    change(obj)
    with pytest.raises(InstanceError) as err:
        instance_from_dict(obj)
    assert message in str(err.value)


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "wfdmpc", "mpc", "solve", *args],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("method", ["centralized", "cvxpy"])
def test_cli_solves_an_instance_file(tmp_path: Path, method: str) -> None:
    path = tmp_path / "instance.json"
    path.write_text(json.dumps(_instance()))
    run = _cli(str(path), "--method", method, "--json")
    assert run.returncode == 0, run.stderr
    out = json.loads(run.stdout)
    assert out["status"] == "optimal" and out["method"] == method
    ct = np.array(out["ct"])
    assert ct.shape == (3, 4)
    params, data = instance_from_dict(_instance())
    assert out["objective"] == pytest.approx(objective_SI(params, data, ct), rel=1e-12)
    assert max(constraint_violations(params, data, ct).values()) <= 1e-7 * 5e6
    assert out["solve_s"] > 0 and out["iterations"] > 0


def test_cli_methods_agree(tmp_path: Path) -> None:
    path = tmp_path / "instance.json"
    path.write_text(json.dumps(_instance()))
    cts = [np.array(json.loads(_cli(str(path), "--method", m, "--json").stdout)["ct"])
           for m in ("clarabel", "cvxpy")]
    np.testing.assert_allclose(cts[0], cts[1], atol=1e-5)


def test_cli_refuses_bad_instances_with_exit_code_2(tmp_path: Path) -> None:
    obj = _instance()
    obj["p_ref_W"] = obj["p_ref_W"][:2]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(obj))
    run = _cli(str(path), "--json")
    assert run.returncode == 2 and run.stdout == ""
    assert "'p_ref_W' has 2 entries" in run.stderr
    path.write_text("{not json")
    run = _cli(str(path))
    assert run.returncode == 2 and "not valid JSON" in run.stderr
    run = _cli(str(tmp_path / "missing.json"))
    assert run.returncode == 2 and "cannot read" in run.stderr


def test_cli_reports_an_infeasible_instance(tmp_path: Path) -> None:
    obj = _instance()
    obj["ct_prev"] = [1.25, 1.55, 2.5]  # 2.5 − 0.2 is above C'_T,max = 2
    path = tmp_path / "infeasible.json"
    path.write_text(json.dumps(obj))
    run = _cli(str(path), "--json")
    out = json.loads(run.stdout)
    assert run.returncode == 1 and out["status"] == "infeasible" and out["ct"] is None

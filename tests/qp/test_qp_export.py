"""``wfdmpc mpc export``: the QP a run solved at step K; ``mpc solve`` gives the run's c again."""

from __future__ import annotations

import json

import netCDF4
import numpy as np
import pytest

from wfdmpc.cli import main
from wfdmpc.config import load_scenario


@pytest.fixture(scope="module")
def central_run(tmp_path_factory):
    from wfdmpc.closedloop import run_closed_loop

    mp = pytest.MonkeyPatch()
    root = tmp_path_factory.mktemp("export")
    mp.setenv("WFDMPC_CACHE", str(root / "cache"))
    try:
        sc = load_scenario("wfsim-9turb").with_overrides(
            {"run.duration_s": 8.0, "plant.time.spinup_s": 150.0, "w": 1e3, "s": 0.5})
        run_closed_loop(sc, root / "run", progress=False)
    finally:
        mp.undo()
    return root / "run"


@pytest.mark.parametrize("step", [0, 4, 7])
def test_exported_instance_solves_to_the_runs_command(central_run, step, capsys):
    out = central_run / f"k{step}.json"
    assert main(["mpc", "export", str(central_run), "--step", str(step), "--out", str(out)]) == 0
    assert "turbines 0, 1, 2, 3, 4, 5, 6, 7, 8" in capsys.readouterr().out
    assert main(["mpc", "solve", str(out), "--json"]) == 0
    solved = json.loads(capsys.readouterr().out)
    with netCDF4.Dataset(central_run / "timeseries.nc") as ds:
        ct_run = np.asarray(ds["ct_command"][step])
    # the same QP, solved again: the applied command c(0) to solver precision
    np.testing.assert_allclose(np.array(solved["ct"])[:, 0], ct_run, atol=1e-6)
    inst = json.loads(out.read_text())
    assert inst["M"] == len(inst["p_ref_W"]) == 10 and len(inst["U"]) == 9
    if step > 0:  # c(−1) of step K is the command applied at step K − 1
        with netCDF4.Dataset(central_run / "timeseries.nc") as ds:
            np.testing.assert_array_equal(inst["ct_prev"], np.asarray(ds["ct_command"][step - 1]))


def test_export_refuses_a_step_the_run_did_not_solve(central_run, capsys):
    assert main(["mpc", "export", str(central_run), "--step", "99"]) == 2
    assert "no QP at step 99 (recorded steps: 0..7)" in capsys.readouterr().err
    assert main(["mpc", "export", str(central_run), "--step", "-1"]) == 2
    assert "--step -1 is out of range" in capsys.readouterr().err


def test_export_of_a_directory_without_records_says_why(tmp_path, capsys):
    (tmp_path / "scenario.toml").write_text("")
    assert main(["mpc", "export", str(tmp_path), "--step", "0"]) == 2
    assert "no qp_steps.jsonl" in capsys.readouterr().err

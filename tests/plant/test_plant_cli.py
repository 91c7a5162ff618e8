"""``wfdmpc plant simulate`` and ``wfdmpc bench plant`` as a user runs them (subprocesses)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from plant.openloop import simulate_open_loop
from wfdmpc.config import load_scenario


def _wfdmpc(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "wfdmpc", *args], capture_output=True,
                          text=True, timeout=timeout, check=False)


def test_simulate_json_matches_the_library():
    proc = _wfdmpc("plant", "simulate", "wfsim-9turb", "--steps", "4", "--ct", "2.0", "--json")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    for key in ("power_W", "thrust_N", "farm_power_W", "steps", "wall_s_per_step", "unknowns"):
        assert key in out
    assert out["steps"] == 4 and out["unknowns"] == 97 * 40 + 98 * 39 + 98 * 40 - 2
    lib = simulate_open_loop(load_scenario("wfsim-9turb").plant, 2.0, 4)
    np.testing.assert_allclose(out["power_W"], lib["power_W"], rtol=1e-12)
    assert out["farm_power_W"] == pytest.approx(sum(out["power_W"]))
    assert out["wall_s_per_step"] > 0


def test_simulate_per_turbine_ct_and_readable_summary():
    cts = ",".join(["2.0"] + ["1.0"] * 8)
    proc = _wfdmpc("plant", "simulate", "wfsim-9turb", "--steps", "2", "--ct", cts)
    assert proc.returncode == 0, proc.stderr
    assert "WT1 " in proc.stdout and "C'_T 1.000" in proc.stdout and "farm power" in proc.stdout


@pytest.mark.parametrize(("ct", "needle"), [("1,2", "expected 1 or 9"), ("-1", "[0, 10]"),
                                             ("nan", "[0, 10]"), ("two", "expected numbers")])
def test_simulate_refuses_bad_ct(ct, needle):
    proc = _wfdmpc("plant", "simulate", "wfsim-9turb", "--steps", "2", "--ct", ct)
    assert proc.returncode == 2 and needle in proc.stderr


def test_bench_plant_json():
    proc = _wfdmpc("bench", "plant", "--json", "--cases", "wfsim-9turb", "--steps", "3",
                   "--warmup", "1", timeout=300)
    assert proc.returncode == 0, proc.stderr
    (case,) = json.loads(proc.stdout)["cases"]
    assert case["name"] == "wfsim-9turb" and case["unknowns"] == 11620
    assert case["wall_s_per_step_median"] > 0 and case["peak_rss_MB"] > 10

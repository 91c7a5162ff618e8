"""The Python API: light import, the documented example runs as written, results and errors."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _python(code: str, cwd: Path | None = None,
            timeout_s: float = 60) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout_s)


def test_import_wfdmpc_is_light_and_names_load_on_use():
    out = _python(
        "import sys, wfdmpc\n"
        "heavy = [m for m in ('xarray', 'bokeh', 'zenoh', 'numpy', 'cvxpy', 'netCDF4') "
        "if m in sys.modules]\n"
        "print('heavy', heavy)\n"
        "run = wfdmpc.run\n"
        "print('after', 'xarray' in sys.modules, 'bokeh' in sys.modules, callable(run))\n"
        "try:\n    wfdmpc.nope\nexcept AttributeError as e:\n    print('err', e)\n")
    assert out.returncode == 0, out.stderr
    assert "heavy []" in out.stdout
    assert "after False False True" in out.stdout  # the API does not load xarray or the monitor
    assert "err module 'wfdmpc' has no attribute 'nope'" in out.stdout


def test_the_worked_example_of_docs_api_md_runs(tmp_path):
    text = (ROOT / "docs" / "api.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 5  # run, compare, plot, fault run, one QP
    shutil.copytree(ROOT / "docs" / "examples", tmp_path / "docs" / "examples")
    script = tmp_path / "api_example.py"
    script.write_text("\n".join(blocks))
    out = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                         text=True, timeout=900,
                         env={**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"})
    assert out.returncode == 0, out.stderr[-4000:]
    assert (tmp_path / "power.png").stat().st_size > 5_000
    assert "| RMS tracking error |" in out.stdout  # the compare table was printed


def test_run_without_out_lives_in_a_temporary_dir_as_long_as_the_result(monkeypatch, tmp_path):
    import gc

    import wfdmpc

    monkeypatch.setenv("WFDMPC_CACHE", str(tmp_path / "cache"))
    r = wfdmpc.run("wfsim-9turb", mode="proportional", duration_s=3,
                   set={"plant.time.spinup_s": 20.0}, progress=False)
    d = r.dir
    assert (d / "summary.json").exists() and r.summary["steps"] == 3
    assert r.timeseries["power_W"].shape == (3, 9)
    assert r.scenario.run.duration_s == 3.0
    kept = r.keep(tmp_path / "kept")
    assert wfdmpc.load_run(tmp_path / "kept").summary == r.summary == kept.summary
    del r
    gc.collect()
    assert not d.exists()  # the temporary run directory went with its result


@pytest.mark.parametrize(("kwargs", "needle"), [
    ({"faults": ["kill:4@5"]}, "need mode='distributed'"),
    ({"mode": "distributed", "faults": ["zap:4@5"]}, "KIND one of kill, freeze, restart"),
    ({"mode": "distributed", "faults": ["kill:42@5"]}, "no turbine 42"),
    ({"mode": "warp"}, "mode = 'warp' is unknown"),
    ({"set": {"control.nope": 1}}, "unknown key 'control.nope'"),
])
def test_bad_arguments_are_refused_by_name_before_anything_runs(kwargs, needle, tmp_path):
    import wfdmpc

    with pytest.raises(wfdmpc.ScenarioError, match=re.escape(needle)):
        wfdmpc.run("wfsim-9turb", duration_s=10, out=tmp_path / "x", progress=False, **kwargs)
    assert not (tmp_path / "x").exists()


def test_solve_qp_takes_a_file_a_dict_or_the_pair():
    import json

    import numpy as np

    import wfdmpc
    from wfdmpc.qp.instance_json import instance_from_dict

    path = ROOT / "docs" / "examples" / "qp-instance-wfsim-9turb.json"
    obj = json.loads(path.read_text())
    a = wfdmpc.solve_qp(path)
    b = wfdmpc.solve_qp(obj, method="cvxpy")
    c = wfdmpc.solve_qp(instance_from_dict(obj), method="admm")
    assert a.status.usable and b.status.usable and c.status.usable
    assert a.ct.shape == (9, obj["M"])
    np.testing.assert_allclose(b.ct, a.ct, atol=1e-4)
    np.testing.assert_allclose(c.ct, a.ct, atol=1e-3)
    assert abs(b.objective - a.objective) <= 1e-5 * abs(a.objective)

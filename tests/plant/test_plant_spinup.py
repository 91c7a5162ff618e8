"""Spin-up cache: built once, reused, keyed on the case and the solver version, corruption-proof."""

from __future__ import annotations

import numpy as np
import pytest

import plant.cache_files as cache_files
import plant.spinup as spinup
from plant.cache_files import cache_key, cache_path
from plant.farm import WindFarm
from plant.spinup import spun_up_farm


def _case(make_plant, **site):
    return make_plant(site={"turbulence_intensity": 0.1, **site}, time={"spinup_s": 8.0})


def test_spin_up_runs_and_is_cached(make_plant, tmp_path):
    config = _case(make_plant)
    farm = spun_up_farm(config, tmp_path)
    assert farm.time_s == pytest.approx(8.0)
    path = cache_path(config, tmp_path)
    assert path.exists() and not list(tmp_path.glob("*.tmp"))
    # the same state as spinning up by hand (turbulence running, lag on)
    manual = WindFarm(config, lag=True)
    spinup.spin_up(manual)
    np.testing.assert_array_equal(farm.u_mps, manual.u_mps)
    # continuing from the cache equals continuing from the spun-up farm
    again = spun_up_farm(config, tmp_path)
    a, b = farm.step_ct(1.3), again.step_ct(1.3)
    np.testing.assert_array_equal(a.power_W, b.power_W)
    assert a.u_inflow_mps == b.u_inflow_mps


def test_cached_state_is_what_is_loaded(make_plant, tmp_path):
    config = _case(make_plant)
    spun_up_farm(config, tmp_path)
    path = cache_path(config, tmp_path)
    with np.load(path) as data:
        snap = {k: data[k] for k in data.files}
    snap["u"] = snap["u"] + 0.125  # a marker only the cache can carry
    spinup._save_atomic(path, {k: v for k, v in snap.items() if k != "cache_key"},
                        cache_key(config))
    loaded = spun_up_farm(config, tmp_path)
    np.testing.assert_array_equal(loaded.u_mps, snap["u"])


def test_corrupt_cache_is_ignored_and_rebuilt(make_plant, tmp_path):
    config = _case(make_plant)
    reference = spun_up_farm(config, tmp_path).u_mps
    path = cache_path(config, tmp_path)
    path.write_bytes(b"not an npz file")
    farm = spun_up_farm(config, tmp_path)
    np.testing.assert_array_equal(farm.u_mps, reference)
    with np.load(path) as data:  # rewritten, valid again
        np.testing.assert_array_equal(data["u"], reference)


def test_key_depends_on_case_and_solver_version(make_plant, monkeypatch):
    a, b = _case(make_plant), _case(make_plant, turbulence_seed=5)
    assert cache_key(a) != cache_key(b) and cache_key(a) == cache_key(_case(make_plant))
    before = cache_key(a)
    monkeypatch.setattr(cache_files, "SOLVER_VERSION", "another-solver")
    assert cache_key(a) != before


def test_default_cache_dir_follows_the_environment(make_plant, tmp_path, monkeypatch):
    monkeypatch.setenv("WFDMPC_CACHE", str(tmp_path / "cache"))
    config = _case(make_plant)
    spun_up_farm(config)
    assert cache_path(config).parent == tmp_path / "cache" and cache_path(config).exists()
    monkeypatch.delenv("WFDMPC_CACHE")
    assert cache_files.default_cache_dir().name == "wfdmpc"


def test_no_spin_up_gives_a_fresh_farm(make_plant, tmp_path):
    farm = spun_up_farm(make_plant(time={"spinup_s": 0.0}), tmp_path)
    assert farm.time_s == 0.0 and not list(tmp_path.iterdir())

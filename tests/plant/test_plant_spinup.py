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


def test_the_ambient_field_and_the_available_power_come_from_the_file(make_plant, tmp_path,
                                                                      monkeypatch):
    """A farm restored from its spin-up file synthesises no ambient field (the plant and the
    reference used to, both at every start-up) and continues as the farm that spun up; the
    file's available power is the restored farm's, to the bit."""
    config = _case(make_plant, turbulence_model="ambient")
    built, built_W = spinup.spun_up_with_available_power(config, tmp_path)
    assert built.ambient is not None

    def no_synthesis(*args, **kwargs):
        raise AssertionError("the ambient field was synthesised again")

    monkeypatch.setattr("plant.ambient.synthesise", no_synthesis)
    restored, restored_W = spinup.spun_up_with_available_power(config, tmp_path)
    np.testing.assert_array_equal(restored.ambient.field_mps, built.ambient.field_mps)
    assert restored_W == built_W == float(np.sum(restored.available_power_W()))
    assert cache_files.spinup_available_power_W(config, tmp_path) == built_W
    a, b = built.step_ct(1.3), restored.step_ct(1.3)
    np.testing.assert_array_equal(a.power_W, b.power_W)
    np.testing.assert_array_equal(a.U_disk_mps, b.U_disk_mps)


def test_the_available_power_of_a_missing_or_foreign_file_is_not_made_up(make_plant, tmp_path):
    config = _case(make_plant)
    assert cache_files.spinup_available_power_W(config, tmp_path) is None  # no file yet
    spun_up_farm(config, tmp_path)
    other = _case(make_plant, turbulence_seed=3)
    cache_path(config, tmp_path).replace(cache_path(other, tmp_path))  # another case's file
    assert cache_files.spinup_available_power_W(other, tmp_path) is None


def test_an_ambient_field_that_does_not_fit_is_refused(make_plant):
    config = _case(make_plant, turbulence_model="ambient")
    field = WindFarm(config).ambient.field_mps
    with pytest.raises(ValueError, match="does not fit"):
        WindFarm(config, ambient_field_mps=field[:, :-1])
    with pytest.raises(ValueError, match="not finite"):
        WindFarm(config, ambient_field_mps=np.where(field > 0, np.nan, field))

"""GridReference: the closed loop's view of P_ref — consistency, causality, horizon options."""

from __future__ import annotations

import numpy as np
import pytest

from wfdmpc.config import ReferenceConfig
from wfdmpc.signals import GridReference, SwingGrid

P_AVAIL_W = 120e6


def _ref(**changes):
    data = {}
    for key, value in changes.items():
        section, _, name = key.partition("__")
        if name:
            data.setdefault(section, {})[name] = value
        else:
            data[section] = value
    cfg = ReferenceConfig.model_validate(data)
    return GridReference.from_config(cfg, duration_s=900.0, h_s=1.0,
                                     available_power_W=P_AVAIL_W)


def test_p_ref_is_eq5_of_the_reported_fields():
    ref = _ref()
    fc = ref.cfg.frequency
    for t in (0.0, 99.9, 100.0, 100.05, 101.7, 450.0, 900.0):
        s = ref.at(t)
        expected = (s.p_cmd_W + fc.K_D_W_per_Hz * (fc.f0_Hz - s.f_meas_Hz)
                    - fc.K_I_Ws_per_Hz * s.dfdt_Hz_per_s)
        assert s.p_ref_W == pytest.approx(expected, rel=1e-12)


def test_nominal_frequency_gives_p_ref_equal_to_command():
    ref = _ref(frequency__source="nominal")
    t = np.arange(0.0, 901.0)
    s = ref.series(t)
    assert np.array_equal(s["p_ref_W"], s["p_cmd_W"])
    assert np.all(s["f_meas_Hz"] == 50.0) and np.all(s["dfdt_Hz_per_s"] == 0.0)


def test_generation_loss_raises_p_ref_by_droop_and_inertia():
    ref = _ref(frequency__noise_Hz=0.0)
    fc = ref.cfg.frequency
    t = np.arange(0.0, 900.0, 0.1)
    s = ref.series(t)
    extra = s["p_ref_W"] - s["p_cmd_W"]
    assert np.all(extra[t < fc.event_time_s] == 0.0)
    after = t > fc.event_time_s
    assert np.all(extra[after] > 0.0)  # under-frequency and falling: more power, never less
    # settled: K_D·|Δf_ss| = 50 MW/Hz · 0.119 Hz ≈ 5.95 MW
    grid = SwingGrid(fc.f0_Hz, fc.inertia_H_s, fc.damping_pu, fc.droop_R_pu, fc.governor_tau_s)
    settled = -fc.K_D_W_per_Hz * grid.steady_state_deviation_Hz(fc.loss_pu)
    assert extra[-1] == pytest.approx(settled, rel=1e-6)
    # PMU grid: the nadir the block sees is the swing model's, sampled at 10 Hz
    assert s["f_meas_Hz"].min() == pytest.approx(
        grid.frequency_Hz(t, fc.event_time_s, fc.loss_pu).min(), abs=1e-12)


def test_samples_are_causal_latest_pmu_sample():
    ref = _ref()
    k = 1003  # t = 100.3 s at 10 Hz
    for t in (100.3, 100.31, 100.399):
        assert ref.at(t).f_meas_Hz == ref.f_meas_Hz[k]
        assert ref.at(t).dfdt_Hz_per_s == ref.dfdt_Hz_per_s[k]


def test_horizon_holds_the_present_value_by_default():
    ref = _ref()
    h = ref.horizon(100.0, 10, 1.0)
    assert h.shape == (10,) and np.all(h == ref.at(100.0).p_ref_W)


def test_oracle_horizon_is_the_true_future_and_stops_at_the_end():
    ref = _ref(horizon_preview="oracle")
    h = ref.horizon(100.0, 10, 1.0)
    assert np.array_equal(h, ref.series(100.0 + np.arange(1, 11.0))["p_ref_W"])
    tail = ref.horizon(895.0, 10, 1.0)
    assert np.all(tail[5:] == ref.at(900.0).p_ref_W)


def test_times_outside_the_window_are_refused():
    ref = _ref()
    with pytest.raises(ValueError, match=r"window \[0, 900\]"):
        ref.at(901.0)
    with pytest.raises(ValueError, match=r"window"):
        ref.at(-1.0)
    with pytest.raises(ValueError, match="M must be"):
        ref.horizon(0.0, 0, 1.0)


def test_bad_construction_arguments_are_refused():
    cfg = ReferenceConfig()
    with pytest.raises(ValueError, match="available_power_W"):
        GridReference.from_config(cfg, duration_s=10.0, h_s=1.0, available_power_W=-1.0)
    with pytest.raises(ValueError, match="duration_s"):
        GridReference.from_config(cfg, duration_s=0.0, h_s=1.0, available_power_W=1.0)


def test_source_typos_are_refused_by_the_config():
    with pytest.raises(ValueError, match="did you mean 'nominal'"):
        ReferenceConfig.model_validate({"frequency": {"source": "nominl"}})

"""RegD-like regulation signal: bounded, held, band-limited, reproducible."""

from __future__ import annotations

import numpy as np
import pytest

from wfdmpc.config import ReferenceConfig
from wfdmpc.signals import GridReference, regd_like_signal
from wfdmpc.signals.regd import REGD_STD


def _r(n, seed=1, hold_s=2.0, bandwidth_Hz=0.01):
    return regd_like_signal(n, hold_s=hold_s, bandwidth_Hz=bandwidth_Hz, seed=seed)


def test_stays_in_unit_band_and_uses_it():
    r = _r(200_000)
    assert r.min() >= -1.0 and r.max() <= 1.0
    assert r.min() < -0.9 and r.max() > 0.9
    assert np.std(r) == pytest.approx(REGD_STD, rel=0.1)
    assert abs(np.mean(r)) < 0.05


def test_reproducible_by_seed_and_longer_runs_extend_shorter_ones():
    assert np.array_equal(_r(500, seed=7), _r(500, seed=7))
    assert not np.array_equal(_r(500, seed=7), _r(500, seed=8))
    assert np.array_equal(_r(2000, seed=7)[:500], _r(500, seed=7))


def test_band_limited_at_its_corner_frequency():
    hold_s, fc = 2.0, 0.01
    r = _r(2**17, hold_s=hold_s, bandwidth_Hz=fc)
    spectrum = np.abs(np.fft.rfft(r - r.mean())) ** 2
    freqs = np.fft.rfftfreq(r.size, hold_s)
    # two cascaded first-order poles at fc: power above 10·fc is a tiny share of the total
    assert spectrum[freqs > 10 * fc].sum() / spectrum.sum() < 0.01
    assert spectrum[freqs < fc].sum() / spectrum.sum() > 0.5


def test_builtin_command_is_held_for_hold_s_and_spans_the_band():
    cfg = ReferenceConfig()
    pc = cfg.power_command
    p_avail = 100e6
    ref = GridReference.from_config(cfg, duration_s=900.0, h_s=1.0, available_power_W=p_avail)
    t = np.arange(0.0, 900.0, 0.25)
    p = ref.p_cmd_W(t)
    # constant inside each hold interval, and changes only at multiples of hold_s
    for j in range(int(900 / pc.hold_s)):
        inside = p[(t >= j * pc.hold_s) & (t < (j + 1) * pc.hold_s)]
        assert np.all(inside == inside[0])
    change_times = t[1:][np.diff(p) != 0]
    assert np.allclose(np.mod(change_times, pc.hold_s), 0.0)
    assert change_times.size > 0.9 * 900 / pc.hold_s
    lo = (pc.base_fraction - pc.band_fraction) * p_avail
    hi = (pc.base_fraction + pc.band_fraction) * p_avail
    assert p.min() >= lo - 1e-6 and p.max() <= hi + 1e-6


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="n_holds"):
        _r(0)
    with pytest.raises(ValueError, match="hold_s"):
        _r(10, hold_s=0.0)

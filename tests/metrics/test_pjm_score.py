"""PJM performance score on responses whose scores are known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from wfdmpc.metrics import pjm_performance_score
from wfdmpc.signals import regd_like_signal


def _signal(T=1801, h=1.0, seed=1):
    r = regd_like_signal(T // 2 + 1, hold_s=2.0, bandwidth_Hz=0.01, seed=seed)
    t = np.arange(T) * h
    return 80e6 + 10e6 * r[np.floor(t / 2.0).astype(int)]


def test_perfect_response_scores_one():
    s = _signal()
    score = pjm_performance_score(s, s.copy(), 1.0)
    assert (score.accuracy, score.delay, score.precision, score.composite) == (1.0, 1.0, 1.0, 1.0)


def test_half_amplitude_response_is_correlated_but_imprecise():
    s = _signal()
    base = float(np.mean(s))
    score = pjm_performance_score(s, base + 0.5 * (s - base), 1.0)
    assert score.accuracy == pytest.approx(1.0, abs=1e-12)
    assert score.delay == 1.0
    # |resp_n − sig_n| = 0.5·|sig_n| at every sample: precision = 1 − 0.5
    assert score.precision == pytest.approx(0.5, rel=1e-12)
    assert score.composite == pytest.approx(2.5 / 3, rel=1e-12)


def test_offset_response_precision_in_closed_form():
    s = _signal()
    base = float(np.mean(s))
    band = float(np.max(np.abs(s - base)))
    offset = 0.05 * band
    score = pjm_performance_score(s, s + offset, 1.0)
    s10 = (s[::10] - base) / band
    assert score.accuracy == pytest.approx(1.0, abs=1e-12)
    assert score.precision == pytest.approx(1.0 - 0.05 / np.mean(np.abs(s10)), rel=1e-9)


def test_delayed_response_is_found_and_scored_for_its_delay():
    s = _signal(T=3601)
    lag = 60  # s, at h = 1 s
    resp = np.concatenate((np.full(lag, s[0]), s[:-lag]))
    score = pjm_performance_score(s, resp, 1.0)
    # where the 60 s shift fits (all windows but the last 6 of 331) the exact copy is found:
    # delay score (300 − (60 − 10))/300 and correlation 1
    assert score.delay_s == pytest.approx(60.0, abs=3.0)
    assert score.delay == pytest.approx(250 / 300, abs=0.01)
    assert score.accuracy > 0.97
    assert score.precision < 0.9  # the lag costs precision


def test_score_is_undefined_for_short_or_flat_references():
    s = _signal()
    assert pjm_performance_score(s[:200], s[:200], 1.0) is None  # < 5 minutes
    flat = np.full(600, 5e7)
    assert pjm_performance_score(flat, flat, 1.0) is None


def test_bad_inputs_are_refused():
    with pytest.raises(ValueError, match="same shape"):
        pjm_performance_score(np.ones(10), np.ones(9), 1.0)
    with pytest.raises(ValueError, match="h_s"):
        pjm_performance_score(np.ones(10), np.ones(10), 0.0)

"""summarise(): every key present, JSON-ready, and equal to the individual metrics."""

from __future__ import annotations

import json

import numpy as np
import pytest

from wfdmpc.metrics import (
    damage_equivalent_load_N,
    dynamic_load_N,
    load_equalisation_N,
    pjm_performance_score,
    summarise,
)

KEYS = {"rms_tracking_error_W", "dF_N", "eF_N", "dF_i_N", "eF_i_N", "del_m4_N", "del_m10_N",
        "del_m4_i_N", "del_m10_i_N", "ct_bound_violations", "ct_rate_violations", "pjm_score"}


def _run(T=601, N=4, seed=0):
    rng = np.random.default_rng(seed)
    P = 2e6 + 1e5 * rng.standard_normal((T, N))
    F = 3e5 + 1e4 * np.cumsum(rng.standard_normal((T, N)), axis=0) / 10
    ct = np.clip(1.0 + np.cumsum(0.02 * rng.standard_normal((T, N)), axis=0), 0.1, 2.0)
    ct[5, 1] = 2.5
    ref = P.sum(axis=1) + 5e4 * rng.standard_normal(T)
    return P, F, ct, ref


def test_keys_types_and_values():
    P, F, ct, ref = _run()
    out = summarise(P, F, ct, ref, 1.0, 0.1, 2.0, 0.2)
    assert KEYS <= set(out)
    json.loads(json.dumps(out, allow_nan=False))
    assert isinstance(out["ct_bound_violations"], int)
    assert all(isinstance(v, float) for v in out["dF_i_N"])
    assert out["dF_N"] == pytest.approx(dynamic_load_N(F)[0])
    assert out["eF_N"] == pytest.approx(load_equalisation_N(F)[0])
    assert out["eF_i_N"] == pytest.approx(load_equalisation_N(F)[1].tolist())
    del10 = damage_equivalent_load_N(F, 1.0, 10)
    assert out["del_m10_i_N"] == pytest.approx(del10.tolist())
    assert out["del_m10_N"] == pytest.approx(float(del10.sum()))
    assert out["ct_bound_violations"] == 1
    assert out["ct_rate_violations"] == 2  # into and out of the 2.5 spike
    assert out["pjm_score"] == pytest.approx(
        pjm_performance_score(ref, P.sum(axis=1), 1.0).composite)


def test_short_window_has_no_pjm_score_but_the_rest():
    P, F, ct, ref = _run(T=30)
    out = summarise(P, F, ct, ref, 1.0, 0.1, 2.0, 0.2)
    assert out["pjm_score"] is None and out["dF_N"] > 0
    json.dumps(out, allow_nan=False)


def test_mismatched_shapes_are_refused():
    P, F, ct, ref = _run(T=30)
    with pytest.raises(ValueError, match="same shape"):
        summarise(P, F[:, :2], ct, ref, 1.0, 0.1, 2.0, 0.2)

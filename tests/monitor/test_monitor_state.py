"""The monitor's bookkeeping: the /api/state JSON, statuses on faults, series cursors."""

from __future__ import annotations

import numpy as np
import pytest

from wfdmpc.monitor.state import SERIES_COLUMNS, FarmLayout, MonitorState

STATE_KEYS = {"step", "time_s", "live_agents", "farm_power_W", "p_ref_W", "admm_iterations",
              "max_ct_gap_vs_centralized", "turbines"}
TURBINE_KEYS = {"turbine", "x_m", "y_m", "ct", "power_W", "thrust_N", "alive"}


def _state(n: int = 4, h: float = 1.0) -> MonitorState:
    return MonitorState(FarmLayout(x_m=np.arange(n) * 600.0, y_m=np.full(n, 400.0), h_s=h,
                                   budget_s=h, name="t"))


def _measure(st: MonitorState, step: int, power_W: np.ndarray) -> None:
    for i, p in enumerate(power_W):
        st.on_measurement(step, i, float(p), 1e5 * (i + 1), 1.0 + 0.1 * i)


def test_snapshot_has_exactly_the_documented_keys_and_null_before_data():
    snap = _state().snapshot()
    assert set(snap) == STATE_KEYS
    assert snap["step"] is None and snap["farm_power_W"] is None
    assert [set(t) for t in snap["turbines"]] == [TURBINE_KEYS] * 4
    assert snap["turbines"][3]["x_m"] == 1800.0 and snap["turbines"][3]["ct"] is None
    assert snap["live_agents"] == [0, 1, 2, 3]


def test_farm_power_is_the_sum_of_one_step_and_lines_up_with_p_ref_at_the_same_time():
    st = _state(h=2.0)
    st.on_step(0, 100.0)
    st.on_reference(2.0, 7.5e6)  # step 0's reference: P_ref(t0 + h)
    _measure(st, 0, np.array([1e6, 2e6, 3e6, 4e6]))
    st.on_step(1, 100.8)
    _measure(st, 1, np.array([1e6, 1e6, 1e6, 1.5e6]))
    snap = st.snapshot()
    assert snap["step"] == 1 and snap["time_s"] == 2.0  # the time of the measured values
    assert snap["farm_power_W"] == pytest.approx(4.5e6)
    assert snap["p_ref_W"] == 7.5e6  # P_ref at t = 2 s, beside the power measured at 2 s
    assert snap["turbines"][2]["thrust_N"] == pytest.approx(3e5)
    new, _ = st.series_since({})
    assert new["power"] == {"time_s": [0.0, 2.0], "farm_power_W": [1e7, 4.5e6]}
    assert new["wall"]["step_wall_s"] == [pytest.approx(0.8)]  # step 0 took 0.8 wall s


def test_p_ref_that_arrives_after_its_step_s_measurements_is_shown_with_them():
    """The reference role answers the step announcement: P_ref(t0) may come after t0's
    measurements (one burst from the plant). It joins them; a reference for another time does
    not replace it."""
    st = _state(h=1.0)
    _measure(st, 3, np.array([1e6, 2e6, 3e6, 4e6]))
    assert st.snapshot()["p_ref_W"] is None  # t = 3 s: its reference is not in yet
    st.on_reference(3.0, 9.5e6)
    assert st.snapshot()["p_ref_W"] == 9.5e6 and st.snapshot()["time_s"] == 3.0
    st.on_reference(4.0, 1.5e6)  # the next step's, before its measurements
    assert st.snapshot()["p_ref_W"] == 9.5e6
    _measure(st, 4, np.array([1e6, 1e6, 1e6, 1e6]))
    assert st.snapshot()["p_ref_W"] == 1.5e6


def test_faults_and_liveliness_set_each_turbines_status():
    st = _state()
    st.on_fault(3, 1, "kill")
    st.on_fault(4, 2, "freeze", 30.0)
    assert st.status() == ["alive", "dropped", "frozen", "alive"]
    assert st.snapshot()["live_agents"] == [0, 3]
    st.on_admm_done(5, 17, [0, 3])  # the aggregator left 1 and 2 out
    st.on_fault(34, 2, "thaw")
    assert st.status()[2] == "dropped"  # thawed, but not back in the ADMM yet
    st.on_fault(40, 1, "restart")
    st.on_liveness(1, True)
    st.on_admm_done(41, 12, [0, 1, 2, 3])
    assert st.status() == ["alive"] * 4
    snap = st.snapshot()
    assert snap["admm_iterations"] == 12 and [t["alive"] for t in snap["turbines"]] == [True] * 4
    new, _ = st.series_since({})
    assert new["events"]["fault"] == ["kill", "freeze", "thaw", "restart"]
    assert new["events"]["text"][1] == "WT3 (turbine 2) agent frozen for 30 s"


def test_departures_after_the_end_of_the_run_are_not_faults():
    st = _state()
    st.finish()
    st.on_liveness(0, False)
    assert st.status()[0] == "alive"


def test_series_cursors_return_each_point_once_and_the_gap_only_when_verified():
    st = _state()
    st.on_verification(0, 20, 1e-4, 2e-3, 5e-5, 0.05)
    st.on_verification(1, 18, 1e-4, 2e-3, None, 0.04)  # not verified: no gap point
    new, cur = st.series_since({})
    assert new["admm"]["iterations"] == [20, 18] and new["gap"]["max_ct_gap"] == [5e-5]
    assert st.snapshot()["max_ct_gap_vs_centralized"] == 5e-5
    st.on_verification(2, 25, 1e-4, 2e-3, 7e-5, 0.06)
    again, cur2 = st.series_since(cur)
    assert again["admm"]["step"] == [2] and again["gap"]["max_ct_gap"] == [7e-5]
    assert st.series_since(cur2)[0] == {}
    assert set(SERIES_COLUMNS["admm"]) == set(new["admm"])


def test_in_a_secure_deployment_the_monitor_may_publish_nothing():
    from agents.monitor_role import MONITOR_ROLE
    from wfdmpc.bus.security import build_acl
    from wfdmpc.bus.topics import TOKEN_ROLES, TOPICS
    from wfdmpc.launch.secure import _cn_of

    assert _cn_of("monitor", 9) == MONITOR_ROLE == "monitor"
    assert MONITOR_ROLE not in TOKEN_ROLES
    assert all(MONITOR_ROLE not in t.publishers for t in TOPICS)
    acl = build_acl("f", 9)
    assert not [r for r in acl["rules"] if r["id"] in ("put-monitor", "token-monitor")
                and r["key_exprs"]]


def test_it_binds_loopback_unless_told_and_then_says_who_can_read(capsys):
    import argparse

    from wfdmpc.cli.monitor import monitor_plan
    from wfdmpc.monitor.server import is_loopback

    assert is_loopback("127.0.0.1") and is_loopback("localhost") and is_loopback("::1")
    assert not is_loopback("0.0.0.0") and not is_loopback("10.0.0.5")
    plan = monitor_plan(argparse.Namespace(monitor=5006, monitor_bind="127.0.0.1"))
    assert plan.bind == "127.0.0.1" and capsys.readouterr().out == ""
    plan = monitor_plan(argparse.Namespace(monitor=5006, monitor_bind="0.0.0.0"))
    assert "anyone who can reach port 5006 can read this farm's data" in capsys.readouterr().out
    assert monitor_plan(argparse.Namespace(monitor=None, monitor_bind="127.0.0.1")) is None


def test_a_step_the_monitor_saw_only_part_of_gives_no_farm_power():
    """Joined mid-step (one host's measurements in, the other's already gone), the monitor
    shows the turbines it has and no farm power until every turbine has been measured."""
    st = _state(h=1.0)
    for i, p_W in ((2, 3e6), (3, 4e6)):
        st.on_measurement(0, i, p_W, 1e5, 1.5)
    st.on_step(1, 100.0)
    _measure(st, 1, np.array([1e6, 2e6, 3e6, 4e6]))  # step 1 closes step 0 first
    new, _ = st.series_since({})
    assert new["power"] == {"time_s": [1.0], "farm_power_W": [1e7]}  # not 7e6 at t = 0
    st2 = _state(h=1.0)
    for i, p_W in ((2, 3e6), (3, 4e6)):
        st2.on_measurement(0, i, p_W, 1e5, 1.5)
    st2.on_step(1, 100.0)
    st2.on_measurement(1, 0, 1e6, 1e5, 1.5)  # step 1 begins: step 0 is shown as it is
    snap = st2.snapshot()
    assert snap["farm_power_W"] is None and snap["turbines"][0]["power_W"] is None
    assert snap["turbines"][3]["power_W"] == 4e6

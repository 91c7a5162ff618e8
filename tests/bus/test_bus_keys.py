"""Key space: every key is built in one place, parses back, and matches its wildcard selector."""

from __future__ import annotations

import pytest
import zenoh

from wfdmpc.bus.keys import INDEXED_TOPICS, PER_HOST_TOPICS, ROLES, TOPICS, FarmKeys

KEYS = FarmKeys("farm-A_1")


def _matches(selector: str, key: str) -> bool:
    return zenoh.KeyExpr(selector).includes(zenoh.KeyExpr(key))


@pytest.mark.parametrize("topic", sorted(TOPICS))
def test_every_topic_key_parses_back_and_is_matched_by_its_selector(topic: str) -> None:
    turbines = [0, 7, 63, 1000] if topic in INDEXED_TOPICS else [None]
    for turbine in turbines:
        key = KEYS.topic_key(topic, turbine)
        assert key.startswith("wfdmpc/farm-A_1/")
        zenoh.KeyExpr(key)  # a valid canonical key expression (raises otherwise)
        info = KEYS.parse(key)
        assert (info.topic, info.turbine) == (topic, turbine)
        assert _matches(KEYS.topic_all(topic), key)
        assert _matches(KEYS.everything(), key)
        if turbine is not None:
            if topic in PER_HOST_TOPICS:  # the index is a host's id, not a turbine
                with pytest.raises(ValueError, match="not a per-turbine key"):
                    KEYS.turbine_of(key)
            else:
                assert KEYS.turbine_of(key) == turbine
            assert not _matches(KEYS.topic_key(topic, turbine + 1), key)


def test_named_helpers_agree_with_the_topic_table() -> None:
    assert KEYS.measurement(3) == "wfdmpc/farm-A_1/plant/meas/3"
    assert KEYS.setpoint(3) == "wfdmpc/farm-A_1/plant/setpoint/3"
    assert KEYS.step_data(3) == KEYS.topic_key("step_data", 3)
    assert KEYS.admm_iterate(3) == KEYS.topic_key("admm_iterate", 3)
    assert KEYS.reference() == "wfdmpc/farm-A_1/reference"
    assert KEYS.admm_broadcast() == "wfdmpc/farm-A_1/admm/broadcast"
    assert KEYS.verification() == "wfdmpc/farm-A_1/verify"
    assert KEYS.control() == "wfdmpc/farm-A_1/control"
    assert KEYS.measurements() == "wfdmpc/farm-A_1/plant/meas/*"
    for sel, key in [(KEYS.setpoints(), KEYS.setpoint(5)),
                     (KEYS.step_data_all(), KEYS.step_data(5)),
                     (KEYS.admm_iterates(), KEYS.admm_iterate(5))]:
        assert _matches(sel, key)
    # selectors of different topics never overlap
    assert not _matches(KEYS.measurements(), KEYS.setpoint(5))
    assert not _matches(KEYS.admm_iterates(), KEYS.admm_broadcast())


def test_alive_log_result_keys() -> None:
    for role in ROLES:
        key = KEYS.alive(role, 12)
        info = KEYS.parse(key)
        assert (info.topic, info.role, info.ident) == ("alive", role, "12")
        assert _matches(KEYS.alive_all(), key) and _matches(KEYS.alive_all(role), key)
    assert not _matches(KEYS.alive_all("agent"), KEYS.alive("plant", 0))
    log = KEYS.log("agent", 4)
    assert KEYS.parse(log).topic == "log" and _matches(KEYS.logs(), log)
    res = KEYS.result("aggregator", "main")
    assert KEYS.parse(res).topic == "result" and _matches(KEYS.results(), res)
    # two farms never see each other
    other = FarmKeys("farmB")
    assert not _matches(other.everything(), KEYS.measurement(0))
    assert not _matches(other.alive_all(), KEYS.alive("agent", 0))


@pytest.mark.parametrize("bad", ["", "a/b", "a*", "x$y", "sp ace", "q?", "h#"])
def test_bad_chunks_are_refused(bad: str) -> None:
    with pytest.raises(ValueError, match="key chunk"):
        FarmKeys(bad)
    with pytest.raises(ValueError, match="key chunk"):
        KEYS.alive("agent", bad)


def test_bad_arguments_are_refused_with_clear_errors() -> None:
    with pytest.raises(ValueError, match="role"):
        KEYS.alive("wizard", 0)
    with pytest.raises(ValueError, match="turbine"):
        KEYS.measurement(-1)
    with pytest.raises(ValueError, match="turbine"):
        KEYS.measurement(True)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="per turbine"):
        KEYS.topic_key("measurement")
    with pytest.raises(ValueError, match="farm-wide"):
        KEYS.topic_key("reference", 2)
    with pytest.raises(ValueError, match="unknown"):
        KEYS.topic_key("nonsense")


@pytest.mark.parametrize("key", [
    "wfdmpc/other/plant/meas/1", "wfdmpc/farm-A_1/plant/meas/-1", "wfdmpc/farm-A_1/plant/meas/01",
    "wfdmpc/farm-A_1/plant/meas/x", "wfdmpc/farm-A_1/plant/meas/1/2", "wfdmpc/farm-A_1/plant",
    "wfdmpc/farm-A_1/alive/wizard/1", "wfdmpc/farm-A_1/alive/agent", "wfdmpc/farm-A_1/plant/meas/٣",
])
def test_foreign_or_malformed_keys_do_not_parse(key: str) -> None:
    with pytest.raises(ValueError):
        KEYS.parse(key)


def test_turbine_of_refuses_farm_wide_keys() -> None:
    with pytest.raises(ValueError, match="not a per-turbine key"):
        KEYS.turbine_of(KEYS.reference())


def test_probe_keys_for_diagnostics() -> None:
    key = KEYS.probe("ping")
    assert key == "wfdmpc/farm-A_1/probe/ping"
    info = KEYS.parse(key)
    assert (info.topic, info.ident) == ("probe", "ping")
    assert _matches(KEYS.everything(), key)
    with pytest.raises(ValueError, match="probe name"):
        KEYS.probe("a/b")

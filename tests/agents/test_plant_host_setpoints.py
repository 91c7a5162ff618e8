"""A host's block is taken only for the turbines of that host (the plant's setpoints, the
aggregator's step data): the router's ACL guards the key, not the rows one message holds."""

from __future__ import annotations

import pytest

from wfdmpc.bus.keys import FarmKeys
from wfdmpc.config import load_scenario, with_overrides
from wfdmpc.launch.plan import host_key_turbines, speaks_for


@pytest.mark.parametrize("topic", ["host_setpoints", "host_step_data"])
def test_a_host_block_speaks_only_for_its_own_turbines(topic: str) -> None:
    sc = with_overrides(load_scenario("paper-9ms"), ["distributed.agents_per_process=32"])
    keys = FarmKeys("t")
    key_of = getattr(keys, topic)
    host_keys = host_key_turbines(sc, key_of)
    assert sorted(host_keys) == [key_of(0), key_of(1)]
    assert speaks_for(host_keys, key_of(0), 31)
    assert not speaks_for(host_keys, key_of(0), 32)  # host 1's turbine
    assert speaks_for(host_keys, key_of(1), 32)
    own_key = keys.setpoint(40) if topic == "host_setpoints" else keys.step_data(40)
    assert speaks_for(host_keys, own_key, 40)  # a lone agent's own key

"""The plant applies a host's setpoints only for the turbines of that host."""

from __future__ import annotations

from agents.plant_process import speaks_for
from wfdmpc.bus.keys import FarmKeys
from wfdmpc.config import load_scenario, with_overrides
from wfdmpc.launch.plan import host_turbines


def test_a_host_block_speaks_only_for_its_own_turbines() -> None:
    sc = with_overrides(load_scenario("paper-9ms"), ["distributed.agents_per_process=32"])
    keys = FarmKeys("t")
    host_keys = {keys.host_setpoints(h): t for h, t in host_turbines(sc).items()}
    assert speaks_for(host_keys, keys.host_setpoints(0), 31)
    assert not speaks_for(host_keys, keys.host_setpoints(0), 32)  # host 1's turbine
    assert speaks_for(host_keys, keys.host_setpoints(1), 32)
    assert speaks_for(host_keys, keys.setpoint(40), 40)  # a lone agent's own key

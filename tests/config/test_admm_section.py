"""[distributed.admm] is the one source of the ADMM settings; the old [distributed] keys work."""

from __future__ import annotations

import re

import pytest

from wfdmpc.admm.settings import AdmmSettings
from wfdmpc.config import ScenarioError, load_scenario, scenario_from_dict, with_overrides
from wfdmpc.config.builtin import builtin_scenario_dict


def test_every_admm_setting_comes_from_the_scenario() -> None:
    sc = with_overrides(load_scenario("wfsim-9turb"), [
        "distributed.admm.admm_rho0=2.5", "distributed.admm.over_relaxation=1.6",
        "distributed.admm.anderson_memory=4", "distributed.admm.acceleration=none"])
    s = AdmmSettings.of(sc.distributed.admm)
    assert (s.admm_rho0, s.over_relaxation, s.anderson_memory, s.acceleration) == (
        2.5, 1.6, 4, "none")
    assert AdmmSettings.of(load_scenario("wfsim-9turb").distributed.admm) == AdmmSettings()


def test_old_distributed_keys_move_into_the_admm_section() -> None:
    data = builtin_scenario_dict("wfsim-9turb")
    data.setdefault("distributed", {}).update({"eps_rel": 1e-6, "max_wall_s": 0.5})
    sc = scenario_from_dict(data)
    assert (sc.distributed.admm.eps_rel, sc.distributed.admm.max_wall_s) == (1e-6, 0.5)
    assert with_overrides(sc, ["distributed.max_iterations=40"]).distributed.admm \
        .max_iterations == 40
    data["distributed"]["admm"] = {"eps_rel": 1e-4}
    both = re.escape("'distributed.eps_rel' and 'distributed.admm.eps_rel'")
    with pytest.raises(ScenarioError, match=both):
        scenario_from_dict(data)


@pytest.mark.parametrize(("key", "value", "allowed"), [
    ("over_relaxation", "2.0", "< 2"), ("anderson_memory", "0", "≥ 1"),
    ("safeguard", "1.0", "> 1"), ("admm_rho0", "-1.0", "≥ 0")])
def test_out_of_range_is_refused_naming_the_key_and_range(key: str, value: str,
                                                          allowed: str) -> None:
    with pytest.raises(ScenarioError, match=f"distributed.admm.{key}: .*{allowed}"):
        with_overrides(load_scenario("wfsim-9turb"), [f"distributed.admm.{key}={value}"])


def test_both_tolerances_zero_is_refused() -> None:
    with pytest.raises(ScenarioError, match="eps_abs and eps_rel are both 0"):
        with_overrides(load_scenario("wfsim-9turb"),
                       ["distributed.admm.eps_abs=0.0", "distributed.admm.eps_rel=0.0"])

"""The built-in paper scenarios follow the paper's protocol; a real-time deployment refuses the
oracle reference; the rotor turbine's C'_T range reaches the controller."""

from __future__ import annotations

import pytest

from plant.rotor import greedy_ct_prime
from wfdmpc.config import ScenarioError, load_scenario, with_overrides
from wfdmpc.control.params import qp_parameters


@pytest.mark.parametrize("name", ["paper-9ms", "paper-12ms"])
def test_paper_scenarios_follow_the_protocol(name: str) -> None:
    sc = load_scenario(name)
    assert sc.run.warmup_s == 300.0
    assert sc.reference.horizon_preview == "oracle"
    assert sc.plant.site.turbulence_model == "ambient"
    assert sc.plant.site.turbulence_intensity == 0.1
    assert sc.plant.turbines.model == "lag"
    causal = with_overrides(sc, ["reference.horizon_preview=hold"])
    assert causal.reference.horizon_preview == "hold"


def test_real_time_deployment_refuses_the_oracle() -> None:
    sc = load_scenario("paper-9ms")
    with pytest.raises(ScenarioError, match="horizon_preview"):
        with_overrides(sc, ["mode=distributed", "distributed.min_step_wall_s=1.0"])
    ok = with_overrides(sc, ["mode=distributed", "distributed.min_step_wall_s=1.0",
                             "reference.horizon_preview=hold"])
    assert ok.distributed.min_step_wall_s == 1.0
    assert with_overrides(sc, ["mode=distributed"]).reference.horizon_preview == "oracle"


def test_warmup_must_be_whole_steps() -> None:
    with pytest.raises(ScenarioError, match="warmup_s"):
        with_overrides(load_scenario("paper-9ms"), ["run.warmup_s=10.5"])


def test_rotor_plant_limits_the_qp_to_its_greedy_ct() -> None:
    sc = with_overrides(load_scenario("paper-9ms"), ["plant.turbines.model=rotor"])
    assert qp_parameters(sc).ct_max == pytest.approx(greedy_ct_prime())
    assert qp_parameters(load_scenario("paper-9ms")).ct_max == 2.0

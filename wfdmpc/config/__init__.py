"""Scenario configuration: strict, typed, frozen sections loaded from TOML or built-ins."""

from wfdmpc.config.base import ScenarioError
from wfdmpc.config.builtin import BUILTIN_SCENARIOS, DEFAULT_SCENARIO
from wfdmpc.config.control import ControlConfig
from wfdmpc.config.distributed import DistributedConfig
from wfdmpc.config.plant import MeshConfig, PlantConfig, SiteConfig, TimeConfig, TurbinesConfig
from wfdmpc.config.reference import FrequencyConfig, PowerCommandConfig, ReferenceConfig
from wfdmpc.config.run import RunConfig
from wfdmpc.config.scenario import (
    Scenario,
    load_scenario,
    scenario_from_dict,
    scenario_to_toml,
    with_overrides,
)
from wfdmpc.config.sensors import SensorsConfig

__all__ = [
    "BUILTIN_SCENARIOS", "DEFAULT_SCENARIO", "ControlConfig", "DistributedConfig",
    "FrequencyConfig", "MeshConfig", "PlantConfig", "PowerCommandConfig", "ReferenceConfig",
    "RunConfig", "Scenario", "ScenarioError", "SensorsConfig", "SiteConfig", "TimeConfig",
    "TurbinesConfig", "load_scenario", "scenario_from_dict", "scenario_to_toml", "with_overrides",
]

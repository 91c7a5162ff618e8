"""Launch configs: one TOML file describing a local deployment (``wfdmpc launch FILE``)."""

from __future__ import annotations

import tomllib
from pathlib import Path

from wfdmpc.config import Scenario, ScenarioError, load_scenario, with_overrides
from wfdmpc.config.base import Section, UsageError, build, field
from wfdmpc.config.files import read_user_text


class FaultPlan(Section):
    kill: list[str] = field(default_factory=list, doc="agents to SIGKILL, TURBINE@TIME")
    freeze: list[str] = field(default_factory=list,
                              doc="agents to SIGSTOP for a while, TURBINE@TIME:DURATION")
    restart: list[str] = field(default_factory=list, doc="agents to start again, TURBINE@TIME")
    kill_host: list[str] = field(default_factory=list,
                                 doc="agent hosts to SIGKILL (all their agents), HOST@TIME")
    freeze_host: list[str] = field(default_factory=list,
                                   doc="agent hosts to SIGSTOP for a while, HOST@TIME:DURATION")


class LaunchConfig(Section):
    scenario: str = field("paper-9ms", doc="built-in scenario name or TOML path (relative to "
                          "this file)")
    out: str | None = field(None, doc="run directory (relative to the working directory); "
                            "refused if it holds results unless --force (default: a new "
                            "runs/SCENARIO-launch-<UTC time>)")
    farm: str = field("farm", doc="key prefix of the farm on the bus")
    duration_s: float | None = field(None, doc="controlled window (default: the scenario's)",
                                     unit="s", gt=0.0, le=1e6)
    set: list[str] = field(default_factory=list, doc="scenario overrides KEY=VALUE")
    agents_per_process: int | None = field(
        None, doc="turbine agents per OS process (default: the scenario's; 1 = one process "
        "per turbine, 0 = one host per CPU core)", ge=0, le=100000)
    faults: FaultPlan = field(default_factory=FaultPlan, doc="fault injection plan")


def load_launch_config(path: Path) -> tuple[LaunchConfig, Scenario]:
    """Read and validate a launch file and the scenario it names, before anything starts."""
    path = Path(path)
    try:
        data = tomllib.loads(read_user_text(path, "launch config (TOML)"))
    except UsageError as err:
        raise ScenarioError(str(err)) from None
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{path}: launch config is not valid TOML: {err}") from None
    cfg: LaunchConfig = build(LaunchConfig, data, prefix="")
    name = cfg.scenario
    candidate = path.parent / name
    scenario = load_scenario(candidate if candidate.suffix == ".toml" else name)
    sets = [*cfg.set, 'control.mode="distributed"']
    if cfg.duration_s is not None:
        sets.append(f"run.duration_s={cfg.duration_s!r}")
    if cfg.agents_per_process is not None:
        sets.append(f"distributed.agents_per_process={cfg.agents_per_process}")
    return cfg, with_overrides(scenario, sets)

"""The scenario: one validated, frozen object describing a whole run.

A scenario comes from a TOML file or a built-in name (:mod:`wfdmpc.config.builtin`). It is refused
as a whole, before anything starts, if any key is unknown, mistyped or out of range.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

from pydantic import model_validator

from wfdmpc.config.base import ScenarioError, Section, allowed_range, build, field
from wfdmpc.config.builtin import BUILTIN_SCENARIOS, builtin_scenario_dict
from wfdmpc.config.control import ControlConfig
from wfdmpc.config.distributed import DistributedConfig
from wfdmpc.config.migrate import migrate_keys, new_key
from wfdmpc.config.plant import PlantConfig
from wfdmpc.config.reference import ReferenceConfig
from wfdmpc.config.run import RunConfig
from wfdmpc.config.sensors import SensorsConfig

SCHEMA_VERSION = 1


class Scenario(Section):
    schema_version: int = field(SCHEMA_VERSION, doc="version of this scenario format",
                                ge=1, le=SCHEMA_VERSION)
    name: str = field("custom", doc="scenario name, shown in results")
    description: str = field("", doc="free text")
    plant: PlantConfig
    control: ControlConfig = field(default_factory=ControlConfig, doc="farm controller")
    distributed: DistributedConfig = field(default_factory=DistributedConfig,
                                           doc="ADMM among turbine agents over the bus")
    reference: ReferenceConfig = field(default_factory=ReferenceConfig, doc="grid signals")
    sensors: SensorsConfig = field(default_factory=SensorsConfig, doc="measurement noise")
    run: RunConfig = field(default_factory=RunConfig, doc="controlled window")

    @model_validator(mode="after")
    def _cross_checks(self) -> Scenario:
        h = self.plant.time.h
        for name, value in (("run.duration_s", self.run.duration_s),
                            ("plant.time.spinup_s", self.plant.time.spinup_s)):
            steps = value / h
            if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
                raise ValueError(f"{name} = {value} s is not a whole number of steps h = {h} s")
        return self

    @property
    def controlled_steps(self) -> int:
        return round(self.run.duration_s / self.plant.time.h)

    @property
    def spinup_steps(self) -> int:
        return round(self.plant.time.spinup_s / self.plant.time.h)


def scenario_from_dict(data: dict[str, Any], source: str = "scenario") -> Scenario:
    """Validate a plain dict (as read from TOML) into a :class:`Scenario` (old key names are
    accepted: :mod:`wfdmpc.config.migrate`)."""
    try:
        return build(Scenario, migrate_keys(data, source))
    except ScenarioError as err:
        raise ScenarioError(f"{source} refused:\n{err}") from None


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A built-in scenario by name, or a TOML file by path."""
    text = str(name_or_path)
    if text in BUILTIN_SCENARIOS:
        return scenario_from_dict(builtin_scenario_dict(text), f"built-in scenario '{text}'")
    path = Path(text)
    if not path.exists():
        import difflib

        close = difflib.get_close_matches(text, list(BUILTIN_SCENARIOS), n=1)
        hint = f" Did you mean '{close[0]}'?" if close else ""
        raise ScenarioError(
            f"'{text}' is neither a scenario file nor a built-in scenario "
            f"({', '.join(BUILTIN_SCENARIOS)}).{hint}")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{path}: not valid TOML: {err}") from None
    return scenario_from_dict(data, str(path))


# Short names accepted by ``--set`` for the keys users sweep most.
OVERRIDE_ALIASES = {
    "w": "control.w", "s": "control.s", "q": "control.q", "r": "control.r",
    "M": "control.horizon", "horizon": "control.horizon", "mode": "control.mode",
    "duration": "run.duration_s", "seed": "run.seed", "u_inf": "plant.site.u_inf",
    "ti": "plant.site.turbulence_intensity",
}


def _parse_value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # a bare string, e.g. mode=distributed


def with_overrides(scenario: Scenario, assignments: list[str]) -> Scenario:
    """Apply ``key=value`` assignments (dotted keys or :data:`OVERRIDE_ALIASES`), re-validated."""
    data = scenario.model_dump()
    for item in assignments:
        if "=" not in item:
            raise ScenarioError(f"--set {item!r}: expected KEY=VALUE, e.g. --set w=1e3")
        key, _, raw = item.partition("=")
        key = new_key(OVERRIDE_ALIASES.get(key.strip(), key.strip()))
        value = _parse_value(raw.strip())
        node = data
        parts = key.split(".")
        for part in parts[:-1]:
            if not isinstance(node.get(part), dict):
                raise ScenarioError(f"--set {item!r}: '{part}' is not a section of the scenario")
            node = node[part]
        if parts[-1] not in node:
            raise ScenarioError(f"--set {item!r}: unknown key '{key}'")
        if isinstance(node[parts[-1]], float) and isinstance(value, int):
            value = float(value)
        node[parts[-1]] = value
    return scenario_from_dict(data, "scenario with --set overrides")


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isinf(value) or math.isnan(value):
            raise ScenarioError(f"cannot write non-finite value {value}")
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise ScenarioError(f"cannot write {type(value).__name__} to TOML")


def scenario_to_toml(scenario: Scenario) -> str:
    """The full scenario as TOML, every key with its description, unit and range as a comment."""
    lines: list[str] = []

    def emit(model: Section, path: str) -> None:
        scalars, sections = [], []
        for name, info in type(model).model_fields.items():
            value = getattr(model, name)
            (sections if isinstance(value, Section) else scalars).append((name, info, value))
        if scalars:
            if path:
                lines.append(f"\n[{path}]")
            for name, info, value in scalars:
                rng = allowed_range(type(model), name)
                comment = info.description or ""
                if rng:
                    comment += f" [{rng}]"
                lines.append(f"{name} = {_toml_value(value)}  # {comment}")
        for name, _info, value in sections:
            emit(value, f"{path}.{name}" if path else name)

    emit(scenario, "")
    return "\n".join(lines).lstrip("\n") + "\n"

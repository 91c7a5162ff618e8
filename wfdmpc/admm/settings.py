"""The ADMM solver's settings: the scenario's ``[distributed.admm]`` section (DESIGN §5).

:class:`AdmmSettings` is :class:`wfdmpc.config.admm.AdmmConfig` (one definition, one validator)
with errors that name ``AdmmSettings.<field>`` when it is built in code rather than read from a
scenario; see that class for the fields, their units and ranges.
"""

from __future__ import annotations

from typing import Any

from pydantic import ValidationError

from wfdmpc.config.admm import AdmmConfig
from wfdmpc.config.base import format_validation_error


class AdmmSettings(AdmmConfig):
    """How ADMM iterates and when it stops (fields: :class:`wfdmpc.config.admm.AdmmConfig`)."""

    def __init__(self, **data: Any) -> None:
        try:
            super().__init__(**data)
        except ValidationError as err:
            raise ValueError(format_validation_error(err, AdmmConfig, "AdmmSettings")) from None

    @classmethod
    def of(cls, config: AdmmConfig) -> AdmmSettings:
        """The settings of a scenario's ``distributed.admm`` section."""
        return config if isinstance(config, cls) else cls(**config.model_dump())

"""Checks of a scenario's grid signals before anything starts (no spin-up, no processes).

A malformed or too-short signal CSV used to surface only after the spin-up, leaving a run
directory with nothing but ``scenario.toml``. Building the run's :class:`GridReference` reads and
validates every signal file exactly as the run will, and costs milliseconds; the available power
only scales the built-in command, so any value builds the same files' checks.
"""

from __future__ import annotations

from wfdmpc.config import Scenario
from wfdmpc.signals.reference import GridReference


def check_before_start(scenario: Scenario) -> None:
    """Raise :class:`~wfdmpc.signals.SignalFileError` (a UsageError) naming the file and line of
    the first problem in the scenario's signal files; return quietly otherwise."""
    GridReference.for_scenario(scenario, available_power_W=0.0)

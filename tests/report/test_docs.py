"""The hand-written docs quote the code's key space and message schemas verbatim: keep them so."""

from __future__ import annotations

from pathlib import Path

from wfdmpc.bus.schema import schema_table
from wfdmpc.bus.topics import key_table

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_architecture_quotes_the_key_table_and_the_schemas() -> None:
    text = (DOCS / "architecture.md").read_text()
    assert key_table() in text, (
        "docs/architecture.md: key table differs from wfdmpc.bus.topics.key_table()")
    assert schema_table().rstrip() in text, (
        "docs/architecture.md: message schemas differ from 'python -m wfdmpc.bus.schema'")


def test_tutorial_commands_name_existing_subcommands() -> None:
    from wfdmpc.cli import COMMANDS

    text = (DOCS / "tutorial.md").read_text()
    used = {line.split()[1] for line in text.splitlines()
            if line.startswith("wfdmpc ") and not line.startswith("wfdmpc --")}
    assert used <= set(COMMANDS), used - set(COMMANDS)
    assert {"run", "report", "sweep", "compare", "scenarios"} <= used

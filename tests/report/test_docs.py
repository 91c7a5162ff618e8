"""The hand-written docs quote the code's key space and message schemas verbatim: keep them so."""

from __future__ import annotations

from pathlib import Path

import wfdmpc.bus.keys as keys
from wfdmpc.bus.schema import schema_table

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_architecture_quotes_the_key_table_and_the_schemas() -> None:
    text = (DOCS / "architecture.md").read_text()
    lines = keys.__doc__.strip("\n").split("\n")
    rules = [i for i, line in enumerate(lines) if line.startswith("====")]
    table = "\n".join(lines[rules[0]:rules[-1] + 1])
    assert table in text, "docs/architecture.md: key table differs from wfdmpc/bus/keys.py"
    assert schema_table().rstrip() in text, (
        "docs/architecture.md: message schemas differ from 'python -m wfdmpc.bus.schema'")


def test_tutorial_commands_name_existing_subcommands() -> None:
    from wfdmpc.cli import COMMANDS

    text = (DOCS / "tutorial.md").read_text()
    used = {line.split()[1] for line in text.splitlines()
            if line.startswith("wfdmpc ") and not line.startswith("wfdmpc --")}
    assert used <= set(COMMANDS), used - set(COMMANDS)
    assert {"run", "report", "sweep", "compare", "scenarios"} <= used

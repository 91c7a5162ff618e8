"""The hand-written docs quote the code's key space and message schemas verbatim: keep them so."""

from __future__ import annotations

import re
from pathlib import Path

from wfdmpc.bus.schema import schema_table
from wfdmpc.bus.topics import key_table

DOCS = Path(__file__).resolve().parents[2] / "docs"
ROOT = DOCS.parent
SOURCE_DIRS = ("wfdmpc", "plant", "agents", "tests", "deploy", "docs")
CITATION = re.compile(r"docs/design\.md §(\d+)")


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


def _project_texts() -> dict[Path, str]:
    files = [ROOT / "README.md"]
    for top in SOURCE_DIRS:
        files += [f for f in (ROOT / top).rglob("*") if f.suffix in (".py", ".md", ".toml")]
    return {f: f.read_text(errors="replace") for f in files}


def test_design_citations_point_to_sections_of_docs_design() -> None:
    """Code cites the design as 'docs/design.md §N'; N exists there, and nothing cites a design
    file that a clean clone does not have."""
    design = (DOCS / "design.md").read_text()
    sections = {int(n) for n in re.findall(r"^## (\d+)\. ", design, flags=re.MULTILINE)}
    assert sections == set(range(1, 8))
    cited: set[int] = set()
    for path, text in _project_texts().items():
        for old in ("DESIGN" + " §", "DESIGN" + ".md"):  # split: this file must pass too
            assert old not in text, f"{path}: cites {old}, use docs/design.md §N"
        numbers = {int(n) for n in CITATION.findall(text)}
        assert numbers <= sections, f"{path}: cites missing sections {numbers - sections}"
        cited |= numbers
    assert cited >= sections - {1}  # every section but the overview is the design of some code


def test_design_names_files_that_exist() -> None:
    design = (DOCS / "design.md").read_text()
    named = set(re.findall(r"`((?:wfdmpc|plant|agents|tests|deploy|results|docs)/[^`\s:<]*"
                           r"(?:\.py|\.md|\.json|/))[`:\s]", design))
    assert len(named) > 40
    missing = sorted(n for n in named if not (ROOT / n).exists())
    assert not missing, f"docs/design.md names files that do not exist: {missing}"


def test_no_merge_conflict_remnants() -> None:
    """A merge once left ``=======`` lines in docs/architecture.md: no text file of the
    repository may carry conflict markers (a heading's ``=======`` underline is fine)."""
    marker = re.compile(r"^(<{7}|>{7})( |$)")
    bad = []
    for folder in (*SOURCE_DIRS, ".ci"):
        for path in (ROOT / folder).rglob("*"):
            if path.suffix not in (".py", ".md", ".toml", ".json5", ".txt", "") or \
                    not path.is_file():
                continue
            try:
                lines = path.read_text().splitlines()
            except UnicodeDecodeError:
                continue
            for n, line in enumerate(lines):
                lone = line == "=======" and (n == 0 or lines[n - 1].strip() in ("", "======="))
                if marker.match(line) or lone:
                    bad.append(f"{path.relative_to(ROOT)}:{n + 1}")
    for name in ("README.md", "pyproject.toml"):
        lines = (ROOT / name).read_text().splitlines()
        bad += [f"{name}:{n + 1}" for n, line in enumerate(lines)
                if re.match(r"^(<{7}|>{7}) ", line)]
    assert not bad, f"conflict markers at {bad}"

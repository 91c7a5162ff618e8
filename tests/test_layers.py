"""Every import of every module (top level and inside functions) runs down the layer table."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from wfdmpc.layers import LAYERS, SHARED, layer_of, layer_table, package_of

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ("wfdmpc", "plant", "agents", "deploy")
PROJECT = set(SOURCES)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, imported module) of every project import in ``path``, relative ones resolved."""
    module = _module_name(path)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            # "from pkg import mod" imports pkg.mod when that is a module
            found += [(node.lineno, f"{target}.{a.name}" if _is_module(f"{target}.{a.name}")
                       else target) for a in node.names]
    return [(line, m) for line, m in found if m.split(".")[0] in PROJECT]


def _is_module(name: str) -> bool:
    path = ROOT.joinpath(*name.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def _all_modules() -> list[Path]:
    return sorted(p for s in SOURCES for p in (ROOT / s).rglob("*.py"))


def test_every_module_has_a_layer() -> None:
    unlayered = [_module_name(p) for p in _all_modules()
                 if _module_name(p) not in SHARED and layer_of(_module_name(p)) is None]
    assert not unlayered, f"add these to wfdmpc/layers.py LAYERS: {unlayered}"


def test_no_import_runs_up_a_layer() -> None:
    upward = []
    for path in _all_modules():
        source = _module_name(path)
        here = layer_of(source)
        for line, target in _imports(path):
            there = layer_of(target)
            if target in SHARED or there is None or here is None:
                continue
            if there > here:
                upward.append(f"{path.relative_to(ROOT)}:{line} imports {target} "
                              f"({LAYERS[here][0]} → {LAYERS[there][0]})")
    assert not upward, "upward imports:\n" + "\n".join(upward)


def test_no_cycle_between_packages() -> None:
    graph: dict[str, set[str]] = {}
    for path in _all_modules():
        src = package_of(_module_name(path))
        for _, target in _imports(path):
            dst = package_of(target)
            if src and dst and dst != src:
                graph.setdefault(src, set()).add(dst)

    def reaches(a: str, b: str, seen: set[str]) -> bool:
        return any(n == b or (n not in seen and reaches(n, b, seen | {n}))
                   for n in graph.get(a, ()))

    cycles = sorted(f"{a} ↔ {b}" for a in graph for b in graph[a] if reaches(b, a, {b}))
    assert not cycles, f"package import cycles: {cycles}"


def test_only_the_entry_point_imports_the_cli() -> None:
    offenders = [f"{p.relative_to(ROOT)}:{line}" for p in _all_modules()
                 if not _module_name(p).startswith(("wfdmpc.cli", "wfdmpc.__main__"))
                 for line, target in _imports(p) if target.startswith("wfdmpc.cli")]
    assert not offenders, offenders


def test_the_checker_sees_an_upward_import(tmp_path: Path) -> None:
    """The parser finds function-level and relative imports (so the checks above can fail)."""
    fake = ROOT / "plant" / "_layer_probe.py"
    fake.write_text("def f():\n    from wfdmpc.closedloop import loop\n    from . import farm\n")
    try:
        found = _imports(fake)
    finally:
        fake.unlink()
    assert (2, "wfdmpc.closedloop.loop") in found and (3, "plant.farm") in found
    upper, lower = layer_of("wfdmpc.closedloop.loop"), layer_of("plant._layer_probe")
    assert upper is not None and lower is not None and upper > lower


def test_architecture_doc_quotes_the_layer_table() -> None:
    text = (ROOT / "docs" / "architecture.md").read_text()
    assert layer_table() in text, "docs/architecture.md: layer table differs from wfdmpc/layers.py"


@pytest.mark.parametrize("module", ["plant.farm", "plant.spinup"])
def test_plant_is_physics_only(module: str) -> None:
    path = ROOT.joinpath(*module.split(".")).with_suffix(".py")
    allowed = ("plant", "wfdmpc.config")
    assert all(t.startswith(allowed) for _, t in _imports(path)), _imports(path)

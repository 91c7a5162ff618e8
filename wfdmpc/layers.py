"""The package layers of wfdmpc, bottom to top: a module imports only from its own layer or below.

``tests/test_layers.py`` parses every module's imports (top level and inside functions) against
this table, and ``docs/architecture.md`` quotes :func:`layer_table`. Packages of one layer do not
import each other in a cycle (the test checks that too). ``deploy`` (the network-namespace
tooling) is a package run with ``python -m deploy.netns`` from the repository root.
"""

from __future__ import annotations

# (layer name, packages) from the bottom up; a package is a dotted module prefix.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("foundations", ("wfdmpc.config", "wfdmpc.qp", "wfdmpc.metrics", "wfdmpc.io", "wfdmpc.bus")),
    ("numerics", ("wfdmpc.admm", "wfdmpc.estimator", "wfdmpc.signals", "wfdmpc.layout", "plant")),
    ("control", ("wfdmpc.control",)),
    ("loops and launch", ("wfdmpc.closedloop", "wfdmpc.launch")),
    ("bus processes", ("agents", "wfdmpc.monitor")),
    ("tools", ("wfdmpc.bench", "wfdmpc.sweep", "wfdmpc.report")),
    ("command line", ("wfdmpc.cli", "wfdmpc.api", "wfdmpc.__main__")),
    ("deployment tooling", ("deploy",)),
)

# modules every layer may import: the package root holds only the version string and the lazy
# (PEP 562, by name) attributes of the Python API, this table holds only data, wfdmpc.lazy only
# the helper that makes a package's attributes lazy (plant, closedloop and launch use it)
SHARED: tuple[str, ...] = ("wfdmpc", "wfdmpc.layers", "wfdmpc.lazy")


def package_of(module: str) -> str | None:
    """The longest package of :data:`LAYERS` that ``module`` lies in (None: not layered)."""
    best: str | None = None
    for _, packages in LAYERS:
        for p in packages:
            if (module == p or module.startswith(p + ".")) and (best is None or len(p) > len(best)):
                best = p
    return best


def layer_of(module: str) -> int | None:
    """Index in :data:`LAYERS` (0 = bottom) of ``module``'s package; None for shared/unknown."""
    package = package_of(module)
    for index, (_, packages) in enumerate(LAYERS):
        if package in packages:
            return index
    return None


def layer_table() -> str:
    """The layers as a Markdown table, top first (quoted by docs/architecture.md)."""
    rows = ["| layer | packages |", "|---|---|"]
    for index, (name, packages) in reversed(list(enumerate(LAYERS))):
        rows.append(f"| {index} {name} | {', '.join(f'`{p}`' for p in packages)} |")
    return "\n".join(rows) + "\n"


if __name__ == "__main__":
    print(layer_table(), end="")

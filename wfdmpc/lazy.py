"""Package attributes that load their module on first use (PEP 562), for light package imports.

A role process imports a few modules of a package; a package ``__init__`` that re-exports its
heavy modules would make every such import pay for all of them (the plant's solver, the closed
loop, the launcher: about 1 s per process on the 2-core machine). Used as::

    __getattr__, __dir__ = lazy_attributes(__name__, {"WindFarm": "plant.farm", ...})

with the same names under ``if TYPE_CHECKING:`` for the type checker.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable
from typing import Any


def lazy_attributes(package: str, table: dict[str, str]
                    ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package``: attribute ``name`` is ``table[name]``'s."""

    def __getattr__(name: str) -> Any:
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        setattr(sys.modules[package], name, value)  # later lookups skip __getattr__
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(table))

    return __getattr__, __dir__

"""wfdmpc: distributed model-predictive control of wind farms (power tracking, fatigue loads).

The Python API (docs/api.md) is reached through this package's attributes, which load on first
use (PEP 562): ``import wfdmpc`` itself costs nothing, so role processes that import a piece of
the package never pay for xarray, the solvers or the monitor.

    wfdmpc.run(...) -> RunResult       wfdmpc.load_run(dir)       wfdmpc.compare(...)
    wfdmpc.Scenario.load(name_or_path).with_overrides(...)       wfdmpc.solve_qp(instance)
"""

from __future__ import annotations

from wfdmpc.lazy import lazy_attributes

__version__ = "0.1.0"

# attribute -> module that defines it (loaded on first access)
_LAZY: dict[str, str] = {
    "run": "wfdmpc.api", "load_run": "wfdmpc.api", "compare": "wfdmpc.api",
    "solve_qp": "wfdmpc.api", "parse_faults": "wfdmpc.api", "RunResult": "wfdmpc.api",
    "CompareResult": "wfdmpc.api", "Scenario": "wfdmpc.config", "ScenarioError": "wfdmpc.config",
    "Fault": "wfdmpc.launch.faults",
}
__all__ = ["__version__", *_LAZY]

__getattr__, __dir__ = lazy_attributes(__name__, _LAZY)

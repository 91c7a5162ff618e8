"""Deployments: the launcher, the process group, the roles' shared options, fault plans.

The launcher's names load on first use (PEP 562), so a role that imports
:mod:`wfdmpc.launch.role` or the router does not pay for the deployment (the closed loop, the
plant, the estimator: about 1 s of imports per process on the 2-core machine).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from wfdmpc.lazy import lazy_attributes

if TYPE_CHECKING:
    from wfdmpc.launch.deployment import DeploymentError, MonitorPlan, run_distributed

# attribute -> module that defines it (loaded on first access)
_LAZY: dict[str, str] = {
    "DeploymentError": "wfdmpc.launch.deployment",
    "MonitorPlan": "wfdmpc.launch.deployment",
    "run_distributed": "wfdmpc.launch.deployment",
}
__all__ = ["DeploymentError", "MonitorPlan", "run_distributed"]

__getattr__, __dir__ = lazy_attributes(__name__, _LAZY)

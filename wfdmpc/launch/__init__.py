"""Deployments: the launcher, the process group, the roles' shared options, fault plans."""

from wfdmpc.launch.deployment import DeploymentError, MonitorPlan, run_distributed

__all__ = ["DeploymentError", "MonitorPlan", "run_distributed"]

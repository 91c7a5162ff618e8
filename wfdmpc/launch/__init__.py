"""Deployments: the launcher, the process group, the roles' shared options, fault plans."""

from wfdmpc.launch.deployment import DeploymentError, run_distributed

__all__ = ["DeploymentError", "run_distributed"]

"""Shared by the deployment tests: a spin-up cache per session, runs across the namespaces."""

from __future__ import annotations

from pathlib import Path

import pytest

from deploy.netns import topology
from deploy.netns.deployment import run_netns_deployment
from wfdmpc.bus.impairment import Impairment
from wfdmpc.config import Scenario, load_scenario, with_overrides


def shared_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One spin-up cache for every deployment test of a pytest session (spin-up is costly)."""
    return tmp_path_factory.getbasetemp() / "wfcache"


def scenario(steps: int) -> Scenario:
    # one process per agent (agent hosts across namespaces: test_netns_hosts.py)
    return with_overrides(load_scenario("wfsim-9turb"),
                          [f"run.duration_s={float(steps)}", "plant.time.spinup_s=150.0",
                           "distributed.agents_per_process=1"])


def run_dir_fixture(steps: int, impairment: Impairment | None):
    """A module-scoped fixture: (scenario, summary, run dir) of one run across the namespaces."""

    @pytest.fixture(scope="module")
    def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Scenario, dict, Path]:
        base = tmp_path_factory.mktemp("netns-run")
        topology.down()
        with pytest.MonkeyPatch.context() as mp:  # the roles inherit the cache; restored after
            mp.setenv("WFDMPC_CACHE", str(shared_cache(tmp_path_factory)))
            try:
                sc = scenario(steps)
                summary = run_netns_deployment(sc, base / "run", impairment=impairment)
            finally:
                topology.down()
        return sc, summary, base / "run"

    return run

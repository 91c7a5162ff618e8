"""``python -m wfdmpc.launch.netns``: the launcher's session for roles started elsewhere.

When the roles of a deployment run on other hosts (or in network namespaces, see
``deploy/netns/deployment.py``), nobody holds their processes; this small session only does
the launcher's bus part: it waits for the liveliness token of every role (plant, reference,
aggregator, agent 0..N-1), publishes ``START``, follows the plant's ``STEP`` barrier until its
``STOP`` (or until the plant's token goes), and exits. Its own token is the ``launcher`` one:
roles started with ``--follow-launcher`` leave when it goes. It prints one JSON line::

    {"status": "complete", "steps": 10, "startup_s": 8.1, "run_s": 6.3}

``status`` is ``complete`` (the plant stopped after its last step), ``interrupted`` (it stopped
early or left), ``no-start`` (a token never came) or ``timeout``. Exit code 0 only if complete.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from typing import Any

from wfdmpc.bus.codec import Limits
from wfdmpc.bus.endpoint import Endpoint
from wfdmpc.bus.keys import FarmKeys
from wfdmpc.bus.zconfig import BusSettings
from wfdmpc.config import Scenario, load_scenario
from wfdmpc.launch.driver import follow, wait_tokens
from wfdmpc.launch.role import DEFAULT_FARM, LAUNCHER_ID, bus_settings


@dataclass(frozen=True)
class DriveResult:
    """What the session saw: ``status`` (see the module doc), steps announced, durations (s)."""

    status: str
    steps: int
    startup_s: float
    run_s: float
    missing: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"status": self.status, "steps": self.steps,
                               "startup_s": self.startup_s, "run_s": self.run_s}
        if self.missing:
            out["missing_tokens"] = list(self.missing)
        return out


def drive(settings: BusSettings, scenario: Scenario, farm: str = DEFAULT_FARM,
          startup_timeout_s: float | None = None, run_timeout_s: float = 600.0) -> DriveResult:
    """Wait for the tokens, START, follow the steps until STOP; see the module doc.

    ``startup_timeout_s``: None takes the scenario's ``distributed.startup_timeout_s``;
    ``run_timeout_s`` bounds the run after START (s).
    """
    keys = FarmKeys(farm)
    n = scenario.plant.turbines.count
    wait_s = scenario.distributed.startup_timeout_s if startup_timeout_s is None \
        else startup_timeout_s
    t0 = time.monotonic()
    with Endpoint(settings, keys, "launcher", LAUNCHER_ID,
                  Limits(n, scenario.control.horizon)) as bus:
        for sel, kind in keys.subscriptions("launcher"):
            bus.subscribe(sel, kind)
        if missing := wait_tokens(bus, n, wait_s):
            return DriveResult("no-start", 0, time.monotonic() - t0, 0.0, missing)
        t_start = time.monotonic()
        status, done = follow(bus, scenario.controlled_steps, run_timeout_s,
                              h_s=scenario.plant.time.h)
        return DriveResult(status, done, t_start - t0, time.monotonic() - t_start)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m wfdmpc.launch.netns", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", required=True, help="scenario name or TOML file (the roles')")
    ap.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                    required=True, help="the router, e.g. tcp/10.77.0.1:7447")
    ap.add_argument("--bus-config", default=None, help="JSON file of BusSettings fields")
    ap.add_argument("--farm", default=DEFAULT_FARM)
    ap.add_argument("--startup-timeout", type=float, default=None, metavar="S")
    ap.add_argument("--run-timeout", type=float, default=600.0, metavar="S")
    args = ap.parse_args(argv)
    args.bus_mode, args.listen = "client", []
    try:
        result = drive(bus_settings(args), load_scenario(args.scenario), args.farm,
                       args.startup_timeout, args.run_timeout)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(json.dumps(result.to_dict()), flush=True)
    return 0 if result.status == "complete" else 1


if __name__ == "__main__":
    sys.exit(main())

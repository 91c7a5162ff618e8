"""``python -m deploy.netns {up,down,status,run,probe,deploy}`` — see :mod:`deploy.netns.topology`.

``run HOSTS.json`` builds the topology, runs the hosts file, prints the exit codes as JSON and
always tears the topology down (``--keep`` leaves it up). ``probe`` is ``run`` on the built-in
``hosts.probe.json`` and prints the pinger's round-trip report (JSON). ``deploy SCENARIO --out
DIR`` runs the real roles across the namespaces (:mod:`deploy.netns.deployment`) and prints
the run's summary numbers (JSON); ``--delay-ms/--loss/--retransmit-ms/--drop`` impair every
role's link in the transport, ``--netem`` on the hosts' links.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from deploy.netns import hosts, topology
from deploy.netns.deployment import run_netns_deployment
from wfdmpc.bus.impairment import Impairment
from wfdmpc.config import load_scenario, with_overrides

PROBE_HOSTS = Path(__file__).with_name("hosts.probe.json")
REPO_ROOT = Path(__file__).resolve().parents[2]  # so "-m deploy..." resolves in namespaces


def run(hosts_file: Path, log_dir: Path, timeout_s: float, netem: str | None,
        keep: bool = False) -> dict[str, int | None]:
    """Up (with ``netem``), run ``hosts_file`` with logs in ``log_dir``, down (unless keep)."""
    commands = hosts.load_hosts(hosts_file)
    topology.up(netem)
    try:
        return hosts.run_hosts(commands, log_dir, timeout_s, cwd=REPO_ROOT)
    finally:
        if not keep:
            topology.down()


def probe(log_dir: Path, netem: str | None, timeout_s: float = 120.0) -> dict:
    """Run the probe hosts file; the pinger's JSON report plus every exit code."""
    codes = run(PROBE_HOSTS, log_dir, timeout_s, netem)
    lines = (log_dir / "wfd-agents.ping.log").read_text().strip().splitlines()
    report = json.loads(lines[-1]) if lines and lines[-1].startswith("{") else {"ok": False}
    return {"netem": netem, "exit_codes": codes, **report}


DEPLOY_REPORT = ("status", "steps", "verified_steps", "admm_iterations_mean",
                 "admm_iterations_max", "admm_status_counts", "step_wall_s_median",
                 "step_wall_s_max", "max_ct_gap_vs_centralized", "ct_bound_violations",
                 "ct_rate_violations", "steps_missed", "rms_tracking_error_W", "wall_s", "netns")


def deploy(args: argparse.Namespace) -> dict:
    scenario = with_overrides(load_scenario(args.scenario), list(args.set))
    imp = Impairment(delay_ms=args.delay_ms, loss=args.loss, retransmit_ms=args.retransmit_ms,
                     drop=args.drop, seed=args.seed)
    return run_netns_deployment(scenario, args.out, farm=args.farm,
                                impairment=imp if imp.active else None, netem=args.netem)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m deploy.netns", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    u = sub.add_parser("up", help="create the namespaces, bridge and links")
    sub.add_parser("down", help="delete them (idempotent)")
    sub.add_parser("status", help="which namespaces exist")
    r = sub.add_parser("run", help="up, run a hosts file, collect logs, down")
    r.add_argument("hosts_file", type=Path)
    r.add_argument("--logs", type=Path, required=True)
    r.add_argument("--timeout", type=float, default=600.0, help="seconds for the whole run")
    r.add_argument("--keep", action="store_true", help="leave the topology up afterwards")
    p = sub.add_parser("probe", help="pub/sub + liveliness round trips agents → router → agg")
    p.add_argument("--logs", type=Path, default=None)
    d = sub.add_parser("deploy", help="run a scenario with the real roles across the hosts")
    d.add_argument("scenario", help="scenario name or TOML file")
    d.add_argument("--out", type=Path, required=True, help="run directory")
    d.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="scenario override (repeatable), e.g. run.duration_s=10")
    d.add_argument("--farm", default="farm")
    d.add_argument("--delay-ms", type=float, default=0.0, help="transport impairment: delay")
    d.add_argument("--loss", type=float, default=0.0, help="… loss probability (resent)")
    d.add_argument("--retransmit-ms", type=float, default=200.0, help="… retransmission timeout")
    d.add_argument("--drop", type=float, default=0.0, help="… true drop probability")
    d.add_argument("--seed", type=int, default=0)
    for q in (u, r, p, d):
        q.add_argument("--netem", default=None, help="e.g. 'delay 20ms loss 5%%'")
    args = ap.parse_args(argv)
    try:
        if args.command == "up":
            topology.up(args.netem)
        elif args.command == "down":
            topology.down()
        elif args.command == "status":
            print(json.dumps(sorted(topology.existing_namespaces())))
        elif args.command == "run":
            codes = run(args.hosts_file, args.logs, args.timeout, args.netem, args.keep)
            print(json.dumps({"exit_codes": codes, "logs": str(args.logs)}))
            return 0 if all(c == 0 for c in codes.values()) else 1
        elif args.command == "deploy":
            summary = deploy(args)
            print(json.dumps({k: summary.get(k) for k in DEPLOY_REPORT}))
            return 0 if summary.get("status") == "complete" else 1
        else:
            logs = args.logs or Path(tempfile.mkdtemp(prefix="wfd-netns-"))
            report = probe(logs, args.netem)
            print(json.dumps(report))
            return 0 if report.get("ok") else 1
    except (ValueError, topology.NetnsError, RuntimeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())

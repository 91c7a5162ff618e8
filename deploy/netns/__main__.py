"""``python -m deploy.netns {up,down,status,run,probe}`` — see :mod:`deploy.netns.topology`.

``run HOSTS.json`` builds the topology, runs the hosts file, prints the exit codes as JSON and
always tears the topology down (``--keep`` leaves it up). ``probe`` is ``run`` on the built-in
``hosts.probe.json`` and prints the pinger's round-trip report (JSON).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

from deploy.netns import hosts, topology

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
    for q in (u, r, p):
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

"""``wfdmpc bench TOPIC --json``: benchmarks that print one JSON object (never timed tests)."""

from __future__ import annotations

import argparse
import importlib

# topic -> module exposing register(subparsers) for ``wfdmpc bench TOPIC``.
BENCHMARKS: dict[str, str] = {
    "plant": "wfdmpc.bench.plant",
    "mpc": "wfdmpc.bench.mpc",
    "admm": "wfdmpc.bench.admm",
    "bus": "wfdmpc.bus.bench",
}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="benchmarks printing JSON (plant, mpc, admm)")
    topics = p.add_subparsers(dest="topic", metavar="TOPIC", required=True)
    for module in BENCHMARKS.values():
        importlib.import_module(module).register(topics)

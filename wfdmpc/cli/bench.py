"""``wfdmpc bench TOPIC --json``: benchmarks that print one JSON object (never timed tests)."""

from __future__ import annotations

import argparse
from types import ModuleType

from wfdmpc.bench import admm, mpc, plant
from wfdmpc.bus import bench as bus

# topic -> module exposing register(subparsers) for ``wfdmpc bench TOPIC``.
BENCHMARKS: dict[str, ModuleType] = {"plant": plant, "mpc": mpc, "admm": admm, "bus": bus}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="benchmarks printing JSON (plant, mpc, admm)")
    topics = p.add_subparsers(dest="topic", metavar="TOPIC", required=True)
    for module in BENCHMARKS.values():
        module.register(topics)

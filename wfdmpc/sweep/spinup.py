"""``python -m wfdmpc.sweep.spinup SCENARIO.toml``: spin the scenario's plant up into the cache.

The sweep runs this once per distinct plant configuration before it fans out, so that parallel
runs of the same case load one cache file instead of each spinning the same flow up.
"""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m wfdmpc.sweep.spinup SCENARIO.toml", file=sys.stderr)
        return 2
    from plant import cache_path, spun_up_farm
    from wfdmpc.config import load_scenario

    scenario = load_scenario(args[0])
    spun_up_farm(scenario.plant)
    print(cache_path(scenario.plant))
    return 0


if __name__ == "__main__":
    sys.exit(main())

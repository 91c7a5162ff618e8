"""Regenerate the config templates in ``deploy/secure`` from :mod:`wfdmpc.bus.security`.

``python -m deploy.secure.make_templates [OUT_DIR]`` (default: this directory). The templates
are what ``gen-certs`` writes for farm ``demo`` with 3 agents and the router on 127.0.0.1,
with the certificate directory written as ``@CERTS@``; a test checks they are up to date.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from wfdmpc.bus.security import gen_certs

FARM = "demo"
N_AGENTS = 3
PLACEHOLDER = "@CERTS@"
FILES = ("router.json5", "acl.json", "plant.bus.json", "aggregator.bus.json",
         "agent-0.bus.json")


def templates() -> dict[str, str]:
    """File name → template text."""
    with tempfile.TemporaryDirectory() as tmp:
        gen_certs(tmp, FARM, N_AGENTS)
        return {name: (Path(tmp) / name).read_text().replace(tmp, PLACEHOLDER)
                for name in FILES}


def main(argv: list[str]) -> int:
    out = Path(argv[0]) if argv else Path(__file__).parent
    for name, text in templates().items():
        (out / name).write_text(text)
    print(f"wrote {', '.join(FILES)} to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""``deploy`` is tooling at the repository root, not an installed package: import it from
there (``python -m pytest`` would add the working directory, plain ``pytest`` does not)."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = str(Path(__file__).resolve().parents[2])
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

"""Regenerate the committed BEM table: ``python -m plant.bem_generate [PATH]``.

Computes :func:`plant.bem_tables.compute_tables` from the committed blade and polars and writes
``plant/data/nrel5mw/cp_ct_table.npz`` (or PATH); see :mod:`plant.bem_tables`.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from plant.bem_tables import (
    PITCH_GRID_DEG,
    TABLE_PATH,
    TABLE_VERSION,
    TSR_GRID,
    compute_tables,
    read_blade,
)


def write_tables(path: Path = TABLE_PATH) -> None:
    """Compute the tables from the committed data and write them to ``path`` (.npz)."""
    cp, ct = compute_tables(read_blade())
    np.savez_compressed(path, tsr=TSR_GRID, pitch_deg=PITCH_GRID_DEG, cp=cp, ct=ct,
                        version=np.array(TABLE_VERSION))


def main(argv: list[str]) -> None:
    out = Path(argv[0]) if argv else TABLE_PATH
    write_tables(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1:])

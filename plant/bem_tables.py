"""The NREL 5-MW rotor's C_P(λ, β) and C_T(λ, β) tables: the data files around plant.bem.

Inputs (``plant/data/nrel5mw/``, sources and licence in its README): the blade of Jonkman et al.
2009 (NREL/TP-500-38060) Table 2-1, ``blade.csv``, and the eight airfoil polars it names,
``airfoils/*.txt``. Output: ``cp_ct_table.npz``, the BEM tables
(:func:`plant.bem.rotor_coefficients`) on :data:`TSR_GRID` × :data:`PITCH_GRID_DEG`, read by the
rotor turbine (:mod:`plant.rotor`). Regenerate with (:mod:`plant.bem_generate`)::

    python -m plant.bem_generate          # rewrites plant/data/nrel5mw/cp_ct_table.npz

(about a second); ``tests/plant/test_plant_bem.py`` recomputes the table from the committed data
and checks the committed file against it, so the two cannot drift apart.
"""

from __future__ import annotations

import csv
import functools
from pathlib import Path

import numpy as np

from plant.bem import Blade, Polar, rotor_coefficients

DATA_DIR = Path(__file__).resolve().parent / "data" / "nrel5mw"
TABLE_PATH = DATA_DIR / "cp_ct_table.npz"
# NREL 5-MW rotor (Jonkman et al. 2009, Table 1-1 and §2): 3 blades, hub radius 1.5 m, rotor
# radius 63 m
BLADES = 3
HUB_RADIUS_M = 1.5
TIP_RADIUS_M = 63.0
# Table grid: λ up to 25 covers the lowest rotor speed (6.9 rpm) down to 1.8 m/s; pitch 0..40°
# is where the pitch loop works (it feathers no further for power control)
TSR_GRID = np.round(np.arange(1.0, 25.0 + 1e-9, 0.2), 6)
PITCH_GRID_DEG = np.round(np.arange(0.0, 40.0 + 1e-9, 0.5), 6)
# Bump with any change of the solver, the data or the grid; the rotor model version follows it
TABLE_VERSION = 1


def read_polar(path: Path) -> Polar:
    """An airfoil file of ``airfoils/``: '#' comment lines, then rows 'alpha_deg cl cd cm'
    (alpha in deg, increasing, −180..180)."""
    try:
        table = np.loadtxt(path, comments="#", ndmin=2)
    except ValueError as exc:
        raise ValueError(f"{path}: expected rows of 'alpha_deg cl cd cm' ({exc})") from exc
    if table.shape[1] < 3:
        raise ValueError(f"{path}: expected rows of 'alpha_deg cl cd cm', got "
                         f"{table.shape[1]} columns")
    return Polar(path.stem, table[:, 0], table[:, 1], table[:, 2])


def read_blade(data_dir: Path = DATA_DIR) -> Blade:
    """The 5-MW blade from ``blade.csv`` with the polars it names (see module doc)."""
    with (data_dir / "blade.csv").open() as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    names = sorted({r["airfoil"] for r in rows}, key=[r["airfoil"] for r in rows].index)
    polars = tuple(read_polar(data_dir / "airfoils" / f"{n}.txt") for n in names)

    def col(key: str) -> np.ndarray:
        return np.array([float(r[key]) for r in rows])

    return Blade(r_m=col("r_m"), dr_m=col("dr_m"), chord_m=col("chord_m"),
                 twist_deg=col("twist_deg"),
                 polar_index=np.array([names.index(r["airfoil"]) for r in rows]),
                 polars=polars, hub_radius_m=HUB_RADIUS_M, tip_radius_m=TIP_RADIUS_M,
                 blades=BLADES)


def compute_tables(blade: Blade) -> tuple[np.ndarray, np.ndarray]:
    """(C_P, C_T) on TSR_GRID × PITCH_GRID_DEG, shapes (len(TSR_GRID), len(PITCH_GRID_DEG))."""
    lam, beta = np.meshgrid(TSR_GRID, PITCH_GRID_DEG, indexing="ij")
    return rotor_coefficients(blade, lam, beta)


@functools.cache
def load_tables(path: Path = TABLE_PATH) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                   np.ndarray]:
    """(λ grid (L,), β grid in deg (M,), C_P (L, M), C_T (L, M)) from the committed table; a
    table of another version or grid is refused (regenerate it, see module doc)."""
    with np.load(path) as z:
        version = int(z["version"])
        tsr, pitch, cp, ct = z["tsr"], z["pitch_deg"], z["cp"], z["ct"]
    if version != TABLE_VERSION or not (np.array_equal(tsr, TSR_GRID)
                                        and np.array_equal(pitch, PITCH_GRID_DEG)):
        raise ValueError(f"{path} is table version {version} on another grid; this code "
                         f"expects version {TABLE_VERSION}: run python -m plant.bem_generate")
    return tsr, pitch, cp, ct

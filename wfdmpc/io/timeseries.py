"""Step-by-step NetCDF time series of a run, readable up to the last completed step after a kill.

The file is netCDF-3 (64-bit offset) with an unlimited ``time`` dimension, written through the
netCDF-C library: each step appends one record and ``sync()`` rewrites only the record count in
the header, so a process killed at any moment leaves a file that ``xarray.open_dataset`` reads up
to the last synced step (at worst the step being written is lost). HDF5-based netCDF-4 is avoided
on purpose: an HDF5 file whose writer is killed mid-write may not open at all.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import netCDF4
import numpy as np

# variables (and global attributes) renamed since older run directories were written: old -> new
RENAMED_VARIABLES: dict[str, str] = {"U_disk_ms": "U_disk_mps", "U_est_ms": "U_est_mps",
                                     "u_inflow_ms": "u_inflow_mps", "u_inf_ms": "u_inf_mps"}


def read_timeseries(path: Path) -> dict[str, np.ndarray]:
    """Every variable of a ``timeseries.nc`` as a numpy array, under its current name (old
    names of :data:`RENAMED_VARIABLES` are translated); the file is closed again."""
    with netCDF4.Dataset(path, "r") as ds:
        ds.set_auto_mask(False)
        return {RENAMED_VARIABLES.get(name, name): np.array(var[:], dtype=float)
                for name, var in ds.variables.items()}


@dataclass(frozen=True)
class SeriesSpec:
    """One recorded variable: per turbine (time, turbine) or farm-wide (time,)."""

    name: str
    units: str
    description: str
    per_turbine: bool = True


class TimeSeriesWriter:
    """Append one record per control step; every record is on disk when ``append`` returns."""

    def __init__(self, path: Path, specs: list[SeriesSpec], n_turbines: int,
                 attrs: Mapping[str, str | float | int] | None = None) -> None:
        self.path = Path(path)
        self._specs = {s.name: s for s in specs}
        if len(self._specs) != len(specs):
            raise ValueError("duplicate series names")
        self._ds = netCDF4.Dataset(self.path, "w", format="NETCDF3_64BIT_OFFSET")
        self._ds.createDimension("time", None)
        self._ds.createDimension("turbine", n_turbines)
        t = self._ds.createVariable("time", "f8", ("time",))
        t.units = "s"
        t.long_name = "simulated time since the start of the controlled window"
        turb = self._ds.createVariable("turbine", "i4", ("turbine",))
        turb.long_name = "turbine number (WT1 = 1)"
        turb[:] = np.arange(1, n_turbines + 1)
        for spec in specs:
            dims = ("time", "turbine") if spec.per_turbine else ("time",)
            var = self._ds.createVariable(spec.name, "f8", dims)
            var.units = spec.units
            var.long_name = spec.description
        for key, value in (attrs or {}).items():
            setattr(self._ds, key, value)
        self._ds.sync()
        self.records = 0

    def append(self, time_s: float, values: Mapping[str, np.ndarray | float]) -> None:
        """Write record ``self.records``; ``values`` must hold every declared series."""
        missing = set(self._specs) - set(values)
        if missing:
            raise KeyError(f"record misses series {sorted(missing)}")
        k = self.records
        for name, value in values.items():
            if name not in self._specs:
                raise KeyError(f"unknown series '{name}'")
            self._ds.variables[name][k] = value
        # time last: a record counts only once its time stamp is written
        self._ds.variables["time"][k] = time_s
        self._ds.sync()
        self.records += 1

    def close(self) -> None:
        if self._ds.isopen():
            self._ds.close()

    def __enter__(self) -> TimeSeriesWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

"""Result files: xarray Datasets as netCDF, written atomically."""

from __future__ import annotations

import logging
import os
import tempfile
from pathlib import Path

import xarray as xr

log = logging.getLogger(__name__)


def write_dataset(ds: xr.Dataset, path: str | Path) -> Path:
    """Write ``ds`` to ``path`` (netCDF4 via h5netcdf) atomically.

    The file is written under a temporary name in the same folder and renamed when complete,
    so a killed process never leaves a partial result under ``path``.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
    os.close(fd)
    try:
        ds.to_netcdf(tmp, engine="h5netcdf")
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    log.info("wrote %s", target)
    return target


def read_dataset(path: str | Path) -> xr.Dataset:
    """Open a result file written by :func:`write_dataset` (loaded into memory)."""
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()

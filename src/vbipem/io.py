"""Result files: xarray Datasets as netCDF, written atomically.

A result is written under a temporary name ``.<name>.<host>.<pid>.<random>.part`` in the
target's folder and renamed when complete, so a killed process never leaves a partial result
under the final name. The host and process id in the name let every later write of the same
file remove the parts of writers that no longer run (killed with SIGKILL, or the machine
stopped), while the parts of live writers, and of writers on other hosts sharing the folder,
are kept.
"""

from __future__ import annotations

import logging
import os
import re
import socket
import tempfile
from pathlib import Path

import xarray as xr

from vbipem.errors import CaseError

log = logging.getLogger(__name__)

#: the case key that the errors of :func:`check_writable` and :func:`check_writable_dir` name
OUT_KEY = "out"


def write_dataset(ds: xr.Dataset, path: str | Path) -> Path:
    """Write ``ds`` to ``path`` (netCDF4 via h5netcdf) atomically.

    The file is written under a temporary name in the same folder and renamed when complete,
    so a killed process never leaves a partial result under ``path``. The file gets the
    permissions of an ordinary new file (``0o666`` less the process umask). Temporary files
    of earlier writes of ``path`` whose writer no longer runs are removed first.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_parts(target)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{target.name}.{_host()}.{os.getpid()}.", suffix=".part", dir=target.parent
    )
    os.close(fd)
    try:
        encoding = string_encoding(ds)
        label_coordinates(ds, [str(n) for n in encoding]).to_netcdf(
            tmp, engine="h5netcdf", encoding=encoding
        )
        os.chmod(tmp, new_file_mode())  # mkstemp made it 0o600
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    log.info("wrote %s", target)
    return target


def string_encoding(ds: xr.Dataset) -> dict[str, dict[str, str]]:
    """The encoding that stores every text variable of ``ds`` (coordinates included) as a
    char array with a string-length dimension (netCDF ``char``, UTF-8), the string type of
    the CF conventions (§2.2; netCDF-4 variable-length strings are not CF). ``xarray`` reads
    them back as the same strings."""
    out: dict[str, dict[str, str]] = {}
    for name, var in ds.variables.items():
        text = var.dtype.kind in "US" or (
            var.dtype.kind == "O" and all(isinstance(x, str) for x in var.values.ravel())
        )
        if text:
            out[str(name)] = {"dtype": "S1"}
    return out


def label_coordinates(ds: xr.Dataset, text: list[str]) -> xr.Dataset:
    """A shallow copy of ``ds`` whose data variables name the text coordinates along their
    dimensions (``source``) in a ``coordinates`` attribute: stored as a char array, such a
    coordinate has two dimensions, and CF reads it as an auxiliary (label) coordinate
    variable only where a data variable names it (§5, §6.1). Other non-index coordinates
    that xarray would list there are kept."""
    labels = [d for d in map(str, ds.dims) if d in text]
    extra = [str(c) for c in ds.coords if c not in ds.dims]
    out = ds.copy(deep=False)
    for name in out.data_vars:
        var = out[name]
        if "coordinates" in var.attrs or "coordinates" in var.encoding:
            continue
        aux = [d for d in labels if d in var.dims]
        if aux:
            aux += [c for c in extra if set(ds[c].dims) <= set(var.dims)]
            var.attrs["coordinates"] = " ".join(aux)
    return out


def read_dataset(path: str | Path) -> xr.Dataset:
    """Open a result file written by :func:`write_dataset` (loaded into memory)."""
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds.load()


def new_file_mode() -> int:
    """The permission bits that ``open(..., "w")`` gives a new file: ``0o666 & ~umask``."""
    return 0o666 & ~_umask()


def _umask() -> int:
    # /proc (Linux ≥ 4.7) reads the umask without changing it, which os.umask cannot do:
    # setting and restoring it would race with other threads creating files meanwhile
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _host() -> str:
    """This machine's name as it goes into temporary file names (letters, digits, '-')."""
    return re.sub(r"[^A-Za-z0-9-]", "-", socket.gethostname().split(".")[0]) or "localhost"


def _part_pattern(name: str) -> re.Pattern[str]:
    # exactly three dot-free fields after the name, so the parts of another file whose name
    # starts with this one (``a.nc`` and ``a.nc.1.nc``) never match
    return re.compile(
        rf"\.{re.escape(name)}\.(?P<host>[A-Za-z0-9-]+)\.(?P<pid>\d+)\.[A-Za-z0-9_]+\.part"
    )


def _alive(pid: int) -> bool:
    if pid <= 0:
        return True  # not a process id of a writer: leave its file alone
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # PermissionError: the process exists under another user
        return True
    return True


def remove_stale_parts(path: str | Path) -> list[Path]:
    """Remove the temporary files of earlier writes of ``path`` whose writer is gone.

    Only ``.<name>.<host>.<pid>.<random>.part`` siblings of ``path`` written on this host by
    a process id that is not running are removed; the parts of running writers, of other
    hosts and of other files are kept. Returns the files removed.
    """
    target = Path(path)
    pattern, host = _part_pattern(target.name), _host()
    removed: list[Path] = []
    try:
        entries = list(target.parent.iterdir())
    except OSError:
        return removed
    for p in entries:
        m = pattern.fullmatch(p.name)
        if m is None or m["host"] != host or _alive(int(m["pid"])):
            continue
        try:
            p.unlink()
        except FileNotFoundError:  # another writer removed it first
            continue
        except OSError as exc:
            log.warning("cannot remove the stale temporary file %s: %s", p, exc)
            continue
        log.info("removed %s, left by a writer that no longer runs", p)
        removed.append(p)
    return removed


def _nearest_existing(path: Path) -> Path:
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _check_folder(folder: Path, what: str) -> None:
    """``folder`` (or, where it does not exist yet, its nearest existing ancestor, in which
    the missing folders would be created) must be a directory that this process can create
    files in; checked by permission bits and by creating and deleting a probe file."""
    anchor = _nearest_existing(folder.absolute())
    if not anchor.is_dir():
        raise CaseError(f"--out {what}: {str(anchor)!r} is a file, not a folder", key=OUT_KEY)
    if not os.access(anchor, os.W_OK | os.X_OK):
        raise CaseError(f"--out {what}: folder {str(anchor)!r} is not writable", key=OUT_KEY)
    try:
        fd, probe = tempfile.mkstemp(prefix=".vbipem-write-check.", dir=anchor)
    except OSError as exc:
        raise CaseError(
            f"--out {what}: cannot create files in {str(anchor)!r}: {exc.strerror or exc}",
            key=OUT_KEY,
        ) from None
    os.close(fd)
    Path(probe).unlink(missing_ok=True)


def check_writable(path: str | Path, overwrite: bool) -> None:
    """Raise :class:`~vbipem.errors.CaseError` (key ``"out"``) when a result cannot be
    written to ``path`` by :func:`write_dataset`, before any work is done: ``path`` is a
    folder; it exists and ``overwrite`` is False; its folder (or the nearest existing one
    above it, where missing folders would be created) is a file or not writable. Writes
    nothing but a probe file that it deletes at once."""
    target = Path(path)
    if target.is_dir():
        raise CaseError(f"--out {str(target)!r} is a folder, not a result file", key=OUT_KEY)
    if target.exists() and not overwrite:
        raise CaseError(
            f"--out {str(target)!r} exists; pass --overwrite to replace it", key=OUT_KEY
        )
    _check_folder(target.parent, repr(str(target)))


def check_writable_dir(path: str | Path, overwrite: bool) -> None:
    """Raise :class:`~vbipem.errors.CaseError` (key ``"out"``) when the result files of a
    sweep cannot be written into folder ``path``: ``path`` is a file; it, or the nearest
    existing folder above it, is not writable; or it already holds result files (``*.nc``
    or the index ``sweep.csv``) and ``overwrite`` is False (a resumed sweep passes True).
    Writes nothing but a probe file that it deletes at once."""
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise CaseError(f"--out {str(folder)!r} is a file, not a folder", key=OUT_KEY)
    _check_folder(folder, repr(str(folder)))
    if not overwrite and folder.is_dir():
        held = [
            p.name
            for p in folder.iterdir()
            if not p.name.startswith(".") and (p.suffix == ".nc" or p.name == "sweep.csv")
        ]
        if held:
            raise CaseError(
                f"--out {str(folder)!r} already holds results ({', '.join(sorted(held)[:3])}"
                f"{', …' if len(held) > 3 else ''}); pass --overwrite or --resume",
                key=OUT_KEY,
            )

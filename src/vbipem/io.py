"""Result files: xarray Datasets as netCDF, never lost, never replaced unasked.

Writing a result goes through three steps.

1. **Reservation.** :class:`Reservation` creates ``.<name>.lock`` beside the target with
   ``O_CREAT | O_EXCL`` (the writer's host, process id and start time inside) and holds it
   until the write ends, however it ends: a second writer of the same file is refused at
   once (:class:`~vbipem.errors.CaseError`, key ``"out"``). A reservation left by a writer
   that no longer runs on this host (killed with SIGKILL, the machine stopped) is removed by
   the next writer.
2. **Serialisation in memory.** The Dataset is encoded to netCDF-4 bytes (h5netcdf) in
   memory, so the HDF5 library never meets a full disk; results are a few MB.
3. **Placement.** The bytes go to a temporary file ``.<name>.<host>.<pid>.<random>.part`` in
   the target's folder with plain writes and ``fsync``, and the file is then put in place: by
   ``os.link`` where an existing file must be kept (fails instead of replacing a file that
   appeared meanwhile), by ``os.replace`` where replacing was asked for. A killed process
   never leaves a partial result under the final name, and every later write of the same
   file removes the parts of writers that no longer run (the parts of live writers, and of
   writers on other hosts sharing the folder, are kept). A full disk or quota is an
   ordinary :class:`~vbipem.errors.WriteError` (``no space left on device writing
   FILE``), with the temporary file and the reservation removed.
"""

from __future__ import annotations

import contextlib
import errno
import io as _bytes_io
import logging
import os
import re
import socket
import tempfile
import time
from pathlib import Path
from types import TracebackType

import xarray as xr

from vbipem.errors import CaseError, WriteError

log = logging.getLogger(__name__)

#: the case key that the errors of :func:`check_writable` and :func:`check_writable_dir` name
OUT_KEY = "out"

#: the suffix that result files must have (any case)
RESULT_SUFFIX = ".nc"

#: a reservation without its writer's line (killed between creating and filling it) is stale
#: once this old, in seconds
EMPTY_RESERVATION_S = 30.0

#: ``os.link`` errors of file systems without hard links: placed by a checked replace instead
_NO_LINK = {errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP, errno.ENOSYS, errno.EMLINK, errno.EXDEV}


def write_dataset(ds: xr.Dataset, path: str | Path, *, overwrite: bool = False) -> Path:
    """Write ``ds`` to ``path`` (netCDF4 via h5netcdf) atomically; return ``path``.

    An existing ``path`` is kept and :class:`~vbipem.errors.CaseError` (key ``"out"``)
    raised unless ``overwrite`` is True; so is a ``path`` that another writer holds (see
    :class:`Reservation`). Missing folders are created. The file gets the permissions of an
    ordinary new file (``0o666`` less the process umask). A write that the file system
    refuses (full disk or quota, file too large) raises :class:`~vbipem.errors.WriteError`
    and leaves neither a temporary file nor a reservation behind.
    """
    with Reservation(path, overwrite=overwrite) as slot:
        return slot.write(ds)


def dataset_bytes(ds: xr.Dataset) -> bytes:
    """``ds`` encoded as a netCDF-4 file (h5netcdf), in memory; text variables as char
    arrays (:func:`string_encoding`)."""
    buf = _bytes_io.BytesIO()
    encoding = string_encoding(ds)
    with _no_dask_scheduler():
        label_coordinates(ds, [str(n) for n in encoding]).to_netcdf(
            buf, engine="h5netcdf", encoding=encoding
        )
    return buf.getvalue()


def _no_dask_scheduler() -> contextlib.AbstractContextManager[object]:
    """Dask's synchronous scheduler for the encoding: inside a Dask worker xarray would
    otherwise take a cluster-wide lock named after the in-memory buffer, which the scheduler
    refuses. The data are in memory; no Dask computation happens."""
    try:
        import dask
    except ImportError:
        return contextlib.nullcontext()
    return dask.config.set(scheduler="synchronous")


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


class Reservation:
    """Exclusive right to write one result file, held from before the work until the file
    is in place (a context manager).

    Entering creates ``.<name>.lock`` beside ``path`` with ``O_CREAT | O_EXCL`` (missing
    folders are created first) and then refuses, with :class:`~vbipem.errors.CaseError`
    (key ``"out"``), a ``path`` that is a folder, or one that exists while ``overwrite`` is
    False. Another live writer's reservation is refused the same way, naming its process;
    one whose writer no longer runs on this host is removed. Leaving removes the
    reservation, and the folders that entering created if no file was written into them.
    """

    def __init__(self, path: str | Path, overwrite: bool = False) -> None:
        self.target = Path(path)
        self.overwrite = overwrite
        self.path = reservation_path(self.target)
        self._held = False
        self._created: list[Path] = []
        self._written = False

    def __enter__(self) -> Reservation:
        self.acquire()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.release()

    def acquire(self) -> None:
        """Take the reservation (see the class); on failure nothing is left behind."""
        self._created = make_folders(self.target.parent)
        try:
            self._take()
            if self.target.is_dir():
                raise CaseError(
                    f"--out {str(self.target)!r} is a folder, not a result file", key=OUT_KEY
                )
            if not self.overwrite and (self.target.exists() or self.target.is_symlink()):
                raise _exists_error(self.target)
        except BaseException:
            self.release()
            raise

    def write(self, ds: xr.Dataset) -> Path:
        """Write ``ds`` to the reserved file (see :func:`write_dataset`)."""
        if not self._held:
            raise RuntimeError(f"{self.path} is not held: enter the reservation first")
        data = dataset_bytes(ds)
        write_bytes(data, self.target, overwrite=self.overwrite)
        self._written = True
        log.info("wrote %s", self.target)
        return self.target

    def release(self) -> None:
        """Remove the reservation (and the folders it created, where still unused)."""
        if self._held:
            self.path.unlink(missing_ok=True)
            self._held = False
        if not self._written:
            for folder in reversed(self._created):
                with contextlib.suppress(OSError):  # not empty: something else is there
                    folder.rmdir()
        self._created = []

    def _take(self) -> None:
        line = f"{_host()} {os.getpid()} {_start_time(os.getpid()) or '-'}\n".encode()
        for _ in range(5):
            try:
                fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            except FileExistsError:
                holder = _read_holder(self.path)
                if _reservation_is_stale(self.path, holder):
                    with contextlib.suppress(FileNotFoundError):
                        self.path.unlink()
                    log.info("removed %s, left by a writer that no longer runs", self.path)
                    continue
                raise _held_error(self.target, self.path, holder) from None
            except OSError as exc:
                raise _write_error(exc, self.target) from None
            self._held = True
            try:
                _write_all(fd, line)
            except OSError as exc:
                raise _write_error(exc, self.target) from None
            finally:
                os.close(fd)
            return
        raise _held_error(self.target, self.path, _read_holder(self.path))


def reservation_path(path: str | Path) -> Path:
    """The reservation file of the result file ``path``: ``.<name>.lock`` beside it."""
    target = Path(path)
    return target.with_name(f".{target.name}.lock")


def remove_reservations(folder: str | Path) -> list[Path]:
    """Remove the result reservations (``.<name>.nc.lock``) in ``folder`` whose writer is not
    a live process on this host: for a folder locked by its one writer (a sweep), where a
    reservation of another host is one of its own earlier workers. Returns those removed."""
    removed: list[Path] = []
    try:
        entries = list(Path(folder).iterdir())
    except OSError:
        return removed
    for p in entries:
        if not (p.name.startswith(".") and p.name.lower().endswith(RESULT_SUFFIX + ".lock")):
            continue
        holder = _read_holder(p)
        here = len(holder) >= 2 and holder[0] == _host()
        if here and not _reservation_is_stale(p, holder):
            continue
        with contextlib.suppress(FileNotFoundError):
            p.unlink()
            log.info("removed %s, left by a writer that no longer runs", p)
            removed.append(p)
    return removed


def make_folders(folder: Path) -> list[Path]:
    """Create ``folder`` and its missing ancestors; return those created, outermost first."""
    missing: list[Path] = []
    p = folder
    while not p.exists() and p != p.parent:
        missing.append(p)
        p = p.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise CaseError(
            f"--out: {str(_nearest_existing(folder))!r} is a file, not a folder", key=OUT_KEY
        ) from None
    except OSError as exc:
        raise _write_error(exc, folder) from None
    return list(reversed(missing))


def _read_holder(path: Path) -> list[str]:
    try:
        return path.read_text(encoding="ascii", errors="replace").split()
    except OSError:
        return []


def _start_time(pid: int) -> str | None:
    """The start time of process ``pid`` (clock ticks since boot, from /proc), or None."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text(encoding="ascii", errors="replace")
        return stat.rpartition(")")[2].split()[19]
    except (OSError, IndexError):
        return None


def _reservation_is_stale(path: Path, holder: list[str]) -> bool:
    """Whether the writer named in a reservation is known to be gone: on this host, its
    process id does not run, or runs as a process started at another time (a reused id)."""
    if len(holder) < 2 or not holder[1].isdigit():
        try:  # empty: its writer died between creating and filling it, or is filling it now
            return time.time() - path.stat().st_mtime > EMPTY_RESERVATION_S
        except OSError:
            return True
    host, pid = holder[0], int(holder[1])
    if host != _host():
        return False
    if not _alive(pid):
        return True
    started = holder[2] if len(holder) > 2 else "-"
    now = _start_time(pid)
    return started != "-" and now is not None and now != started


def _held_error(target: Path, lock: Path, holder: list[str]) -> CaseError:
    if len(holder) >= 2:
        who = f"process {holder[1]} on host {holder[0]}"
        other_host = holder[0] != _host()
    else:
        who, other_host = "another process", False
    hint = f"; if no writer runs there any more, remove {str(lock)!r}" if other_host else ""
    return CaseError(
        f"--out {str(target)!r} is being written by {who}; wait for it or choose another "
        f"--out{hint}",
        key=OUT_KEY,
    )


def _exists_error(target: Path) -> CaseError:
    return CaseError(f"--out {str(target)!r} exists; pass --overwrite to replace it", key=OUT_KEY)


def _write_error(exc: OSError, target: Path) -> WriteError:
    return WriteError(
        exc.errno or errno.EIO, exc.strerror or str(exc) or type(exc).__name__, str(target)
    )


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        n = os.write(fd, view)
        view = view[n:]


def write_bytes(data: bytes, path: str | Path, overwrite: bool = False) -> Path:
    """Put ``data`` in the file ``path`` atomically (see the module): a temporary file in
    the same folder, written, ``fsync``-ed and then linked (``overwrite`` False: an existing
    ``path`` is kept and :class:`~vbipem.errors.CaseError` raised) or renamed (``overwrite``
    True) to ``path``. The caller serialises writers of ``path`` (a :class:`Reservation`,
    or a lock on the folder). An operating-system error raises
    :class:`~vbipem.errors.WriteError`; the temporary file is removed on every path out."""
    target = Path(path)
    remove_stale_parts(target)
    try:
        fd, tmp = tempfile.mkstemp(
            prefix=f".{target.name}.{_host()}.{os.getpid()}.", suffix=".part", dir=target.parent
        )
    except OSError as exc:
        raise _write_error(exc, target) from None
    try:
        try:
            _write_all(fd, data)
            os.fchmod(fd, new_file_mode())  # mkstemp made it 0o600
            os.fsync(fd)
        finally:
            os.close(fd)
        if overwrite:
            os.replace(tmp, target)
        else:
            _link_new(Path(tmp), target)
        _sync_folder(target.parent)
    except FileExistsError:
        raise _exists_error(target) from None
    except OSError as exc:
        raise _write_error(exc, target) from None
    finally:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
    return target


def _link_new(tmp: Path, target: Path) -> None:
    """``tmp`` as the new file ``target``: FileExistsError, never a replace, where it exists."""
    try:
        os.link(tmp, target)
    except FileExistsError:
        raise
    except OSError as exc:
        if exc.errno not in _NO_LINK:
            raise
        # no hard links here: the reservation keeps vbipem's writers out; check, then rename
        if target.exists() or target.is_symlink():
            raise FileExistsError(errno.EEXIST, "File exists", str(target)) from None
        os.replace(tmp, target)


def _sync_folder(folder: Path) -> None:
    """Make the new name durable (best effort: not every file system can sync a folder)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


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
    written to ``path`` by :func:`write_dataset`, before any work is done: ``path`` names a
    folder (an existing one, or text ending in a path separator); its suffix is not ``.nc``
    (any case); it exists and ``overwrite`` is False; its folder (or the nearest existing one
    above it, where missing folders would be created) is a file or not writable. Writes
    nothing but a probe file that it deletes at once."""
    text = os.fspath(path)
    target = Path(path)
    seps = tuple(s for s in (os.sep, os.altsep) if s)
    if target.is_dir() or text.endswith(seps) or target.name in ("", ".", ".."):
        raise CaseError(
            f"--out {text!r} is a folder; give a result file name ending in {RESULT_SUFFIX} "
            f"(e.g. {str(Path(text) / ('result' + RESULT_SUFFIX))!r})",
            key=OUT_KEY,
        )
    if target.suffix.lower() != RESULT_SUFFIX:
        raise CaseError(
            f"--out {text!r}: a result file name must end in {RESULT_SUFFIX} (netCDF)",
            key=OUT_KEY,
        )
    if (target.exists() or target.is_symlink()) and not overwrite:
        raise _exists_error(target)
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

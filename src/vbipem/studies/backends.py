"""Where a sweep's points run, and the lock on its folder.

Points run in a pool of forked processes (:func:`run_pool`) or on a Dask cluster
(:func:`run_dask`, reached by :func:`dask_client` before anything is written, with a connect
timeout of :data:`CONNECT_TIMEOUT_S` seconds). :class:`SweepLock` keeps a second sweep out
of a folder while one writes to it.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from vbipem.errors import CaseError
from vbipem.forked import stop_pool, worker_init

log = logging.getLogger(__name__)


LOCK_NAME = ".sweep.lock"


class SweepLock:
    """An exclusive lock on a sweep folder (``flock`` on ``DIR/.sweep.lock``), held for the
    whole sweep; the kernel releases it when the process ends, however it ends."""

    def __init__(self, folder: Path) -> None:
        self.path = folder / LOCK_NAME
        self._fh: Any = None

    def __enter__(self) -> SweepLock:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX: no lock
            return self
        for _ in range(5):
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fh = self.path.open("a+")
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.seek(0)
                holder = fh.read().strip() or "another process"
                fh.close()
                raise CaseError(
                    f"--out {str(self.path.parent)!r}: another sweep (pid {holder}) is writing "
                    "to this folder; wait for it or choose another --out",
                    "out",
                ) from None
            if _same_file(fh.fileno(), self.path):
                break
            fh.close()  # locked a lock file that its holder removed meanwhile: again
        else:
            raise CaseError(f"--out {str(self.path.parent)!r}: cannot lock the folder", "out")
        fh.seek(0)
        fh.truncate()
        fh.write(str(os.getpid()))
        fh.flush()
        self._fh = fh
        return self

    def __exit__(self, *exc: object) -> None:
        if self._fh is not None:
            self._fh.close()  # closing releases the flock
            self._fh = None

    def remove(self) -> None:
        """Delete the lock file while still holding it (a sweep that leaves nothing in a
        folder it made); a sweep waiting on the deleted file sees it gone and locks anew."""
        if self._fh is not None:
            self.path.unlink(missing_ok=True)


def _same_file(fd: int, path: Path) -> bool:
    try:
        a, b = os.fstat(fd), os.stat(path)
    except OSError:
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def holds_only_lock(out: Path) -> bool:
    """Whether ``out`` holds nothing but the sweep's lock."""
    return all(p.name == LOCK_NAME for p in out.iterdir())


def _collect(
    finished: Iterable[Any], progress: Callable[[int, int], None] | None, done: int, total: int
) -> None:
    """Wait for the points' futures as they finish (re-raising a point's error), counting."""
    for f in finished:
        f.result()
        done += 1
        if progress:
            progress(done, total)


def run_pool(
    n: int,
    fn: Callable[..., Any],
    calls: list[tuple[Any, ...]],
    progress: Callable[[int, int], None] | None,
    done: int,
    total: int,
) -> None:
    """``fn(*args)`` for every ``args`` of ``calls`` in a pool of ``n`` forked processes,
    counting ``progress(done, total)`` as they finish; a failure or an interrupt stops the
    workers at once and is raised."""
    ex = ProcessPoolExecutor(max_workers=n, initializer=worker_init)
    try:
        futs = [ex.submit(fn, *args) for args in calls]
        _collect(as_completed(futs), progress, done, total)
    except BaseException:
        # interrupted or a point failed: stop the workers now instead of letting them finish
        # the queue (their half-written files are removed by the next sweep into the folder)
        stop_pool(ex)
        raise
    ex.shutdown(wait=True)


#: seconds to wait for a Dask scheduler (``--scheduler tcp://HOST:PORT``) to answer
CONNECT_TIMEOUT_S = 5


def dask_client(kind: str, arg: int | str) -> tuple[Any, Any]:
    """A Dask client (and the local cluster it drives, or None) for ``local:N`` or
    ``tcp://HOST:PORT``. A scheduler that does not answer within :data:`CONNECT_TIMEOUT_S`
    seconds, or a local cluster that does not start, is a :class:`CaseError` naming
    ``--scheduler``; a missing dask.distributed is one too."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise CaseError(
            "--scheduler needs dask.distributed: pip install 'vbipem[distributed]'", "scheduler"
        ) from None
    quiet = logging.getLogger("vbipem").getEffectiveLevel() > logging.INFO
    if quiet:  # Dask's own logging config (INFO) is applied at import: lower it again
        for name in list(logging.root.manager.loggerDict):
            if name.split(".")[0] in ("distributed", "dask", "tornado", "bokeh"):
                logging.getLogger(name).setLevel(logging.WARNING)
    if kind == "tcp":
        try:
            return Client(str(arg), timeout=CONNECT_TIMEOUT_S), None
        except (OSError, TimeoutError) as exc:
            log.debug("connecting to %s: %s", arg, exc)
            raise CaseError(
                f"--scheduler {str(arg)!r}: cannot reach the Dask scheduler (no answer within "
                f"the connect timeout of {CONNECT_TIMEOUT_S} s)",
                "scheduler",
            ) from None
    try:
        cluster = LocalCluster(
            n_workers=int(arg),
            threads_per_worker=1,
            processes=True,
            silence_logs=logging.WARNING if quiet else logging.INFO,
            dashboard_address=None,
        )
    except (OSError, TimeoutError, RuntimeError) as exc:
        raise CaseError(
            f"--scheduler local:{arg}: the local Dask cluster did not start "
            f"({type(exc).__name__}: {exc})",
            "scheduler",
        ) from None
    try:
        return Client(cluster), cluster
    except BaseException:
        cluster.close()
        raise


def close_dask(client: Any, cluster: Any) -> None:
    """Close what :func:`dask_client` opened."""
    client.close()
    if cluster is not None:
        cluster.close()


def run_dask(
    client: Any,
    fn: Callable[..., Any],
    calls: list[tuple[Any, ...]],
    progress: Callable[[int, int], None] | None,
    done: int,
    total: int,
) -> None:
    """``fn(*args)`` for every ``args`` of ``calls`` on the Dask ``client``'s workers, as
    :func:`run_pool`; a failure or an interrupt cancels the rest."""
    from dask.distributed import as_completed as d_completed

    futs: list[Any] = []
    try:
        futs = [client.submit(fn, *args, pure=False) for args in calls]
        _collect(d_completed(futs), progress, done, total)
    except BaseException:
        client.cancel(futs)
        raise

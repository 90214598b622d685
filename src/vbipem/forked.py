"""One job split over forked worker processes (PEM columns, MCM sample blocks, the residual
rail's band of node blocks).

The work is handed over by inheritance: the caller passes a function of the worker's index
that holds the work (a closure, or a bound method of the run's frozen description), which
the forked process inherits with everything it refers to, so nothing large is pickled; the
workers return their partial sums. A shared
counter lets the parent report progress while it waits.
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import multiprocessing as mp
from collections.abc import Callable
from typing import Any, TypeVar

from vbipem.errors import CaseError

T = TypeVar("T")
log = logging.getLogger(__name__)


#: ``analysis.workers = "auto"`` uses at most this many processes: each holds its own sums
#: of a pass, so a process more costs memory (D-23); the cores beyond go to BLAS threads
#: (:func:`blas_threads`)
AUTO_WORKERS_MAX = 4
#: seconds between the parent's polls of the workers' shared progress counter
POLL_S = 0.5
#: cores a process needs to itself before its BLAS runs on more than one thread: on a
#: 2-core machine two threads were 1.55× slower than one even idle (docs/performance.md,
#: decisions.md D-240)
BLAS_MIN_CORES = 3
#: the environment variable that sets the BLAS threads of ``analysis.blas_threads = "auto"``
THREADS_ENV = "VBIPEM_THREADS"
#: set by :func:`share_cores` in a process that runs beside others of its kind
_SHARED: list[bool] = [False]


def usable_cores() -> int:
    """The CPU cores this process may run on (its affinity mask where the OS has one)."""
    import os

    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - no sched_getaffinity (macOS, Windows)
        return os.cpu_count() or 1


def share_cores() -> None:
    """Mark this process as one of several running side by side (a sweep's point workers):
    ``"auto"`` workers then mean one process, so that the cores are not oversubscribed."""
    _SHARED[0] = True


def resolve_workers(value: int | str) -> int:
    """The process count of an ``analysis.workers`` value: an integer as it is; ``"auto"``
    one per usable core up to ``AUTO_WORKERS_MAX``, or 1 where the platform cannot fork or
    the process shares the cores with its siblings (:func:`share_cores`)."""
    if not isinstance(value, str):
        return int(value)
    if _SHARED[0] or not fork_available():
        return 1
    return max(1, min(usable_cores(), AUTO_WORKERS_MAX))


def blas_threads(value: int | str, workers: int) -> int:
    """The BLAS threads of each of ``workers`` processes of one run: an integer
    ``analysis.blas_threads`` as it is; ``"auto"`` the environment variable
    ``VBIPEM_THREADS`` where it is set, else the usable cores shared out over the processes,
    ⌊cores / workers⌋, where that is at least :data:`BLAS_MIN_CORES`, and one thread
    otherwise (and in a process beside others of its kind, :func:`share_cores`)."""
    import os

    if not isinstance(value, str):
        return int(value)
    env = os.environ.get(THREADS_ENV, "").strip()
    if env:
        if not env.isdigit() or int(env) < 1:
            raise CaseError(f"{THREADS_ENV}={env!r}: a thread count >= 1", key=THREADS_ENV)
        return int(env)
    if _SHARED[0]:
        return 1
    per_process = usable_cores() // max(workers, 1)
    return per_process if per_process >= BLAS_MIN_CORES else 1


def fork_available() -> bool:
    """Whether the platform can fork (POSIX); callers fall back to one process otherwise."""
    return "fork" in mp.get_all_start_methods()


def shared_counter() -> Any:
    """An integer shared with forked workers (``.value``, ``.get_lock()``)."""
    return mp.get_context("fork").Value("i", 0)


def die_with_parent() -> None:
    """Make the calling (child) process end when its parent ends, however the parent ends
    (SIGKILL included): Linux's ``PR_SET_PDEATHSIG``, and elsewhere a daemon thread that
    watches the parent's pid."""
    import ctypes
    import os
    import signal
    import sys
    import threading
    import time

    parent = os.getppid()
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            if libc.prctl(1, signal.SIGTERM, 0, 0, 0) == 0:  # 1 = PR_SET_PDEATHSIG
                if os.getppid() != parent:  # the parent died before prctl took effect
                    os._exit(1)
                return
        except (OSError, AttributeError):  # pragma: no cover - no prctl
            pass

    def watch() -> None:  # pragma: no cover - non-Linux fallback
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()  # pragma: no cover


def worker_init() -> None:
    """Set up a worker process (forked or a pool's): Ctrl-C is left to the parent, SIGTERM
    ends it, and it dies with its parent."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the parent's cleanup handler
    die_with_parent()


def stop_pool(ex: cf.ProcessPoolExecutor) -> None:
    """Cancel what is queued and terminate the pool's worker processes now (a plain
    ``shutdown`` would let them finish the work they hold)."""
    procs = list((getattr(ex, "_processes", None) or {}).values())
    ex.shutdown(wait=False, cancel_futures=True)
    _end_all(procs)
    # the executor's manager thread notices the dead workers and ends; wait for it here,
    # bounded, rather than in the interpreter's exit (which waits without a limit)
    manager = getattr(ex, "_executor_manager_thread", None)
    if manager is not None:
        manager.join(timeout=5)


def _run_one(fn: Callable[[int], Any], j: int, conn: Any) -> None:
    """A worker's body: ``fn(j)`` sent back through ``conn`` as ``(True, value)``, or the
    failure as ``(False, exception, formatted traceback)``."""
    import traceback

    worker_init()
    try:
        message: tuple[Any, ...] = (True, fn(j))
    except BaseException as exc:  # reported to the parent, which re-raises it
        message = (False, exc, traceback.format_exc())
    try:
        conn.send(message)
    except Exception as exc:  # the exception itself would not pickle
        conn.send((False, RuntimeError(f"worker {j}: {message[1]!r} ({exc})"), ""))
    finally:
        conn.close()


def _end_all(procs: list[Any]) -> None:
    """Terminate the worker processes still running and reap them all (SIGKILL for one
    that does not end within a few seconds)."""
    for proc in procs:
        if proc.is_alive():
            proc.terminate()
    for proc in procs:
        proc.join(timeout=5)
        if proc.is_alive():  # pragma: no cover - ignores SIGTERM
            proc.kill()
            proc.join(timeout=5)


def map_forked(
    fn: Callable[[int], T],
    workers: int,
    counter: Any = None,
    total: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> list[T]:
    """``[fn(0), …, fn(workers − 1)]``, each in its own forked process; while they run,
    ``progress(counter.value, total)`` every 0.5 s.

    Plain processes with one pipe each, no executor: nothing but the caller's own thread
    waits on them, so nothing can hold up the caller's exit. The workers end with the
    caller: if it is interrupted (Ctrl-C, SIGTERM) or one worker fails, the others are
    terminated at once; if it is killed, they receive SIGTERM."""
    from multiprocessing.connection import wait

    ctx = mp.get_context("fork")
    procs: list[Any] = []
    pending: dict[Any, int] = {}
    results: dict[int, T] = {}
    try:
        for j in range(workers):
            receiver, sender = ctx.Pipe(duplex=False)
            pending[receiver] = j
            proc = ctx.Process(target=_run_one, args=(fn, j, sender), name=f"vbipem-{j}")
            proc.start()
            procs.append(proc)
            sender.close()  # the child holds the only sending end: EOF if it dies
        while pending:
            ready: list[Any] = wait(list(pending), timeout=POLL_S)
            for conn in ready:
                j = pending.pop(conn)
                try:
                    message: tuple[Any, ...] = conn.recv()
                except EOFError:
                    procs[j].join(timeout=5)
                    raise RuntimeError(
                        f"worker {j} ended without a result (exit code {procs[j].exitcode})"
                    ) from None
                finally:
                    conn.close()
                if not message[0]:
                    if message[2]:
                        log.debug("worker %d failed:\n%s", j, message[2])
                    raise message[1]
                results[j] = message[1]
            if progress is not None and counter is not None:
                progress(int(counter.value), total)
        for proc in procs:
            proc.join()
    except BaseException:
        _end_all(procs)
        raise
    finally:
        for conn in pending:
            conn.close()
    return [results[j] for j in range(workers)]

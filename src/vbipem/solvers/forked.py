"""One run's work split over forked worker processes (PEM columns, MCM sample blocks).

The work is handed over by inheritance: the caller puts it in a module-level dict before
the fork, so nothing large is pickled; the workers return their partial sums. A shared
counter lets the parent report progress while it waits.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")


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


def _child_init() -> None:
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the parent's cleanup handler
    die_with_parent()


def stop_pool(ex: cf.ProcessPoolExecutor) -> None:
    """Cancel what is queued and terminate the pool's worker processes now (a plain
    ``shutdown`` would let them finish the work they hold)."""
    procs = list((getattr(ex, "_processes", None) or {}).values())
    ex.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        if proc.is_alive():
            proc.terminate()
    for proc in procs:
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

    The workers end with the caller: if it is interrupted (Ctrl-C, SIGTERM) or one worker
    fails, the others are terminated at once; if it is killed, they receive SIGTERM."""
    ctx = mp.get_context("fork")
    ex = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_child_init)
    try:
        futures = [ex.submit(fn, j) for j in range(workers)]
        while not all(f.done() for f in futures):
            done, _ = cf.wait(futures, timeout=0.5, return_when=cf.FIRST_EXCEPTION)
            if any(f.exception() is not None for f in done):
                break
            if progress is not None and counter is not None:
                progress(int(counter.value), total)
        results = [f.result() for f in futures]
    except BaseException:
        stop_pool(ex)
        raise
    ex.shutdown(wait=True)
    return results

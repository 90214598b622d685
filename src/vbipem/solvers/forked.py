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


def map_forked(
    fn: Callable[[int], T],
    workers: int,
    counter: Any = None,
    total: int = 0,
    progress: Callable[[int, int], None] | None = None,
) -> list[T]:
    """``[fn(0), …, fn(workers − 1)]``, each in its own forked process; while they run,
    ``progress(counter.value, total)`` every 0.5 s."""
    ctx = mp.get_context("fork")
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as ex:
        futures = [ex.submit(fn, j) for j in range(workers)]
        while not all(f.done() for f in futures):
            cf.wait(futures, timeout=0.5)
            if progress is not None and counter is not None:
                progress(int(counter.value), total)
        return [f.result() for f in futures]

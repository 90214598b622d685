"""Per-step operators computed once and shared by the forked workers of one integration.

The operator of a time step (its inverse and the products built on it, decisions.md D-30)
depends on the time only, not on the columns, so W workers that integrate different
columns over the same time grid need it once, not W times. Step k's operator is computed
by worker (k − 1) mod W into a ring of shared slots (an anonymous shared memory mapping
made before the fork) and read by all; a worker that waits for a step owned by another
computes its own next steps meanwhile. Slot k mod D is written again only when every
worker has finished step k (D = 2 W slots). A lock orders the writes of a slot before its
stamp and the reads after it.

:func:`vbipem.solvers.columns.accumulate.accumulate_split` makes the ring when every worker runs
the same steps; the stepping loop (:class:`vbipem.solvers.integration.stepper.SharedSteps`) reads
it.
"""

from __future__ import annotations

import math
import mmap
import multiprocessing as mp
import time
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["OperatorRing", "RingMember"]

#: a worker that waits longer than this for another's operator gives up, s
WAIT_LIMIT_S = 600.0


class OperatorRing:
    """Shared slots for the per-step operators of ``workers`` forked processes; ``layout``
    names the arrays of one operator and their shapes (float64)."""

    def __init__(self, workers: int, layout: dict[str, tuple[int, ...]]) -> None:
        self.workers = workers
        self.depth = 2 * workers
        self.layout = dict(layout)
        self.sizes = {k: math.prod(s) for k, s in self.layout.items()}
        self.slot_size = sum(self.sizes.values())
        self._data = mmap.mmap(-1, 8 * max(self.slot_size * self.depth, 1))
        self._meta = mmap.mmap(-1, 8 * (self.depth + workers))
        meta = np.frombuffer(self._meta, dtype=np.int64)
        self.stamps = meta[: self.depth]
        self.progress = meta[self.depth :]
        self.stamps[:] = -1
        self.progress[:] = 0
        self.lock = mp.get_context("fork").Lock()

    @property
    def nbytes(self) -> int:
        """Shared memory of the slots, bytes."""
        return 8 * self.slot_size * self.depth

    def views(self, slot: int) -> dict[str, Any]:
        """The arrays of one slot (views into the shared mapping)."""
        flat = np.frombuffer(self._data, dtype=np.float64)
        out, off = {}, slot * self.slot_size
        for k, shape in self.layout.items():
            out[k] = flat[off : off + self.sizes[k]].reshape(shape)
            off += self.sizes[k]
        return out

    def member(
        self, worker: int, n_steps: int, compute: Callable[[int], dict[str, Any]]
    ) -> RingMember:
        """Worker ``worker``'s side of the ring for steps 1 … n_steps; ``compute(k)`` gives
        step k's arrays."""
        return RingMember(self, worker, n_steps, compute)


class RingMember:
    """One worker's use of an :class:`OperatorRing`: :meth:`get` step k's operator (after
    computing its own share), :meth:`done` when the step no longer reads it."""

    def __init__(
        self,
        ring: OperatorRing,
        worker: int,
        n_steps: int,
        compute: Callable[[int], dict[str, Any]],
    ) -> None:
        if not 0 <= worker < ring.workers:
            raise ValueError(f"worker {worker} is not one of the ring's {ring.workers}")
        self.ring, self.worker, self.n_steps, self.compute = ring, worker, n_steps, compute
        self.next_own = worker + 1  # steps w + 1, w + 1 + W, …
        self.computed = 0

    def _ready(self, k: int) -> bool:
        r = self.ring
        with r.lock:
            return bool(r.stamps[k % r.depth] == k)

    def _produce_next(self) -> bool:
        """Compute this worker's next step into its slot if the slot is free; whether it
        did."""
        r, j = self.ring, self.next_own
        if j > self.n_steps:
            return False
        with r.lock:
            free = int(r.progress.min()) >= j - r.depth
        if not free:
            return False
        arrays = self.compute(j)
        dest = r.views(j % r.depth)
        for name, a in arrays.items():
            dest[name][...] = a
        with r.lock:
            r.stamps[j % r.depth] = j
        self.next_own += r.workers
        self.computed += 1
        return True

    def get(self, k: int) -> dict[str, Any]:
        """Step k's operator arrays (views: valid until :meth:`done` of step k)."""
        r = self.ring
        deadline = time.monotonic() + WAIT_LIMIT_S
        while True:
            own = self.next_own <= k  # this worker's own step: everyone needs it now
            if not own and self._ready(k):
                return r.views(k % r.depth)
            if not self._produce_next():  # else, waiting for another worker: work ahead
                if time.monotonic() > deadline:
                    raise RuntimeError(
                        f"worker {self.worker}: no operator for step {k} after "
                        f"{WAIT_LIMIT_S:g} s (another worker stopped)"
                    )
                time.sleep(1e-4)

    def done(self, k: int) -> None:
        """Step k no longer reads its slot."""
        r = self.ring
        with r.lock:
            r.progress[self.worker] = k

"""Accumulating PEM columns: Σ_c g_cs |ỹ_c|² per step into groups, in one process or split
over forked workers.

Every group is a weighted sum over columns: a spectral moment of a source (weights 1, ω, ω²:
:func:`moment_groups`), a frequency band's share or its error estimate
(:mod:`vbipem.solvers.sizing.auto_frequencies`). Nothing is stored per (ω, t, DOF).
"""

from __future__ import annotations

import logging
import time as _time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from vbipem.coupling.system import CoupledSystem
from vbipem.forked import fork_available, map_forked, shared_counter
from vbipem.solvers.columns.engine import Engine, describe_run_in, run_in_steps
from vbipem.solvers.integration.residual_trapezoid import (
    factored_route,
    operator_layout,
    uses_trapezoid_residual,
)
from vbipem.solvers.integration.shared_operator import OperatorRing

log = logging.getLogger(__name__)
#: the stages of a run before its first time step, for the progress display
#: (:mod:`vbipem.progress`)
stage = logging.getLogger("vbipem.stages")

#: forked workers of one run share the per-step operator where their steps agree
#:  (:mod:`vbipem.solvers.integration.shared_operator`); False makes each compute its own
#: (benchmarks)
SHARE_OPERATOR = True


def moment_groups(blocks: list[Any], sources: list[int], n_src: int) -> list[Any]:
    """Per block, its columns' weights (m_i, 3 n_src) in the groups of λ0, λ1, λ2 of every
    source (group moment · n_src + source; weights 1, ω, ω² in the column's source)."""
    out = []
    for b, s in zip(blocks, sources, strict=True):
        g = np.zeros((b.m, 3, n_src))
        g[:, 0, s], g[:, 1, s], g[:, 2, s] = 1.0, b.omega, b.omega**2
        out.append(g.reshape(b.m, 3 * n_src))
    return out


def accumulate_groups(
    sys_: CoupledSystem,
    blocks: list[Any],
    groups: list[Any],
    sw: Any,
    times: Any,
    n_out: int,
    progress: Callable[[int, int], None] | None = None,
    dtype: Any = np.float64,
    share: tuple[OperatorRing, int] | None = None,
) -> tuple[Any, Any]:
    """Integrate ``blocks`` (plus the optional self-weight column ``sw``) and accumulate, at
    every step, G_g = Σ_c groups[c, g] |ỹ_c|² for every output: returns (G (n_g, n_t, n_out)
    of ``dtype``, mean (n_t, n_out) | None).

    ``groups[i]`` (m_i, n_g) weighs block i's columns in each group (a spectral moment of a
    source, a frequency band's share, an error estimate:
    :mod:`vbipem.solvers.sizing.auto_frequencies`). Sparse group matrices (one band per column) are
    applied as such. ``share`` = (ring, worker): this process is that worker of a split run sharing
    the per-step operators.
    """
    import scipy.sparse as sp

    gmat = np.concatenate(groups, axis=0) if groups else np.zeros((0, 0))
    n_g = gmat.shape[1]
    m = gmat.shape[0]
    acc = np.zeros((n_g, times.size, n_out), dtype=dtype)
    mean = np.zeros((times.size, n_out)) if sw is not None else None
    eng = Engine(sys_, [*blocks, *([sw] if sw is not None else [])])
    eng.operator_share = share
    # complex outputs are squared as real views (re, im interleaved): each row doubled
    g2 = np.repeat(gmat, 2, axis=0) if eng.complex else gmat
    dense = np.count_nonzero(g2) > 0.25 * g2.size or n_g <= 24
    g_op: Any = g2 if dense else sp.csr_matrix(g2.T)

    def reduce(k: int, Y: Any) -> None:
        if mean is not None:
            mean[k] = Y[:, -1].real
        if eng.complex:
            sq = np.square(np.ascontiguousarray(Y).view(np.float64)[:, : 2 * m])
        else:
            sq = np.square(Y[:, :m])
        acc[:, k, :] = (sq @ g_op).T if dense else g_op @ sq.T

    total = times.size - 1
    t_loop = _time.perf_counter()

    def cb(k: int) -> None:
        if progress is not None:
            progress(k, total)
        if k % max(total // 10, 1) == 0:
            el = _time.perf_counter() - t_loop
            log.info("PEM step %d/%d, %.1f s, %.2f s/step", k, total, el, el / k)

    eng.run(times, reduce, progress=cb, steps=_run_in_stages(total, sys_.case))
    return acc, mean


#: seconds a long stage goes on before the next tenth of it is reported
STAGE_REPORT_S = 5.0


def _run_in_stages(window: int, case: Any) -> Callable[[int, int], None]:
    """A ``steps(i, n)`` callback of :meth:`Engine.run` that logs the run-in (the n − window
    steps before t = 0, which the window's progress does not count) as a stage: its start,
    and the tenths reached once it has gone on for :data:`STAGE_REPORT_S` since the last
    line."""
    t0 = _time.perf_counter()
    last = [-1, t0]

    def steps(i: int, n: int) -> None:
        k0 = n - window
        if i > k0:
            return
        tenth, now = (10 * (i - 1)) // k0, _time.perf_counter()
        if tenth == 0 and last[0] < 0:
            stage.info("run-in: %d steps before t = 0 (%s)", k0, describe_run_in(case))
            last[0] = 0
        elif tenth > last[0] and now - last[1] >= STAGE_REPORT_S:
            stage.info("run-in: %d %% of %d steps, %.0f s so far", 10 * tenth, k0, now - t0)
            last[:] = [tenth, now]

    return steps


@dataclass(frozen=True)
class _SplitRun:
    """The work of a split run: worker j's blocks and groups (the self-weight column with
    worker 0), handed to the forked workers by inheritance (never pickled)."""

    system: CoupledSystem
    blocks: list[list[Any]]
    groups: list[list[Any]]
    sw: Any
    times: Any
    n_out: int
    dtype: Any
    counter: Any
    ring: OperatorRing | None

    def worker(self, j: int) -> tuple[Any, Any]:
        """Worker j's sums (:func:`accumulate_groups`); worker 0 reports the steps."""
        counter = self.counter

        def tick(k: int, total: int) -> None:
            if j == 0:
                counter.value = k

        return accumulate_groups(
            self.system,
            self.blocks[j],
            self.groups[j],
            self.sw if j == 0 else None,
            self.times,
            self.n_out,
            tick,
            self.dtype,
            None if self.ring is None else (self.ring, j),
        )


def accumulate_split(
    sys_: CoupledSystem,
    blocks: list[Any],
    groups: list[Any],
    sw: Any,
    times: Any,
    n_out: int,
    workers: int,
    progress: Callable[[int, int], None] | None,
    dtype: Any = np.float64,
) -> tuple[Any, Any]:
    """:func:`accumulate_groups`, the columns split over ``workers`` forked processes.

    The columns are independent right-hand sides of one operator, so the group sums of a
    split run are sums of the parts (exactly, up to round-off). Columns are dealt
    round-robin so that every worker gets every source and frequency range. Where every
    worker integrates the same steps the per-step operator (assembly, inverse) is computed
    once between them (:func:`_operator_ring`); elsewhere each worker repeats it, which is
    what limits the speed-up (docs/performance.md).
    """
    if sys_.case.analysis.scheduler is not None:  # the columns on a Dask cluster (D-266)
        from vbipem.solvers.columns.dask_columns import accumulate_dask

        return accumulate_dask(
            accumulate_groups, sys_, blocks, groups, sw, times, n_out, progress, dtype
        )
    workers = min(workers, sum(b.m for b in blocks))
    if workers <= 1 or not fork_available():
        if workers > 1:  # pragma: no cover - non-POSIX
            log.warning("no fork start method: running PEM in one process")
        return accumulate_groups(sys_, blocks, groups, sw, times, n_out, progress, dtype)
    parts_b: list[list[Any]] = [[] for _ in range(workers)]
    parts_g: list[list[Any]] = [[] for _ in range(workers)]
    for b, g in zip(blocks, groups, strict=True):
        for j in range(workers):
            idx = np.arange(j, b.m, workers)
            if idx.size:
                parts_b[j].append(b.subset(idx))
                parts_g[j].append(g[idx])
    counter = shared_counter()
    ring = _operator_ring(sys_, parts_b, sw, times)
    run = _SplitRun(sys_, parts_b, parts_g, sw, times, n_out, dtype, counter, ring)
    total = times.size - 1
    dt = float(times[1] - times[0]) if times.size > 1 else sys_.case.analysis.dt_s
    k0 = run_in_steps(sys_.case, [*parts_b[0], *([sw] if sw is not None else [])], dt)
    if k0:  # the workers' own run-in stages are theirs, not shown
        stage.info(
            "run-in: %d steps before t = 0 (%s), in each worker", k0, describe_run_in(sys_.case)
        )
    parts = map_forked(run.worker, workers, counter, total, progress)
    acc = parts[0][0]
    for p in parts[1:]:
        acc += p[0]
    return acc, parts[0][1]


def _operator_ring(
    sys_: CoupledSystem, parts: list[list[Any]], sw: Any, times: Any
) -> OperatorRing | None:
    """A ring for the workers' per-step operators, or None where they do not share one:
    sharing is off, the step has none to share (not the residual rail's), or the workers'
    runs differ in their steps (a run-in for some only)."""
    if not SHARE_OPERATOR or not uses_trapezoid_residual(sys_) or len(parts) < 2:
        return None
    dt = float(times[1] - times[0]) if times.size > 1 else sys_.case.analysis.dt_s
    k0 = {
        run_in_steps(sys_.case, [*p, *([sw] if j == 0 and sw is not None else [])], dt)
        for j, p in enumerate(parts)
    }
    if len(k0) > 1:
        return None
    # one route for all (the ring's layout): by the largest part's real columns
    columns = 2 * max(sum(b.m for b in p) for p in parts)
    ring = OperatorRing(len(parts), operator_layout(sys_, factored_route(sys_, columns)))
    log.info("workers share the per-step operator (%.1f MiB of slots)", ring.nbytes / 2**20)
    return ring

"""Pseudo-excitation method (paper §3, Eqs. 33–61).

All frequencies of all sources advance together as the columns of one block through the
integrator; after every step the variance of each output is accumulated per source as
Σ_columns |ỹ|² (the quadrature weights are folded into the pseudo-excitation amplitudes), with
the spectral moments λ0, λ1, λ2 (weights 1, ω, ω²). Nothing is stored per (ω, t, DOF).
"""

from __future__ import annotations

import logging
import time as _time
from collections.abc import Callable
from typing import Any

import numpy as np
import xarray as xr

from vbipem.config import Case
from vbipem.coupling.system import CoupledSystem, require_same_model, with_case
from vbipem.forked import fork_available, map_forked, shared_counter
from vbipem.response.first_passage import add_safety, layout_means
from vbipem.response.outputs import output_layout
from vbipem.solvers.deterministic import self_weight_block
from vbipem.solvers.engine import Engine, time_grid
from vbipem.solvers.excitation_blocks import make_seismic_block, make_track_blocks
from vbipem.solvers.results import build_dataset
from vbipem.solvers.step import build_system, prepare

log = logging.getLogger(__name__)


def pem_blocks(case: Case, system: CoupledSystem) -> tuple[list[Any], list[Any]]:
    """The track (wheel) and seismic (ground) pseudo-excitation blocks of a case."""
    nf = case.analysis.n_frequencies
    wheel: list[Any] = []
    ground: list[Any] = []
    if "track" in case.analysis.sources and system.n_wheelsets:
        kin = system.kinematics.with_window(case)  # the system's object for its own case
        wheel = list(make_track_blocks(case, kin, nf, case.analysis.track_grid))
    if "seismic" in case.analysis.sources and case.seismic.intensity != "0":
        ground = [make_seismic_block(case, system.structure.x_supports, nf)]
    return wheel, ground


def run_pem(
    case: Case,
    system: CoupledSystem | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> xr.Dataset:
    """Time-dependent standard deviations of every output by PEM.

    Parameters
    ----------
    case
        The case (``analysis.sources`` chooses the random sources).
    system
        A prebuilt coupled system of the same case (optional, saves the modal analysis).
    progress
        Optional ``progress(done, total)`` callback over time steps.

    Returns
    -------
    xarray.Dataset
        The result schema (docs/result-files.md): SDs (time × span/car/wheelset), plus
        per-source spectral moments.
    """
    t0 = _time.perf_counter()
    if system is not None:  # the step's constants stay with the caller's system for reuse
        require_same_model(system, case)
        sys_ = with_case(prepare(system, case.analysis.dt_s), case)
    else:
        sys_ = build_system(case)
    t_build = _time.perf_counter() - t0
    wheel, ground = pem_blocks(case, sys_)
    blocks = [*wheel, *ground]
    times = time_grid(sys_)
    names = [b.name for b in blocks]
    layout = output_layout(
        case.bridge.n_spans, len(sys_.train.body_vertical_v_index), sys_.n_wheelsets
    )
    n_out = layout.size
    # the deterministic mean (self-weight response) rides along as one real column
    sw = self_weight_block(case, sys_) if blocks else None
    n_columns = sum(b.m for b in blocks)
    lam = np.zeros((3, len(blocks), times.size, n_out))
    mean: Any = None
    if blocks:
        workers = min(case.analysis.workers, n_columns)
        log.info(
            "PEM: %d columns (%s), %d steps, %d worker(s)",
            n_columns,
            ", ".join(names),
            times.size - 1,
            workers,
        )
        if workers > 1:
            lam, mean = _accumulate_parallel(sys_, blocks, sw, times, n_out, workers, progress)
        else:
            lam, mean = accumulate(
                sys_, blocks, list(range(len(blocks))), sw, times, n_out, progress
            )
    wall = _time.perf_counter() - t0
    ds = build_dataset(
        case,
        sys_,
        times,
        names,
        lam[0],
        lam,
        method="pem",
        extra_attrs={
            "n_frequencies": case.analysis.n_frequencies,
            "n_columns": int(n_columns),
            "workers": int(min(case.analysis.workers, max(n_columns, 1))),
            "wall_time_s": wall,
            "build_time_s": t_build,
        },
        layout=layout,
    )
    if "wheel_left_load_lambda2" in ds:  # first-passage running safety (response.first_passage)
        ds = add_safety(ds, case, mean=None if mean is None else layout_means(mean, layout))
    return ds


def accumulate(
    sys_: CoupledSystem,
    blocks: list[Any],
    sources: list[int],
    sw: Any,
    times: Any,
    n_out: int,
    progress: Callable[[int, int], None] | None = None,
    n_sources: int | None = None,
) -> tuple[Any, Any]:
    """Integrate ``blocks`` (plus the optional self-weight column ``sw``) and accumulate
    λ0, λ1, λ2 per source: returns (lam (3, n_sources, n_t, n_out), mean (n_t, n_out) | None).

    ``sources[i]`` is the source index of ``blocks[i]`` (several blocks may share one when a
    source is split over workers).
    """
    n_src = n_sources if n_sources is not None else len(blocks)
    lam = np.zeros((3, n_src, times.size, n_out))
    mean = np.zeros((times.size, n_out)) if sw is not None else None
    eng = Engine(sys_, [*blocks, *([sw] if sw is not None else [])])
    # column → source indicator, weighted by ω^0, ω^1, ω^2
    om = np.concatenate([b.omega for b in blocks])
    src = np.concatenate([np.full(b.m, sources[i]) for i, b in enumerate(blocks)])
    ind = np.zeros((om.size, n_src))
    ind[np.arange(om.size), src] = 1.0
    # (m, 3 n_src): λ_c of source s at column c n_src + s; one product per step. Complex
    # outputs are squared as real views (re, im interleaved), so each weight row is doubled.
    weights = np.stack([ind, ind * om[:, None], ind * (om**2)[:, None]], axis=1)
    weights = weights.reshape(om.size, 3 * n_src)
    w2 = np.repeat(weights, 2, axis=0)
    m = om.size

    def reduce(k: int, Y: Any) -> None:
        if mean is not None:
            mean[k] = Y[:, -1].real
        if np.iscomplexobj(Y):
            yr = np.ascontiguousarray(Y).view(np.float64)[:, : 2 * m]
            lam_k = np.square(yr) @ w2
        else:
            lam_k = np.square(Y[:, :m]) @ weights
        lam[:, :, k, :] = lam_k.reshape(-1, 3, n_src).transpose(1, 2, 0)

    total = times.size - 1
    t_loop = _time.perf_counter()

    def cb(k: int) -> None:
        if progress is not None:
            progress(k, total)
        if k % max(total // 10, 1) == 0:
            el = _time.perf_counter() - t_loop
            log.info("PEM step %d/%d, %.1f s, %.2f s/step", k, total, el, el / k)

    eng.run(times, reduce, progress=cb)
    return lam, mean


#: the work of a parallel run, inherited by forked workers (never pickled)
_JOB: dict[str, Any] = {}


def _worker(j: int) -> tuple[Any, Any]:
    job = _JOB
    counter = job["counter"]

    def tick(k: int, total: int) -> None:
        if j == 0:
            counter.value = k

    return accumulate(
        job["system"],
        job["groups"][j],
        job["sources"][j],
        job["sw"] if j == 0 else None,
        job["times"],
        job["n_out"],
        tick,
        n_sources=job["n_sources"],
    )


def _accumulate_parallel(
    sys_: CoupledSystem,
    blocks: list[Any],
    sw: Any,
    times: Any,
    n_out: int,
    workers: int,
    progress: Callable[[int, int], None] | None,
) -> tuple[Any, Any]:
    """Split every source's columns over ``workers`` forked processes and add their moments.

    The columns are independent right-hand sides of one operator, so the moments of a split
    run are sums of the parts (exactly, up to round-off); each worker repeats the per-step
    operator work (assembly, inverse), which is what limits the speed-up (docs/performance.md).
    Columns are dealt round-robin so that every worker gets every source and frequency range.
    """
    if not fork_available():  # pragma: no cover - non-POSIX
        log.warning("no fork start method: running PEM in one process")
        return accumulate(sys_, blocks, list(range(len(blocks))), sw, times, n_out, progress)
    groups: list[list[Any]] = [[] for _ in range(workers)]
    sources: list[list[int]] = [[] for _ in range(workers)]
    for i, b in enumerate(blocks):
        for j in range(workers):
            idx = np.arange(j, b.m, workers)
            if idx.size:
                groups[j].append(b.subset(idx))
                sources[j].append(i)
    counter = shared_counter()
    _JOB.update(
        system=sys_,
        groups=groups,
        sources=sources,
        sw=sw,
        times=times,
        n_out=n_out,
        n_sources=len(blocks),
        counter=counter,
    )
    total = times.size - 1
    try:
        parts = map_forked(_worker, workers, counter, total, progress)
    finally:
        _JOB.clear()
    lam = sum(p[0] for p in parts)
    return lam, parts[0][1]

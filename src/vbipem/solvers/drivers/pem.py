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
from vbipem.forked import resolve_workers
from vbipem.response.first_passage import add_safety, layout_means
from vbipem.response.outputs import case_layout
from vbipem.response.results import build_dataset
from vbipem.solvers.blocks.source_blocks import make_seismic_block, make_track_blocks
from vbipem.solvers.columns.accumulate import accumulate_split, moment_groups
from vbipem.solvers.columns.dask_columns import reach_cluster
from vbipem.solvers.columns.engine import time_grid
from vbipem.solvers.drivers.deterministic import self_weight_block
from vbipem.solvers.integration.modal_trapezoid import prepare, prepared_system
from vbipem.solvers.sizing.auto_frequencies import pilot_blocks, run_auto, sources_of
from vbipem.solvers.sizing.frequency_rule import FixedCounts, fixed_counts

log = logging.getLogger(__name__)


def pem_blocks(
    case: Case, system: CoupledSystem, counts: FixedCounts | None = None
) -> tuple[list[Any], list[Any]]:
    """The track (wheel) and seismic (ground) pseudo-excitation blocks of a case (for
    ``n_frequencies = "auto"``: those of the first pass); a fixed count per source as
    :func:`vbipem.solvers.sizing.frequency_rule.fixed_counts` gives it (``counts``, if made)."""
    nf = case.analysis.n_frequencies
    if nf == "auto":
        return pilot_blocks(case, system)
    if counts is None:
        counts = fixed_counts(case, system, time_grid(system), log_warnings=False)
    wheel: list[Any] = []
    ground: list[Any] = []
    if "track" in case.analysis.sources and system.n_wheelsets:
        kin = system.kinematics.with_window(case)  # the system's object for its own case
        n = counts.used["track"]
        wheel = list(make_track_blocks(case, kin, n, case.analysis.track_grid))
    if "seismic" in case.analysis.sources and case.seismic.intensity != "0":
        n = counts.used["seismic"]
        ground = [make_seismic_block(case, system.structure.x_supports, n)]
    return wheel, ground


def pem_driver(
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
    reach_cluster(case)  # a scheduler's bad address fails before the build (D-266)
    if system is not None:  # the step's constants stay with the caller's system for reuse
        require_same_model(system, case)
        sys_ = with_case(prepare(system, case.analysis.dt_s), case)
    else:
        sys_ = prepared_system(case)
    t_build = _time.perf_counter() - t0
    blocks: list[Any] = []
    times = time_grid(sys_)
    counts: FixedCounts | None = None
    if case.analysis.n_frequencies == "auto":
        sources = sources_of(case, sys_)
        names = [s.name for s in sources]
    else:
        sources = []
        counts = fixed_counts(case, sys_, times)
        wheel, ground = pem_blocks(case, sys_, counts)
        blocks = [*wheel, *ground]
        names = [b.name for b in blocks]
    layout = case_layout(case, sys_)
    n_out = layout.size
    # the deterministic mean (self-weight response) rides along as one real column
    sw = self_weight_block(case, sys_) if names else None
    n_columns = sum(b.m for b in blocks)
    lam = np.zeros((3, len(names), times.size, n_out))
    mean: Any = None
    extra: dict[str, Any] = {"n_frequencies": case.analysis.n_frequencies}
    if counts is not None:  # the fixed grid's counts and the rule's (decisions.md D-63)
        extra.update(counts.attrs(names))
    if sources:
        res = run_auto(case, sys_, sw, times, n_out, progress, sources)
        lam, mean, n_columns = res.lam, res.mean, res.n_columns
        extra.update(res.attrs())
    elif blocks:
        lam, mean = _fixed_grid(case, sys_, blocks, sw, times, n_out, progress)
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
            **extra,
            "n_columns": int(n_columns),
            "workers": int(min(resolve_workers(case.analysis.workers), max(n_columns, 1))),
            "wall_time_s": wall,
            "build_time_s": t_build,
        },
        layout=layout,
    )
    if "wheel_left_load_lambda2" in ds:  # first-passage running safety (response.first_passage)
        ds = add_safety(ds, case, mean=None if mean is None else layout_means(mean, layout))
    return ds


def _fixed_grid(
    case: Case,
    sys_: CoupledSystem,
    blocks: list[Any],
    sw: Any,
    times: Any,
    n_out: int,
    progress: Callable[[int, int], None] | None,
) -> tuple[Any, Any]:
    """λ0, λ1, λ2 (3, n_src, n_t, n_out) and the mean of one pass over fixed grids."""
    n_columns = sum(b.m for b in blocks)
    workers = min(resolve_workers(case.analysis.workers), n_columns)
    log.info(
        "PEM: %d columns (%s), %d steps, %d worker(s)",
        n_columns,
        ", ".join(b.name for b in blocks),
        times.size - 1,
        workers,
    )
    n_src = len(blocks)
    groups = moment_groups(blocks, list(range(n_src)), n_src)
    acc, mean = accumulate_split(sys_, blocks, groups, sw, times, n_out, workers, progress)
    return acc.reshape(3, n_src, times.size, n_out), mean

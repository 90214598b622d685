"""Monte-Carlo method on the same model and integrator as PEM (paper §4.1).

Every sample is a real column of the block integrator: a ground-motion history at every
support and/or irregularity profiles along the track read by every wheelset at its position,
both drawn by the trigonometric series of Eq. 62 (:mod:`vbipem.excitation.samples`, with the
coherency model's pseudo vectors, wave-passage lags and modulation for the ground). Samples
advance in blocks; per time step the sum and the sum of squares of every output are
accumulated, so memory does not grow with the sample count. Sample i is drawn from its own
generator spawned from ``SeedSequence(seed)``: results do not depend on the block size.
"""

from __future__ import annotations

import logging
import math
import time as _time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from vbipem.config import Case
from vbipem.coupling.directions import seismic_directions
from vbipem.coupling.system import CoupledSystem, require_same_model, with_case
from vbipem.excitation import make_coherency_model
from vbipem.excitation.samples import (
    DEFAULT_N_TERMS,
    profile_grid,
    support_histories,
    track_profiles,
)
from vbipem.excitation.track import band_from_wavelengths
from vbipem.forked import fork_available, map_forked, resolve_workers, shared_counter
from vbipem.kinematics import rail_kernel_reach_m
from vbipem.response.outputs import OUTPUTS, OutputLayout, case_layout
from vbipem.response.results import build_dataset
from vbipem.solvers.blocks.source_blocks import (
    component_amplitudes,
    component_factor,
    seismic_psd_ref,
    track_spectrum,
    wave_path,
)
from vbipem.solvers.columns.engine import Engine, time_grid
from vbipem.solvers.drivers.deterministic import GroundHistories, TrackProfiles, _Merged
from vbipem.solvers.integration.modal_trapezoid import prepare, prepared_system

log = logging.getLogger(__name__)

Array = NDArray[np.float64]

#: harmonics of every sampled component (the Eq. 62 series, D-6)
DEFAULT_TERMS = DEFAULT_N_TERMS


def sample_rngs(seed: int, n: int) -> list[np.random.Generator]:
    """One generator per sample, spawned from ``SeedSequence(seed)`` (D-6): sample k is the
    same whatever the block size or the number of samples drawn after it."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]


def seismic_histories(
    case: Case,
    x_supports: Array,
    times: Array,
    rngs: list[np.random.Generator],
    n_terms: int = DEFAULT_TERMS,
) -> tuple[Array, Array, Array]:
    """Ground motions (m, m/s, m/s²) of the case at every support and component, each
    (n_g, n_t, m): :func:`vbipem.excitation.samples.support_histories` (Eq. 62 with the
    two-sided amplitude 2√(S Δω), the coherency model's pseudo vectors, the modulation
    g(t − t0 − τ_j) of Eq. 4, and velocity and displacement built as
    ``seismic.ground_motion`` says: numerical integrals of the baseline-corrected
    acceleration (``"consistent"``, D-37) or the term-by-term integrals times the same g of
    Eqs. 43–44 (``"paper"``), as PEM builds them). Rows: n_b per seismic component
    (``seismic.direction``), direction-major; the components get the cross-covariance
    (L Lᵀ)_de of PEM through :func:`~vbipem.solvers.blocks.source_blocks.component_factor` and
    :func:`~vbipem.solvers.blocks.source_blocks.component_amplitudes`."""
    s = case.seismic
    model = make_coherency_model(s.coherency, v_app=s.v_app_m_s, **s.coherency_params)
    xi, start = wave_path(case, x_supports)
    return support_histories(
        seismic_psd_ref(case).psd,
        model,
        xi,
        times,
        rngs,
        s.band_rad_s,
        start=start,
        tb=s.tb_s,
        tc=s.tc_s,
        c=s.c,
        factor=component_factor(case),
        amplitudes=lambda omega: component_amplitudes(case, omega),
        eigen_tolerance=s.eigen_tolerance,
        n_terms=n_terms,
        ground_motion=s.ground_motion,
    )


def sample_block(
    case: Case,
    system: CoupledSystem,
    times: Array,
    rngs: list[np.random.Generator],
    n_terms: int = DEFAULT_TERMS,
) -> Any:
    """The excitation of a block of samples (one generator per sample), as an engine block."""
    m = len(rngs)
    parts: list[Any] = []
    sources = case.analysis.sources
    if "track" in sources and system.n_wheelsets:
        irr = case.track.irregularity
        spec = track_spectrum(case)
        band = band_from_wavelengths(*irr.wavelength_m)
        kin = system.kinematics.with_window(case)  # the system's object for its own case
        x_lo, h, n_x = profile_grid(
            np.asarray(kin.x_w0), kin.speed_m_s, kin.t_start_s, float(times[-1]),
            irr.wavelength_m[0],
        )  # fmt: skip
        x = np.asarray(x_lo + h * np.arange(n_x), dtype=np.float64)
        prof: dict[str, tuple[Array, Array, Array]] = {
            comp: track_profiles(spec, comp, x_lo, h, n_x, band, rngs, n_terms)
            for comp in irr.components
        }
        parts.append(TrackProfiles(x, prof, kin, system.gauge))
    if "seismic" in sources and case.seismic.intensity != "0":
        grid = _ground_grid(case, times)
        disp, vel, acc = seismic_histories(case, system.structure.x_supports, grid, rngs, n_terms)
        dirs = seismic_directions(case)
        dt = float(times[1] - times[0])
        parts.append(GroundHistories(dt, disp, vel, acc, directions=dirs, t0=float(times[0])))
    return _Merged(parts, m)


def _ground_grid(case: Case, times: Array) -> Array:
    """The time grid of the support histories: the analysis window, extended past its end by
    the longest wave-passage delay across an approach where its ground moves at its own
    arrival time (the approach ground is an abutment's motion shifted in time, D-36),
    plus the reach of the rail's kernel beyond the approach (D-190)."""
    v_app = case.seismic.v_app_m_s
    if case.track.approach_ground != "travelling" or math.isinf(v_app):
        return times
    # the farthest fastener a wheelset feels lies the kernel's reach beyond it (D-190)
    extra = (max(case.approach_lengths_m()) + rail_kernel_reach_m(case)[1]) / v_app
    dt = float(times[1] - times[0])
    n_extra = int(np.ceil(extra / dt)) + 2
    return np.asarray(times[0] + dt * np.arange(times.size + n_extra), dtype=np.float64)


def _block_edges(n: int, block_size: int, checkpoints: Sequence[int]) -> list[int]:
    """Sample indices where blocks start/end: every ``block_size`` and at every checkpoint."""
    edges = set(range(0, n, max(block_size, 1))) | {n}
    edges |= {c for c in checkpoints if 0 < c < n}
    return sorted(edges)


def _block_sums(
    case: Case,
    sys_: CoupledSystem,
    times: Array,
    rngs: list[np.random.Generator],
    n_terms: int,
    start: int,
    tracker: PeakTracker | None = None,
    step: Callable[[int, int], None] | None = None,
) -> tuple[Array, Array] | None:
    """Integrate one block of samples; per time step the sum and the sum of squares of every
    output over the block's samples: (n_t, n_out) each, or ``None`` without a random source.
    ``step(i, n)`` is called after each of the n steps integrated, the run-in's included
    (:meth:`~vbipem.solvers.columns.engine.Engine.run`)."""
    blk = sample_block(case, sys_, times, rngs, n_terms)
    if not blk.blocks:
        return None
    eng = Engine(sys_, [blk])
    s1 = np.zeros((times.size, eng.layout.size))
    s2 = np.zeros_like(s1)

    def reduce(k: int, Y: Any) -> None:
        s1[k] = Y.sum(axis=1)
        s2[k] = np.einsum("om,om->o", Y, Y)
        if tracker is not None:
            tracker.update(k, Y, start)

    eng.run(times, reduce, steps=step)
    return s1, s2


@dataclass(frozen=True)
class _SampleRun:
    """The work of an MCM run: the samples' generators, the block edges (sample indices)
    and the checkpoint segment of every block; forked workers inherit it (never pickled)."""

    case: Case
    system: CoupledSystem
    times: Array
    rngs: list[np.random.Generator]
    n_terms: int
    edges: list[int]
    segment: list[int]
    tracker: PeakTracker | None


def _segment_sums(
    job: _SampleRun, j: int, workers: int, tick: Callable[[int], None]
) -> dict[int, tuple[Array, Array]]:
    """Worker j's blocks of ``job.edges`` (:func:`_deal_blocks`), their sums added per
    segment (the samples between two consecutive checkpoints): memory grows with the
    checkpoints, not the samples.

    ``tick(k)`` counts k more samples done. A block's samples advance together, so a block
    of m samples counts m·i/n samples after i of its n time steps (the run-in's included:
    the work done, in samples): the count moves with the steps however large the block."""
    edges, seg_of = job.edges, job.segment
    out: dict[int, tuple[Array, Array]] = {}
    for b in _deal_blocks(edges, workers)[j]:
        lo, hi = edges[b], edges[b + 1]
        counted = 0

        def step(i: int, n: int, m: int = hi - lo) -> None:
            nonlocal counted
            now = (m * i) // max(n, 1)
            if now > counted:
                tick(now - counted)
                counted = now

        r = _block_sums(
            job.case, job.system, job.times, job.rngs[lo:hi], job.n_terms, lo, job.tracker, step
        )
        if r is not None:
            g = seg_of[b]
            if g in out:
                out[g][0][...] += r[0]
                out[g][1][...] += r[1]
            else:
                out[g] = r
        if hi - lo > counted:
            tick(hi - lo - counted)
        log.debug("MCM: samples %d-%d done", lo, hi - 1)
    return out


def _deal_blocks(edges: Sequence[int], workers: int) -> list[list[int]]:
    """Block indices per worker, balanced by sample count: the largest blocks first, each to
    the least-loaded worker (blocks differ in size where checkpoints cut them)."""
    sizes = np.diff(np.asarray(edges))
    load = [0] * workers
    dealt: list[list[int]] = [[] for _ in range(workers)]
    for b in sorted(range(sizes.size), key=lambda i: (-sizes[i], i)):
        w = min(range(workers), key=lambda i: (load[i], i))
        dealt[w].append(b)
        load[w] += int(sizes[b])
    return [sorted(d) for d in dealt]


def _parallel_segment_sums(
    job: _SampleRun, workers: int, progress: Callable[[int, int], None] | None
) -> list[dict[int, tuple[Array, Array]]]:
    """The blocks dealt over ``workers`` forked processes by sample count; each returns its sums
    per segment, so the total equals a one-process run (up to round-off)."""
    counter = shared_counter()

    def worker(j: int) -> dict[int, tuple[Array, Array]]:
        def tick(k: int) -> None:
            with counter.get_lock():
                counter.value += k

        return _segment_sums(job, j, workers, tick)

    return map_forked(worker, workers, counter, job.edges[-1], progress)


def mcm_driver(
    case: Case,
    system: CoupledSystem | None = None,
    progress: Callable[[int, int], None] | None = None,
    block_size: int = 100,
    n_terms: int = DEFAULT_TERMS,
    peaks: bool = False,
    peak_offset: Mapping[str, Any] | None = None,
) -> xr.Dataset:
    """Ensemble standard deviations of every output by Monte Carlo.

    ``case.analysis.samples`` samples with seed ``case.analysis.seed``; every chosen source is
    sampled in the same columns (the total response). Returns the result-file schema
    (:func:`vbipem.response.results.build_dataset`) with ``method = "mcm"``; the per-source
    variance variables carry one source, ``"all"``.
    With ``peaks=True`` it also returns, per sample, the maximum and minimum over time of
    every output plus ``peak_offset`` (output name → (n_t, n) array, e.g. the self-weight
    mean; missing names: 0) as ``<name>_sample_max`` / ``<name>_sample_min``
    (sample, span/car/wheelset), for first-passage checks (:class:`PeakTracker`).
    With ``analysis.workers`` > 1 (and ``peaks=False``) the blocks are shared by forked
    processes; the result does not change.
    """
    n = case.analysis.samples
    return mcm_nested_driver(case, [n], system, progress, block_size, n_terms, peaks, peak_offset)[
        n
    ]


def mcm_nested_driver(
    case: Case,
    counts: Sequence[int],
    system: CoupledSystem | None = None,
    progress: Callable[[int, int], None] | None = None,
    block_size: int = 100,
    n_terms: int = DEFAULT_TERMS,
    peaks: bool = False,
    peak_offset: Mapping[str, Any] | None = None,
) -> dict[int, xr.Dataset]:
    """Monte Carlo with the ensemble statistics of the first N samples for every N in
    ``counts`` (the largest is the number run; ``case.analysis.samples`` is ignored).

    Sample i is the same whatever the count, so the result for N equals ``mcm_driver`` with
    ``analysis.samples = N``: one run of the largest count gives a whole convergence study.
    """
    t0 = _time.perf_counter()
    counts = sorted({int(c) for c in counts})
    if not counts or counts[0] < 2:
        raise ValueError(f"MCM sample counts must be >= 2, got {counts}")
    n = counts[-1]
    # a prebuilt system runs this case: its window, time step and run-in (with_case, D-34)
    if system is None:
        sys_ = prepared_system(case)
    else:  # the step's constants stay with the caller's system for reuse
        require_same_model(system, case)
        sys_ = with_case(prepare(system, case.analysis.dt_s), case)
    times = time_grid(sys_)
    rngs = sample_rngs(case.analysis.seed, n)
    tracker = PeakTracker.for_case(case, sys_, times, n, peak_offset) if peaks else None
    edges = _block_edges(n, block_size, counts)
    # segment of every block: index of the first checkpoint at or after the block's end
    segment = [int(np.searchsorted(counts, hi)) for hi in edges[1:]]
    job = _SampleRun(case, sys_, times, rngs, n_terms, edges, segment, tracker)
    workers = min(resolve_workers(case.analysis.workers), len(edges) - 1)
    parts: list[dict[int, tuple[Array, Array]]]
    if workers > 1 and tracker is None and fork_available():
        parts = _parallel_segment_sums(job, workers, progress)
    else:
        parts = [_segment_sums(job, 0, 1, _sample_ticker(n, progress))]
    extra = {"seed": case.analysis.seed, "wall_time_s": _time.perf_counter() - t0}
    out = _nested_datasets(case, sys_, times, counts, parts, {**extra, "n_terms": n_terms})
    if tracker is not None:
        out[n] = out[n].assign(tracker.variables())
    return out


def _sample_ticker(n: int, progress: Callable[[int, int], None] | None) -> Callable[[int], None]:
    """A callback counting samples done (:func:`_segment_sums`): reports
    ``progress(done, n)`` and logs every tenth."""
    done = 0

    def tick(k: int) -> None:
        nonlocal done
        before, done = done, done + k
        if progress is not None:
            progress(done, n)
        if (10 * done) // n > (10 * before) // n:
            log.info("MCM: %d/%d samples", done, n)

    return tick


def _nested_datasets(
    case: Case,
    sys_: CoupledSystem,
    times: Array,
    counts: Sequence[int],
    parts: Sequence[Mapping[int, tuple[Array, Array]]],
    attrs: dict[str, Any],
) -> dict[int, xr.Dataset]:
    """The result of the first N samples for every N in ``counts`` (ascending) from the
    workers' segment sums (Σy, Σy² of the samples between two counts): mean and unbiased
    variance of the samples so far."""
    n_out = case_layout(case, sys_).size
    out: dict[int, xr.Dataset] = {}
    s1 = np.zeros((times.size, n_out))
    s2 = np.zeros_like(s1)
    random = any(parts)
    for g, hi in enumerate(counts):
        for p in parts:
            if g in p:
                s1 += p[g][0]
                s2 += p[g][1]
        if random:
            mean = s1 / hi
            var = ((s2 - hi * mean**2) / (hi - 1))[None]
            names = ["all"]
        else:
            var = np.zeros((0, times.size, n_out))
            names = []
        out[hi] = build_dataset(
            case,
            sys_,
            times,
            names,
            var,
            None,
            method="mcm",
            extra_attrs={"n_samples": hi, **attrs},
        )
    return out


class PeakTracker:
    """Per-sample maximum and minimum over time of every output z(t) = y(t) + offset(t).

    Fed one step at a time with the block's outputs (n_out, m). Besides the sampled values,
    every interior discrete extremum is refined by the vertex of the parabola through it and
    its two neighbours (the peak between time steps; the correction is at most 1/8 of the
    second difference), so that the maxima approximate those of the continuous process whose
    up-crossing rate PEM's λ2 describes.

    Parameters
    ----------
    n_samples
        Total number of samples.
    layout
        Stacked output layout.
    offset
        (n_t, n_out) added to the outputs before the extremes are taken, or ``None``.
    """

    def __init__(self, n_samples: int, layout: OutputLayout, offset: Array | None = None) -> None:
        self.layout = layout
        self.hi = np.full((n_samples, layout.size), -np.inf)
        self.lo = np.full((n_samples, layout.size), np.inf)
        self.offset = offset
        self._p1: Array | None = None
        self._p2: Array | None = None

    @classmethod
    def for_case(
        cls,
        case: Case,
        system: CoupledSystem,
        times: Array,
        n_samples: int,
        offset: Mapping[str, Any] | None = None,
    ) -> PeakTracker:
        """A tracker for the outputs of ``case`` with offsets given per output group."""
        lay = case_layout(case, system)
        off = None
        if offset:
            off = np.zeros((times.size, lay.size))
            for name, arr in offset.items():
                off[:, lay.slices[name]] = np.asarray(arr, float).reshape(times.size, -1)
        return cls(n_samples, lay, off)

    def update(self, k: int, Y: Any, start: int) -> None:
        """Take step k's outputs Y (n_out, m) of samples start … start + m − 1."""
        z = np.array(np.real(Y), dtype=float).T  # (m, n_out)
        if self.offset is not None:
            z += self.offset[k][None, :]
        if k == 0:  # a new block starts
            self._p1 = self._p2 = None
        sl = slice(start, start + z.shape[0])
        hi, lo = self.hi[sl], self.lo[sl]
        np.maximum(hi, z, out=hi)
        np.minimum(lo, z, out=lo)
        if self._p1 is not None and self._p2 is not None:
            a, c, d = self._p2, self._p1, z
            curv = a - 2.0 * c + d
            safe = np.where(curv != 0.0, curv, 1.0)
            vertex = np.where(curv != 0.0, c - (d - a) ** 2 / (8.0 * safe), c)
            top = (c >= a) & (c >= d) & (curv < 0.0)
            bottom = (c <= a) & (c <= d) & (curv > 0.0)
            np.maximum(hi, np.where(top, vertex, -np.inf), out=hi)
            np.minimum(lo, np.where(bottom, vertex, np.inf), out=lo)
        self._p2, self._p1 = self._p1, z

    def variables(self) -> dict[str, Any]:
        """``<name>_sample_max`` and ``<name>_sample_min`` (sample, dim) of every output."""
        out: dict[str, Any] = {}
        for name, (dim, units, long) in OUTPUTS.items():
            sl = self.layout.slices[name]
            for key, arr, word in (("max", self.hi, "maximum"), ("min", self.lo, "minimum")):
                out[f"{name}_sample_{key}"] = (
                    ("sample", dim),
                    arr[:, sl],
                    {
                        "units": units,
                        "long_name": f"per-sample {word} over time of {long} (+ offset)",
                        "statistic": f"sample {word}",
                    },
                )
        return out

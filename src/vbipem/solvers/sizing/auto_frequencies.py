"""PEM frequencies chosen to a stated accuracy (``analysis.n_frequencies = "auto"``, D-46).

Every source integrates over a variable s in which its nodes are equally spaced: s = ln(ω/ω_lo)
up to a crossover ω*, then (ω − ω*)/ω* (:class:`FrequencyMap`). ω* = 2π/(κ T ρ) is where a
relative step ρ reaches 1/κ of the period 2π/T with which the integrand oscillates in ω for the
source's longest lag T (track: the train's length over V; seismic: the spread of the supports'
arrival lags); without lags the map is logarithmic. A step h in s is then a relative step h
below ω* (the resolution lightly damped resonances need) and a fixed step h ω* above it (the
one the lags need).

The s-range of a source is cut into bands. Band b at level L holds n0 · 3^L equal intervals,
each with its midpoint as node and weight h ω'(s) (the midpoint rule in s). Trisection keeps
every node: level L+1 holds level L's nodes (the middle thirds) and two new ones per interval,
and its weights on the old nodes are a third of level L's. So, with the weights folded into the
pseudo-excitations, a band's variance at level L+1 is A_L / 3 + (the new columns), and the
difference Δ = A_{L+1} − A_L comes out of the same pass at no extra integration.

The result is the finer sum; its error estimate is the change from the next-coarser nested
grid (every band one level down), in the norm

    ε = max over outputs o and times t of |σ_fine(t, o) − σ_coarse(t, o)| / max_t σ(t, o),

evaluated for every source's SD, σ then that source's own SD (so that a source much smaller
than the other, which a study may scale up, is held to the tolerance of itself; D-64), and
for the total, σ the SD from all sources together; each over the outputs that are not
negligible within their unit for it (:func:`counted`). All must be ≤
``analysis.frequency_tolerance``. For a rule that converges
(O(h²) for the midpoint rule, faster for the Lorentzian peaks of damped resonances) the change
from the coarser grid bounds the finer grid's error from above.

Passes: the pilot pass integrates every band at level 1 (the level-0 estimate comes with it);
each later pass refines the bands whose share of the estimate is largest, by one level, until
the tolerance is met (at most ``MAX_PASSES``). A pass is one integration of all its columns
together (all sources, all refined bands), optionally split over workers; only the per-band
sums (λ0, λ1, λ2 and Δλ0 per time and output, float32) are kept between passes.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vbipem.config import Case
from vbipem.config.limits import AUTO_PILOT_STEP
from vbipem.coupling.system import CoupledSystem
from vbipem.forked import resolve_workers
from vbipem.response.outputs import OUTPUTS, case_layout
from vbipem.solvers.blocks.source_blocks import (
    seismic_block_at,
    seismic_lag_span_s,
    track_band_rad_s,
    track_block_at,
)
from vbipem.solvers.columns.accumulate import accumulate_split
from vbipem.solvers.columns.engine import time_grid

log = logging.getLogger(__name__)

Array = NDArray[np.float64]

#: step in s of the pilot (level-1) grid: Δω/ω below the crossover
PILOT_RHO = AUTO_PILOT_STEP
#: pilot nodes per period of the longest lag above the crossover (spacing 2/3 of the period:
#: below one period, so that the pilot and its coarser estimate cannot alias a lag alike)
PILOT_KAPPA = 1.5
#: passes at most (the pilot and four refinements)
MAX_PASSES = 5
#: a band is not trisected beyond this level (n0 · 3^6 intervals)
MAX_LEVEL = 6
#: bytes the per-band sums may take (4 float32 per band, time step and output); bands per
#: source are chosen within it, between MIN_BANDS and MAX_BANDS
BAND_BYTES = 384 * 2**20
MIN_BANDS = 4
MAX_BANDS = 24
#: a band count may give this many more pilot nodes than the fewest (for more bands)
BAND_SLACK = 0.03
#: the share of its change a refined band is predicted to keep, for marking only (the estimate
#: after the pass is measured, never predicted). Past the lag window or a resonance's width a
#: trisection removes far more than the midpoint rule's O(h²) 8/9 (paper case: the refined
#: track bands kept 10⁻³–10⁻² of their change, the seismic, unresolved at the pilot, 0.12;
#: decisions.md D-46). A prediction that proves short costs a pass, not accuracy. Bands are
#: marked until the predicted estimate is MARK_TARGET × the tolerance
REFINED_SHARE = 1.0 / 27.0
MARK_TARGET = 0.5
#: outputs whose largest SD is below this fraction of the largest of their unit are left out
#: of the norm (:func:`counted`)
NEGLIGIBLE = 1e-6


@dataclass(frozen=True)
class FrequencyMap:
    """ω(s) on [0, s_hi]: ω_lo e^s up to ω_c = clip(ω*, ω_lo, ω_hi), then ω_c + (s − s_c) ω*.

    ``omega_star`` is inf for a purely logarithmic map.
    """

    low: float
    high: float
    omega_star: float

    @property
    def omega_c(self) -> float:
        return min(max(self.omega_star, self.low), self.high)

    @property
    def s_c(self) -> float:
        return math.log(self.omega_c / self.low)

    @property
    def s_hi(self) -> float:
        if math.isinf(self.omega_star):
            return self.s_c
        return self.s_c + (self.high - self.omega_c) / self.omega_star

    def omega(self, s: Array) -> Array:
        """ω (rad/s) at s."""
        s = np.asarray(s, dtype=np.float64)
        slope = self.omega_star if math.isfinite(self.omega_star) else 0.0
        log_part = self.low * np.exp(np.minimum(s, self.s_c))
        lin_part = self.omega_c + (s - self.s_c) * slope
        return np.asarray(np.where(s <= self.s_c, log_part, lin_part), dtype=np.float64)

    def derivative(self, s: Array) -> Array:
        """dω/ds (rad/s) at s."""
        s = np.asarray(s, dtype=np.float64)
        slope = self.omega_star if math.isfinite(self.omega_star) else 0.0
        return np.asarray(np.where(s <= self.s_c, self.omega(s), slope), dtype=np.float64)


def source_map(low: float, high: float, lag_s: float) -> FrequencyMap:
    """The map of a source on [low, high] rad/s whose longest lag is ``lag_s`` seconds."""
    if lag_s <= 0.0:
        return FrequencyMap(low, high, math.inf)
    return FrequencyMap(low, high, 2.0 * math.pi / (PILOT_KAPPA * lag_s * PILOT_RHO))


@dataclass
class Band:
    """One band [s0, s0 + width] of a source's s-range, at ``level`` (0: not yet integrated)."""

    s0: float
    width: float
    n0: int
    level: int = 0
    #: (4, n_t, n_out) float32: λ0, λ1, λ2 of the band at its level, and Δλ0 (its change
    #: from the level below)
    sums: Any = None
    #: max over times and outputs of |Δλ0| / max_t σ², at the last and the level before
    change: float = math.nan
    previous_change: float = math.nan
    #: Δ merged but its change not yet measured
    fresh: bool = False

    @property
    def factor(self) -> float:
        """The share of the last change Δ the band's finer sum is taken to be in error: the
        observed ratio of its last two changes (at most 1), or 1 with only one change."""
        if not (self.previous_change > 0.0 and math.isfinite(self.change)):
            return 1.0
        return min(1.0, self.change / self.previous_change)

    def intervals(self, level: int | None = None) -> int:
        return int(self.n0 * 3 ** (self.level if level is None else level))

    def pass_nodes(self) -> tuple[Array, float, Array]:
        """The nodes (s) the band's next level adds, their interval width h in s, and each
        node's weight in Δ = A_next − A_now in units of its own weight (old nodes: the
        middle thirds; their level-`now` weight is 3 × theirs at the next level)."""
        n = self.intervals(self.level + 1)
        h = self.width / n
        i = np.arange(n)
        middle = i % 3 == 1
        s = self.s0 + (i + 0.5) * h
        if self.level == 0:  # the pilot: every node, the coarse sum on the middle ones
            return s, h, np.where(middle, -2.0, 1.0)
        return s[~middle], h, np.ones(int(np.count_nonzero(~middle)))

    def merge(self, new: Any) -> None:
        """Take the pass's sums of the added nodes (4, n_t, n_out): the band moves up a level."""
        if self.level == 0:
            self.sums = new.astype(np.float32, copy=False)
        else:
            old = self.sums
            delta = new[3] - (2.0 / 3.0) * old[0]
            old[:3] *= 1.0 / 3.0
            old[:3] += new[:3]
            old[3] = delta
        self.level += 1
        self.fresh = True


@dataclass
class Source:
    """One random source: its name, frequency map, block maker and bands."""

    name: str
    fmap: FrequencyMap
    make: Callable[[Array, Array], Any]
    #: "track" (wheel inputs) or "seismic" (ground inputs)
    kind: str
    bands: list[Band] = field(default_factory=list)

    @property
    def n_frequencies(self) -> int:
        return sum(b.intervals() for b in self.bands)


def sources_of(case: Case, system: CoupledSystem) -> list[Source]:
    """The PEM sources of a case (as :func:`vbipem.solvers.drivers.pem.pem_blocks`), unbanded."""
    out: list[Source] = []
    if "track" in case.analysis.sources and system.n_wheelsets:
        kin = system.kinematics.with_window(case)
        lo, hi = track_band_rad_s(case)
        x = kin.x_w0
        lag = float(np.ptp(x)) / kin.speed_m_s if x.size > 1 else 0.0
        for comp in case.track.irregularity.components:

            def make(om: Array, w: Array, comp: str = comp) -> Any:
                return track_block_at(case, kin, comp, om, w)

            out.append(Source(f"track_{comp}", source_map(lo, hi, lag), make, "track"))
    if "seismic" in case.analysis.sources and case.seismic.intensity != "0":
        xs = system.structure.x_supports
        lo, hi = case.seismic.band_rad_s
        lag = seismic_lag_span_s(case, xs)

        def make_s(om: Array, w: Array) -> Any:
            return seismic_block_at(case, xs, om, w)

        out.append(Source("seismic", source_map(lo, hi, lag), make_s, "seismic"))
    return out


def band_count(s_hi: float, most: int) -> tuple[int, int]:
    """(bands, n0) for an s-range of ``s_hi`` with at most ``most`` bands: the pilot step
    s_hi / (3 n0 · bands) at most ``PILOT_RHO`` with the fewest pilot nodes, and among counts
    within ``BAND_SLACK`` of the fewest the most bands (finer refinement)."""
    need = s_hi / (3.0 * PILOT_RHO)  # level-0 intervals the pilot step asks for
    top = max(1, min(most, math.ceil(need)))
    options = [(n, max(1, math.ceil(need / n))) for n in range(min(MIN_BANDS, top), top + 1)]
    fewest = min(n * n0 for n, n0 in options)
    return max(o for o in options if o[0] * o[1] <= (1.0 + BAND_SLACK) * fewest)


def cut_bands(sources: list[Source], n_t: int, n_out: int) -> None:
    """Cut every source's s-range into bands within ``BAND_BYTES``; each band's pilot step is
    at most ``PILOT_RHO`` (:func:`band_count`)."""
    per_band = 16.0 * n_t * max(n_out, 1)
    n_b = int(BAND_BYTES // (per_band * max(len(sources), 1)))
    for src in sources:
        s_hi = src.fmap.s_hi
        n, n0 = band_count(s_hi, min(max(n_b, MIN_BANDS), MAX_BANDS))
        width = s_hi / n
        src.bands = [Band(k * width, width, n0) for k in range(n)]


@dataclass
class Estimate:
    """Totals and error estimates after a pass."""

    lam: Any  # (3, n_src, n_t, n_out) float64
    errors: list[float]  # per source
    total_error: float
    sig_f: Any  # (n_src, n_t, n_out)
    sig_c: Any
    smax: Any  # (n_out,): the largest total SD of every output (counted)
    #: (n_src, n_out): the largest SD of every output from each source alone (counted)
    src_max: Any = None


def counted(smax: Array, units: list[str] | None) -> Array:
    """``smax`` with the outputs the norm leaves out set to 0: those whose largest SD is below
    ``NEGLIGIBLE`` × the largest of the outputs with the same unit (``units`` per output; a
    bridge's vertical response to a lateral wave is round-off, 10⁻¹² of its lateral one)."""
    if units is None:
        return smax
    out = smax.copy()
    names = np.asarray(units)
    for u in set(units):
        rows = names == u
        out[rows & (smax < NEGLIGIBLE * smax[rows].max())] = 0.0
    return out


def estimate(
    sources: list[Source], n_t: int, n_out: int, units: list[str] | None = None
) -> Estimate:
    """The sums of every source's bands and the error norm ε (module docstring) per source and
    for the total."""
    n_src = len(sources)
    lam = np.zeros((3, n_src, n_t, n_out))
    for i, src in enumerate(sources):
        for b in src.bands:
            lam[:, i] += b.sums[:3]
    tot_f = np.sqrt(np.maximum(lam[0].sum(axis=0), 0.0))
    smax = counted(tot_f.max(axis=0), units) if n_t else np.zeros(n_out)
    scale = _inverse(smax)
    sig_f = np.sqrt(np.maximum(lam[0], 0.0))
    # each source against its own largest SD (a small source scaled up, as the intensity
    # study scales the seismic one, keeps its tolerance)
    src_max = np.zeros((n_src, n_out))
    for i in range(n_src):
        src_max[i] = counted(sig_f[i].max(axis=0), units) if n_t else 0.0
    src_scale = _inverse(src_max)
    coarse = lam[0].copy()
    for i, src in enumerate(sources):
        for b in src.bands:
            if b.fresh:  # the change just merged, measured against this pass's σ
                b.previous_change = b.change
                b.change = float(np.max(np.abs(b.sums[3]) * src_scale[i] ** 2)) if n_t else 0.0
                b.fresh = False
            coarse[i] -= b.factor * b.sums[3]
    sig_c = np.sqrt(np.maximum(coarse, 0.0))
    tot_c = np.sqrt(np.maximum(coarse.sum(axis=0), 0.0))

    def norm(a: Any, b: Any, sc: Any) -> float:
        return float(np.max(np.abs(a - b) * sc)) if a.size else 0.0

    errors = [norm(sig_f[i], sig_c[i], src_scale[i]) for i in range(n_src)]
    return Estimate(lam, errors, norm(tot_f, tot_c, scale), sig_f, sig_c, smax, src_max)


def _inverse(a: Array) -> Array:
    """1/a where a > 0, else 0."""
    return np.divide(1.0, a, out=np.zeros_like(a), where=a > 0.0)


def mark(sources: list[Source], est: Estimate, tol: float) -> list[tuple[int, int]]:
    """(source, band) pairs to refine in the next pass.

    Per source above the tolerance, the SD change the estimate is made of, band by band:
    e_b(t, o) = c_b Δ_b / ((σ_f + σ_c) σ_max) (c_b the band's :attr:`Band.factor`, σ_max the
    source's own largest SD of the output); the
    bands are taken in the order of their largest |e_b|, each refined one expected to keep
    ``REFINED_SHARE`` of it, until the predicted max |Σ_b e_b| is ``MARK_TARGET`` × tol. The
    signed sum is the estimate itself, so bands whose changes cancel are not refined for
    it; a prediction that proves short is made up by the next pass. If every source meets
    the tolerance but the total does not, each source aims at tol / n_sources.
    """
    n_src = len(sources)
    need = [i for i in range(n_src) if est.errors[i] > tol]
    target = MARK_TARGET * tol
    if not need and est.total_error > tol:
        need, target = list(range(n_src)), MARK_TARGET * tol / n_src
    out: list[tuple[int, int]] = []
    for i in need:
        denom = (est.sig_f[i] + est.sig_c[i]) * est.src_max[i][None, :]
        shares = []
        for b in sources[i].bands:
            d = b.factor * b.sums[3].astype(np.float64)
            shares.append(np.divide(d, denom, out=np.zeros_like(d), where=denom > 0.0))
        predicted = np.sum(shares, axis=0)
        order = np.argsort([-float(np.abs(g).max()) for g in shares])
        for j in order:
            if float(np.abs(predicted).max()) <= target:
                break
            if sources[i].bands[j].level >= MAX_LEVEL:
                continue
            predicted -= (1.0 - REFINED_SHARE) * shares[j]
            out.append((i, int(j)))
    return out


def pass_blocks(
    sources: list[Source], marked: list[tuple[int, int]]
) -> tuple[list[Any], list[Any], list[tuple[int, int]]]:
    """The blocks of one pass (one per source with marked bands), their group weights (m_i,
    4 n_marked: λ0, λ1, λ2 and Δλ0 of every marked band) and the order of the bands."""
    blocks: list[Any] = []
    groups: list[Any] = []
    n_g = 4 * len(marked)
    for i, src in enumerate(sources):
        mine = [(k, j) for k, (ii, j) in enumerate(marked) if ii == i]
        if not mine:
            continue
        s_all, w_all, d_all, g_all = [], [], [], []
        for k, j in mine:
            s, h, dcoef = src.bands[j].pass_nodes()
            s_all.append(s)
            w_all.append(h * src.fmap.derivative(s))
            d_all.append(dcoef)
            g_all.append(np.full(s.size, k))
        s = np.concatenate(s_all)
        om = src.fmap.omega(s)
        block = src.make(om, np.concatenate(w_all))
        per = block.m // om.size
        col_om = np.repeat(om, per)
        col_d = np.repeat(np.concatenate(d_all), per)
        col_g = np.repeat(np.concatenate(g_all), per)
        g = np.zeros((block.m, n_g))
        rows = np.arange(block.m)
        g[rows, 4 * col_g] = 1.0
        g[rows, 4 * col_g + 1] = col_om
        g[rows, 4 * col_g + 2] = col_om**2
        g[rows, 4 * col_g + 3] = col_d
        blocks.append(block)
        groups.append(g)
    return blocks, groups, marked


@dataclass
class AutoResult:
    lam: Any  # (3, n_src, n_t, n_out)
    mean: Any
    names: list[str]
    n_frequencies: list[int]
    errors: list[float]
    total_error: float
    passes: int
    columns_per_pass: list[int]
    tolerance: float

    @property
    def n_columns(self) -> int:
        """Columns integrated, all passes."""
        return sum(self.columns_per_pass)

    def attrs(self) -> dict[str, Any]:
        """The result's global attributes of the selection (docs/result-files.md)."""
        out: dict[str, Any] = {
            "frequency_tolerance": self.tolerance,
            "frequency_error_estimate": self.total_error,
            "frequency_passes": self.passes,
            "columns_per_pass": np.asarray(self.columns_per_pass, dtype=np.int64),
        }
        for name, n, e in zip(self.names, self.n_frequencies, self.errors, strict=True):
            out[f"n_frequencies_{name}"] = int(n)
            out[f"frequency_error_estimate_{name}"] = float(e)
        return out


def pilot_blocks(case: Case, system: CoupledSystem) -> tuple[list[Any], list[Any]]:
    """The track (wheel) and seismic (ground) blocks of the first pass of ``case`` (every
    band at level 1)."""
    sources = sources_of(case, system)
    n_out = case_layout(case, system).size
    cut_bands(sources, time_grid(system).size, n_out)
    marked = [(i, j) for i, s in enumerate(sources) for j in range(len(s.bands))]
    blocks = pass_blocks(sources, marked)[0]  # one per source: every source has bands
    kinds = [s.kind for s in sources]
    return (
        [b for b, k in zip(blocks, kinds, strict=True) if k == "track"],
        [b for b, k in zip(blocks, kinds, strict=True) if k == "seismic"],
    )


#: integrate(blocks, groups, first) -> (sums (n_g, n_t, n_out), mean | None): one pass
Integrate = Callable[[list[Any], list[Any], bool], tuple[Any, Any]]


def run_auto(
    case: Case,
    system: CoupledSystem,
    sw: Any,
    times: Array,
    n_out: int,
    progress: Callable[[int, int], None] | None = None,
    sources: list[Source] | None = None,
) -> AutoResult:
    """PEM with the frequencies of every source refined until ``analysis.frequency_tolerance``
    is met (module docstring): the passes of :func:`select` through the coupled system
    (``sources``: those of :func:`sources_of`, if already made)."""
    sources = sources_of(case, system) if sources is None else sources
    steps = times.size - 1
    passes = [0]

    def integrate(blocks: list[Any], groups: list[Any], first: bool) -> tuple[Any, Any]:
        done = passes[0] * steps
        passes[0] += 1

        def tick(k: int, total: int) -> None:
            if progress is not None:
                progress(done + k, done + total)

        return accumulate_split(
            system,
            blocks,
            groups,
            sw if first else None,
            times,
            n_out,
            resolve_workers(case.analysis.workers),
            tick,
            np.float32,
        )

    layout = case_layout(case, system)
    units = [""] * n_out
    for name, sl in layout.slices.items():
        units[sl] = [OUTPUTS[name][1]] * (sl.stop - sl.start)
    tol = float(case.analysis.frequency_tolerance)
    return select(sources, integrate, tol, times.size, n_out, units)


def select(
    sources: list[Source],
    integrate: Integrate,
    tol: float,
    n_t: int,
    n_out: int,
    units: list[str] | None = None,
) -> AutoResult:
    """Cut ``sources`` into bands and refine them pass by pass until the error estimate of
    every source and of the total is at most ``tol`` (or ``MAX_PASSES``); ``units`` (per
    output) lets the norm leave out negligible outputs (:func:`counted`)."""
    cut_bands(sources, n_t, n_out)
    marked = [(i, j) for i, s in enumerate(sources) for j in range(len(s.bands))]
    mean: Any = None
    columns_per_pass: list[int] = []
    est: Estimate | None = None
    passes = 0
    while marked:
        blocks, groups, order = pass_blocks(sources, marked)
        m = sum(b.m for b in blocks)
        log.info(
            "PEM frequency pass %d: %d columns in %d band(s) of %d source(s)",
            passes + 1,
            m,
            len(order),
            len(blocks),
        )
        acc, mean_p = integrate(blocks, groups, passes == 0)
        if passes == 0:
            mean = mean_p
        for k, (i, j) in enumerate(order):
            sources[i].bands[j].merge(acc[4 * k : 4 * k + 4])
        del acc
        passes += 1
        columns_per_pass.append(m)
        est = estimate(sources, n_t, n_out, units)
        log.info(
            "PEM frequency pass %d: error estimate %s, total %.2g (tolerance %.2g)",
            passes,
            ", ".join(f"{s.name} {e:.2g}" for s, e in zip(sources, est.errors, strict=True)),
            est.total_error,
            tol,
        )
        if max(est.errors, default=0.0) <= tol and est.total_error <= tol:
            break
        if passes >= MAX_PASSES:
            log.warning(
                "PEM frequencies: the error estimate %.2g is above analysis.frequency_tolerance"
                " = %.2g after %d passes; the result keeps the estimate in its attributes",
                max([est.total_error, *est.errors]),
                tol,
                passes,
            )
            break
        marked = mark(sources, est, tol)
    if est is None:
        est = estimate(sources, n_t, n_out, units)
    return AutoResult(
        lam=est.lam,
        mean=mean,
        names=[s.name for s in sources],
        n_frequencies=[s.n_frequencies for s in sources],
        errors=est.errors,
        total_error=est.total_error,
        passes=passes,
        columns_per_pass=columns_per_pass,
        tolerance=tol,
    )

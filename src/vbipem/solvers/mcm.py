"""Monte-Carlo method on the same model and integrator as PEM (paper §4.1).

Every sample is a real column of the block integrator: a ground-motion history at every
support (trigonometric series, Eq. 62, with wave-passage lags and modulation) and/or
irregularity profiles along the track read by every wheelset at its position. Samples advance
in blocks; per time step the sum and the sum of squares of every output are accumulated, so
memory does not grow with the sample count. Sample i is drawn from its own generator spawned
from ``SeedSequence(seed)``: results do not depend on the block size.
"""

from __future__ import annotations

import logging
import math
import time as _time
from collections.abc import Callable
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from vbipem.config import Case
from vbipem.coupling.system import CoupledSystem, build_system
from vbipem.excitation import make_coherency_model, modulation
from vbipem.excitation.track import band_from_wavelengths
from vbipem.response.outputs import output_layout
from vbipem.solvers.deterministic import GroundHistories, TrackProfiles, _Merged
from vbipem.solvers.engine import Engine, time_grid
from vbipem.solvers.excitation_blocks import seismic_spectrum, track_spectrum
from vbipem.solvers.results import build_dataset

log = logging.getLogger(__name__)

Array = NDArray[np.float64]

#: grid step of the irregularity profiles as a fraction of the shortest wavelength
PROFILE_STEP_PER_WAVELENGTH = 1.0 / 40.0
DEFAULT_TERMS = 2000


def _sample_rngs(seed: int, n: int) -> list[np.random.Generator]:
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]


def fft_series(
    coef: NDArray[np.complex128], w0: float, step: float, n_out: int, n_fft: int
) -> Array:
    """Evaluate Re Σ_l coef[..., l] e^{i (w0 + l Δw) s_k} at s_k = k·step, k < n_out, by FFT.

    Requires Δw·step = 2π/n_fft (the grid of the series is matched to the output grid); the
    result is the exact sum of the series, at O(n_fft log n_fft) instead of O(L n_out).
    """
    full = np.fft.ifft(coef, n=n_fft, axis=-1)[..., :n_out] * n_fft
    return np.asarray((full * np.exp(1j * w0 * step * np.arange(n_out))).real)


def _series_grid(
    band: tuple[float, float], step: float, n_terms: int, n_out: int
) -> tuple[Array, float, int]:
    """Frequencies ω_l = ω_lo + (l + ½)Δω with Δω = 2π/(N·step): N the FFT size chosen so that
    about ``n_terms`` harmonics fill the band and the period 2π/Δω exceeds the record."""
    lo, hi = band
    target = (hi - lo) / n_terms
    n_fft = max(int(np.ceil(2 * np.pi / (target * step))), 2 * n_out)
    n_fft = int(2 ** np.ceil(np.log2(n_fft)))
    dw = 2 * np.pi / (n_fft * step)
    n_l = max(int(np.floor((hi - lo) / dw)), 1)
    omega = np.asarray(lo + (np.arange(n_l) + 0.5) * dw, dtype=np.float64)
    return omega, dw, n_fft


def track_profiles(
    spectrum: Any,
    component: str,
    x0: float,
    h: float,
    n_x: int,
    band_omega: tuple[float, float],
    rngs: list[np.random.Generator],
    n_terms: int = DEFAULT_TERMS,
) -> tuple[Array, Array, Array]:
    """Irregularity samples r, r_x, r_xx (n_x, m) on x_p = x0 + p·h by the one-sided
    trigonometric series r = Σ √(2 S(Ω_l) ΔΩ) cos(Ω_l x + φ_l) (Eq. 62 in space), evaluated
    by FFT. One generator per sample draws its phases."""
    omega, dw, n_fft = _series_grid(band_omega, h, n_terms, n_x)
    amp = np.sqrt(2.0 * spectrum.psd(component, omega) * dw)
    phases = np.stack([rng.uniform(0.0, 2 * np.pi, omega.size) for rng in rngs])  # (m, L)
    base = amp * np.exp(1j * (phases + omega * x0))
    w0 = omega[0]
    r = fft_series(base, w0, h, n_x, n_fft).T
    rx = fft_series(base * (1j * omega), w0, h, n_x, n_fft).T
    rxx = fft_series(base * (-(omega**2)), w0, h, n_x, n_fft).T
    return r, rx, rxx


def seismic_histories(
    case: Case,
    x_supports: Array,
    times: Array,
    rngs: list[np.random.Generator],
    n_terms: int = DEFAULT_TERMS,
) -> tuple[Array, Array, Array]:
    """Ground motions at every support (n_b, n_t, m): Eq. 62 with the two-sided amplitude
    2√(S Δω) (conventions.md), the coherency model's pseudo-vectors (P_j = √S e^{−iωτ_j} for
    wave passage, so support j is support 1 delayed by τ_j) and the modulation
    g(t − t0 − τ_j) (Eq. 4). Velocity and displacement are the term-by-term integrals times
    the same g (the slowly-varying modulation of Eqs. 43–44, as PEM)."""
    s = case.seismic
    cp = seismic_spectrum(case)
    model = make_coherency_model(s.coherency, v_app=s.v_app_m_s)
    dt = float(times[1] - times[0])
    n_t = times.size
    omega, dw, n_fft = _series_grid(s.band_rad_s, dt, n_terms, n_t)
    p = model.pseudo_vectors(omega, x_supports, cp.psd(omega))  # (L, n_b, n_vec)
    n_vec = p.shape[2]
    phases = np.stack([rng.uniform(0.0, 2 * np.pi, (n_vec, omega.size)) for rng in rngs])
    # c[s, j, l] = 2 √Δω Σ_k P_jk(ω_l) e^{i φ_skl}
    c = 2.0 * np.sqrt(dw) * np.einsum("ljk,skl->sjl", p, np.exp(1j * phases))
    c = c * np.exp(1j * omega * times[0])
    w0 = omega[0]
    acc = fft_series(c, w0, dt, n_t, n_fft)
    vel = fft_series(c / (1j * omega), w0, dt, n_t, n_fft)
    disp = fft_series(-c / omega**2, w0, dt, n_t, n_fft)
    lags = model.lags(x_supports)
    env = modulation(times[None, :] - s.start_s - lags[:, None], s.tb_s, s.tc_s, s.c)
    d, v, a = (
        np.ascontiguousarray(np.transpose(z * env[None], (1, 2, 0))) for z in (disp, vel, acc)
    )
    return d, v, a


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
        x_w0 = system.train.x_w0
        x_lo = float(x_w0.min()) - 1.0
        x_hi = float(x_w0.max()) + system.speed * float(times[-1]) + 1.0
        h = irr.wavelength_m[0] * PROFILE_STEP_PER_WAVELENGTH
        n_x = int(np.ceil((x_hi - x_lo) / h)) + 1
        x = np.asarray(x_lo + h * np.arange(n_x), dtype=np.float64)
        prof: dict[str, tuple[Array, Array, Array]] = {
            comp: track_profiles(spec, comp, x_lo, h, n_x, band, rngs, n_terms)
            for comp in irr.components
        }
        parts.append(TrackProfiles(x, prof, system.speed, x_w0, system.gauge))
    if "seismic" in sources and case.seismic.intensity != "0":
        disp, vel, acc = seismic_histories(case, system.structure.x_supports, times, rngs, n_terms)
        parts.append(GroundHistories(float(times[1] - times[0]), disp, vel, acc))
    return _Merged(parts, m)


def run_mcm(
    case: Case,
    system: CoupledSystem | None = None,
    progress: Callable[[int, int], None] | None = None,
    block_size: int = 100,
    n_terms: int = DEFAULT_TERMS,
) -> xr.Dataset:
    """Ensemble standard deviations of every output by Monte Carlo.

    ``case.analysis.samples`` samples with seed ``case.analysis.seed``; every chosen source is
    sampled in the same columns (the total response). Returns the schema of INTERFACE.md
    with ``method = "mcm"``; the per-source variance variables carry one source, ``"all"``.
    """
    t0 = _time.perf_counter()
    sys_ = system if system is not None else build_system(case)
    times = time_grid(sys_)
    n = case.analysis.samples
    rngs = _sample_rngs(case.analysis.seed, n)
    s1: Array | None = None
    s2: Array | None = None
    done = 0
    n_blocks = math.ceil(n / block_size)
    for b in range(n_blocks):
        chunk = rngs[b * block_size : (b + 1) * block_size]
        blk = sample_block(case, sys_, times, chunk, n_terms)
        if not blk.blocks:
            break
        eng = Engine(sys_, [blk])
        if s1 is None:
            s1 = np.zeros((times.size, eng.layout.size))
            s2 = np.zeros_like(s1)
        acc1, acc2 = s1, s2

        def reduce(k: int, Y: Any, acc1: Array = acc1, acc2: Any = acc2) -> None:
            acc1[k] += Y.sum(axis=1)
            acc2[k] += np.einsum("om,om->o", Y, Y)

        eng.run(times, reduce)
        done += len(chunk)
        if progress is not None:
            progress(done, n)
        log.info("MCM: %d/%d samples", done, n)
    if s1 is None or s2 is None:  # no random source in this case: zero SDs
        n_out = output_layout(
            case.bridge.n_spans, len(sys_.train.body_vertical_v_index), sys_.n_wheelsets
        ).size
        var = np.zeros((0, times.size, n_out))
        names: list[str] = []
    else:
        mean = s1 / n
        var = ((s2 - n * mean**2) / (n - 1))[None]
        names = ["all"]
    wall = _time.perf_counter() - t0
    return build_dataset(
        case,
        sys_,
        times,
        names,
        var,
        None,
        method="mcm",
        extra_attrs={
            "n_samples": n,
            "seed": case.analysis.seed,
            "wall_time_s": wall,
            "n_terms": n_terms,
        },
    )

r"""Monte-Carlo samples of the random inputs: the trigonometric series of Eq. 62, by FFT.

Every sample of a stationary component is the series

.. math:: y(s) = \operatorname{Re}\sum_{l} c_l\,e^{\mathrm i\omega_l s},\qquad
          |c_l| = 2\sqrt{S(\omega_l)\,\Delta\omega}\ \text{(two-sided } S\text{)}
          \quad\text{or}\quad \sqrt{2\,G(\omega_l)\,\Delta\omega}\ \text{(one-sided } G\text{)},

with independent phases uniform on [0, 2π) (Eq. 62). Either way the ensemble variance is
Σ_l 2 S(ω_l) Δω, the PEM variance over the same band (decisions.md D-2). The frequencies sit
at bin centres, ω_l = ω_lo + (l + ½) Δω with Δω = 2π/(N h) for an FFT size N and the step h
of the evaluation grid (time step or track step), so that the series is evaluated exactly on
the uniform grid s_k = s_0 + k h by one FFT (:func:`fft_series`). N is a power of 2 chosen
so that about ``n_terms`` harmonics fill the band and the period 2π/Δω = N h is at least
twice the record, so that no sample repeats within it (:func:`series_grid`, D-6).

* :func:`support_histories` — ground motions at the supports (Eqs. 1–4) from the coherency
  model's pseudo vectors (S = P* Pᵀ, Eq. 15; the spectral representation of Deodatis 1996,
  decisions.md D-317), for one seismic component or several correlated ones. By default
  (``ground_motion = "consistent"``, D-37) velocity and displacement are the numerical
  integrals of the modulated acceleration over the whole motion, baseline-corrected from the
  sample itself so that they end at rest: the MCM counterpart, computed independently, of
  PEM's closed forms (:func:`vbipem.excitation.seismic.modulated_motion`). ``"paper"``: the
  term-by-term integrals of the series times the same modulation, the approximation of
  Eqs. 43–44 (D-5).
* :func:`track_profiles` — irregularity profiles r, dr/dx and d²r/dx² along the track from a
  one-sided spatial spectrum.

Random numbers: one :class:`numpy.random.Generator` per sample (one output column). Each
draws the phases of its own sample only, so a sample does not depend on the samples drawn
with it (MCM results do not depend on the block size, D-6).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from typing import Any, Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

import vbipem.excitation._checks as _checks
from vbipem.excitation.seismic import GROUND_MOTIONS, SEISMIC_BAND_PAPER, modulation
from vbipem.excitation.spectral_matrix import DEFAULT_EIGEN_TOLERANCE, CoherencyModel
from vbipem.excitation.track import TrackSpectrum

__all__ = [
    "DEFAULT_N_TERMS",
    "PROFILE_STEP_PER_WAVELENGTH",
    "RECORD_END_MODULATION",
    "cumulative_integral",
    "fft_series",
    "profile_grid",
    "series_grid",
    "support_histories",
    "track_profiles",
]

logger = logging.getLogger(__name__)

Array = NDArray[np.float64]

DEFAULT_N_TERMS: Final[int] = 2000
"""Default number of harmonics that fill the band (``n_terms``)."""

PROFILE_STEP_PER_WAVELENGTH: Final[float] = 1.0 / 40.0
"""Grid step of the irregularity profiles as a fraction of the shortest wavelength."""


def series_grid(
    band: tuple[float, float], step: float, n_terms: int, n_out: int
) -> tuple[Array, float, int]:
    """Frequencies of the series on a grid of step h: bin centres matched to an FFT (D-6).

    ω_l = ω_lo + (l + ½) Δω, l = 0 … L − 1, with Δω = 2π/(N h) and N the smallest power of 2
    with N >= 2π/(h (ω_hi − ω_lo)/n_terms) (about ``n_terms`` harmonics in the band) and
    N >= 2 n_out (the period N h is at least twice the record); L = ⌊(ω_hi − ω_lo)/Δω⌋.

    Parameters
    ----------
    band : tuple of float
        ``(ω_lo, ω_hi)``, rad/s or rad/m, 0 <= ω_lo < ω_hi, with (ω_hi − ω_lo) h <= 2π (the
        band fits below the grid's Nyquist frequency, so that L <= N).
    step : float
        Grid step h, s or m, > 0.
    n_terms : int
        Target number of harmonics, >= 1.
    n_out : int
        Number of grid points of the record, >= 1.

    Returns
    -------
    omega : numpy.ndarray
        ω_l, rad/s or rad/m, shape (L,).
    dw : float
        Δω, rad/s or rad/m.
    n_fft : int
        N.

    Raises
    ------
    ValueError
        On an invalid band, step or count, or a band wider than 2π/h.
    """
    lo, hi = _checks.band("band", band)
    h = _checks.positive("step", step)
    _checks.positive_int("n_terms", n_terms)
    _checks.positive_int("n_out", n_out)
    if (hi - lo) * h > 2 * np.pi:
        raise ValueError(
            f"band {band!r} is wider than 2π/step = {2 * np.pi / h:.6g}: the FFT grid of step "
            f"{step!r} cannot carry it"
        )
    target = (hi - lo) / n_terms
    n_fft = max(int(np.ceil(2 * np.pi / (target * h))), 2 * n_out)
    n_fft = int(2 ** np.ceil(np.log2(n_fft)))
    dw = 2 * np.pi / (n_fft * h)
    n_l = max(int(np.floor((hi - lo) / dw)), 1)
    omega = np.asarray(lo + (np.arange(n_l) + 0.5) * dw, dtype=np.float64)
    return omega, dw, n_fft


def fft_series(
    coef: NDArray[np.complex128], w0: float, step: float, n_out: int, n_fft: int
) -> Array:
    """Re Σ_l coef[..., l] e^{i (w0 + l Δw) s_k} at s_k = k·step, k < n_out, by one FFT.

    Requires Δw · step = 2π/n_fft (the grid of :func:`series_grid`); the result is then the
    exact sum of the series, at O(n_fft log n_fft) instead of O(L n_out) per row.

    Parameters
    ----------
    coef : numpy.ndarray
        Complex coefficients, shape (..., L), L <= n_fft.
    w0 : float
        Frequency of the first coefficient, rad/s or rad/m.
    step : float
        Grid step, s or m.
    n_out : int
        Number of grid points, <= n_fft.
    n_fft : int
        FFT size N.

    Returns
    -------
    numpy.ndarray
        The series at the grid points, shape (..., n_out).

    Raises
    ------
    ValueError
        If L or n_out exceeds n_fft.
    """
    if coef.shape[-1] > n_fft or n_out > n_fft:
        raise ValueError(
            f"{coef.shape[-1]} harmonics and {n_out} points need n_fft >= both, got {n_fft}"
        )
    full = np.fft.ifft(coef, n=n_fft, axis=-1)[..., :n_out] * n_fft
    return np.asarray((full * np.exp(1j * w0 * step * np.arange(n_out))).real)


def _generators(rngs: Sequence[np.random.Generator]) -> Sequence[np.random.Generator]:
    if len(rngs) == 0:
        raise ValueError("rngs must hold one numpy.random.Generator per sample, got none")
    for rng in rngs:
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rngs must be numpy.random.Generator, got {type(rng).__name__}")
    return rngs


def _uniform_grid(times: ArrayLike) -> tuple[Array, float]:
    """Times as an array and their step; the grid must be uniform with >= 2 points."""
    tt = _checks.finite_1d("times", times)
    if tt.size < 2:
        raise ValueError(f"times must hold at least 2 points, got {tt.size}")
    dt = float(tt[1] - tt[0])
    if dt <= 0.0 or np.max(np.abs(tt - (tt[0] + dt * np.arange(tt.size)))) > 1e-6 * dt:
        raise ValueError("times must be a uniform increasing grid")
    return tt, dt


def support_histories(
    psd: Callable[[Array], ArrayLike],
    model: CoherencyModel,
    x_supports: ArrayLike,
    times: ArrayLike,
    rngs: Sequence[np.random.Generator],
    band: tuple[float, float] = SEISMIC_BAND_PAPER,
    *,
    start: float = 0.0,
    tb: float = 0.5,
    tc: float = 5.5,
    c: float = 0.45,
    factor: Array | None = None,
    amplitudes: Callable[[Array], Array] | None = None,
    eigen_tolerance: float = DEFAULT_EIGEN_TOLERANCE,
    n_terms: int = DEFAULT_N_TERMS,
    ground_motion: str = "consistent",
) -> tuple[Array, Array, Array]:
    r"""Ground displacement, velocity and acceleration samples at the supports (Eqs. 1–4, 62).

    Acceleration: g(t − t_0 − τ_j) times the series of :func:`_series_coefficients`.
    ``ground_motion = "consistent"`` (D-37): integrated numerically over the whole motion
    (:func:`_record_grid`) and baseline-corrected, a_c = ü − β g − γ s g with β, γ of each
    sample and row bringing velocity and displacement back to zero
    (:func:`_baseline_corrected`). ``"paper"``: every harmonic divided by iω and −ω²
    before the same g (Eqs. 43–44, D-5).

    Parameters
    ----------
    psd, model : callable, CoherencyModel
        Two-sided auto-PSD S(ω), m² s⁻³, vectorised; the coherency model (with its lags).
    x_supports, times : array_like
        Support coordinates x_j, m, (n_b,), support 1 first; uniform times, s, (n_t >= 2,).
    rngs : sequence of numpy.random.Generator
        One per sample (m samples); generator s draws the phases of sample s in one call.
    band : tuple of float
        ``(ω_lo, ω_hi)``, rad/s. Default (0.2π, 100π) (paper case).
    start, tb, tc, c : float
        Arrival t_0 at support 1 (s); Eq. 3's t_b, t_c, c (s, s, 1/s; t_b, c > 0 if consistent).
    factor, amplitudes, eigen_tolerance, n_terms
        As :func:`_series_coefficients`; harmonics in the band (:func:`series_grid`).
    ground_motion : {"consistent", "paper"}
        The displacement–velocity construction (``seismic.ground_motion``).

    Returns
    -------
    tuple of numpy.ndarray
        (u_g, u̇_g, ü_g), m, m/s, m/s², each (n_dirs · n_b, n_t, m), component-major rows.

    Raises
    ------
    ValueError
        On a bad grid, band, shape or ``ground_motion`` (or t_b, c <= 0 if consistent);
        TypeError if ``rngs`` holds a non-Generator.
    """
    x = _checks.finite_1d("x_supports", x_supports)
    tt, dt = _uniform_grid(times)
    gens = _generators(rngs)
    _checks.one_of("ground_motion", ground_motion, GROUND_MOTIONS)
    delay = np.tile(model.lags(x), 1 if factor is None else np.shape(factor)[0])
    rec = _record_grid(tt, dt, start, delay, tb, tc, c) if ground_motion == "consistent" else None
    grid = tt if rec is None else rec[0]
    omega, dw, n_fft = series_grid(band, dt, n_terms, grid.size)
    coef = _series_coefficients(psd, model, x, omega, dw, gens, factor, amplitudes, eigen_tolerance)
    coef = coef * np.exp(1j * omega * grid[0])
    acc = fft_series(coef, omega[0], dt, grid.size, n_fft)
    env = modulation(grid[None, :] - start - delay[:, None], tb, tc, c)
    if rec is None:
        vel = fft_series(coef / (1j * omega), omega[0], dt, tt.size, n_fft)
        disp = fft_series(-coef / omega**2, omega[0], dt, tt.size, n_fft)
        motion = (disp * env[None], vel * env[None], acc * env[None])
    else:  # the correction shapes g and s g (s = t − t_0 − τ_r, zero before the arrival)
        shape2 = np.maximum(grid[None, :] - start - delay[:, None], 0.0) * env
        motion = _baseline_corrected(acc * env[None], env, shape2, dt, rec[2], rec[1], tt.size)
    logger.debug(
        "support histories (%s): %d samples, %d rows, %d times (%d synthesized), %d harmonics",
        *(ground_motion, len(gens), acc.shape[1], tt.size, grid.size, omega.size),
    )
    d_, v_, a_ = (np.ascontiguousarray(np.transpose(z, (1, 2, 0))) for z in motion)
    return d_, v_, a_


def _series_coefficients(
    psd: Callable[[Array], ArrayLike],
    model: CoherencyModel,
    x: Array,
    omega: Array,
    dw: float,
    gens: Sequence[np.random.Generator],
    factor: Array | None,
    amplitudes: Callable[[Array], Array] | None,
    eigen_tolerance: float,
) -> NDArray[np.complex128]:
    r"""coef[s, d·n_b + j, l] = 2 √Δω a_d(ω_l) Σ_c L_dc Σ_k P_jk(ω_l) e^{iφ_sckl} (Eq. 62).

    P: the pseudo vectors of ``model`` for the auto-PSD S (S = P* Pᵀ; P_j = √S e^{−iωτ_j}
    for wave passage), truncated at ``eigen_tolerance`` (:meth:`CoherencyModel.pseudo_vectors`);
    L = ``factor``, (n_dirs, n_sets), the lower Cholesky factor of the components'
    correlation matrix (default ``[[1]]``, one component); a_d = ``amplitudes(ω)`` =
    √(S_d/S), (n_dirs, L) (default 1); φ independent and uniform on [0, 2π): generator s
    draws those of sample s, shape (n_sets, n_vec, L), in one call.
    """
    p = model.pseudo_vectors(omega, x, psd(omega), tol=eigen_tolerance)
    n_vec = p.shape[2]
    fac = np.ones((1, 1)) if factor is None else np.asarray(factor, dtype=np.float64)
    if fac.ndim != 2:
        raise ValueError(f"factor must have shape (n_dirs, n_sets), got {fac.shape}")
    n_dirs, n_sets = fac.shape
    amp = np.ones((n_dirs, omega.size)) if amplitudes is None else amplitudes(omega)
    if amp.shape != (n_dirs, omega.size):
        raise ValueError(f"amplitudes must return shape {(n_dirs, omega.size)}, got {amp.shape}")
    phases = np.stack([rng.uniform(0.0, 2 * np.pi, (n_sets, n_vec, omega.size)) for rng in gens])
    # e[c][s, j, l] = Σ_k P_jk(ω_l) e^{i φ_sckl}
    e = [np.einsum("ljk,skl->sjl", p, np.exp(1j * phases[:, k])) for k in range(n_sets)]
    coef = np.stack(
        [
            2.0 * np.sqrt(dw) * (amp[d] * sum(fac[d, k] * e[k] for k in range(n_sets)))
            for d in range(n_dirs)
        ],
        axis=1,
    )
    logger.debug("support series: %d pseudo vectors, %d sets", n_vec, n_sets)
    return np.asarray(coef.reshape(len(gens), n_dirs * p.shape[1], omega.size))


RECORD_END_MODULATION: Final[float] = 1e-6
"""The consistent record runs on until the modulation g has decayed below this value."""


def _record_grid(
    tt: Array, dt: float, start: float, delay: Array, tb: float, tc: float, c: float
) -> tuple[Array, int, NDArray[np.intp]]:
    """The grid of the whole motion: ``tt`` extended, on its own step, back to before the
    first arrival and on until g < :data:`RECORD_END_MODULATION` at every row (delay τ_r).

    Returns the grid, the index of tt[0] in it and, per row, the index that ends the row's
    record: the same time after the row's own arrival for every row.
    """
    _checks.positive("tb", tb)
    if not (math.isfinite(c) and c > 0.0):
        raise ValueError(
            f"c must be > 0 and finite for the consistent ground motion (the record must "
            f"decay to rest), got c={c!r}"
        )
    duration = tc + math.log(1.0 / RECORD_END_MODULATION) / c
    # >= 4 points at rest before the first arrival: the interior stencils of
    # cumulative_integral reach there, the same for every row
    k0 = min(0, math.floor((start + float(np.min(delay)) - tt[0]) / dt) - 4)
    arrival = (start + delay - tt[0]) / dt
    near = np.abs(arrival - np.rint(arrival)) < 1e-6  # lags of whole steps: exact copies
    arrival = np.where(near, np.rint(arrival), np.ceil(arrival))
    ends = (arrival + math.ceil(duration / dt)).astype(np.intp) - k0
    n = max(tt.size - k0, int(np.max(ends)) + 3)  # the ends are interior points
    grid = np.asarray(tt[0] + dt * np.arange(k0, k0 + n), dtype=np.float64)
    return grid, -k0, ends


def cumulative_integral(f: NDArray[Any], h: float) -> NDArray[Any]:
    """∫ from the first point, along the last axis, of samples on a uniform grid of step h.

    Interval integrals of the cubic through four neighbours, h/24 (−f₋₁ + 13 f₀ + 13 f₁ − f₂)
    (of the quadratic through three at the two end intervals), summed: error O(h⁴) times
    the fourth derivative inside. Needs at least 3 points.
    """
    n = f.shape[-1]
    if n < 3:
        raise ValueError(f"cumulative_integral needs at least 3 points, got {n}")
    parts = np.empty((*f.shape[:-1], n - 1), dtype=f.dtype)
    parts[..., 1:-1] = (h / 24.0) * (
        -f[..., :-3] + 13.0 * f[..., 1:-2] + 13.0 * f[..., 2:-1] - f[..., 3:]
    )
    parts[..., 0] = (h / 12.0) * (5.0 * f[..., 0] + 8.0 * f[..., 1] - f[..., 2])
    parts[..., -1] = (h / 12.0) * (-f[..., -3] + 8.0 * f[..., -2] + 5.0 * f[..., -1])
    out = np.zeros_like(f)
    np.cumsum(parts, axis=-1, out=out[..., 1:])
    return out


def _baseline_corrected(
    acc: Array,
    env: Array,
    rate: Array,
    dt: float,
    ends: NDArray[np.intp],
    first: int,
    n_t: int,
) -> tuple[Array, Array, Array]:
    """(d, v, a_c) of modulated acceleration samples ``acc`` (m, rows, n) on a grid that holds
    their whole motion: a_c = acc − β g − γ r with the correction shapes g = ``env`` and
    r = ``rate`` (rows, n; s g for the consistent motion), v = ∫a_c, d = ∫v
    (:func:`cumulative_integral` from before the arrival), with β, γ of every sample and row
    solving v = d = 0 at the row's record end ``ends[row]`` for the same quadrature; zero
    before the arrival. Returned: n_t times from index ``first``."""
    keep = slice(first, first + n_t)
    a1 = cumulative_integral(acc, dt)
    a2 = cumulative_integral(a1, dt)
    g1 = cumulative_integral(env, dt)
    g2 = cumulative_integral(g1, dt)
    r1 = cumulative_integral(rate, dt)
    r2 = cumulative_integral(r1, dt)
    rows = np.arange(env.shape[0])

    def at_end(f: Array) -> Array:
        return np.asarray(f[..., rows, ends])

    # [g1 r1; g2 r2]_end [β; γ] = [a1; a2]_end, per row (the matrix) and sample
    det = at_end(g1) * at_end(r2) - at_end(r1) * at_end(g2)
    beta = ((at_end(a1) * at_end(r2) - at_end(r1) * at_end(a2)) / det)[..., None]
    gamma = ((at_end(g1) * at_end(a2) - at_end(g2) * at_end(a1)) / det)[..., None]
    moving = env[:, keep] > 0.0  # at rest until the arrival (the stencils reach one step back)
    disp = (a2[..., keep] - beta * g2[:, keep] - gamma * r2[:, keep]) * moving
    vel = (a1[..., keep] - beta * g1[:, keep] - gamma * r1[:, keep]) * moving
    acc_c = (acc[..., keep] - beta * env[:, keep] - gamma * rate[:, keep]) * moving
    return disp, vel, acc_c


def profile_grid(
    x_w0: Array, speed: float, t_start: float, t_end: float, shortest_wavelength: float
) -> tuple[float, float, int]:
    """The track grid the irregularity profiles are sampled on: first point x0, m, step h,
    m (:data:`PROFILE_STEP_PER_WAVELENGTH` of the shortest wavelength) and point count, so
    that it covers every wheelset at initial positions ``x_w0`` (m) moving at ``speed``
    (m/s) from ``t_start`` to ``t_end`` (s), with 1 m to spare at both ends."""
    x_lo = float(np.min(x_w0)) + speed * t_start - 1.0
    x_hi = float(np.max(x_w0)) + speed * t_end + 1.0
    h = shortest_wavelength * PROFILE_STEP_PER_WAVELENGTH
    return x_lo, h, int(np.ceil((x_hi - x_lo) / h)) + 1


def track_profiles(
    spectrum: TrackSpectrum,
    component: str,
    x0: float,
    h: float,
    n_x: int,
    band_omega: tuple[float, float],
    rngs: Sequence[np.random.Generator],
    n_terms: int = DEFAULT_N_TERMS,
) -> tuple[Array, Array, Array]:
    """Irregularity samples on the track grid x_p = x0 + p h (Eq. 62 in space).

    r(x) = Σ_l √(2 S(Ω_l) ΔΩ) cos(Ω_l x + φ_l) from the one-sided spatial spectrum S, and
    its term-by-term derivatives: E[r²] = Σ_l S(Ω_l) ΔΩ ≈ ∫ S dΩ, E[r_x²] ≈ ∫ Ω² S dΩ and
    E[r_xx²] ≈ ∫ Ω⁴ S dΩ over the band. At speed V, ṙ = V r_x and r̈ = V² r_xx.

    Parameters
    ----------
    spectrum : TrackSpectrum
        One-sided spatial spectrum, m²/(rad/m).
    component : str
        One of ``spectrum.components``.
    x0 : float
        First grid point, m.
    h : float
        Grid step, m, > 0, with (Ω_hi − Ω_lo) h <= 2π.
    n_x : int
        Number of grid points, >= 1.
    band_omega : tuple of float
        ``(Ω_lo, Ω_hi)``, rad/m (see :func:`~vbipem.excitation.band_from_wavelengths`).
    rngs : sequence of numpy.random.Generator
        One generator per sample; generator s draws the L phases of sample s in one call.
    n_terms : int
        Target number of harmonics in the band (:func:`series_grid`).

    Returns
    -------
    tuple of numpy.ndarray
        (r, dr/dx, d²r/dx²) in m, – and 1/m, each shape (n_x, m).

    Raises
    ------
    ValueError
        On an unknown component, an invalid band, step or count; TypeError if an entry of
        ``rngs`` is not a Generator.
    """
    spectrum._check_component(component)
    gens = _generators(rngs)
    x_start = float(x0)
    if not math.isfinite(x_start):
        raise ValueError(f"x0 must be finite, got {x0!r}")
    omega, dw, n_fft = series_grid(band_omega, h, n_terms, n_x)
    amp = np.sqrt(2.0 * spectrum.psd(component, omega) * dw)
    phases = np.stack([rng.uniform(0.0, 2 * np.pi, omega.size) for rng in gens])  # (m, L)
    base = amp * np.exp(1j * (phases + omega * x_start))
    w0 = omega[0]
    r = fft_series(base, w0, h, n_x, n_fft).T
    rx = fft_series(base * (1j * omega), w0, h, n_x, n_fft).T
    rxx = fft_series(base * (-(omega**2)), w0, h, n_x, n_fft).T
    return r, rx, rxx

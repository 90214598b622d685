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
  decisions.md C-8), for one seismic component or several correlated ones. Velocity and
  displacement are the term-by-term integrals of the series times the same modulation: the
  approximation PEM makes in Eqs. 43–44 (D-5), so that MCM and PEM see the same input.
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
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vbipem.excitation import _checks
from vbipem.excitation.seismic import SEISMIC_BAND_PAPER, modulation
from vbipem.excitation.spectral_matrix import DEFAULT_EIGEN_TOLERANCE, CoherencyModel
from vbipem.excitation.track import TrackSpectrum

__all__ = [
    "DEFAULT_N_TERMS",
    "fft_series",
    "series_grid",
    "support_histories",
    "track_profiles",
]

logger = logging.getLogger(__name__)

Array = NDArray[np.float64]

DEFAULT_N_TERMS: Final[int] = 2000
"""Default number of harmonics that fill the band (``n_terms``)."""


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
) -> tuple[Array, Array, Array]:
    r"""Ground displacement, velocity and acceleration samples at the supports (Eqs. 1–4, 62).

    Component d of support j, sample s:

    .. math:: \ddot u_{dj}(t) = g(t - t_0 - \tau_j)\,\operatorname{Re}\sum_l 2\sqrt{\Delta\omega}
              \,a_d(\omega_l)\sum_c L_{dc}\sum_k P_{jk}(\omega_l)\,
              e^{\mathrm i(\omega_l t + \phi_{sckl})},

    with P the pseudo vectors of ``model`` for the two-sided auto-PSD ``psd`` (S = P* Pᵀ;
    P_j = √S e^{−iωτ_j} for wave passage, so support j is support 1 delayed by τ_j), L the
    factor of the components' correlation matrix, a_d(ω) = √(S_d/S) and one independent
    phase per (set c, vector k, frequency l). Velocity and displacement divide every harmonic
    by iω and −ω² before the same modulation g (Eq. 3) is applied (D-5).

    Parameters
    ----------
    psd : callable
        Two-sided auto-PSD S(ω) of the (first) component's stationary acceleration,
        m² s⁻³, vectorised (e.g. :meth:`CloughPenzien.psd`).
    model : CoherencyModel
        Coherency model; its :meth:`~CoherencyModel.lags` delay the modulation.
    x_supports : array_like
        Support coordinates x_j, m, shape (n_b,), support 1 first.
    times : array_like
        Uniform time grid, s, shape (n_t,), n_t >= 2.
    rngs : sequence of numpy.random.Generator
        One generator per sample (m samples); generator s draws the phases of sample s,
        shape (n_sets, n_vec, L), in one call.
    band : tuple of float
        ``(ω_lo, ω_hi)``, rad/s. Default (0.2π, 100π) (paper case).
    start : float
        Arrival time t_0 of the wave at support 1, s.
    tb, tc, c : float
        Modulation parameters of Eq. 3 (s, s, 1/s).
    factor : numpy.ndarray, optional
        L, shape (n_dirs, n_sets): lower Cholesky factor of the components' correlation
        matrix. Default ``[[1]]`` (one component).
    amplitudes : callable, optional
        ω → a_d(ω), shape (n_dirs, L), –. Default 1 for every component.
    eigen_tolerance : float
        ε of the eigen truncation of incoherent models (:meth:`CoherencyModel.pseudo_vectors`).
    n_terms : int
        Target number of harmonics in the band (:func:`series_grid`).

    Returns
    -------
    tuple of numpy.ndarray
        (u_g, u̇_g, ü_g) in m, m/s and m/s², each shape (n_dirs · n_b, n_t, m): n_b rows per
        component, component-major.

    Raises
    ------
    ValueError
        On a non-uniform time grid, an invalid band or shapes that do not agree;
        TypeError if an entry of ``rngs`` is not a Generator.
    """
    x = _checks.finite_1d("x_supports", x_supports)
    tt, dt = _uniform_grid(times)
    gens = _generators(rngs)
    n_t = tt.size
    omega, dw, n_fft = series_grid(band, dt, n_terms, n_t)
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
    # coef[s, d, j, l] = 2 √Δω a_d(ω_l) Σ_c L_dc e[c][s, j, l]
    coef = np.stack(
        [
            2.0 * np.sqrt(dw) * (amp[d] * sum(fac[d, k] * e[k] for k in range(n_sets)))
            for d in range(n_dirs)
        ],
        axis=1,
    )
    n_b = p.shape[1]
    coef = coef.reshape(len(gens), n_dirs * n_b, omega.size)
    coef = coef * np.exp(1j * omega * tt[0])
    w0 = omega[0]
    acc = fft_series(coef, w0, dt, n_t, n_fft)
    vel = fft_series(coef / (1j * omega), w0, dt, n_t, n_fft)
    disp = fft_series(-coef / omega**2, w0, dt, n_t, n_fft)
    lags = np.tile(model.lags(x), n_dirs)
    env = modulation(tt[None, :] - start - lags[:, None], tb, tc, c)
    d_, v_, a_ = (
        np.ascontiguousarray(np.transpose(z * env[None], (1, 2, 0))) for z in (disp, vel, acc)
    )
    logger.debug(
        "support histories: %d samples, %d rows, %d times, %d harmonics (FFT %d), %d vectors",
        len(gens),
        n_dirs * n_b,
        n_t,
        omega.size,
        n_fft,
        n_vec,
    )
    return d_, v_, a_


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

"""Tests of vbipem.excitation.samples, the Eq. 62 series that MCM draws its samples with, and
of the pseudo ground motion of Eqs. 42–44 against them.

What they prove (decisions.md D-2, D-6: the variance of generated samples equals the PEM
variance integrated over the same band, for each source):

* seismic: mean square of samples = two-sided ∫_{±band} S dω (and ∫ S/ω², ∫ S/ω⁴ for the
  velocity and displacement), also for modulated support motions in the strong phase;
* track: mean square of r, r_x, r_xx = one-sided ∫ S, ∫ Ω² S, ∫ Ω⁴ S over the band; at a
  speed V the same samples have the time-domain variance ∫ S(ω) dω of Eq. 19;
* Welch PSD of long samples = the target PSD; cross-spectrum phase and the
  cross-correlation lag of support motions = the PSD matrix convention of Eqs. 9, 15;
* the FFT evaluation is the series: term-by-term derivatives and integrals, one function of
  time whatever the grid's start, samples independent of the samples drawn with them.

Tolerances. Mean squares are pooled over samples and evaluation points; for a zero-mean
Gaussian process Var(mean x²) = 2 Σ_ab R(t_a − t_b)² / (N n²) with R the theoretical
autocovariance (the random-phase series is platykurtic, so this is conservative), and the
tests allow 5 standard errors. The bin-centred frequencies make the ensemble variance the
midpoint sum Σ 2 S(ω_l) Δω, within 3e-4 of the integral for these bands and harmonic counts
(far below the sampling tolerances). Welch estimates average K segments; with only the
non-overlapping ones counted, each bin has a relative standard deviation <= 1/√K.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pytest
from numpy.typing import ArrayLike, NDArray
from scipy import signal

from vbipem.excitation import (
    PAPER_WAVELENGTHS_M,
    SEISMIC_BAND_PAPER,
    CloughPenzien,
    FRASpectrum,
    LucoWong1986,
    WavePassage,
    band_from_wavelengths,
    modulation,
    psd_matrix,
    pseudo_ground_motion,
    series_grid,
    support_histories,
    time_psd,
    track_profiles,
)
from vbipem.excitation.coherency import CoherencyModel

CP = CloughPenzien.from_intensity("VI")
N_SIGMA = 5.0
#: Eq. 3 with t_b = 0, no decay: g ≡ 1 from t = 0 (stationary motions; the term-by-term
#: integrals of Eqs. 43–44, since a motion that never ends has no baseline correction)
STATIONARY: dict[str, Any] = {"tb": 0.0, "tc": 1e9, "c": 0.0, "ground_motion": "paper"}

ArrayFn = Callable[[NDArray[np.float64]], NDArray[np.float64]]


def gens(seed: int, n: int) -> list[np.random.Generator]:
    """One generator per sample, spawned as MCM spawns them."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]


def histories(
    x: ArrayLike,
    model: CoherencyModel,
    t: NDArray[np.float64],
    rngs: Sequence[np.random.Generator],
    keep: slice | NDArray[np.intp] = slice(None),
    chunk: int = 500,
    **kw: object,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """support_histories drawn in chunks of samples, times ``keep`` kept (memory bound):
    every sample has its own generator, so chunking gives the same samples."""
    parts = [
        support_histories(CP.psd, model, x, t, rngs[i : i + chunk], **kw)
        for i in range(0, len(rngs), chunk)
    ]
    d, v, a = (np.concatenate([p[k][:, keep, :] for p in parts], axis=-1) for k in range(3))
    return d, v, a


def autocovariance(
    psd: ArrayFn, band: tuple[float, float], lags: NDArray[np.float64], factor: float
) -> NDArray[np.float64]:
    """R(τ) = factor · ∫_band S(ω) cos(ωτ) dω (factor 2 for a two-sided S, 1 for one-sided).

    Trapezoidal rule on 4001 points: a few % accuracy, enough for a standard error.
    """
    w = np.linspace(*band, 4001)
    return factor * np.asarray(
        np.trapezoid(psd(w) * np.cos(np.multiply.outer(lags, w)), w, axis=-1)
    )


def pooled_standard_error(
    psd: ArrayFn, band: tuple[float, float], points: ArrayLike, n: int, factor: float
) -> float:
    """Standard error of mean_{samples, points} x², Gaussian process (module docstring)."""
    pts = np.asarray(points, dtype=np.float64).ravel()
    r = autocovariance(psd, band, np.subtract.outer(pts, pts), factor)
    return math.sqrt(2.0 * np.sum(r**2) / (n * pts.size**2))


# -- variance = PEM integral ------------------------------------------------------------


def test_stationary_variance_equals_two_sided_integral() -> None:
    """E[ü²] = ∫_{−ω_u}^{−ω_l} S + ∫_{ω_l}^{ω_u} S with the amplitude 2√(SΔω) (two-sided)."""
    band = SEISMIC_BAND_PAPER
    t = 0.01 * np.arange(1000)
    every = np.arange(37, 1000, 50)  # 20 points 0.5 s apart
    n = 2000
    _, _, acc = histories([0.0], WavePassage(), t, gens(11, n), every, n_terms=1000, **STATIONARY)
    assert acc.shape == (1, every.size, n)
    se = pooled_standard_error(CP.psd, band, t[every], n, 2.0)
    assert abs(np.mean(acc**2) - CP.variance(band)) <= N_SIGMA * se
    assert se < 0.02 * CP.variance(band)  # the test can tell a factor 2 (sidedness) apart


def test_seismic_strong_phase_variances() -> None:
    """Modulated support motions (Eq. 4) at times where g(t − τ_j) = 1 have the stationary
    variances: acc ∫S, vel ∫S/ω², disp ∫S/ω⁴ (two-sided over ±band; Eqs. 43–44, D-5)."""
    band = SEISMIC_BAND_PAPER
    x = np.array([0.0, 24.0, 48.0, 120.0])
    model = WavePassage(1000.0)
    t = 0.6 + 0.01 * np.arange(486)  # t_b + τ_max <= t <= t_c
    every = np.arange(10, 486, 43)
    n = 3000
    out = histories(x, model, t, gens(5, n), every, band=band, n_terms=500, ground_motion="paper")
    assert out[0].shape == (x.size, every.size, n)
    lags = model.lags(x)
    np.testing.assert_array_equal(modulation(t[every][None, :] - lags[:, None]), 1.0)
    points = t[every][None, :] - lags[:, None]  # effective times of the stationary process
    for arr, power in [(out[2], 0), (out[1], -2), (out[0], -4)]:

        def psd(w: NDArray[np.float64], p: int = power) -> NDArray[np.float64]:
            return w**p * CP.psd(w)

        se = pooled_standard_error(psd, band, points, n, 2.0)
        assert abs(np.mean(arr**2) - CP.spectral_moment(power, band)) <= N_SIGMA * se


@pytest.mark.parametrize("component", ["vertical", "alignment", "cross_level"])
def test_track_variances_one_sided(component: str) -> None:
    """E[r²] = ∫S dΩ, E[r_x²] = ∫Ω²S dΩ, E[r_xx²] = ∫Ω⁴S dΩ (one-sided, amplitude
    √(2SΔΩ), Eq. 62), and at speed V the time-domain variance ∫ S(ω) dω of Eq. 19."""
    sp = FRASpectrum(grade=6)
    band = band_from_wavelengths(*PAPER_WAVELENGTHS_M)
    h, n_x = 0.5, 520
    every = np.arange(0, n_x, 26)  # 20 points 13 m apart
    xs = 7.3 + h * every
    n = 3000
    rngs = gens(21, n)
    parts = [
        track_profiles(sp, component, 7.3, h, n_x, band, rngs[i : i + 500], n_terms=1000)
        for i in range(0, n, 500)
    ]
    r, r_x, r_xx = (np.concatenate([p[k][every] for p in parts], axis=1) for k in range(3))
    assert r.shape == (every.size, n)
    for arr, order in [(r, 0), (r_x, 2), (r_xx, 4)]:

        def psd(om: NDArray[np.float64], p: int = order) -> NDArray[np.float64]:
            return om**p * sp.psd(component, om)

        se = pooled_standard_error(psd, band, xs, n, 1.0)
        target = sp.spectral_moment(component, band, order)
        assert abs(np.mean(arr**2) - target) <= N_SIGMA * se
        assert se < 0.05 * target
    # time domain at 210 km/h: same samples, variance = ∫ S_t(ω) dω over [VΩ_l, VΩ_u]
    v = 210 / 3.6
    w = np.linspace(v * band[0], v * band[1], 200_001)
    var_t = float(np.trapezoid(time_psd(sp, component, w, v), w))
    se = pooled_standard_error(lambda om: sp.psd(component, om), band, xs, n, 1.0)
    assert abs(np.mean(r**2) - var_t) <= N_SIGMA * se


# -- spectra of long samples -------------------------------------------------------------

DT = 0.005  # s: Nyquist 200π rad/s > 100π
N_LONG = 2**15
N_SEG = 512
T_LONG = 1.0 + DT * np.arange(N_LONG)  # from 1 s: every support is in the stationary phase


@pytest.fixture(scope="module")
def long_support_samples() -> NDArray[np.float64]:
    """Stationary (g ≡ 1) wave-passage accelerations of two supports 100 m apart, V_app =
    5000 m/s, 8 samples: shape (2, N_LONG, 8).

    τ = 0.02 s is short against the 2.56 s Welch segments, so the time-delay bias of the
    cross-spectrum estimate, ≈ (1 − τ/T_seg)² (Bendat & Piersol §9.1.4), is below 2 %.
    """
    return support_histories(
        CP.psd, WavePassage(5000.0), [0.0, 100.0], T_LONG, gens(7, 8), **STATIONARY
    )[2]


def welch_two_sided(
    a: NDArray[np.float64], b: NDArray[np.float64] | None = None
) -> tuple[NDArray[np.float64], NDArray[np.complex128]]:
    """Welch auto/cross PSD of (n_t, samples) records averaged over samples, converted to
    two-sided in ω.

    scipy's one-sided density per Hz G(f) relates to the two-sided S(ω) by G = 4π S
    (∫_0^∞ G df = ∫_{−∞}^{∞} S dω).
    """
    fs = 1.0 / DT
    if b is None:
        f, g = signal.welch(a, fs=fs, nperseg=N_SEG, axis=0)
    else:
        f, g = signal.csd(a, b, fs=fs, nperseg=N_SEG, axis=0)
    return 2 * np.pi * f, np.mean(g, axis=-1) / (4 * np.pi)


def n_independent_segments(n_samples: int) -> int:
    return n_samples * (N_LONG // N_SEG)


def test_welch_psd_matches_clough_penzien(long_support_samples: NDArray[np.float64]) -> None:
    """Welch PSD of the stationary accelerations = S(ω) of Eq. 1 in the mid band 5–150 rad/s.

    8 samples × 64 non-overlapping segments = 512: per-bin relative SD <= 1/√512 = 4.4 %;
    Hann bins two apart are nearly uncorrelated, so the band mean of M bins has relative
    SD <= 4.4 %·√(3/M).
    """
    w, s_hat = welch_two_sided(long_support_samples[0])
    mid = (w > 5.0) & (w < 150.0)
    ratio = s_hat.real[mid] / CP.psd(w[mid])
    rel_sd = 1.0 / math.sqrt(n_independent_segments(8))
    assert np.all(np.abs(ratio - 1.0) <= N_SIGMA * rel_sd)
    assert abs(np.mean(ratio) - 1.0) <= N_SIGMA * rel_sd * math.sqrt(3.0 / mid.sum())


def test_support_cross_spectrum_has_eq9_phase(long_support_samples: NDArray[np.float64]) -> None:
    """csd(ü_1, ü_2) (∝ E[X_1* X_2], scipy's convention) equals S_12 of psd_matrix:
    modulus S, phase ω(τ_1 − τ_2) = −ω d/V_app (Eq. 9); the motions are fully coherent."""
    a = long_support_samples
    w, s11 = welch_two_sided(a[0])
    _, s22 = welch_two_sided(a[1])
    _, s12 = welch_two_sided(a[0], a[1])
    mid = (w > 5.0) & (w < 150.0)
    model = psd_matrix(w[mid], [0.0, 100.0], CP.psd(w[mid]), WavePassage(5000.0))
    rel_sd = 1.0 / math.sqrt(n_independent_segments(8))
    np.testing.assert_allclose(
        np.abs(s12[mid]) / np.abs(model[:, 0, 1]), 1.0, atol=N_SIGMA * rel_sd
    )
    # phase of the estimate against the model: fully coherent signals give (almost) no
    # phase noise; the opposite sign convention would be off by 2ωτ >= 0.2 rad here
    dphi = np.angle(s12[mid] * np.conj(model[:, 0, 1]))
    assert np.max(np.abs(dphi)) < 0.05
    assert np.min(2 * w[mid] * 0.02) > 0.2
    coherence = np.abs(s12[mid]) ** 2 / (s11.real[mid] * s22.real[mid])
    assert np.all(coherence > 0.95)


def test_support_cross_correlation_peaks_at_lag(long_support_samples: NDArray[np.float64]) -> None:
    """R_12(s) = E[ü_1(t) ü_2(t + s)] peaks at s = τ_2 − τ_1 = d/V_app = 0.02 s: support 2
    lags support 1 (Eq. 9; waves travel along +x, decisions.md D-1)."""
    a = long_support_samples
    max_lag = int(1.0 / DT)
    lags = np.arange(-max_lag, max_lag + 1)
    n = a.shape[1]
    r = np.array(
        [np.mean(a[0, max(0, -k) : n - max(0, k)] * a[1, max(0, k) : n - max(0, -k)]) for k in lags]
    )
    assert lags[np.argmax(r)] * DT == pytest.approx(0.02, abs=1e-12)
    assert r.max() == pytest.approx(CP.variance(SEISMIC_BAND_PAPER), rel=0.15)


@pytest.mark.parametrize("ground_motion", ["paper", "consistent"])
def test_support_motion_is_delayed_copy(ground_motion: str) -> None:
    """Eq. 4: u_2(t) = u_1(t − τ) including the modulation, exactly (round-off), for the
    acceleration, velocity and displacement, for both constructions (the consistent one
    integrates every support's record over the same time after its own arrival)."""
    t = 0.01 * np.arange(900)
    out = support_histories(
        CP.psd,
        WavePassage(500.0),
        [0.0, 100.0],
        t,
        gens(1, 4),
        n_terms=500,
        ground_motion=ground_motion,
    )
    k = 20  # τ = 0.2 s = 20 steps
    for arr in out:
        scale = np.abs(arr).max()
        np.testing.assert_allclose(arr[1, k:], arr[0, :-k], rtol=0, atol=1e-10 * scale)
        assert np.all(arr[1, : k + 1] == 0.0)  # g(t − τ) = 0 before the wave arrives


def test_luco_wong_samples_reproduce_coherency() -> None:
    """Rank > 1 synthesis from the eigen pseudo vectors (S = P* Pᵀ; Deodatis 1996):
    auto PSDs = S, normalised cross-spectrum = γ_12 of Luco–Wong with the wave-passage phase.

    Random errors of Welch coherence estimates with n_d segments (Bendat & Piersol,
    "Random Data", 4th ed., Table 9.6): SD(|γ̂|) ≈ (1 − γ²)/√(2n_d) and
    SD(phase) ≈ √(1 − γ²)/(|γ|√(2n_d)) rad.
    """
    x = [0.0, 50.0]
    model = LucoWong1986(v_app=1000.0, gamma_c=0.2, v_s=300.0)
    n_s = 8
    acc = support_histories(CP.psd, model, x, T_LONG, gens(9, n_s), **STATIONARY)[2]
    w, s11 = welch_two_sided(acc[0])
    _, s22 = welch_two_sided(acc[1])
    _, s12 = welch_two_sided(acc[0], acc[1])
    mid = (w > 8.0) & (w < 40.0)
    rel_sd = 1.0 / math.sqrt(n_independent_segments(n_s))
    for s_hat in (s11, s22):
        np.testing.assert_allclose(s_hat.real[mid] / CP.psd(w[mid]), 1.0, atol=N_SIGMA * rel_sd)
    gamma = model.matrix(w[mid], x)[:, 0, 1]
    gamma_hat = s12[mid] / np.sqrt(s11.real[mid] * s22.real[mid])
    g2 = np.abs(gamma) ** 2
    n_d = n_independent_segments(n_s)
    sd_mag = (1 - g2) / math.sqrt(2 * n_d) + 1.0 / n_d  # + bias bound
    sd_phase = np.sqrt(1 - g2) / (np.abs(gamma) * math.sqrt(2 * n_d))
    assert np.all(np.abs(np.abs(gamma_hat) - np.abs(gamma)) <= N_SIGMA * sd_mag)
    assert np.all(np.abs(np.angle(gamma_hat * np.conj(gamma))) <= N_SIGMA * sd_phase + 0.02)
    assert np.min(np.abs(gamma)) < 0.3  # the band really is partially coherent


def test_welch_track_spectrum() -> None:
    """Welch PSD of track samples (one-sided in Ω: S(Ω) = G(f)/(2π), f in 1/m) = FRA."""
    sp = FRASpectrum(grade=6)
    band = band_from_wavelengths(*PAPER_WAVELENGTHS_M)
    dx = 0.25
    r = track_profiles(sp, "cross_level", 0.0, dx, N_LONG, band, gens(4, 8))[0]
    f, g = signal.welch(r, fs=1.0 / dx, nperseg=N_SEG, axis=0)
    om, s_hat = 2 * np.pi * f, np.mean(g, axis=-1) / (2 * np.pi)
    mid = (om > 0.5) & (om < 4.0)
    ratio = s_hat[mid] / sp.psd("cross_level", om[mid])
    rel_sd = 1.0 / math.sqrt(n_independent_segments(8))
    assert np.all(np.abs(ratio - 1.0) <= N_SIGMA * rel_sd)


# -- the FFT evaluation is the series -----------------------------------------------------


def test_term_by_term_derivatives_and_integrals() -> None:
    """vel = ∫acc and disp = ∫vel (g ≡ 1); r_x = dr/dx, r_xx = d²r/dx², by central
    differences on a fine grid (error O(h²·ω_max²) relative)."""
    h = 1e-4
    t = 2.0 + h * np.arange(3)
    disp, vel, acc = support_histories(
        CP.psd, WavePassage(800.0), [0.0, 30.0], t, gens(2, 5), n_terms=400, **STATIONARY
    )
    for lo, hi in [(vel, acc), (disp, vel)]:
        d = (lo[:, 2] - lo[:, 0]) / (2 * h)
        np.testing.assert_allclose(d, hi[:, 1], rtol=0, atol=1e-3 * np.abs(hi).max())
    sp = FRASpectrum(grade=4)
    band = band_from_wavelengths(1.0, 100.0)
    hx = 1e-3
    r, r_x, r_xx = track_profiles(sp, "vertical", 5.0 - hx, hx, 3, band, gens(2, 5), 400)
    np.testing.assert_allclose(
        (r[2] - r[0]) / (2 * hx), r_x[1], atol=1e-4 * np.abs(r_x).max(), rtol=0
    )
    np.testing.assert_allclose(
        (r[2] - 2 * r[1] + r[0]) / hx**2, r_xx[1], atol=1e-3 * np.abs(r_xx).max(), rtol=0
    )


def test_fft_equals_direct_series() -> None:
    """The FFT evaluation equals the series Σ_l Re[c_l e^{iω_l t}] summed directly, for a grid
    that does not start at 0 and for the track grid's x0 (Eq. 62 as written)."""
    t = 0.37 + 0.01 * np.arange(300)
    omega, dw, _ = series_grid(SEISMIC_BAND_PAPER, 0.01, 200, t.size)
    x = [0.0, 40.0]
    model = WavePassage(400.0)
    # the phases the sample's generator draws (one call, shape (n_sets, n_vec, L))
    phases = gens(3, 1)[0].uniform(0.0, 2 * np.pi, (1, 1, omega.size))
    acc = support_histories(CP.psd, model, x, t, gens(3, 1), n_terms=200, **STATIONARY)[2]
    p = model.pseudo_vectors(omega, x, CP.psd(omega))[:, :, 0]  # (L, n_b)
    coef = 2.0 * np.sqrt(dw) * p.T * np.exp(1j * phases[0, 0])  # (n_b, L)
    direct = np.real(coef @ np.exp(1j * np.multiply.outer(omega, t)))
    np.testing.assert_allclose(acc[:, :, 0], direct, rtol=0, atol=1e-9 * np.abs(direct).max())
    sp = FRASpectrum()
    band = band_from_wavelengths(*PAPER_WAVELENGTHS_M)
    x0, hx = 123.4, 0.05
    r = track_profiles(sp, "alignment", x0, hx, 500, band, gens(6, 1), 300)[0]
    om, dom, _ = series_grid(band, hx, 300, 500)
    ph = gens(6, 1)[0].uniform(0.0, 2 * np.pi, om.size)
    xs = x0 + hx * np.arange(500)
    amp = np.sqrt(2.0 * sp.psd("alignment", om) * dom)
    direct_r = np.cos(np.multiply.outer(xs, om) + ph) @ amp
    np.testing.assert_allclose(r[:, 0], direct_r, rtol=0, atol=1e-9 * np.abs(direct_r).max())


def test_one_function_of_time_whatever_the_grid_start() -> None:
    """Grids of equal step and length that start 1 s apart give the same sample function
    (the same generators): the later grid's values are the earlier one's, shifted."""
    a = support_histories(
        CP.psd, WavePassage(), [0.0], 0.01 * np.arange(400), gens(8, 3), **STATIONARY
    )[2]
    b = support_histories(
        CP.psd, WavePassage(), [0.0], 0.01 * (100 + np.arange(400)), gens(8, 3), **STATIONARY
    )[2]
    np.testing.assert_allclose(b[:, :300], a[:, 100:], rtol=0, atol=1e-10 * np.abs(a).max())


def test_grid_period_and_harmonic_count() -> None:
    """D-6: at least ``n_terms`` harmonics fill the band, inside it, and the period 2π/Δω of
    the series is at least twice the record (no sample repeats within it)."""
    for band, step, n_terms, n_out in [
        (SEISMIC_BAND_PAPER, 0.005, 2000, 3000),
        (SEISMIC_BAND_PAPER, 0.002, 2000, 50_000),
        (band_from_wavelengths(1.11, 120.0), 1.11 / 40, 2000, 200_000),
    ]:
        omega, dw, n_fft = series_grid(band, step, n_terms, n_out)
        assert omega.size >= n_terms
        assert band[0] < omega[0] and omega[-1] < band[1]
        np.testing.assert_allclose(np.diff(omega), dw, rtol=1e-9)
        assert 2 * np.pi / dw >= 2 * n_out * step * (1 - 1e-12)
        assert n_fft & (n_fft - 1) == 0 and omega.size <= n_fft


# -- random numbers ----------------------------------------------------------------------


def test_reproducible_and_independent_of_the_samples_drawn_with() -> None:
    """Same generators → identical samples; other seeds → other samples; samples drawn in
    two calls equal those drawn in one (one generator per sample, D-6); the track components
    drawn one after the other from the same generators differ."""
    t = 0.01 * np.arange(300)
    band = band_from_wavelengths(*PAPER_WAVELENGTHS_M)
    sp = FRASpectrum()

    def draw(rngs: list[np.random.Generator]) -> list[NDArray[np.float64]]:
        s = support_histories(CP.psd, WavePassage(300.0), [0.0, 24.0], t, rngs, n_terms=200)
        tr = [track_profiles(sp, c, -5.0, 0.1, 300, band, rngs, 200)[0] for c in sp.components]
        return [*s, *tr]

    a, b, c = draw(gens(42, 3)), draw(gens(42, 3)), draw(gens(43, 3))
    first, rest = draw(gens(42, 3)[:1]), draw(gens(42, 3)[1:])
    for x, y, z, u, v in zip(a, b, c, first, rest, strict=True):
        np.testing.assert_array_equal(x, y)
        assert not np.allclose(x, z)
        scale = np.abs(x).max()
        np.testing.assert_allclose(np.concatenate([u, v], axis=-1), x, rtol=0, atol=1e-13 * scale)
    r_vertical, r_alignment = a[3], a[4]
    assert not np.allclose(r_vertical / np.std(r_vertical), r_alignment / np.std(r_alignment))


def test_samples_scale_with_sqrt_s0() -> None:
    """Same generator state: samples of S0' = 4 S0 are exactly twice those of S0 (Eq. 62 is
    linear in √S), the MCM counterpart of PEM's SD ∝ √S0; intensity 0 gives zeros."""
    t = 0.01 * np.arange(800)
    x = [0.0, 24.0, 48.0]
    cp4 = CloughPenzien(s0=4 * CP.s0)
    a = support_histories(CP.psd, WavePassage(400.0), x, t, gens(6, 4), n_terms=300)
    b = support_histories(cp4.psd, WavePassage(400.0), x, t, gens(6, 4), n_terms=300)
    for u, v in zip(a, b, strict=True):
        np.testing.assert_allclose(v, 2.0 * u, rtol=1e-12, atol=0)
    zero = support_histories(
        CloughPenzien.from_intensity("0").psd, WavePassage(400.0), x, t, gens(6, 2), n_terms=50
    )
    assert all(np.all(z == 0.0) for z in zero)


# -- bad arguments -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "fragment"),
    [
        (lambda r: series_grid((1.0, 0.5), 0.01, 10, 10), "(1.0, 0.5)"),
        (lambda r: series_grid((0.5, 1.0), 0.0, 10, 10), "step"),
        (lambda r: series_grid((0.5, 1.0), 0.01, 0, 10), "n_terms"),
        (lambda r: series_grid((0.5, 1000.0), 0.01, 10, 10), "wider than"),
        (lambda r: support_histories(CP.psd, WavePassage(), [0.0], [0.0], r), "at least 2"),
        (
            lambda r: support_histories(CP.psd, WavePassage(), [0.0], [0.0, 0.1, 0.3], r),
            "uniform",
        ),
        (lambda r: support_histories(CP.psd, WavePassage(), [math.nan], [0.0, 0.1], r), "x_"),
        (lambda r: support_histories(CP.psd, WavePassage(), [0.0], [0.0, 0.1], []), "none"),
        (
            lambda r: support_histories(
                CP.psd,
                WavePassage(),
                [0.0],
                [0.0, 0.01],
                r,
                factor=np.ones((2, 1)),
                amplitudes=lambda w: np.ones((1, w.size)),
            ),
            "amplitudes",
        ),
        (
            lambda r: track_profiles(FRASpectrum(), "gauge", 0.0, 0.1, 10, (0.1, 1.0), r),
            "'gauge'",
        ),
        (
            lambda r: track_profiles(FRASpectrum(), "vertical", 0.0, 0.1, 10, (1.0, 0.1), r),
            "(1.0, 0.1)",
        ),
        (
            lambda r: track_profiles(FRASpectrum(), "vertical", math.inf, 0.1, 10, (0.1, 1.0), r),
            "x0",
        ),
    ],
)
def test_bad_arguments(call: Callable[[list[np.random.Generator]], object], fragment: str) -> None:
    with pytest.raises(ValueError) as info:
        call(gens(0, 2))
    assert fragment in str(info.value)


def test_rng_must_be_generator() -> None:
    with pytest.raises(TypeError, match="Generator"):
        support_histories(CP.psd, WavePassage(), [0.0], [0.0, 0.1], [123])  # type: ignore[list-item]


# -- PEM (Eqs. 42–44) and MCM (Eq. 62): two routes to the same input statistics -----------


def pseudo_columns(
    model: CoherencyModel, x: ArrayLike, n: int = 20_000
) -> tuple[NDArray[np.complex128], NDArray[np.float64], NDArray[np.float64]]:
    """PEM columns over the paper band: p (n_b, n) from the one-sided weighted PSD 2 S Δω
    (D-2) on n midpoint intervals, their ω, and the support lags."""
    edges = np.linspace(*SEISMIC_BAND_PAPER, n + 1)
    w = 0.5 * (edges[1:] + edges[:-1])
    p = model.pseudo_vectors(w, x, 2.0 * CP.psd(w) * np.diff(edges))[:, :, 0].T
    return np.ascontiguousarray(p), w, model.lags(x)


@pytest.mark.parametrize("t_now", [0.3, 3.0, 7.0])
def test_pem_pseudo_ground_motion_matches_samples(t_now: float) -> None:
    """Eqs. 42–44 against Eqs. 4, 62 at build-up, strong and decay times.

    PEM: σ²_y(t) = Σ_columns |ỹ(ω, t)|² (P carries the one-sided weight 2 S Δω). For each
    support this is g(t − τ_j)² ∫_{±band} S ω^{−2m}; for the differential motion
    y = ü_2 − ü_1 (supports reached at different times, so with different g) the PEM value
    must equal the ensemble mean square of the samples, within 5 standard errors
    (Gaussian: SE = σ_y² √(2/N)).
    """
    band = SEISMIC_BAND_PAPER
    x = np.array([0.0, 60.0, 120.0])
    model = WavePassage(300.0)  # τ = 0, 0.2, 0.4 s
    p, w, lags = pseudo_columns(model, x)
    disp, vel, acc = pseudo_ground_motion(p, w, t_now, lags)
    g = modulation(t_now - lags)

    def pem_var(y: NDArray[np.complex128]) -> NDArray[np.float64]:
        return np.asarray(np.sum(np.abs(y) ** 2, axis=-1))

    for arr, order in [(acc, 0), (vel, -2), (disp, -4)]:
        np.testing.assert_allclose(
            pem_var(arr), g**2 * CP.spectral_moment(order, band), rtol=1e-5, atol=1e-300
        )
    n = 4000
    times = t_now + np.array([0.0, 0.01])
    smp = histories(x, model, times, gens(13, n), [0], n_terms=500, ground_motion="paper")[2]
    for j, k in [(1, 0), (2, 1)]:
        var_pem = float(pem_var(acc[j] - acc[k]))
        diff = smp[j, 0] - smp[k, 0]
        if var_pem == 0.0:
            assert np.all(diff == 0.0)
            continue
        assert abs(np.mean(diff**2) - var_pem) <= N_SIGMA * var_pem * math.sqrt(2.0 / n)


def test_pem_time_shift_convention() -> None:
    """ü_2(t) − ü_1(t − τ) ≡ 0 for pure wave passage: the pseudo excitations of Eq. 42 obey
    the same delay as the samples (a conjugated P would not); u̇ = ü/(iω), u = −ü/ω²."""
    x = np.array([0.0, 60.0])
    p, w, lags = pseudo_columns(WavePassage(300.0), x, 101)
    now = pseudo_ground_motion(p, w, 2.0, lags)
    before = pseudo_ground_motion(p, w, 2.0 - lags[1], lags)
    for a, b in zip(now, before, strict=True):
        assert np.max(np.abs(a[1] - b[0])) <= 1e-12 * np.max(np.abs(a))
    disp, vel, acc = now
    np.testing.assert_allclose(vel * (1j * w), acc, rtol=1e-14)
    np.testing.assert_allclose(-disp * w**2, acc, rtol=1e-14)
    with pytest.raises(ValueError, match="shape"):
        pseudo_ground_motion(p[:1], w, 2.0, lags)

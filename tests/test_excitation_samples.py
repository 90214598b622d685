"""Tests of vbipem.excitation.samples: the trigonometric series of Eq. 62.

What they prove (conventions.md "Spectra": the variance of generated samples equals the PEM
variance integrated over the same band, for each source):

* seismic: mean square of samples = two-sided ∫_{±band} S dω (and ∫ S/ω², ∫ S/ω⁴ for the
  velocity and displacement), also for modulated support motions in the strong phase;
* track: mean square of r, r_x, r_xx = one-sided ∫ S, ∫ Ω² S, ∫ Ω⁴ S over the band; at a
  speed V the same samples have the time-domain variance ∫ S(ω) dω of Eq. 19;
* Welch PSD of long samples = the target PSD; cross-spectrum phase and the
  cross-correlation lag of support motions = the PSD matrix convention of Eq. 9/15.

Tolerances. Mean squares are pooled over samples and evaluation points; for a zero-mean
Gaussian process Var(mean x²) = 2 Σ_ab R(t_a − t_b)² / (N n²) with R the theoretical
autocovariance (the random-phase series is platykurtic, so this is conservative), and the
tests allow 5 standard errors. Welch estimates average K segments; with only the
non-overlapping ones counted, each bin has a relative standard deviation <= 1/√K.
"""

from __future__ import annotations

import math
from collections.abc import Callable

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
    SeismicSamples,
    WavePassage,
    band_from_wavelengths,
    modulation,
    psd_matrix,
    pseudo_ground_motion,
    seismic_support_samples,
    stationary_samples,
    time_psd,
    track_samples,
    track_samples_all,
)

CP = CloughPenzien.from_intensity("VI")
N_SIGMA = 5.0

ArrayFn = Callable[[NDArray[np.float64]], NDArray[np.float64]]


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
    """E[x²] = ∫_{−ω_u}^{−ω_l} S + ∫_{ω_l}^{ω_u} S with the amplitude 2√(SΔω) (two-sided)."""
    band = SEISMIC_BAND_PAPER
    t = 0.37 + 0.5 * np.arange(20)
    n = 3000
    x = stationary_samples(CP.psd, band, t, n, np.random.default_rng(11), n_terms=1000)
    assert x.shape == (n, t.size)
    se = pooled_standard_error(CP.psd, band, t, n, 2.0)
    assert abs(np.mean(x**2) - CP.variance(band)) <= N_SIGMA * se
    assert se < 0.02 * CP.variance(band)  # the test can tell a factor 2 (sidedness) apart


def test_seismic_strong_phase_variances() -> None:
    """Modulated support motions (Eq. 4) at times where g(t − τ_j) = 1 have the stationary
    variances: acc ∫S, vel ∫S/ω², disp ∫S/ω⁴ (two-sided over ±band; Eqs. 43–44)."""
    band = SEISMIC_BAND_PAPER
    x = np.array([0.0, 24.0, 48.0, 120.0])
    v_app = 1000.0
    t = np.linspace(0.7, 5.4, 12)  # t_b + τ_max <= t <= t_c
    n = 3000
    smp = seismic_support_samples(
        CP, x, v_app, t, n, np.random.default_rng(5), band=band, n_terms=1000
    )
    assert smp.acc.shape == smp.vel.shape == smp.disp.shape == (n, x.size, t.size)
    np.testing.assert_array_equal(modulation(t[None, :] - smp.lags[:, None]), 1.0)
    points = t[None, :] - smp.lags[:, None]  # effective times of the stationary process
    for arr, power in [(smp.acc, 0), (smp.vel, -2), (smp.disp, -4)]:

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
    xs = 7.3 + 13.0 * np.arange(20)
    n = 3000
    smp = track_samples(sp, component, xs, n, np.random.default_rng(21), band, n_terms=1000)
    for arr, order in [(smp.r, 0), (smp.r_x, 2), (smp.r_xx, 4)]:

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
    assert abs(np.mean(smp.r**2) - var_t) <= N_SIGMA * se


# -- spectra of long samples -------------------------------------------------------------

DT = 0.005  # s: Nyquist 200π rad/s > 100π
N_LONG = 2**15
N_SEG = 512


@pytest.fixture(scope="module")
def long_support_samples() -> SeismicSamples:
    """Stationary (g ≡ 1) wave-passage motions of two supports 100 m apart, V_app = 5000 m/s.

    τ = 0.02 s is short against the 2.56 s Welch segments, so the time-delay bias of the
    cross-spectrum estimate, ≈ (1 − τ/T_seg)² (Bendat & Piersol §9.1.4), is below 2 %.
    """
    t = DT * np.arange(N_LONG)
    return seismic_support_samples(
        CP, [0.0, 100.0], 5000.0, t, 8, np.random.default_rng(7), n_terms=2000, modulated=False
    )


def welch_two_sided(
    a: NDArray[np.float64], b: NDArray[np.float64] | None = None
) -> tuple[NDArray[np.float64], NDArray[np.complex128]]:
    """Welch auto/cross PSD averaged over samples, converted to two-sided in ω.

    scipy's one-sided density per Hz G(f) relates to the two-sided S(ω) by G = 4π S
    (∫_0^∞ G df = ∫_{−∞}^{∞} S dω).
    """
    fs = 1.0 / DT
    if b is None:
        f, g = signal.welch(a, fs=fs, nperseg=N_SEG, axis=-1)
    else:
        f, g = signal.csd(a, b, fs=fs, nperseg=N_SEG, axis=-1)
    return 2 * np.pi * f, np.mean(g, axis=0) / (4 * np.pi)


def n_independent_segments(n_samples: int) -> int:
    return n_samples * (N_LONG // N_SEG)


def test_welch_psd_matches_clough_penzien() -> None:
    """Welch PSD of stationary_samples = S(ω) of Eq. 1 in the mid band 5–150 rad/s.

    8 samples × 64 non-overlapping segments = 512: per-bin relative SD <= 1/√512 = 4.4 %;
    Hann bins two apart are nearly uncorrelated, so the band mean of M bins has relative
    SD <= 4.4 %·√(3/M).
    """
    t = DT * np.arange(N_LONG)
    x = stationary_samples(CP.psd, SEISMIC_BAND_PAPER, t, 8, np.random.default_rng(3))
    w, s_hat = welch_two_sided(x)
    mid = (w > 5.0) & (w < 150.0)
    ratio = s_hat.real[mid] / CP.psd(w[mid])
    rel_sd = 1.0 / math.sqrt(n_independent_segments(8))
    assert np.all(np.abs(ratio - 1.0) <= N_SIGMA * rel_sd)
    assert abs(np.mean(ratio) - 1.0) <= N_SIGMA * rel_sd * math.sqrt(3.0 / mid.sum())


def test_support_cross_spectrum_has_eq9_phase(long_support_samples: SeismicSamples) -> None:
    """csd(ü_1, ü_2) (∝ E[X_1* X_2], scipy's convention) equals S_12 of psd_matrix:
    modulus S, phase ω(τ_1 − τ_2) = −ω d/V_app (Eq. 9); the motions are fully coherent."""
    smp = long_support_samples
    w, s11 = welch_two_sided(smp.acc[:, 0])
    _, s22 = welch_two_sided(smp.acc[:, 1])
    _, s12 = welch_two_sided(smp.acc[:, 0], smp.acc[:, 1])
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


def test_support_cross_correlation_peaks_at_lag(long_support_samples: SeismicSamples) -> None:
    """R_12(s) = E[ü_1(t) ü_2(t + s)] peaks at s = τ_2 − τ_1 = d/V_app = 0.02 s: support 2
    lags support 1 (conventions.md "Wave passage")."""
    a = long_support_samples.acc
    max_lag = int(1.0 / DT)
    lags = np.arange(-max_lag, max_lag + 1)
    n = a.shape[-1]
    r = np.array(
        [
            np.mean(a[:, 0, max(0, -k) : n - max(0, k)] * a[:, 1, max(0, k) : n - max(0, -k)])
            for k in lags
        ]
    )
    assert lags[np.argmax(r)] * DT == pytest.approx(0.02, abs=1e-12)
    assert r.max() == pytest.approx(CP.variance(SEISMIC_BAND_PAPER), rel=0.15)


def test_support_motion_is_delayed_copy() -> None:
    """Eq. 4: ü_2(t) = ü_1(t − τ) including the modulation, exactly (round-off)."""
    t = 0.01 * np.arange(900)
    smp = seismic_support_samples(
        CP, [0.0, 100.0], 500.0, t, 4, np.random.default_rng(1), n_terms=500
    )
    k = 20  # τ = 0.2 s = 20 steps
    for arr in (smp.acc, smp.vel, smp.disp):
        scale = np.abs(arr).max()
        np.testing.assert_allclose(arr[:, 1, k:], arr[:, 0, :-k], rtol=0, atol=1e-10 * scale)
        assert np.all(arr[:, 1, : k + 1] == 0.0)  # g(t − τ) = 0 before the wave arrives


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
    t = DT * np.arange(N_LONG)
    smp = seismic_support_samples(
        CP, x, None, t, n_s, np.random.default_rng(9), coherency=model, modulated=False
    )
    w, s11 = welch_two_sided(smp.acc[:, 0])
    _, s22 = welch_two_sided(smp.acc[:, 1])
    _, s12 = welch_two_sided(smp.acc[:, 0], smp.acc[:, 1])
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
    xs = dx * np.arange(N_LONG)
    smp = track_samples(sp, "cross_level", xs, 8, np.random.default_rng(4), band, n_terms=2000)
    f, g = signal.welch(smp.r, fs=1.0 / dx, nperseg=N_SEG, axis=-1)
    om, s_hat = 2 * np.pi * f, np.mean(g, axis=0) / (2 * np.pi)
    mid = (om > 0.5) & (om < 4.0)
    ratio = s_hat[mid] / sp.psd("cross_level", om[mid])
    rel_sd = 1.0 / math.sqrt(n_independent_segments(8))
    assert np.all(np.abs(ratio - 1.0) <= N_SIGMA * rel_sd)


# -- analytic derivatives and integrals ---------------------------------------------------


def test_term_by_term_derivatives_and_integrals() -> None:
    """vel = ∫acc and disp = ∫vel (g ≡ 1); r_x = dr/dx, r_xx = d²r/dx², by central
    differences (error O(h²·ω_max²) relative)."""
    h = 1e-4
    t = np.array([2.0 - h, 2.0, 2.0 + h, 3.3 - h, 3.3, 3.3 + h])
    smp = seismic_support_samples(
        CP, [0.0, 30.0], 800.0, t, 5, np.random.default_rng(2), n_terms=400, modulated=False
    )
    for lo, hi in [(smp.vel, smp.acc), (smp.disp, smp.vel)]:
        d = (lo[..., 2::3] - lo[..., 0::3]) / (2 * h)
        np.testing.assert_allclose(d, hi[..., 1::3], rtol=0, atol=1e-3 * np.abs(hi).max())
    sp = FRASpectrum(grade=4)
    band = band_from_wavelengths(1.0, 100.0)
    hx = 1e-3
    xs = np.array([5.0 - hx, 5.0, 5.0 + hx])
    tr = track_samples(sp, "vertical", xs, 5, np.random.default_rng(2), band, n_terms=400)
    np.testing.assert_allclose(
        (tr.r[:, 2] - tr.r[:, 0]) / (2 * hx), tr.r_x[:, 1], atol=1e-4 * np.abs(tr.r_x).max()
    )
    np.testing.assert_allclose(
        (tr.r[:, 2] - 2 * tr.r[:, 1] + tr.r[:, 0]) / hx**2,
        tr.r_xx[:, 1],
        atol=1e-3 * np.abs(tr.r_xx).max(),
    )


def test_track_samples_shapes_and_all_components() -> None:
    sp = FRASpectrum(grade=6)
    band = band_from_wavelengths(*PAPER_WAVELENGTHS_M)
    xw = np.array([[0.0, 1.0, 2.0], [17.5, 18.5, 19.5]])  # (n_wheelsets, n_t) positions
    allc = track_samples_all(sp, xw, 3, np.random.default_rng(0), band, n_terms=100)
    assert set(allc) == set(sp.components)
    for smp in allc.values():
        assert smp.r.shape == smp.r_x.shape == smp.r_xx.shape == (3, 2, 3)
    # the components are independent draws, not copies
    assert not np.allclose(allc["vertical"].r, allc["alignment"].r)


# -- reproducibility ---------------------------------------------------------------------


def test_reproducible_from_generator() -> None:
    """Same seed → identical samples; different seed → different samples."""
    t = np.linspace(0.0, 10.0, 101)
    band = band_from_wavelengths(*PAPER_WAVELENGTHS_M)
    sp = FRASpectrum()

    def draw(seed: int) -> list[NDArray[np.float64]]:
        rng = np.random.default_rng(seed)
        s = seismic_support_samples(CP, [0.0, 24.0], 300.0, t, 3, rng, n_terms=200)
        return [
            stationary_samples(CP.psd, SEISMIC_BAND_PAPER, t, 3, rng, n_terms=200),
            s.acc,
            s.vel,
            s.disp,
            track_samples(sp, "alignment", t, 3, rng, band, n_terms=200).r,
        ]

    for a, b, c in zip(draw(42), draw(42), draw(43), strict=True):
        np.testing.assert_array_equal(a, b)
        assert not np.allclose(a, c)


def test_samples_within_a_draw_differ_and_do_not_repeat() -> None:
    """Samples are independent; randomised frequencies break the period 2π/Δω."""
    n_terms = 200
    delta = (SEISMIC_BAND_PAPER[1] - SEISMIC_BAND_PAPER[0]) / n_terms
    period = 2 * np.pi / delta  # a uniform grid ω_l + jΔω would repeat after this (up to phase)
    t = np.array([1.0, 1.0 + period])
    x = stationary_samples(CP.psd, SEISMIC_BAND_PAPER, t, 50, np.random.default_rng(0), n_terms)
    assert not np.allclose(x[0], x[1])
    assert np.corrcoef(x[:, 0], x[:, 1])[0, 1] < 0.9


# -- bad arguments -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "fragment"),
    [
        (lambda r: stationary_samples(CP.psd, (1.0, 0.5), [0.0], 2, r), "(1.0, 0.5)"),
        (lambda r: stationary_samples(CP.psd, (0.5, 1.0), [0.0], 0, r), "n_samples"),
        (lambda r: stationary_samples(CP.psd, (0.5, 1.0), [0.0], 2, r, n_terms=0), "n_terms"),
        (lambda r: stationary_samples(CP.psd, (0.5, 1.0), [math.nan], 2, r), "t"),
        (lambda r: seismic_support_samples(CP, [0.0], 0.0, [0.0], 2, r), "v_app"),
        (lambda r: seismic_support_samples(CP, [0.0], None, [0.0], 2, r), "exactly one"),
        (
            lambda r: seismic_support_samples(
                CP, [0.0], 100.0, [0.0], 2, r, coherency=WavePassage(100.0)
            ),
            "exactly one",
        ),
        (
            lambda r: seismic_support_samples(CP, [0.0], 100.0, [0.0], 2, r, band=(0.0, 10.0)),
            "(0.0, 10.0)",
        ),
        (lambda r: track_samples(FRASpectrum(), "gauge", [0.0], 2, r, (0.1, 1.0)), "'gauge'"),
        (lambda r: track_samples(FRASpectrum(), "vertical", [0.0], 2, r, (0.0, 1.0)), "(0.0, 1.0)"),
    ],
)
def test_bad_arguments(call: Callable[[np.random.Generator], object], fragment: str) -> None:
    with pytest.raises(ValueError) as info:
        call(np.random.default_rng(0))
    assert fragment in str(info.value)


def test_rng_must_be_generator() -> None:
    with pytest.raises(TypeError, match="Generator"):
        stationary_samples(CP.psd, (0.5, 1.0), [0.0], 2, 123)  # type: ignore[arg-type]


# -- the synthesis engine ----------------------------------------------------------------


def test_engine_paths_agree(monkeypatch: pytest.MonkeyPatch) -> None:
    """The blocked-phasor basis (uniform grids) and the direct cos/sin basis give the same
    samples, and so does any chunking of samples and terms (memory limit)."""
    from vbipem.excitation import samples as samples_module

    t = 0.3 + 0.004 * np.arange(700)
    perm = np.random.default_rng(0).permutation(t.size)  # a shuffled grid is not uniform

    def run(tt: ArrayLike) -> SeismicSamples:
        return seismic_support_samples(
            CP, [0.0, 50.0], 700.0, tt, 6, np.random.default_rng(8), n_terms=300
        )

    ref = run(t)
    shuffled = run(t[perm])
    monkeypatch.setattr(samples_module, "_MAX_TEMP_BYTES", 20_000)
    chunked = run(t)
    for name in ("acc", "vel", "disp"):
        a = getattr(ref, name)
        scale = np.abs(a).max()
        np.testing.assert_allclose(getattr(shuffled, name), a[..., perm], atol=1e-11 * scale)
        np.testing.assert_allclose(getattr(chunked, name), a, atol=1e-11 * scale)


def test_samples_scale_with_sqrt_s0() -> None:
    """Same generator state: samples of S0' = 4 S0 are exactly twice those of S0 (Eq. 62 is
    linear in √S), the MCM counterpart of PEM's SD ∝ √S0 (DESIGN.md, validation rung 5)."""
    t = np.linspace(0.0, 8.0, 50)
    x = [0.0, 24.0, 48.0]
    a = seismic_support_samples(CP, x, 400.0, t, 4, np.random.default_rng(6), n_terms=300)
    cp4 = CloughPenzien(s0=4 * CP.s0)
    b = seismic_support_samples(cp4, x, 400.0, t, 4, np.random.default_rng(6), n_terms=300)
    for name in ("acc", "vel", "disp"):
        np.testing.assert_allclose(getattr(b, name), 2.0 * getattr(a, name), rtol=1e-12, atol=0)
    zero = seismic_support_samples(
        CloughPenzien.from_intensity("0"), x, 400.0, t, 2, np.random.default_rng(6), n_terms=50
    )
    assert np.all(zero.acc == 0.0) and np.all(zero.disp == 0.0)


def test_engine_rows_of_uniform_grids() -> None:
    """Wheel positions x_w0 + V t of several wheelsets (rows of one common step) use the
    row-offset phasor path; it equals the direct evaluation at the shuffled points."""
    sp = FRASpectrum(grade=6)
    band = band_from_wavelengths(*PAPER_WAVELENGTHS_M)
    xw = np.array([[0.0], [17.5], [20.0]]) + 0.5 * np.arange(400)  # (3 wheelsets, 400 steps)
    perm = np.random.default_rng(1).permutation(xw.size)
    a = track_samples(sp, "alignment", xw, 3, np.random.default_rng(2), band, n_terms=300)
    b = track_samples(sp, "alignment", xw.ravel()[perm], 3, np.random.default_rng(2), band, 300)
    for name in ("r", "r_x", "r_xx"):
        ref = getattr(a, name).reshape(3, -1)[:, perm]
        np.testing.assert_allclose(getattr(b, name), ref, atol=1e-11 * np.abs(ref).max())


# -- PEM and MCM: two routes to the same input statistics ----------------------------------


@pytest.mark.parametrize("t_now", [0.3, 3.0, 7.0])
def test_pem_pseudo_ground_motion_matches_samples(t_now: float) -> None:
    """Eqs. 42–44 against Eq. 4/62 at build-up, strong and decay times.

    PEM: σ²_y(t) = 2 ∫_band |ỹ(ω, t)|² dω (P carries the two-sided S). For each support
    this is g(t − τ_j)² ∫_{±band} S ω^{−2m}; for the differential motion
    y = ü_2 − ü_1 (supports reached at different times, so with different g) the PEM value
    must equal the ensemble mean square of the samples, within 5 standard errors
    (Gaussian: SE = σ_y² √(2/N)).
    """
    band = SEISMIC_BAND_PAPER
    x = np.array([0.0, 60.0, 120.0])
    model = WavePassage(300.0)  # τ = 0, 0.2, 0.4 s
    lags = model.lags(x)
    w = np.linspace(*band, 20_001)
    pm = pseudo_ground_motion(model.pseudo_vectors(w, x, CP.psd(w)), w, t_now, lags)
    g = modulation(t_now - lags)

    def pem_var(y: NDArray[np.complex128]) -> NDArray[np.float64]:
        return 2.0 * np.trapezoid(np.sum(np.abs(y) ** 2, axis=-1), w, axis=0)

    for arr, order in [(pm.acc, 0), (pm.vel, -2), (pm.disp, -4)]:
        np.testing.assert_allclose(
            pem_var(arr), g**2 * CP.spectral_moment(order, band), rtol=1e-5, atol=1e-300
        )
    n = 4000
    smp = seismic_support_samples(
        CP, x, 300.0, np.array([t_now]), n, np.random.default_rng(13), n_terms=1000
    )
    for pair in [(1, 0), (2, 1)]:
        var_pem = float(pem_var(pm.acc[:, pair[0]] - pm.acc[:, pair[1]]))
        diff = smp.acc[:, pair[0], 0] - smp.acc[:, pair[1], 0]
        if var_pem == 0.0:
            assert np.all(diff == 0.0)
            continue
        assert abs(np.mean(diff**2) - var_pem) <= N_SIGMA * var_pem * math.sqrt(2.0 / n)


def test_pem_time_shift_convention() -> None:
    """ü_2(t) − ü_1(t − τ) ≡ 0 for pure wave passage: the pseudo excitations of Eq. 42 obey
    the same delay as the samples (a conjugated P would not)."""
    x = np.array([0.0, 60.0])
    model = WavePassage(300.0)
    lags = model.lags(x)
    w = np.linspace(*SEISMIC_BAND_PAPER, 101)
    p = model.pseudo_vectors(w, x, CP.psd(w))
    now = pseudo_ground_motion(p, w, 2.0, lags)
    before = pseudo_ground_motion(p, w, 2.0 - lags[1], lags)
    y = now.acc[:, 1] - before.acc[:, 0]
    assert np.max(np.abs(y)) <= 1e-12 * np.max(np.abs(now.acc))
    with pytest.raises(ValueError, match="shape"):
        pseudo_ground_motion(p[:, :1], w, 2.0, lags)

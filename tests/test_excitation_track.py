"""Tests of vbipem.excitation.track: FRA spectra (Eqs. 20–22) and Eq. 19 conversion.

Sources: the paper §3 (Eqs. 17–23, paper case: wavelength band 1.11–120 m) with the FRA
table, the standard labels (the paper's Eqs. 20–21 swap A_v and A_a), the one-sided spatial
PSD and its time-domain conversion (decisions.md D-2).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

from vbipem.excitation import (
    FRA_GRADES,
    PAPER_WAVELENGTHS_M,
    TRACK_SPECTRA,
    FRASpectrum,
    TrackSpectrum,
    band_from_wavelengths,
    make_track_spectrum,
    time_psd,
)

BAND = band_from_wavelengths(*PAPER_WAVELENGTHS_M)


def test_registry_and_components() -> None:
    assert TRACK_SPECTRA["FRA"] is FRASpectrum
    assert make_track_spectrum("FRA", grade=4) == FRASpectrum(grade=4)
    assert FRASpectrum().components == ("vertical", "alignment", "cross_level")
    with pytest.raises(ValueError, match="'German'"):
        make_track_spectrum("German")


def test_band_from_wavelengths() -> None:
    """Ω = 2π/λ: the paper band 1.11–120 m is [2π/120, 2π/1.11] rad/m (paper §3)."""
    lo, hi = band_from_wavelengths(1.11, 120.0)
    assert lo == pytest.approx(2 * math.pi / 120.0, rel=1e-15)
    assert hi == pytest.approx(2 * math.pi / 1.11, rel=1e-15)


@pytest.mark.parametrize("grade", sorted(FRA_GRADES))
def test_fra_formulas(grade: int) -> None:
    """Standard FRA statement: S_v with A_v, S_a with A_a, S_c with A_v and
    Ω_s; A in cm² rad/m ×1e-4; no V_t in the spatial PSD (that is Eq. 19)."""
    a_v, a_a, om_s, om_c = FRA_GRADES[grade]
    sp = FRASpectrum(grade=grade)
    om = np.geomspace(0.01, 10.0, 50)
    k = 0.25
    sv = k * a_v * 1e-4 * om_c**2 / (om**2 * (om**2 + om_c**2))
    sa = k * a_a * 1e-4 * om_c**2 / (om**2 * (om**2 + om_c**2))
    sc = 4 * k * a_v * 1e-4 * om_c**2 / ((om**2 + om_c**2) * (om**2 + om_s**2))
    np.testing.assert_allclose(sp.psd("vertical", om), sv, rtol=1e-14)
    np.testing.assert_allclose(sp.psd("alignment", om), sa, rtol=1e-14)
    np.testing.assert_allclose(sp.psd("cross_level", om), sc, rtol=1e-14)


def test_grade6_paper_values() -> None:
    """Paper case (§3): grade 6, A_v = A_a = 0.0339 cm² rad/m, Ω_c = 0.8245, Ω_s = 0.4380."""
    sp = FRASpectrum(grade=6)
    assert sp.a_v == pytest.approx(0.0339e-4) and sp.a_a == pytest.approx(0.0339e-4)
    assert (sp.omega_c, sp.omega_s) == (0.8245, 0.4380)
    om = np.linspace(0.1, 5, 11)
    np.testing.assert_array_equal(sp.psd("vertical", om), sp.psd("alignment", om))
    # Ω = 0: the Ω⁻² spectra are infinite (no warning); cross-level is finite
    assert sp.psd("vertical", 0.0) == math.inf
    assert math.isfinite(float(sp.psd("cross_level", 0.0)))


def test_variance_and_moments_by_quadrature() -> None:
    """variance = ∫ S dΩ (one-sided) over the band; moments of order 2, 4 = ∫ Ω² S, ∫ Ω⁴ S."""
    sp = FRASpectrum(grade=5)
    om = np.geomspace(*BAND, 400_001)
    for comp in sp.components:
        s = sp.psd(comp, om)
        for order in (0, 2, 4):
            trap = np.trapezoid(om**order * s, om)
            assert sp.spectral_moment(comp, BAND, order) == pytest.approx(trap, rel=1e-8)
        assert sp.variance(comp, BAND) == sp.spectral_moment(comp, BAND, 0)


@pytest.mark.parametrize("speed", [110 / 3.6, 210 / 3.6, 420 / 3.6])
def test_time_domain_psd_preserves_variance(speed: float) -> None:
    """Eq. 19: S(ω) = S(Ω)/V, ω = VΩ; ∫_{VΩ₁}^{VΩ₂} S(ω) dω = ∫_{Ω₁}^{Ω₂} S(Ω) dΩ."""
    sp = FRASpectrum(grade=6)
    for comp in sp.components:
        val = integrate.quad(
            lambda w, c=comp: float(time_psd(sp, c, w, speed)),
            speed * BAND[0],
            speed * BAND[1],
            limit=200,
        )[0]
        assert val == pytest.approx(sp.variance(comp, BAND), rel=1e-9)
    np.testing.assert_allclose(
        sp.time_psd("vertical", np.array([3.0]), speed),
        sp.psd("vertical", np.array([3.0 / speed])) / speed,
    )


@given(grade=st.sampled_from(sorted(FRA_GRADES)), om=st.floats(1e-3, 100.0))
@settings(max_examples=50, deadline=None)
def test_property_positive_decreasing(grade: int, om: float) -> None:
    """Property: every FRA component is positive and decreasing in Ω (red spectra)."""
    sp = FRASpectrum(grade=grade)
    for comp in sp.components:
        a, b = sp.psd(comp, np.array([om, 1.01 * om]))
        assert 0.0 < b < a


def test_subclass_registry_extension() -> None:
    """A new spectrum is a subclass with ``name``, ``components`` and ``_psd`` only."""

    class WhiteTrack(TrackSpectrum):
        name = "white"
        components = ("vertical",)

        def _psd(self, component: str, omega_sp: np.ndarray) -> np.ndarray:
            return np.full_like(omega_sp, 2e-7)

    sp = WhiteTrack()
    assert sp.variance("vertical", (1.0, 3.0)) == pytest.approx(4e-7)
    with pytest.raises(ValueError, match="'alignment'"):
        sp.psd("alignment", 1.0)


@pytest.mark.parametrize(
    ("call", "fragment"),
    [
        (lambda: FRASpectrum(grade=7), "7"),
        (lambda: FRASpectrum(grade=0), "0"),
        (lambda: FRASpectrum(grade=6, k=0.0), "k"),
        (lambda: FRASpectrum().psd("gauge", 1.0), "'gauge'"),
        (lambda: FRASpectrum().psd("vertical", -1.0), "-1.0"),
        (lambda: time_psd(FRASpectrum(), "vertical", 1.0, 0.0), "speed"),
        (lambda: band_from_wavelengths(120.0, 1.11), "lmin"),
        (lambda: band_from_wavelengths(-1.0, 1.11), "-1.0"),
        (lambda: FRASpectrum().variance("vertical", (2.0, 1.0)), "(2.0, 1.0)"),
    ],
)
def test_bad_arguments(call: object, fragment: str) -> None:
    with pytest.raises(ValueError) as info:
        call()  # type: ignore[operator]
    assert fragment in str(info.value)


@pytest.mark.parametrize("t", [-0.31, 0.0, 0.42])
def test_track_pseudo_excitation_lags_and_derivatives(t: float) -> None:
    """The PEM track input of wheelset l is √(S Δω) e^{iω(t − τ_l)} on its DOF only, with
    τ_l = (x_1 − x_l)/V (Eqs. 50–51); ṙ and r̈ are its time derivatives, taper included during
    the run-in (checked by central differences)."""
    from vbipem.kinematics import Kinematics
    from vbipem.solvers.blocks.source_blocks import TrackPseudoBlock

    x_w0 = np.array([0.0, -2.5, -17.5, -20.0])
    omega = np.array([3.0, 11.0, 40.0])
    kin = Kinematics(speed_m_s=50.0, x_w0=x_w0, run_in_s=0.5)
    blk = TrackPseudoBlock("track_vertical", omega, np.array([1e-3, 4e-4, 1e-4]), 1, kin)
    r, rd, rdd = blk.wheel_inputs(t)
    assert np.all(r[0::3] == 0) and np.all(r[2::3] == 0)  # only the vertical DOF is driven
    if t >= 0:
        tau = (x_w0[0] - x_w0) / 50.0
        ref = blk.amp * np.exp(1j * omega[None, :] * (t - tau[:, None]))
        np.testing.assert_allclose(r[1::3], ref, rtol=1e-12)
    h = 1e-5
    rp, rm = blk.wheel_inputs(t + h)[0], blk.wheel_inputs(t - h)[0]
    scale = np.abs(r).max()
    np.testing.assert_allclose(rd, (rp - rm) / (2 * h), atol=1e-6 * scale * omega.max())
    np.testing.assert_allclose(rdd, (rp - 2 * r + rm) / h**2, atol=1e-3 * scale * omega.max() ** 2)

"""Tests of vbipem.excitation.seismic: Clough–Penzien spectrum, Eq. 2, modulation, lags.

Sources: the paper §2 (Eqs. 1–3, 9, Table 1); the two-sided Clough–Penzien PSD
(decisions.md D-2); x along the travel and wave direction (D-1).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

from vbipem.excitation import (
    INTENSITY_PGA_G,
    SEISMIC_BAND_PAPER,
    STANDARD_GRAVITY,
    TABLE1_S0_M2_S3,
    CloughPenzien,
    modulation,
    support_lags,
)


@pytest.mark.parametrize("intensity", ["VI", "VII", "VIII", "IX"])
def test_s0_from_eq2_reproduces_table1(intensity: str) -> None:
    """Eq. 2 with g = 9.80665 gives Table 1's S0 (printed to 5 significant digits).

    Eq. 2 reproduces the table within 0.03 %; a test should hold both to 0.05 %, hence
    rtol = 5e-4.
    """
    cp = CloughPenzien.from_intensity(intensity)
    assert cp.s0 == pytest.approx(TABLE1_S0_M2_S3[intensity], rel=5e-4)


def test_from_intensity_zero_and_case() -> None:
    assert CloughPenzien.from_intensity("0").s0 == 0.0
    assert CloughPenzien.from_intensity("vi") == CloughPenzien.from_intensity("VI")
    assert np.all(CloughPenzien.from_intensity("0").psd(np.linspace(0, 300, 7)) == 0.0)


def test_from_pga_formula_and_params() -> None:
    """Eq. 2: S0 = a² / (γ² π ω_g (2ζ_g + 1/(2ζ_g))); other fields pass through."""
    cp = CloughPenzien.from_pga(2.0, gamma=3.0, omega_g=15.0, zeta_g=0.4, omega_f=1.5)
    expected = 4.0 / (9.0 * math.pi * 15.0 * (0.8 + 1.0 / 0.8))
    assert cp.s0 == pytest.approx(expected, rel=1e-14)
    assert (cp.omega_g, cp.zeta_g, cp.omega_f, cp.zeta_f) == (15.0, 0.4, 1.5, 0.64)


def test_kanai_tajimi_variance_identity() -> None:
    """∫_{−∞}^{∞} S0 |H_KT|² dω = π ω_g (2ζ_g + 1/(2ζ_g)) S0 — the identity behind Eq. 2.

    Derivation: |H_KT|² = (ω_g⁴ + 4ζ²ω_g²ω²)/|ω_g² − ω² + 2iζω_gω|² and the standard
    integrals ∫ dω/|D|² = π/(2ζω_g³), ∫ ω² dω/|D|² = π/(2ζω_g) (e.g. Newland, "An
    Introduction to Random Vibrations", 3rd ed., Appendix 1; Clough & Penzien,
    "Dynamics of Structures"), giving πω_g/(2ζ) + 2πζω_g. So with S0 from Eq. 2 the
    Kanai–Tajimi variance is (ā_max/γ)².
    """
    for zeta, omega_g in [(0.64, 25.13), (0.3, 10.0), (1.2, 40.0)]:
        cp = CloughPenzien(s0=1.7e-4, omega_g=omega_g, zeta_g=zeta)
        val = 2.0 * integrate.quad(cp.kanai_tajimi_psd, 0.0, math.inf, limit=400)[0]
        assert val == pytest.approx(
            math.pi * omega_g * (2 * zeta + 1 / (2 * zeta)) * cp.s0, rel=1e-7
        )
    cp = CloughPenzien.from_pga(0.1 * STANDARD_GRAVITY)
    val = 2.0 * integrate.quad(cp.kanai_tajimi_psd, 0.0, math.inf, limit=400)[0]
    assert val == pytest.approx((0.1 * STANDARD_GRAVITY / 3.45) ** 2, rel=1e-7)


def test_psd_even_positive_high_pass() -> None:
    """Eq. 1 is even in ω, > 0 for ω ≠ 0, → 0 as ω → 0 like ω⁴ (high-pass factor)."""
    cp = CloughPenzien.from_intensity("VII")
    w = np.geomspace(1e-3, 1e3, 301)
    s = cp.psd(w)
    np.testing.assert_array_equal(cp.psd(-w), s)
    assert np.all(s > 0.0)
    assert cp.psd(0.0) == 0.0
    # small-ω asymptote: S ≈ S0 (ω/ω_f)⁴
    w_small = np.array([1e-4, 1e-3])
    np.testing.assert_allclose(cp.psd(w_small), cp.s0 * (w_small / cp.omega_f) ** 4, rtol=1e-4)
    # vectorised over any shape
    assert cp.psd(np.ones((2, 3))).shape == (2, 3)


def test_variance_is_two_sided_band_integral() -> None:
    """variance(band) = ∫_{−ω_u}^{−ω_l} S + ∫_{ω_l}^{ω_u} S (two-sided, D-2)."""
    cp = CloughPenzien.from_intensity("VI")
    lo, hi = SEISMIC_BAND_PAPER
    w = np.linspace(lo, hi, 200_001)
    trap = 2.0 * np.trapezoid(cp.psd(w), w)
    assert cp.variance(SEISMIC_BAND_PAPER) == pytest.approx(trap, rel=1e-8)
    # the total variance exceeds the band variance, and both are below the KT variance
    assert cp.variance(SEISMIC_BAND_PAPER) < cp.variance() < (0.05 * STANDARD_GRAVITY / 3.45) ** 2
    # velocity / displacement moments: ∫ S/ω² and ∫ S/ω⁴
    trap_v = 2.0 * np.trapezoid(cp.psd(w) / w**2, w)
    assert cp.spectral_moment(-2, SEISMIC_BAND_PAPER) == pytest.approx(trap_v, rel=1e-7)
    assert math.isfinite(cp.spectral_moment(-4))


@given(
    scale=st.floats(1e-6, 1e3),
    w=st.floats(-500.0, 500.0),
)
@settings(max_examples=50, deadline=None)
def test_psd_linear_in_s0(scale: float, w: float) -> None:
    """Property: S(ω) is proportional to S0 (Eq. 1)."""
    a = CloughPenzien(s0=1e-4)
    b = CloughPenzien(s0=1e-4 * scale)
    assert float(b.psd(w)) == pytest.approx(scale * float(a.psd(w)), rel=1e-12, abs=1e-300)


def test_modulation_values_and_continuity() -> None:
    """Eq. 3 with Table 1's t_b = 0.5 s, t_c = 5.5 s, c = 0.45; g = 0 for t < 0."""
    t = np.array([-1.0, 0.0, 0.25, 0.5, 3.0, 5.5, 6.5])
    g = modulation(t)
    np.testing.assert_allclose(g, [0.0, 0.0, 0.25, 1.0, 1.0, 1.0, math.exp(-0.45)], rtol=1e-15)
    eps = 1e-9
    for tk in (0.5, 5.5):
        left, right = modulation(np.array([tk - eps, tk + eps]))
        assert abs(left - right) < 1e-8
    assert modulation(np.zeros((3, 4))).shape == (3, 4)
    # t_b = 0 is an instantaneous onset
    np.testing.assert_array_equal(
        modulation(np.array([-0.1, 0.0, 1.0]), tb=0.0, tc=2.0), [0.0, 1.0, 1.0]
    )


def test_support_lags() -> None:
    """τ_j = (x_j − x_1)/V_app (Eq. 9, D-1); V_app = inf gives zeros."""
    x = np.array([10.0, 34.0, 58.0])
    np.testing.assert_allclose(support_lags(x, 120.0), [0.0, 0.2, 0.4], rtol=1e-15)
    np.testing.assert_array_equal(support_lags(x, math.inf), np.zeros(3))


@pytest.mark.parametrize(
    ("call", "fragment"),
    [
        (lambda: CloughPenzien.from_intensity("X"), "'X'"),
        (lambda: CloughPenzien.from_intensity("V"), "'V'"),
        (lambda: CloughPenzien(s0=-1.0), "-1.0"),
        (lambda: CloughPenzien(s0=1.0, zeta_g=0.0), "zeta_g"),
        (lambda: CloughPenzien.from_pga(-0.1), "-0.1"),
        (lambda: support_lags([0.0, 10.0], 0.0), "v_app"),
        (lambda: support_lags([0.0, 10.0], -300.0), "-300.0"),
        (lambda: support_lags([0.0, 10.0], math.nan), "nan"),
        (lambda: modulation(1.0, tb=2.0, tc=1.0), "tc"),
        (lambda: modulation(1.0, c=-0.1), "-0.1"),
        (lambda: CloughPenzien(1.0).variance((5.0, 1.0)), "(5.0, 1.0)"),
    ],
)
def test_bad_arguments_raise_value_error(call: object, fragment: str) -> None:
    with pytest.raises(ValueError, match=None) as info:
        call()  # type: ignore[operator]
    assert fragment in str(info.value)


def test_intensity_table_is_complete() -> None:
    assert set(INTENSITY_PGA_G) == {"0", *TABLE1_S0_M2_S3}

"""Tests of the track spectra beyond the paper: German low/high disturbance and the Chinese
ballastless-track spectrum TB/T 3352-2014.

Sources: the German spectra's constants and formulas and the Chinese standard's power laws as
decisions.md D-300 to D-304 state them (one-sided spatial PSD in m²/(rad/m), D-2; cross-level is
the elevation difference between the rails, D-302); reference RMS values: the German spectra's
usual magnitude check and the Chinese values of a public implementation's own test,
reproduced here independently (docs/results.md).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from vbipem.config import load_case
from vbipem.coupling.system import build_system
from vbipem.errors import CaseError
from vbipem.excitation.samples import track_profiles
from vbipem.excitation.track import (
    CHINA_BALLASTLESS_SEGMENTS,
    GERMAN_LEVELS,
    PAPER_WAVELENGTHS_M,
    TRACK_SPECTRA,
    ChineseBallastlessSpectrum,
    GermanHighSpectrum,
    GermanLowSpectrum,
    GermanSpectrum,
    TrackSpectrum,
    band_from_wavelengths,
    make_track_spectrum,
)
from vbipem.solvers.drivers.pem import pem_driver

CHINA_BAND = band_from_wavelengths(2.0, 200.0)  # f = 0.005–0.5 1/m, the standard's band
GERMAN_BAND = band_from_wavelengths(1.0, 80.0)  # usual band of the German spectra


def _rms_mm(spectrum: TrackSpectrum, component: str, band: tuple[float, float]) -> float:
    return math.sqrt(spectrum.variance(component, band)) * 1e3


# -- registry -------------------------------------------------------------------------------


def test_registry_and_engine_construction() -> None:
    """Registered under their case names; the engine builds every spectrum as
    ``cls(grade=..., k=...)`` (excitation_blocks.track_spectrum), which the tabulated spectra
    accept and ignore."""
    expected = {
        "german_low": GermanLowSpectrum,
        "german_high": GermanHighSpectrum,
        "china_ballastless": ChineseBallastlessSpectrum,
    }
    for name, cls in expected.items():
        assert TRACK_SPECTRA[name] is cls
        assert make_track_spectrum(name) == cls()
        sp: TrackSpectrum = TRACK_SPECTRA[name](grade=3, k=0.5)
        assert sp == cls()  # k does not scale a tabulated spectrum
        np.testing.assert_array_equal(
            sp.psd("vertical", [0.1, 1.0]), cls().psd("vertical", [0.1, 1.0])
        )
        assert sp.components == ("vertical", "alignment", "cross_level", "gauge")
    assert GermanLowSpectrum.standard_wavelengths_m == (1.0, 80.0)
    assert ChineseBallastlessSpectrum.standard_wavelengths_m == (2.0, 200.0)
    with pytest.raises(TypeError, match="abstract"):
        GermanSpectrum()
    with pytest.raises(ValueError, match="'lateral'"):
        ChineseBallastlessSpectrum().psd("lateral", 1.0)


# -- German ---------------------------------------------------------------------------------


@pytest.mark.parametrize("level", ["low", "high"])
def test_german_formulas(level: str) -> None:
    """The German formulas restated with the literal constants; cross-level is the angle
    PSD (A_v/b²)(…) times (2b)², b = 0.75 m, i.e. exactly 2.25 × the angle PSD."""
    cls = GermanLowSpectrum if level == "low" else GermanHighSpectrum
    sp = cls()
    a_v, a_a, a_g = GERMAN_LEVELS[level]
    oc, o_r, o_s, b = 0.8246, 0.0206, 0.438, 0.75
    om = np.geomspace(1e-3, 20.0, 60)
    d2 = (om**2 + o_r**2) * (om**2 + oc**2)
    d3 = d2 * (om**2 + o_s**2)
    np.testing.assert_allclose(sp.psd("vertical", om), a_v * oc**2 / d2, rtol=1e-14)
    np.testing.assert_allclose(sp.psd("alignment", om), a_a * oc**2 / d2, rtol=1e-14)
    angle = (a_v / b**2) * oc**2 * om**2 / d3  # roll-angle PSD, 1/(rad/m)
    np.testing.assert_allclose(sp.psd("cross_level", om), 2.25 * angle, rtol=1e-14)
    np.testing.assert_allclose(sp.psd("gauge", om), a_g * oc**2 * om**2 / d3, rtol=1e-14)
    # finite at Ω = 0 (Ω_r), cross-level and gauge vanish there
    assert math.isfinite(float(sp.psd("vertical", 0.0)))
    assert float(sp.psd("cross_level", 0.0)) == 0.0


@pytest.mark.parametrize(("cls", "ref_mm"), [(GermanLowSpectrum, 2.1), (GermanHighSpectrum, 3.4)])
def test_german_vertical_rms(cls: type[GermanSpectrum], ref_mm: float) -> None:
    """Magnitude check: vertical RMS over 1–80 m ≈ 2.1 mm (low), 3.4 mm (high), one-sided.
    The reference is printed to two significant figures, so it holds to ±0.05 mm (half a
    unit of its last digit); we get 2.074 and 3.394 mm. A two-sided reading would give
    RMS × √2 (2.93, 4.80 mm) and an A in cm² a factor 100 off: both fail."""
    assert _rms_mm(cls(), "vertical", GERMAN_BAND) == pytest.approx(ref_mm, abs=0.05)


# -- Chinese --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("component", "ref_mm"),
    [("vertical", 1.2203), ("alignment", 0.6678), ("cross_level", 0.5235), ("gauge", 0.3437)],
)
def test_china_rms_reference(component: str, ref_mm: float) -> None:
    """Reference RMS over 2–200 m (mm). Required: within 0.5 %. The reference
    prints four decimals, so we hold it to ±5e-5 mm (≤ 0.015 %), which implies 0.5 %. This
    fails for a missing 2π (Hz-type vs rad/m: RMS × √(2π)) or a missing 1e-6 (mm² → m²)."""
    rms = _rms_mm(ChineseBallastlessSpectrum(), component, CHINA_BAND)
    assert rms == pytest.approx(ref_mm, rel=5e-3)
    assert rms == pytest.approx(ref_mm, abs=5e-5)


@pytest.mark.parametrize("component", list(CHINA_BALLASTLESS_SEGMENTS))
def test_china_variance_closed_form(component: str) -> None:
    """Second route: ∫ A f⁻ⁿ df of each power-law segment in closed form (mm²) equals the
    quadrature of S(Ω) in m² ×1e6. Also guards the quadrature: with quad's default absolute
    tolerance (1.5e-8, against variances ~1e-7 m²) it was off by up to 5e-4 relative here."""
    seg = CHINA_BALLASTLESS_SEGMENTS[component]
    edges = [0.005, *seg.breakpoints, 0.5]
    var_mm2 = sum(
        a * (edges[i + 1] ** (1 - n) - edges[i] ** (1 - n)) / (1 - n)
        for i, (a, n) in enumerate(zip(seg.a, seg.n, strict=True))
    )
    var_m2 = ChineseBallastlessSpectrum().variance(component, CHINA_BAND)
    assert var_m2 * 1e6 == pytest.approx(var_mm2, rel=1e-8)


# Relative jumps S(f_i⁺)/S(f_i⁻) − 1 of the published coefficients (computed from the table):
# vertical +3.99e-3, −6.0e-4, +3.9e-4; alignment −2.1e-4, +3.0e-4; cross-level −1.27e-3,
# +5.8e-4; gauge +1.7e-4, +3.7e-4. The largest (vertical, f = 0.0187 1/m) sets the bound 5e-3.
@pytest.mark.parametrize(
    ("component", "i"),
    [(c, i) for c, s in CHINA_BALLASTLESS_SEGMENTS.items() for i in range(len(s.breakpoints))],
)
def test_china_continuity_at_breakpoints(component: str, i: int) -> None:
    """The piecewise law is continuous to the precision of the published coefficients (a
    wrong segment index at a breakpoint gives jumps of orders of magnitude)."""
    f = CHINA_BALLASTLESS_SEGMENTS[component].breakpoints[i]
    om = 2.0 * math.pi * f * np.array([1.0 - 1e-12, 1.0 + 1e-12])
    below, above = ChineseBallastlessSpectrum().psd(component, om)
    assert abs(above / below - 1.0) < 5e-3


def test_china_unit_conversion_pointwise() -> None:
    """S(Ω) = S(f = Ω/2π) · 1e-6 / (2π): middle vertical segment, f = 0.1 1/m."""
    a, n = 1.9784e-2, 1.3643
    expected = a / 0.1**n * 1e-6 / (2.0 * math.pi)
    got = float(ChineseBallastlessSpectrum().psd("vertical", 2.0 * math.pi * 0.1))
    assert got == pytest.approx(expected, rel=1e-14)


# -- samples --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "comp"),
    [
        ("china_ballastless", "vertical"),
        ("german_low", "cross_level"),
        ("german_high", "alignment"),
    ],
)
def test_sample_variance_equals_spectrum_integral(name: str, comp: str) -> None:
    """Eq. 62 samples as MCM draws them (samples.track_profiles, one-sided amplitude
    √(2SΔΩ), one generator per sample): E[r²] = ∫ S dΩ and E[r_x²] = ∫ Ω² S dΩ over the
    spectrum's band, pooled over 3000 samples at 10 points 137 m apart.

    Tolerance: for a Gaussian process the pooled mean of r² has the variance
    2 Σ_ab R(x_a − x_b)² / (N n²), R(d) = ∫ S cos(Ωd) dΩ the autocovariance (a random-phase
    sum has lighter tails, so this is conservative); assert within 4 SE plus the midpoint-rule
    error of the bin-centred frequencies at the production harmonic count (2000 harmonics:
    below 8e-4 here, at the steep low-wavenumber end of the Chinese vertical spectrum)."""
    sp = make_track_spectrum(name)
    assert sp.standard_wavelengths_m is not None
    band = band_from_wavelengths(*sp.standard_wavelengths_m)
    n = 3000
    every = 137 * np.arange(10)
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(20240611).spawn(n)]
    r, rx = (
        np.concatenate(z, axis=1)
        for z in zip(
            *(
                track_profiles(sp, comp, 0.0, 1.0, every[-1] + 1, band, rngs[i : i + 500])[:2]
                for i in range(0, n, 500)
            ),
            strict=True,
        )
    )
    w = np.geomspace(*band, 200_001)
    lag, count = np.unique(np.abs(np.subtract.outer(every, every)), return_counts=True)
    for est, order in ((r[every] ** 2, 0), (rx[every] ** 2, 2)):
        exact = sp.spectral_moment(comp, band, order)
        cov = np.trapezoid(w**order * sp.psd(comp, w) * np.cos(np.multiply.outer(lag, w)), w)
        se = math.sqrt(2.0 * float(np.sum(count * cov**2)) / (n * every.size**2)) / exact
        tol = 4.0 * se + 1e-3
        assert tol < 0.05  # the test can see a sidedness or unit error
        assert float(np.mean(est)) == pytest.approx(exact, rel=tol), (order, tol)


# -- case file and PEM ----------------------------------------------------------------------


def test_case_loads_german_and_checks_components(monkeypatch: pytest.MonkeyPatch) -> None:
    paper = load_case("paper")
    case = paper.with_overrides({"track.irregularity.spectrum": "german_low"})
    irr = case.track.irregularity
    assert irr.spectrum == "german_low"
    assert tuple(irr.wavelength_m) == PAPER_WAVELENGTHS_M  # the case key governs the band
    # grade is validated only for FRA (and ignored otherwise)
    assert case.with_overrides({"track.irregularity.grade": 9}).track.irregularity.grade == 9
    with pytest.raises(CaseError) as err:
        paper.with_overrides({"track.irregularity.grade": 9})
    assert err.value.key == "track.irregularity.grade"
    # gauge: defined by the spectrum, but the coupled model has no gauge DOF
    with pytest.raises(CaseError) as err:
        case.with_overrides(
            {
                "track.irregularity.spectrum": "china_ballastless",
                "track.irregularity.components": ["gauge"],
            }
        )
    assert (err.value.key or "").startswith("track.irregularity.components")

    class VerticalOnly(TrackSpectrum):
        name = "vertical_only"
        components = ("vertical",)

        def _psd(self, component: str, omega_sp: np.ndarray) -> np.ndarray:
            return np.full_like(omega_sp, 1e-7)

    monkeypatch.setitem(TRACK_SPECTRA, "vertical_only", VerticalOnly)
    with pytest.raises(CaseError, match="cross_level") as err:
        paper.with_overrides({"track.irregularity.spectrum": "vertical_only"})
    assert err.value.key == "track.irregularity.components"
    ok = paper.with_overrides(
        {
            "track.irregularity.spectrum": "vertical_only",
            "track.irregularity.components": ["vertical"],
        }
    )
    assert ok.track.irregularity.components == ["vertical"]


def test_pem_sd_ratio_high_over_low(small_case) -> None:
    """PEM is linear in the PSD and S_v(high)/S_v(low) = A_v,high/A_v,low at every Ω (same
    Ω_c, Ω_r), so every SD of a vertical-only track run scales by √(A_v,high/A_v,low)."""
    base = small_case.with_overrides(
        {
            "analysis.sources": ["track"],
            "track.irregularity.components": ["vertical"],
            "track.irregularity.spectrum": "german_low",
        }
    )
    system = build_system(base)
    low = pem_driver(base, system=system)
    high = pem_driver(
        base.with_overrides({"track.irregularity.spectrum": "german_high"}), system=system
    )
    ratio = math.sqrt(GERMAN_LEVELS["high"].a_v / GERMAN_LEVELS["low"].a_v)
    for v in (
        "bridge_vertical_acceleration",
        "bridge_vertical_displacement",
        "car_vertical_acceleration",
        "wheel_vertical_force",
    ):
        a, b = low[v].values, high[v].values
        assert np.all(np.isfinite(a)) and np.all(np.isfinite(b)) and float(a.max()) > 0.0, v
        np.testing.assert_allclose(b, ratio * a, rtol=1e-6, atol=1e-12 * float(b.max()), err_msg=v)

"""The band limit of the bridge accelerations (``analysis.bridge_acceleration_cutoff_hz``,
decisions.md D-43): a 4th-order Butterworth low-pass applied step by step."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as ss

import vbipem
from vbipem.errors import CaseError
from vbipem.response.low_pass import StepLowPass


def _through(lp: StepLowPass, x: np.ndarray) -> np.ndarray:
    """x (time, rows, columns) through ``lp`` one step at a time."""
    out = np.empty_like(x)
    for k in range(x.shape[0]):
        y = x[k].copy()
        lp(y)
        out[k] = y
    return out


@pytest.mark.parametrize("f_hz", [5.0, 30.0, 60.0])
def test_the_steady_gain_is_the_butterworth_magnitude(f_hz):
    """A sinusoid at f through the filter settles to the amplitude of the digital Butterworth
    response with the bilinear transform prewarped at f_c (Oppenheim & Schafer, Discrete-Time
    Signal Processing, §7.1): |H|² = 1 / (1 + (tan(π f / f_s) / tan(π f_c / f_s))^(2 n)),
    1/√2 at the cutoff whatever the time step."""
    dt, fc, n = 0.002, 30.0, 4
    t = np.arange(0, 3.0, dt)
    x = np.sin(2 * np.pi * f_hz * t)[:, None, None] * np.ones((1, 2, 1))
    lp = StepLowPass(fc, dt, np.array([0]))
    y = _through(lp, x)
    tail = t > 2.0
    amp = np.sqrt(2.0) * y[tail, 0, 0].std()
    ratio = np.tan(np.pi * f_hz * dt) / np.tan(np.pi * fc * dt)
    expected = 1.0 / np.sqrt(1.0 + ratio ** (2 * n))
    assert amp == pytest.approx(expected, rel=2e-3)
    # rows not named pass unchanged
    np.testing.assert_array_equal(y[:, 1, 0], x[:, 1, 0])


def test_step_by_step_equals_the_whole_record_filtered_and_handles_complex_columns():
    """Filtering one step at a time (the engine's way) is scipy's sosfilt of the whole record
    from rest, for real and complex (PEM's pseudo-response) columns alike."""
    rng = np.random.default_rng(4)
    x = rng.standard_normal((400, 3, 5)) + 1j * rng.standard_normal((400, 3, 5))
    lp = StepLowPass(30.0, 0.002, np.array([0, 2]))
    y = _through(lp, x)
    sos = ss.butter(4, 30.0, fs=500.0, output="sos")
    ref = ss.sosfilt(sos, x[:, [0, 2]], axis=0)
    np.testing.assert_allclose(y[:, [0, 2]], ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(y[:, 1], x[:, 1])


def test_a_cutoff_at_or_above_nyquist_filters_nothing(paper_case):
    """The time grid carries nothing above 1/(2 dt): such a cutoff is moot and filters
    nothing; a cutoff ≤ 0 is refused, naming the key."""
    case = paper_case.with_overrides({"analysis.bridge_acceleration_cutoff_hz": 250.0})
    assert case.analysis.bridge_acceleration_low_pass_hz is None
    assert paper_case.analysis.bridge_acceleration_low_pass_hz == 30.0
    with pytest.raises(CaseError, match="bridge_acceleration_cutoff_hz"):
        paper_case.with_overrides({"analysis.bridge_acceleration_cutoff_hz": 0.0})
    with pytest.raises(ValueError, match="Nyquist"):
        StepLowPass(250.0, 0.002, np.array([0]))


@pytest.fixture(scope="module")
def one_span(paper_case):
    return paper_case.with_overrides(
        {
            "bridge.n_spans": 1,
            "train.cars": ["motor"],
            "analysis.sources": ["track"],
            "analysis.n_modes": 30,
            "bridge.elements_per_span": 8,
            "track.rail_elements_per_spacing": 1,
            "analysis.run_in_s": 0.0,  # the filter acts on outputs; no run-in needed
        }
    )


def test_the_engine_filters_the_bridge_accelerations_and_nothing_else(one_span):
    """One realisation with the cutoff equals the unfiltered realisation's bridge accelerations
    through the same filter from the first output time, and every other output unchanged:
    the filter acts on the outputs, never on the dynamics."""
    cut = one_span.with_overrides({"analysis.bridge_acceleration_cutoff_hz": 20.0})
    raw = one_span.with_overrides({"analysis.bridge_acceleration_cutoff_hz": "none"})
    a = vbipem.simulate_sample(cut, seed=2)
    b = vbipem.simulate_sample(raw, seed=2)
    sos = ss.butter(4, 20.0, fs=1.0 / one_span.analysis.dt_s, output="sos")
    for name in ("bridge_vertical_acceleration", "bridge_lateral_acceleration"):
        ref = ss.sosfilt(sos, b[name].values, axis=0)
        scale = np.abs(ref).max()
        assert scale > 0
        np.testing.assert_allclose(a[name].values, ref, rtol=0, atol=1e-9 * scale)
    for name in (
        "bridge_vertical_displacement",
        "wheel_vertical_force",
        "car_vertical_acceleration",
    ):
        np.testing.assert_array_equal(a[name].values, b[name].values)
    # the girder's response above 20 Hz is a real part of the raw acceleration
    assert a["bridge_vertical_acceleration"].std() < 0.9 * b["bridge_vertical_acceleration"].std()

"""The prewarped track pseudo-excitation (``analysis.frequency_prewarp``, decisions.md D-48).

The average-acceleration Newmark rule is the trapezoidal rule on (x, ẋ); its steady response
to a sampled harmonic e^{iω_t t_k} is the continuous response at ω̂ = (2/Δt) tan(ω_tΔt/2)
(the bilinear transformation: Oppenheim & Schafer, Discrete-Time Signal Processing, §7.1;
Newmark's average-acceleration rule as the trapezoidal rule: Hughes, The Finite Element
Method, ch. 9). A PEM column that stands for ω
is therefore driven at ω_t = (2/Δt) arctan(ωΔt/2), with its amplitudes (ṙ = iω r, r̈ = −ω² r)
and wheelset lags at ω.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import scipy.signal as ss

from vbipem.coupling.system import build_system, with_case
from vbipem.kinematics import Kinematics
from vbipem.response.low_pass import StepLowPass, low_pass_sos
from vbipem.solvers.blocks.source_blocks import TrackPseudoBlock, make_track_blocks
from vbipem.solvers.drivers.pem import pem_driver
from vbipem.solvers.integration.newmark import integrate, prewarped_frequency

#: a 2-DOF chain (kg, N/m, N s/m): modes near 10 and 19 rad/s, ~2–4 % damping
M2 = np.diag([2.0, 1.0])
K2 = np.array([[400.0, -150.0], [-150.0, 150.0]])
C2 = 0.004 * K2 + 0.2 * M2


class _Harmonic:
    """The 2-DOF chain under F_k = f̂ e^{iw t_k} (the integrator's StepSystem)."""

    def __init__(self, f: np.ndarray, w: float, dt: float) -> None:
        self.f, self.w, self.dt = f, w, dt

    def matrices(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return M2, C2, K2

    def forcing(self, k: int) -> np.ndarray:
        return (self.f * np.exp(1j * self.w * k * self.dt))[:, None]


def _steady(w_time: float, dt: float, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Displacement and acceleration amplitudes over the last steps (the start transient
    decayed to e^{−ζω t} < 1e-9), e^{−i w_time t} taken off."""
    f = np.array([1.0, 0.3])
    out: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def observe(k: int, x: Any, v: Any, a: Any) -> None:
        if k > n_steps - 5:
            ph = np.exp(-1j * w_time * k * dt)
            out[k] = (x[:, 0] * ph, a[:, 0] * ph)

    integrate(_Harmonic(f, w_time, dt), n_steps, dt, observe, constant_operator=True)
    x = np.mean([v[0] for v in out.values()], axis=0)
    a = np.mean([v[1] for v in out.values()], axis=0)
    return x, a


@pytest.mark.parametrize("w", [8.0, 14.0, 25.0])
def test_a_prewarped_drive_gives_the_continuous_steady_response(w):
    """Driven at ω_t = (2/Δt) arctan(ωΔt/2) with ωΔt up to 2.5, the integrated steady
    displacement and acceleration are the continuous ones at ω, (K + iωC − ω²M)⁻¹ f̂ and −ω²
    times it, to 1e-8; driven at ω itself they are those at (2/Δt) tan(ωΔt/2), more than 5 %
    off (the time step's frequency error that the prewarp removes)."""
    dt, n_steps = 0.1, 1200  # ζω t ≥ 0.2 · 120 s: the start transient has decayed
    f = np.array([1.0, 0.3])

    def exact(om: float) -> np.ndarray:
        return np.linalg.solve(K2 + 1j * om * C2 - om**2 * M2, f)

    x, a = _steady(float(prewarped_frequency(w, dt)), dt, n_steps)
    np.testing.assert_allclose(x, exact(w), rtol=1e-8)
    np.testing.assert_allclose(a, -(w**2) * exact(w), rtol=1e-8)
    x_plain, _ = _steady(w, dt, n_steps)
    w_hat = 2.0 / dt * np.tan(0.5 * w * dt)
    np.testing.assert_allclose(x_plain, exact(w_hat), rtol=1e-8)
    assert np.max(np.abs(x_plain / exact(w) - 1)) > 0.05


def test_prewarped_frequencies_tend_to_omega_and_stay_below_nyquist():
    """ω_t → ω as ωΔt → 0 with ω − ω_t ≈ ω³Δt²/12 (arctan's series), and ω_t < π/Δt."""
    dt = 0.002
    w = np.geomspace(1.0, 1e5, 50)
    wt = prewarped_frequency(w, dt)
    small = w * dt < 1e-2
    np.testing.assert_allclose((w - wt)[small], (w**3 * dt**2 / 12)[small], rtol=1e-3)
    assert np.all(wt < np.pi / dt) and np.all(np.diff(wt) > 0)


def test_the_track_block_runs_at_the_prewarped_frequency_with_physical_lags_and_rates():
    """Prewarped, r̃_l(t) = √(S Δω) e^{i(ω_t t − ω τ_l)}: it advances by e^{iω_t h} over h,
    wheelset l lags wheelset 1 by the phase ω τ_l of the physical frequency, and ṙ, r̈ are
    iω r̃ and −ω² r̃ (the column's physical rates, not its time derivatives)."""
    x_w0 = np.array([0.0, -2.5, -17.5, -20.0])
    omega, dt = np.array([30.0, 150.0, 450.0]), 0.002
    wt = prewarped_frequency(omega, dt)
    kin = Kinematics(speed_m_s=80.0, x_w0=x_w0, run_in_s=0.5)
    amp = np.array([1e-3, 4e-4, 1e-4])
    blk = TrackPseudoBlock("track_vertical", omega, amp, 1, kin, time_omega=wt)
    assert blk.prewarped
    t, h = 0.37, 0.0123
    r, rd, rdd = blk.wheel_inputs(t)
    tau = (x_w0[0] - x_w0) / 80.0
    np.testing.assert_allclose(
        r[1::3], amp * np.exp(1j * (wt * t - omega * tau[:, None])), rtol=1e-12
    )
    np.testing.assert_allclose(blk.wheel_inputs(t + h)[0], r * np.exp(1j * wt * h), rtol=1e-12)
    np.testing.assert_allclose(rd, 1j * omega * r, rtol=1e-12)
    np.testing.assert_allclose(rdd, -(omega**2) * r, rtol=1e-12)
    sub = blk.subset(np.array([2, 0]))  # a worker's share keeps each column's two frequencies
    np.testing.assert_array_equal(sub.time_omega, wt[[2, 0]])
    np.testing.assert_allclose(sub.wheel_inputs(t)[0][1::3], r[1::3][:, [2, 0]], rtol=1e-14)
    plain = TrackPseudoBlock("track_vertical", omega, amp, 1, kin)
    assert not plain.prewarped


@pytest.fixture(scope="module")
def fast_train(small_case):
    """The reduced coupled case at 300 km/h, track source, short window, and its system."""
    case = small_case.with_overrides(
        {
            "train.speed_kmh": 300.0,
            "analysis.sources": ["track"],
            "analysis.t_end_s": 0.4,
            "analysis.run_in_s": 0.3,
            "analysis.n_frequencies": 12,
        }
    )
    return case, build_system(case)


def test_the_case_prewarps_its_track_blocks_at_its_time_step(fast_train):
    """``analysis.frequency_prewarp`` (default true) gives every track block the prewarped
    time frequencies of ``analysis.dt_s``; false (the paper's method) the frequencies
    themselves."""
    from vbipem.config import PAPER_METHOD

    assert PAPER_METHOD["analysis.frequency_prewarp"] is False
    case = fast_train[0].with_overrides({"analysis.dt_s": 0.004})
    kin = fast_train[1].kinematics
    for blk in make_track_blocks(case, kin, 8):
        np.testing.assert_allclose(blk.time_omega, 500.0 * np.arctan(0.002 * blk.omega))
        assert blk.prewarped
    off = case.with_overrides({"analysis.frequency_prewarp": False})
    assert not any(b.prewarped for b in make_track_blocks(off, kin, 8))


@pytest.mark.parametrize("f_hz", [5.0, 30.0, 60.0])
def test_behind_prewarped_columns_the_low_pass_has_the_analog_gain(f_hz):
    """For a column standing for f and running at f_t (prewarped), the matched filter's steady
    gain is the analog Butterworth's at f, 1/√(1 + (f/f_c)^8); the cutoff-prewarped design
    (for unwarped signals) would give it at tan(π f_t Δt)/π Δt."""
    dt, fc = 0.002, 30.0
    ft = float(prewarped_frequency(2 * np.pi * f_hz, dt)) / (2 * np.pi)
    t = np.arange(0, 3.0, dt)
    x = np.exp(2j * np.pi * ft * t)[:, None, None]
    lp = StepLowPass(fc, dt, np.array([0]), prewarped_input=True)
    y = np.empty_like(x)
    for k in range(t.size):
        yk = x[k].copy()
        lp(yk)
        y[k] = yk
    gain = np.abs(y[t > 2.0, 0, 0]).mean()
    assert gain == pytest.approx(1.0 / np.sqrt(1.0 + (f_hz / fc) ** 8), rel=1e-6)
    _, h = ss.sosfreqz(low_pass_sos(fc, dt), worN=[ft], fs=1 / dt)
    if f_hz >= 30.0:  # the unmatched design passes more there
        assert abs(h[0]) > gain * 1.005


def test_prewarped_wheel_forces_are_converged_in_the_time_step(fast_train):
    """On the reduced coupled case at 300 km/h (FRA band up to 75 Hz, the wheel on the
    rail–fastener spring near 50 Hz), halving dt from 2 ms moves no prewarped SD of the wheel
    forces, offload factor or bridge by 0.3 %, where without the prewarp the vertical force
    moves by more than 2 %, the lateral force by more than 1 % and the bridge's vertical
    acceleration by more than 0.7 %: what is left of the time step's error is its part in
    the time-varying coupling, not in the frequency of the input."""
    base, system = fast_train
    names = (
        "wheel_vertical_force",
        "wheel_lateral_force",
        "offload_factor",
        "bridge_vertical_acceleration",
    )
    sd: dict[tuple[bool, float], dict[str, float]] = {}
    for warp in (True, False):
        for dt in (0.002, 0.001):
            c = base.with_overrides({"analysis.dt_s": dt, "analysis.frequency_prewarp": warp})
            ds = pem_driver(c, system=with_case(system, c))
            assert ds.attrs["frequency_prewarp"] == int(warp)
            sd[warp, dt] = {k: float(ds[k].max()) for k in names}
    change = {
        w: {k: abs(sd[w, 0.002][k] / sd[w, 0.001][k] - 1) for k in names} for w in (True, False)
    }
    assert max(change[True].values()) < 0.003, change[True]
    plain = change[False]
    assert plain["wheel_vertical_force"] > 0.02, plain
    assert plain["wheel_lateral_force"] > 0.01, plain
    assert plain["bridge_vertical_acceleration"] > 0.007, plain

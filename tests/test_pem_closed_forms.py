"""PEM against closed forms (issue 5): SDOF under white noise and Clough–Penzien, modulated
white noise against the Lyapunov covariance equation, a 2-DOF two-support system with wave
passage against an independent frequency-domain calculation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from vbipem.excitation import CloughPenzien, modulation
from vbipem.solvers.excitation_blocks import frequency_grid
from vbipem.solvers.pem_linear import pem_time_invariant

WN = 2 * np.pi * 1.0  # SDOF natural frequency, rad/s
ZETA = 0.05


def _sdof():
    m = np.array([[1.0]])
    return m, np.array([[2 * ZETA * WN]]), np.array([[WN**2]]), -np.ones((1, 1))


def test_sdof_white_noise_stationary_variance():
    """x'' + 2ζω x' + ω² x = −ü_g, ü_g white with two-sided S0: σ_x² = π S0 / (2 ζ ω³)
    (Clough & Penzien, Dynamics of Structures, 2nd ed., Eq. 22-29 / Crandall & Mark 1963)."""
    s0 = 0.01
    om, w = frequency_grid(0.05, 200.0, 800, "log")
    pseudo = np.sqrt(2 * s0 * w)[None, :] + 0j  # one-sided G = 2 S0
    t = np.arange(0, 35.0, 0.005)
    vx, _va = pem_time_invariant(*_sdof(), om, pseudo, t)
    exact = np.pi * s0 / (2 * ZETA * WN**3)
    # band truncation below 1e-4 relative; the transient decays as exp(−2ζωt) (e^-50 at 40 s)
    assert vx[-1, 0] == pytest.approx(exact, rel=0.01)


def test_sdof_clough_penzien_stationary_variance():
    """σ_x² = ∫ |H(ω)|² S_CP(ω) dω over ±band, integrated independently with scipy.quad."""
    cp = CloughPenzien.from_intensity("VII")
    band = (0.2 * np.pi, 100 * np.pi)
    om, w = frequency_grid(*band, 800, "log")
    pseudo = np.sqrt(2 * cp.psd(om) * w)[None, :] + 0j
    t = np.arange(0, 40.0, 0.005)
    vx, _ = pem_time_invariant(*_sdof(), om, pseudo, t)

    def h2(x: float) -> float:
        return 1.0 / ((WN**2 - x**2) ** 2 + (2 * ZETA * WN * x) ** 2)

    ref = 2 * quad(lambda x: h2(x) * float(cp.psd(x)), *band, points=[WN, 25.13], limit=400)[0]
    assert vx[-1, 0] == pytest.approx(ref, rel=0.01)


def test_sdof_modulated_white_noise_matches_lyapunov():
    """Uniformly modulated white noise g(t) w(t): the covariance P of z = [x, ẋ] obeys
    Ṗ = A P + P Aᵀ + 2π S0 g(t)² B Bᵀ (Lin 1967, Probabilistic Theory of Structural Dynamics,
    §5.5); PEM σ(t) must agree within 1 % at all t once σ is non-negligible."""
    s0 = 0.01
    om, w = frequency_grid(0.05, 300.0, 1000, "log")
    pseudo = np.sqrt(2 * s0 * w)[None, :] + 0j
    t = np.arange(0, 15.0, 0.002)

    def g(tt: float) -> np.ndarray:
        return modulation(np.array([tt]), 0.5, 5.5, 0.45)

    vx, _ = pem_time_invariant(*_sdof(), om, pseudo, t, modulation=g)
    A = np.array([[0.0, 1.0], [-(WN**2), -2 * ZETA * WN]])
    B = np.array([[0.0], [-1.0]])

    def rhs(tt: float, p: np.ndarray) -> np.ndarray:
        P = p.reshape(2, 2)
        gg = float(g(tt)[0])
        return (A @ P + P @ A.T + 2 * np.pi * s0 * gg**2 * (B @ B.T)).ravel()

    sol = solve_ivp(rhs, (0, t[-1]), np.zeros(4), t_eval=t, rtol=1e-9, atol=1e-14, max_step=0.01)
    lyap = sol.y[0]
    sd_p, sd_l = np.sqrt(vx[:, 0]), np.sqrt(np.maximum(lyap, 0.0))
    mask = sd_l > 0.05 * sd_l.max()
    assert np.max(np.abs(sd_p[mask] / sd_l[mask] - 1)) < 0.01


def test_two_dof_two_supports_wave_passage_frequency_domain():
    """Two masses on their own supports, coupled by a spring; support 2 lags support 1 by
    τ = d / V_app (Eq. 9). Stationary absolute displacement variance from PEM time stepping
    equals the frequency-domain integral Σ |H(ω) P(ω)|² Δω with H = (K − ω²M + iωC)⁻¹ L_d,
    computed here directly (Der Kiureghian & Neuenhofer 1992 set-up)."""
    m1, m2, k1, k2, kc = 1.0, 2.0, 40.0, 90.0, 15.0
    M = np.diag([m1, m2])
    K = np.array([[k1 + kc, -kc], [-kc, k2 + kc]])
    C = 0.02 * M + 0.01 * K
    Kg = np.diag([-k1, -k2])  # K_fg: each mass tied to its support by k1, k2
    tau = 0.15
    s0 = 0.02
    om, w = frequency_grid(0.3, 100.0, 1200, "log")
    P = np.sqrt(2 * s0 * w)[None, :] * np.exp(-1j * om[None, :] * np.array([[0.0], [tau]]))
    # absolute formulation with support displacement u_g = −ü_g/ω²: load = −K_g u_g
    pseudo_disp = -P / om**2
    t = np.arange(0, 30.0, 0.005)
    vx, va = pem_time_invariant(M, C, K, -Kg, om, pseudo_disp.astype(complex), t)
    Z = K[None] - om[:, None, None] ** 2 * M[None] + 1j * om[:, None, None] * C[None]
    H = np.linalg.solve(Z, np.broadcast_to(-Kg, (om.size, 2, 2)))
    X = np.einsum("wij,jw->iw", H, pseudo_disp)
    np.testing.assert_allclose(vx[-1], np.sum(np.abs(X) ** 2, axis=1), rtol=0.01)
    ref_a = np.sum(np.abs(om**2 * X) ** 2, axis=1)
    np.testing.assert_allclose(va[-1], ref_a, rtol=0.01)
    # and the lag matters: with τ = 0 the acceleration variance differs by far more
    X0 = np.einsum("wij,jw->iw", H, -np.sqrt(2 * s0 * w)[None, :] / om**2 * np.ones((2, 1)))
    assert np.max(np.abs(np.sum(np.abs(om**2 * X0) ** 2, axis=1) / ref_a - 1)) > 0.05

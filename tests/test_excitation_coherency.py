"""Tests of vbipem.excitation.coherency: PSD matrix (Eq. 10) and pseudo vectors (Eqs. 11–16).

Convention under test (module docstring): S_jk ∝ E[X_j* X_k], S = P* Pᵀ (Eq. 15), pure
wave passage S_jk = S e^{iω(τ_j − τ_k)} (Eq. 9), P_j = √S e^{−iωτ_j} (Eq. 16).
The sample-based check of the same convention is in test_excitation_samples.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from vbipem.excitation import (
    COHERENCY_MODELS,
    SEISMIC_BAND_PAPER,
    CloughPenzien,
    CoherencyModel,
    LucoWong1986,
    WavePassage,
    make_coherency_model,
    psd_matrix,
    support_lags,
)

X_PAPER = np.arange(11) * 24.0  # 10 spans of 24 m: supports of the paper case, m
OMEGA = np.linspace(*SEISMIC_BAND_PAPER, 64)
CP = CloughPenzien.from_intensity("VI")


def reconstruct(p: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """Σ_k p_k* p_kᵀ = P* Pᵀ (Eq. 15), vectorised over ω."""
    return np.einsum("wjk,wlk->wjl", np.conj(p), p)


def assert_hermitian_psd(s: NDArray[np.complex128]) -> None:
    np.testing.assert_allclose(
        s, np.conj(np.swapaxes(s, -1, -2)), rtol=0, atol=1e-15 * np.abs(s).max()
    )
    lam = np.linalg.eigvalsh(s)
    trace = np.trace(s, axis1=-2, axis2=-1).real
    assert np.all(lam >= -1e-12 * trace[:, None])


def test_registry() -> None:
    assert COHERENCY_MODELS["wave_passage"] is WavePassage
    assert COHERENCY_MODELS["luco_wong_1986"] is LucoWong1986
    for name, cls in COHERENCY_MODELS.items():
        assert cls.name == name
    assert make_coherency_model("wave_passage", v_app=500.0) == WavePassage(500.0)
    with pytest.raises(ValueError, match="'cosine'"):
        make_coherency_model("cosine")


def test_wave_passage_matrix_is_eq9() -> None:
    """γ_jk = exp(iθ_jk), θ_jk = ω(τ_j − τ_k) = −ω d_jk / V_app for k right of j (Eq. 9)."""
    v = 500.0
    g = WavePassage(v).matrix(OMEGA, X_PAPER)
    tau = support_lags(X_PAPER, v)
    expected = np.exp(1j * OMEGA[:, None, None] * (tau[None, :, None] - tau[None, None, :]))
    np.testing.assert_allclose(g, expected, rtol=0, atol=1e-13)
    # j = 1, k = 2: θ = −ω d / V_app
    np.testing.assert_allclose(
        np.angle(g[:, 0, 1]), np.angle(np.exp(-1j * OMEGA * 24.0 / v)), atol=1e-12
    )


@pytest.mark.parametrize("v_app", [100.0, 500.0, 5000.0, math.inf])
def test_wave_passage_pseudo_vector_closed_form(v_app: float) -> None:
    """P = B D Q (Eqs. 12–16): P_j = √S e^{−iωτ_j}; P* Pᵀ equals the PSD matrix (Eq. 15)."""
    model = WavePassage(v_app)
    s_auto = CP.psd(OMEGA)
    p = model.pseudo_vectors(OMEGA, X_PAPER, s_auto)
    assert p.shape == (OMEGA.size, X_PAPER.size, 1)
    tau = support_lags(X_PAPER, v_app)
    np.testing.assert_allclose(
        p[:, :, 0], np.sqrt(s_auto)[:, None] * np.exp(-1j * np.outer(OMEGA, tau))
    )
    s = psd_matrix(OMEGA, X_PAPER, s_auto, model)
    np.testing.assert_allclose(reconstruct(p), s, rtol=0, atol=1e-14 * s_auto.max())
    assert_hermitian_psd(s)
    # the generic eigendecomposition route of the base class gives the same S (rank one)
    p_eig = CoherencyModel.pseudo_vectors(model, OMEGA, X_PAPER, s_auto)
    assert p_eig.shape[-1] == 1
    np.testing.assert_allclose(reconstruct(p_eig), s, rtol=0, atol=1e-13 * s_auto.max())


def test_uniform_limit() -> None:
    """V_app = ∞ (uniform excitation) equals a very large V_app (Eq. 9).

    |e^{−iωτ} − 1| <= ωτ = ω d / V: with ω <= 100π rad/s and d <= 240 m this is 7.5e-8 for
    V = 1e12 m/s and 7.5e-11 for V = 1e15 m/s (the 1e-9 level).
    """
    s_auto = CP.psd(OMEGA)
    p_inf = WavePassage(math.inf).pseudo_vectors(OMEGA, X_PAPER, s_auto)
    scale = math.sqrt(s_auto.max())
    for v, bound in [(1e12, 7.6e-8), (1e15, 1e-9)]:
        p_v = WavePassage(v).pseudo_vectors(OMEGA, X_PAPER, s_auto)
        assert np.max(np.abs(p_v - p_inf)) <= bound * scale
        g_v = WavePassage(v).matrix(OMEGA, X_PAPER)
        assert np.max(np.abs(g_v - WavePassage(math.inf).matrix(OMEGA, X_PAPER))) <= bound
    np.testing.assert_array_equal(WavePassage(math.inf).matrix(OMEGA, X_PAPER), 1.0 + 0j)


def test_luco_wong_rank_and_reconstruction() -> None:
    """Luco & Wong (1986) with γ_c = 0.3, V_s = 300 m/s has rank > 1; the eigen pseudo
    vectors (λ > 1e-10·trace) reproduce S(ω) to the dropped-variance level."""
    model = LucoWong1986(v_app=800.0, gamma_c=0.3, v_s=300.0)
    s_auto = CP.psd(OMEGA)
    s = model.psd_matrix(OMEGA, X_PAPER, s_auto)
    assert_hermitian_psd(s)
    p = model.pseudo_vectors(OMEGA, X_PAPER, s_auto, tol=1e-10)
    assert p.shape[-1] > 1
    # dropped eigenvalues are each < tol·trace, so the error is < n_b · tol · trace
    trace = np.trace(s, axis1=-2, axis2=-1).real
    err = np.abs(reconstruct(p) - s).max(axis=(1, 2))
    assert np.all(err <= X_PAPER.size * 1e-10 * trace + 1e-15 * trace)
    # exact with tol = 0
    np.testing.assert_allclose(
        reconstruct(model.pseudo_vectors(OMEGA, X_PAPER, s_auto, tol=0.0)),
        s,
        rtol=0,
        atol=1e-13 * s_auto.max(),
    )
    # modulus: exp[−(γ_c ω d / V_s)²]; phase: the wave passage phase
    g = model.matrix(OMEGA, X_PAPER)
    d = 48.0
    np.testing.assert_allclose(
        np.abs(g[:, 0, 2]), np.exp(-((0.3 * OMEGA * d / 300.0) ** 2)), rtol=1e-12
    )
    np.testing.assert_allclose(
        g[:, 0, 2] / np.abs(g[:, 0, 2]), WavePassage(800.0).matrix(OMEGA, X_PAPER)[:, 0, 2]
    )
    # γ_c = 0 is pure wave passage
    np.testing.assert_allclose(
        LucoWong1986(800.0, 0.0, 300.0).matrix(OMEGA, X_PAPER),
        WavePassage(800.0).matrix(OMEGA, X_PAPER),
    )


def test_eigen_pseudo_vectors_zero_padding_and_zero_psd() -> None:
    """n_vec is the largest rank kept over ω; ω with S = 0 (ω = 0 for CP) gives zero columns."""
    model = LucoWong1986(v_app=math.inf, gamma_c=0.2, v_s=500.0)
    w = np.array([0.0, 1.0, 300.0])  # rank grows with ω (the coherency decays)
    p = model.pseudo_vectors(w, X_PAPER, CP.psd(w))
    assert np.all(p[0] == 0.0)
    ranks = (np.abs(p) > 0).any(axis=1).sum(axis=1)
    assert ranks[1] < ranks[2] == p.shape[-1]


@given(
    x=st.lists(st.floats(0.0, 500.0), min_size=1, max_size=8).map(sorted),
    v_app=st.one_of(st.floats(10.0, 1e5), st.just(math.inf)),
    gamma_c=st.floats(0.0, 1.0),
    w=st.floats(0.0, 400.0),
)
@settings(max_examples=60, deadline=None)
def test_property_hermitian_psd_and_reconstruction(
    x: list[float], v_app: float, gamma_c: float, w: float
) -> None:
    """Property: for any supports, the PSD matrix is Hermitian PSD and P* Pᵀ = S."""
    omega = np.array([w])
    s_auto = np.array([1.0])
    for model in (WavePassage(v_app), LucoWong1986(v_app, gamma_c, 250.0)):
        s = model.psd_matrix(omega, x, s_auto)
        assert_hermitian_psd(s)
        np.testing.assert_allclose(np.diagonal(s, axis1=1, axis2=2), 1.0, rtol=1e-14)
        p = model.pseudo_vectors(omega, x, s_auto, tol=0.0)
        np.testing.assert_allclose(reconstruct(p), s, rtol=0, atol=1e-12)


def test_site_dependent_auto_psd() -> None:
    """psd_values of shape (n_omega, n_b): S_jk = γ_jk √(S_jj S_kk) (Eq. 10)."""
    rng = np.random.default_rng(3)
    s_auto = rng.uniform(0.5, 2.0, size=(OMEGA.size, 3))
    x = [0.0, 30.0, 90.0]
    model = WavePassage(300.0)
    s = psd_matrix(OMEGA, x, s_auto, model)
    np.testing.assert_allclose(np.diagonal(s, axis1=1, axis2=2).real, s_auto)
    np.testing.assert_allclose(reconstruct(model.pseudo_vectors(OMEGA, x, s_auto)), s, atol=1e-14)


@pytest.mark.parametrize(
    ("call", "fragment"),
    [
        (lambda: WavePassage(0.0), "0.0"),
        (lambda: WavePassage(-5.0), "-5.0"),
        (lambda: LucoWong1986(100.0, -0.1, 300.0), "-0.1"),
        (lambda: LucoWong1986(100.0, 0.1, 0.0), "v_s"),
        (lambda: WavePassage(100.0).pseudo_vectors(OMEGA, X_PAPER, np.ones(3)), "(3,)"),
        (lambda: WavePassage(100.0).pseudo_vectors(OMEGA, X_PAPER, -np.ones(OMEGA.size)), ">= 0"),
        (
            lambda: LucoWong1986().pseudo_vectors(OMEGA, X_PAPER, np.ones(OMEGA.size), tol=1.5),
            "1.5",
        ),
    ],
)
def test_bad_arguments(call: object, fragment: str) -> None:
    with pytest.raises(ValueError) as info:
        call()  # type: ignore[operator]
    assert fragment in str(info.value)

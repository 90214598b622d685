"""Coherency models beyond pure wave passage ("Beyond the paper", item 2).

Harichandran–Vanmarcke (1986) and Der Kiureghian (1996) next to Luco–Wong (1986) and the
paper's wave passage: limits and a hand value of each formula, Hermitian positive
semi-definite S(ω) on a 10-support line, the ε eigen truncation, the case keys
``seismic.coherency_params`` / ``seismic.eigen_tolerance``, the MCM synthesis (a Deodatis
(1996) spectral representation with the eigen factor of S), and PEM against MCM on the
reduced coupled case with an incoherent input.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray
from scipy.integrate import quad

from vbipem.cli import main as cli_main
from vbipem.config import Case
from vbipem.coupling.system import CoupledSystem, build_system
from vbipem.errors import CaseError
from vbipem.excitation.coherency import (
    COHERENCY_MODELS,
    DEFAULT_EIGEN_TOLERANCE,
    CoherencyModel,
    DerKiureghian1996,
    HarichandranVanmarcke1986,
    LucoWong1986,
    WavePassage,
    coherency_parameters,
    make_coherency_model,
    retained_eigenpairs,
)
from vbipem.excitation.seismic import CloughPenzien
from vbipem.solvers.blocks.source_blocks import make_seismic_block, seismic_spectrum
from vbipem.solvers.drivers.mcm import mcm_driver, sample_rngs, seismic_histories
from vbipem.solvers.drivers.pem import pem_driver

X10 = 30.0 * np.arange(10)  # a 10-support line, 30 m spacing, m
OMEGA = np.geomspace(0.2 * math.pi, 100 * math.pi, 40)  # rad/s
CP = CloughPenzien.from_intensity("VI")
V_APP = 800.0  # m/s

#: DK with four different sites over the 10 supports (ω_j in rad/s, ζ_j)
SITES_OMEGA = [5.0, 10.0, 15.0, 25.0, 5.0, 10.0, 15.0, 25.0, 8.0, 12.0]
SITES_ZETA = [0.2, 0.4, 0.6, 0.3, 0.5, 0.4, 0.2, 0.6, 0.35, 0.45]


def all_models() -> list[CoherencyModel]:
    return [
        WavePassage(V_APP),
        LucoWong1986(V_APP, 0.3, 300.0),
        HarichandranVanmarcke1986(V_APP),
        HarichandranVanmarcke1986(math.inf, k=500.0),
        DerKiureghian1996(V_APP, alpha=0.4, v_s=300.0),
        DerKiureghian1996(V_APP, 0.4, 300.0, SITES_OMEGA, SITES_ZETA),
    ]


def reconstruct(p: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """Σ_k p_k* p_kᵀ = P* Pᵀ (Eq. 15), vectorised over ω."""
    return np.einsum("wjk,wlk->wjl", np.conj(p), p)


def trace(s: NDArray[np.complex128]) -> NDArray[np.float64]:
    return np.asarray(np.trace(s, axis1=-2, axis2=-1).real)


# ---- the formulas ----------------------------------------------------------------------------


@pytest.mark.parametrize("model", all_models(), ids=lambda m: m.name)
def test_modulus_at_most_one_unit_at_zero_distance_hermitian_psd(model: CoherencyModel) -> None:
    """|γ| <= 1, γ = 1 for coincident supports, S(ω) Hermitian PSD on a 10-support line
    (eigenvalues >= −1e-12 · tr S), γ(−ω) = γ(ω)*."""
    g = model.matrix(OMEGA, X10)
    assert np.all(np.abs(g) <= 1.0 + 1e-14)
    np.testing.assert_allclose(np.diagonal(g, axis1=1, axis2=2), 1.0, rtol=0, atol=1e-14)
    x_twin = X10.copy()
    x_twin[2] = x_twin[1]  # supports 2 and 3 coincide (d = 0)
    g12 = model.matrix(OMEGA, x_twin)[:, 1, 2]
    np.testing.assert_allclose(np.abs(g12), 1.0, rtol=0, atol=1e-14)
    if not isinstance(model, DerKiureghian1996) or not isinstance(model.site_omega, tuple):
        np.testing.assert_allclose(g12, 1.0, rtol=0, atol=1e-14)  # (only a site phase else)
    np.testing.assert_allclose(model.matrix(-OMEGA, X10), np.conj(g), rtol=0, atol=1e-14)
    s = model.psd_matrix(OMEGA, X10, CP.psd(OMEGA))
    np.testing.assert_allclose(s, np.conj(np.swapaxes(s, 1, 2)), rtol=0, atol=1e-15 * s.max())
    lam = np.linalg.eigvalsh(s)
    assert np.all(lam >= -1e-12 * trace(s)[:, None])


def test_psd_for_random_layouts() -> None:
    """Property: any (unsorted, irregular) support layout gives a PSD coherency matrix."""
    rng = np.random.default_rng(20240611)
    for _ in range(20):
        x = rng.uniform(0.0, 600.0, size=int(rng.integers(2, 12)))
        for model in (
            HarichandranVanmarcke1986(
                float(rng.uniform(100, 3000)), k=float(rng.uniform(50, 9000))
            ),
            DerKiureghian1996(
                float(rng.uniform(100, 3000)),
                float(rng.uniform(0, 1)),
                300.0,
                list(rng.uniform(3, 30, x.size)),
                list(rng.uniform(0.1, 0.8, x.size)),
            ),
        ):
            g = model.matrix(OMEGA, x)
            lam = np.linalg.eigvalsh(g)
            assert np.all(lam >= -1e-12 * x.size), model


def test_harichandran_vanmarcke_hand_value_and_limits() -> None:
    """One value by hand (d = 100 m, f = 5 Hz, SMART-1 parameters), d → 0, large d → 0,
    f → 0 (θ → k), the phase is the wave-passage phase, and k = inf is pure wave passage."""
    hv = HarichandranVanmarcke1986()
    a, alpha, k, f0, b = 0.736, 0.147, 5210.0, 1.09, 2.78
    theta = k * (1.0 + (5.0 / f0) ** b) ** -0.5
    c = 2.0 * 100.0 * (1.0 - a + alpha * a)
    hand = a * math.exp(-c / (alpha * theta)) + (1.0 - a) * math.exp(-c / theta)
    assert hand == pytest.approx(0.56055, rel=1e-4)  # θ = 622.5 m
    w5 = np.array([2 * math.pi * 5.0])
    assert float(hv.modulus(w5, np.array(100.0))[0]) == pytest.approx(hand, rel=1e-12)
    assert float(hv.modulus(w5, np.array(1e-9))[0]) == pytest.approx(1.0, abs=1e-10)
    assert float(hv.modulus(w5, np.array(1e5))[0]) < 1e-12
    assert float(hv.scale_of_fluctuation(np.array([1e-8]))[0]) == pytest.approx(k, rel=1e-12)
    # decreasing in d and in f
    d = np.linspace(0.0, 500.0, 11)
    assert np.all(np.diff(hv.modulus(w5, d)[0]) < 0)
    assert np.all(np.diff(hv.modulus(OMEGA, np.array(48.0))) < 0)
    # modulus × wave-passage phase
    wp = WavePassage(V_APP).matrix(OMEGA, X10)
    hv_app = HarichandranVanmarcke1986(V_APP)
    np.testing.assert_allclose(
        hv_app.matrix(OMEGA, X10), hv_app.modulus(OMEGA, np.abs(X10[:, None] - X10)) * wp
    )
    np.testing.assert_array_equal(
        HarichandranVanmarcke1986(V_APP, k=math.inf).matrix(OMEGA, X10), wp
    )


@pytest.mark.parametrize("f_hz", [0.3, 2.0, 10.0])
def test_harichandran_vanmarcke_scale_of_fluctuation(f_hz: float) -> None:
    """With (1 − A + αA) multiplying d (the original paper), θ(f) is the scale of fluctuation
    ∫_{−∞}^{∞} |γ(d, f)| dd; dividing by it instead (one public code) would give
    θ (αA + 1 − A)/(1 − A + αA)³ = θ/0.139 for the SMART-1 values."""
    hv = HarichandranVanmarcke1986()
    w = np.array([2 * math.pi * f_hz])
    theta = float(hv.scale_of_fluctuation(w)[0])
    half = quad(lambda d: float(hv.modulus(w, np.array(d))[0]), 0.0, math.inf, limit=200)[0]
    assert 2.0 * half == pytest.approx(theta, rel=1e-8)


def test_der_kiureghian_reductions() -> None:
    """Identical sites: |γ| = exp[−½(αωd/v_s)²] × wave passage, i.e. Luco–Wong with
    γ_c = α/√2; α = 0 is pure wave passage exactly (as is Luco–Wong with γ_c = 0)."""
    wp = WavePassage(V_APP).matrix(OMEGA, X10)
    d = np.abs(X10[:, None] - X10[None, :])
    dk = DerKiureghian1996(V_APP, alpha=0.4, v_s=300.0, site_omega=12.0, site_zeta=0.3)
    incoh = np.exp(-0.5 * (0.4 * OMEGA[:, None, None] * d / 300.0) ** 2)
    np.testing.assert_allclose(dk.matrix(OMEGA, X10), incoh * wp, rtol=1e-13, atol=1e-300)
    np.testing.assert_allclose(
        dk.matrix(OMEGA, X10),
        LucoWong1986(V_APP, 0.4 / math.sqrt(2.0), 300.0).matrix(OMEGA, X10),
        rtol=1e-12,
        atol=1e-300,
    )
    # the same sites given per support are identical sites too
    same = DerKiureghian1996(V_APP, 0.4, 300.0, [12.0] * 10, [0.3] * 10)
    np.testing.assert_array_equal(same.matrix(OMEGA, X10), dk.matrix(OMEGA, X10))
    np.testing.assert_array_equal(DerKiureghian1996(V_APP, alpha=0.0).matrix(OMEGA, X10), wp)
    np.testing.assert_array_equal(LucoWong1986(V_APP, 0.0, 300.0).matrix(OMEGA, X10), wp)


def test_der_kiureghian_site_phase_by_hand() -> None:
    """θ^s_jk = arg(H_k H_j*) from the Kanai–Tajimi transfer function, time factor e^{iωt}
    (S_jk ∝ E[X_j* X_k] with X_j = H_j X_rock): the coherency of two unit-modulus-filtered
    copies of one rock motion (α = 0, V_app = ∞)."""
    wg, zg = np.array(SITES_OMEGA), np.array(SITES_ZETA)
    w = OMEGA[:, None]
    h = (wg**2 + 2j * zg * wg * w) / (wg**2 - w**2 + 2j * zg * wg * w)
    u = h / np.abs(h)
    expected = np.conj(u)[:, :, None] * u[:, None, :]
    dk = DerKiureghian1996(math.inf, alpha=0.0, site_omega=SITES_OMEGA, site_zeta=SITES_ZETA)
    np.testing.assert_allclose(dk.matrix(OMEGA, X10), expected, rtol=0, atol=1e-13)
    # low frequency: H → 1, no phase; at ω = ω_j the soil column lags the rock
    assert np.max(np.abs(dk.site_phase(np.array([1e-6]), X10))) < 1e-6
    phase_1 = np.angle(dk.site_transfer(np.array([5.0]), 10))[0, 0]
    assert -math.pi / 2 < phase_1 < 0.0


def test_der_kiureghian_site_list_length_checked() -> None:
    dk = DerKiureghian1996(site_omega=[5.0, 10.0, 15.0])
    with pytest.raises(ValueError, match="site_omega has 3 values but there are 10 supports"):
        dk.matrix(OMEGA, X10)
    with pytest.raises(ValueError, match=r"site_zeta\[1\]"):
        DerKiureghian1996(site_zeta=[0.2, -0.1])


# ---- eigen truncation ------------------------------------------------------------------------


@pytest.mark.parametrize("eps", [1e-2, 1e-4, DEFAULT_EIGEN_TOLERANCE, 0.0])
@pytest.mark.parametrize(
    "model",
    [HarichandranVanmarcke1986(V_APP), DerKiureghian1996(V_APP, 0.4, 300.0, SITES_OMEGA, 0.4)],
    ids=lambda m: m.name,
)
def test_eigen_truncation_variance_criterion(model: CoherencyModel, eps: float) -> None:
    """At every ω the dropped variance tr(S − P* Pᵀ) is <= ε · tr S, ‖S − P* Pᵀ‖_F <= ε · tr S,
    and the count kept is the smallest that achieves it."""
    s_auto = CP.psd(OMEGA)
    s = model.psd_matrix(OMEGA, X10, s_auto)
    p = model.pseudo_vectors(OMEGA, X10, s_auto, tol=eps)
    tr = trace(s)
    err = s - reconstruct(p)
    slack = 1e-12 * tr
    assert np.all(trace(err) <= eps * tr + slack)
    assert np.all(np.linalg.norm(err, axis=(1, 2)) <= eps * tr + slack)
    lam = np.linalg.eigvalsh(s)[:, ::-1]
    n = retained_eigenpairs(lam, eps)
    kept = (np.abs(p) > 0).any(axis=1).sum(axis=1)
    np.testing.assert_array_equal(kept, n)
    if eps > 0.0:  # minimal (with ε = 0 the last kept pairs are at round-off level)
        short_by_one = np.array([lam[i, : n[i] - 1].sum() for i in range(OMEGA.size)])
        assert np.all(short_by_one < (1 - eps) * lam.clip(0).sum(axis=1))
    if eps == 1e-2:  # truncation actually drops pairs at low frequency (nearly coherent)
        assert n.min() < X10.size


def test_wave_passage_keeps_one_vector_at_default_tolerance(paper_case: Case) -> None:
    """The default ε keeps exactly 1 vector for the paper wave-passage case, in closed form,
    through the generic eigen route, and as PEM columns (one per frequency)."""
    x = paper_case.bridge.span_m * np.arange(paper_case.bridge.n_spans + 1)
    s_auto = CP.psd(OMEGA)
    for v_app in (math.inf, 150.0, 1000.0):
        wp = WavePassage(v_app)
        assert wp.pseudo_vectors(OMEGA, x, s_auto).shape[-1] == 1
        assert CoherencyModel.pseudo_vectors(wp, OMEGA, x, s_auto).shape[-1] == 1
        assert LucoWong1986(v_app, 0.0, 300.0).pseudo_vectors(OMEGA, x, s_auto).shape[-1] == 1
        case = paper_case.with_overrides({"seismic.v_app_m_s": v_app})
        assert case.seismic.eigen_tolerance == DEFAULT_EIGEN_TOLERANCE
        assert make_seismic_block(case, x, 30).m == 30


def test_retained_eigenpairs_edge_cases() -> None:
    lam = np.array([[3.0, 1.0, 0.0], [0.0, 0.0, 0.0], [1.0, 1.0, -1e-17]])
    np.testing.assert_array_equal(retained_eigenpairs(lam, 0.0), [2, 0, 2])
    np.testing.assert_array_equal(retained_eigenpairs(lam, 0.3), [1, 0, 2])
    np.testing.assert_array_equal(retained_eigenpairs(lam, 0.5), [1, 0, 1])
    with pytest.raises(ValueError, match=r"1\.5"):
        retained_eigenpairs(lam, 1.5)


# ---- registry and case keys ------------------------------------------------------------------


def test_registry_and_parameter_names() -> None:
    assert set(COHERENCY_MODELS) == {
        "wave_passage",
        "luco_wong_1986",
        "harichandran_vanmarcke_1986",
        "der_kiureghian_1996",
    }
    assert coherency_parameters("harichandran_vanmarcke_1986") == (
        "v_app",
        "a",
        "alpha",
        "k",
        "f0",
        "b",
    )
    assert coherency_parameters("der_kiureghian_1996") == (
        "v_app",
        "alpha",
        "v_s",
        "site_omega",
        "site_zeta",
    )
    m = make_coherency_model("harichandran_vanmarcke_1986", v_app=500.0, k=800.0)
    assert m == HarichandranVanmarcke1986(500.0, k=800.0)
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['kk'\]"):
        make_coherency_model("harichandran_vanmarcke_1986", kk=800.0)
    with pytest.raises(ValueError, match="must be in"):
        HarichandranVanmarcke1986(a=1.2)
    with pytest.raises(ValueError, match="alpha"):
        HarichandranVanmarcke1986(alpha=0.0)


def test_case_keys_validated(paper_case: Case) -> None:
    """coherency_params keys must belong to the chosen model; the error names the key."""
    case = paper_case.with_overrides(
        {
            "seismic.coherency": "der_kiureghian_1996",
            "seismic.coherency_params": {"alpha": 0.3, "site_omega": [5, 10] * 5 + [7]},
            "seismic.eigen_tolerance": 1e-4,
        }
    )
    assert case.seismic.coherency_params["site_omega"][0] == 5.0
    again = Case.model_validate(Case.model_dump(case))
    assert again == case
    import tomllib

    from vbipem.config import case_from_dict

    assert case_from_dict(tomllib.loads(case.to_toml())) == case
    bad = [
        ({"seismic.coherency_params": {"k": 500.0}}, "coherency_params.k"),  # wave_passage
        (
            {
                "seismic.coherency": "harichandran_vanmarcke_1986",
                "seismic.coherency_params": {"K": 1},
            },
            "coherency_params.K: not a parameter",
        ),
        ({"seismic.coherency_params": {"v_app": 100.0}}, "seismic.v_app_m_s"),
        (
            {
                "seismic.coherency": "harichandran_vanmarcke_1986",
                "seismic.coherency_params": {"a": 2},
            },
            "a must be in",
        ),
        ({"seismic.eigen_tolerance": 1.0}, "eigen_tolerance"),
    ]
    for overrides, fragment in bad:
        with pytest.raises(CaseError, match=fragment) as info:
            paper_case.with_overrides(overrides)
        assert info.value.key is not None and info.value.key.startswith("seismic")


def test_cli_unknown_coherency_parameter_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    rc = cli_main(["case", "show", "paper", "--set", "seismic.coherency_params={foo=1.0}"])
    assert rc == 2
    assert "coherency_params.foo" in capsys.readouterr().err


# ---- MCM synthesis = Deodatis (1996) with the eigen factor -----------------------------------


def test_mcm_histories_reproduce_cross_covariance(small_case: Case) -> None:
    """The MCM support motions c_j = Re Σ_l Σ_k 2√Δω P_jk(ω_l) e^{i(ω_l t + φ_kl)} (S = P* Pᵀ)
    have the target zero-lag covariance E[ü_j ü_k] = 2 ∫ Re S_jk dω over the band (strong
    phase, g = 1) for an incoherent model: the second-order statistics of Deodatis' spectral
    representation, whatever factor of S is used (here the eigen factor, not Cholesky). The
    pure wave-passage covariance is rejected by a wide margin."""
    v_app, params = 2000.0, {"k": 300.0}
    case = small_case.with_overrides(
        {
            "seismic.coherency": "harichandran_vanmarcke_1986",
            "seismic.coherency_params": params,
            "seismic.v_app_m_s": v_app,
        }
    )
    x = np.array([0.0, 24.0, 72.0])
    t = np.arange(0.0, 5.0, 0.005)
    n = 500
    _, _, acc = seismic_histories(case, x, t, sample_rngs(9, n))
    strong = (t > 1.0) & (t < 5.0)
    a = acc[:, strong, :]  # (n_b, n_t, n)
    per_sample = np.einsum("itn,jtn->ijn", a, a) / a.shape[1]  # independent over samples
    cov = per_sample.mean(axis=-1)
    se = per_sample.std(axis=-1, ddof=1) / math.sqrt(n)
    cp = seismic_spectrum(case)
    lo, hi = case.seismic.band_rad_s

    def target(model: CoherencyModel, j: int, k: int) -> float:
        f = lambda w: float((model.matrix([w], x)[0, j, k] * cp.psd(w)).real)  # noqa: E731
        return 2.0 * quad(f, lo, hi, limit=400)[0]

    hv = HarichandranVanmarcke1986(v_app, **params)
    for j, k in [(0, 0), (0, 1), (0, 2), (1, 2)]:
        assert abs(cov[j, k] - target(hv, j, k)) < 4 * se[j, k], (j, k)
        if j != k:
            assert abs(cov[j, k] - target(WavePassage(v_app), j, k)) > 20 * se[j, k], (j, k)


# ---- PEM against MCM with incoherence --------------------------------------------------------

N_SAMPLES = 1000
GROUPS = [
    "bridge_lateral_acceleration",
    "bridge_lateral_displacement",
    "car_lateral_acceleration",
    "wheel_lateral_force",
    "offload_factor",
]
#: strong incoherence: HV with a 500 m low-frequency scale of fluctuation (SMART-1: 5210 m)
HV_STRONG = {"k": 500.0}


def mc_tol(n: int) -> float:
    """4 standard errors of a sample SD, 1/√(2N), plus 2 % for the PEM quadrature (test_mcm)."""
    return 4 / math.sqrt(2 * n) + 0.02


@pytest.fixture(scope="module")
def incoherent_case(small_case: Case) -> Case:
    return small_case.with_overrides(
        {
            "analysis.n_frequencies": 96,
            "analysis.samples": N_SAMPLES,
            "analysis.seed": 11,
            "analysis.sources": ["seismic"],
            "seismic.v_app_m_s": 1000.0,
        }
    )


@pytest.fixture(scope="module")
def incoherent_system(incoherent_case: Case) -> CoupledSystem:
    return build_system(incoherent_case, with_seismic=True)


def _with(case: Case, coherency: str, params: dict[str, float | list[float]]) -> Case:
    return case.with_overrides({"seismic.coherency": coherency, "seismic.coherency_params": params})


@pytest.fixture(scope="module")
def hv_strong_results(incoherent_case: Case, incoherent_system: CoupledSystem):
    case = _with(incoherent_case, "harichandran_vanmarcke_1986", HV_STRONG)
    return pem_driver(case, system=incoherent_system), mcm_driver(case, system=incoherent_system)


def _at_pem_peak(p, m, var: str) -> tuple[float, float]:
    sp = p[var].values
    k, j = np.unravel_index(np.argmax(sp), sp.shape)
    return float(sp[k, j]), float(m[var].values[k, j])


def test_pem_equals_mcm_incoherent_hv(hv_strong_results) -> None:
    """Harichandran–Vanmarcke, V_app = 1000 m/s, k = 500 m (3 pseudo vectors per ω): at the
    time where PEM peaks, |σ_MCM/σ_PEM − 1| < 4 standard errors + 2 % for every lateral
    output group (N = 1000: 10.9 %)."""
    p, m = hv_strong_results
    assert p.attrs["n_columns"] == 96 * 3
    for v in GROUPS:
        sp, sm = _at_pem_peak(p, m, v)
        assert abs(sm / sp - 1) < mc_tol(N_SAMPLES), (v, sm / sp)


def test_pem_equals_mcm_der_kiureghian_sites(
    incoherent_case: Case, incoherent_system: CoupledSystem
) -> None:
    """Der Kiureghian with three different sites (site phase) and strong incoherence."""
    n = 600
    case = _with(
        incoherent_case,
        "der_kiureghian_1996",
        {"alpha": 0.5, "v_s": 200.0, "site_omega": [5.0, 15.0, 25.0], "site_zeta": [0.2, 0.6, 0.4]},
    ).with_overrides({"analysis.samples": n, "analysis.seed": 5})
    p = pem_driver(case, system=incoherent_system)
    m = mcm_driver(case, system=incoherent_system)
    for v in GROUPS:
        sp, sm = _at_pem_peak(p, m, v)
        assert abs(sm / sp - 1) < mc_tol(n), (v, sm / sp)


def test_incoherence_changes_the_answer(
    incoherent_case: Case, incoherent_system: CoupledSystem, hv_strong_results
) -> None:
    """The case parameters reach both solvers: with k = 500 m the wheelset lateral force SD
    differs from pure wave passage (and from HV with the SMART-1 k = 5210 m) by far more than
    the MCM tolerance, in PEM and in MCM alike."""
    p_hv, m_hv = hv_strong_results
    p_wp = pem_driver(_with(incoherent_case, "wave_passage", {}), system=incoherent_system)
    p_hv0 = pem_driver(
        _with(incoherent_case, "harichandran_vanmarcke_1986", {}), system=incoherent_system
    )
    tol = mc_tol(N_SAMPLES)
    v = "wheel_lateral_force"
    sp, sm = _at_pem_peak(p_hv, m_hv, v)
    k, j = np.unravel_index(np.argmax(p_hv[v].values), p_hv[v].shape)
    s_wp = float(p_wp[v].values[k, j])
    s_hv0 = float(p_hv0[v].values[k, j])
    assert sp / s_wp - 1 > 3 * tol, (sp, s_wp)
    assert sm / s_wp - 1 > 3 * tol, (sm, s_wp)  # MCM sees it too
    assert sp / s_hv0 - 1 > 3 * tol, (sp, s_hv0)  # the value of k flows through

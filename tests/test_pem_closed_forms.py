"""PEM against closed forms and an independent frequency-domain calculation, through the
production engine: the pseudo-excitation blocks of a case (``pem_blocks`` →
``make_seismic_block``, Eqs. 42–44), the coupled system's modal operator and seismic loads
(Eqs. 33, 40), the block integrator of ``Engine.run`` and, for the multi-support case,
``pem_driver`` with its accumulation Σ|ỹ|² (Eq. 54).

The SDOF closed forms need an SDOF, and the engine builds one: a one-span bridge without a
train, reduced to its first mode (lateral bending). In the quasi-static decomposition its
modal coordinate obeys q̈ + c q̇ + ω² q = Γ ü_g (Eq. 40) with Γ = −φᵀ(M R + M_fg) summed over
the supports, which move together for V_app = ∞. ``Engine.run`` hands the pseudo response q̃
of every column to its ``state`` callback, on the same Newmark path that ``pem_driver`` takes
for a system without a train.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from vbipem.coupling.system import CoupledSystem, build_system
from vbipem.excitation import modulation
from vbipem.solvers.blocks.source_blocks import seismic_spectrum
from vbipem.solvers.columns.engine import Engine, time_grid
from vbipem.solvers.drivers.pem import pem_blocks, pem_driver

#: a one-span bridge without a train, its first mode only, seismic source only
SDOF_KEYS: dict[str, Any] = {
    "bridge.n_spans": 1,
    "train.cars": [],
    "analysis.sources": ["seismic"],
    "analysis.n_modes": 1,
    "analysis.run_in_s": 0.0,
    "analysis.t_end_s": 12.0,
    "analysis.n_frequencies": 800,
}
#: Eq. 1 made flat: with ω_g = 1e4 and ω_f = 1e-3 rad/s, S = S0 within 2e-3 over the band
#: and within 1e-4 near the mode
WHITE: dict[str, Any] = {"seismic.omega_g_rad_s": 1e4, "seismic.omega_f_rad_s": 1e-3}
#: the closed forms below are for the acceleration g(t) × stationary process itself, with
#: the velocity and displacement of Eqs. 43–44: the paper's ground motion (the consistent
#: default adds its baseline correction, tested in tests/test_ground_motion_consistent.py)
PAPER_GROUND: dict[str, Any] = {"seismic.ground_motion": "paper"}
#: modulation g = 1 from t = 0.01 s to beyond the end of the analysis: a stationary input
STATIONARY: dict[str, Any] = {"seismic.tb_s": 0.01, "seismic.tc_s": 100.0, **PAPER_GROUND}
VARIANTS = {
    "white": {**WHITE, **STATIONARY},
    "clough_penzien": STATIONARY,
    "modulated": {**WHITE, **PAPER_GROUND},
}


def lateral_ground_columns(system: CoupledSystem) -> np.ndarray:
    """The lateral (y) ground DOF of every support: 3 j + 1 (Engine's ground partition)."""
    return np.arange(system.n_supports) * 3 + 1


@pytest.fixture(scope="module")
def sdof(paper_case):
    """The one-mode system, its Γ, ω, c, and the variance history Σ_columns |q̃|² of each
    variant's pseudo excitation: all variants' blocks advance together in one engine run
    (independent columns of one operator)."""
    cases = {k: paper_case.with_overrides({**SDOF_KEYS, **v}) for k, v in VARIANTS.items()}
    system = build_system(cases["white"])
    assert system.n == 1 and system.n_wheelsets == 0  # the SDOF, nothing else
    st, cols = system.structure, lateral_ground_columns(system)
    lm = -np.asarray(system.modes.phi.T @ (st.M @ system.R[:, cols] + st.M_fg[:, cols]))
    blocks = {k: pem_blocks(c, system)[1][0] for k, c in cases.items()}
    times = time_grid(system)
    edges = np.cumsum([0] + [b.m for b in blocks.values()])
    var = {k: np.zeros(times.size) for k in blocks}

    def state(k: int, x: Any, v: Any, a: Any) -> None:
        for i, name in enumerate(blocks):
            var[name][k] = np.sum(np.abs(x[0, edges[i] : edges[i + 1]]) ** 2)

    Engine(system, list(blocks.values())).run(times, lambda k, y: None, state=state)
    return {
        "cases": cases,
        "times": times,
        "var": var,
        "gamma": float(lm.sum()),
        "omega": float(system.modes.omega[0]),
        "c": float(system.Cq[0, 0]),
    }


def test_sdof_white_noise_stationary_variance(sdof):
    """q̈ + 2ζω q̇ + ω² q = Γ ü_g, ü_g white with two-sided S0: σ_q² = Γ² π S0 / (2ζω³)
    = Γ² π S0 / (c ω²) (Clough & Penzien, Dynamics of Structures, 2nd ed., Eq. 22-29;
    Crandall & Mark 1963). The band truncation is below 4e-4; the transient has decayed as
    exp(−c t) (e^-21 at 12 s); the trapezoidal step's frequency warping lowers σ² by
    (ω Δt/2)² ≈ 2e-3."""
    s0 = seismic_spectrum(sdof["cases"]["white"]).s0
    exact = sdof["gamma"] ** 2 * np.pi * s0 / (sdof["c"] * sdof["omega"] ** 2)
    assert sdof["var"]["white"][-1] == pytest.approx(exact, rel=0.01)


def test_sdof_clough_penzien_stationary_variance(sdof):
    """σ_q² = Γ² ∫_{±band} |H(ω)|² S_CP(ω) dω, H = 1/(ω_n² − ω² + i c ω), integrated
    independently with scipy.quad (Eq. 1, two-sided)."""
    case = sdof["cases"]["clough_penzien"]
    cp = seismic_spectrum(case)
    wn, c = sdof["omega"], sdof["c"]

    def h2(x: float) -> float:
        return 1.0 / ((wn**2 - x**2) ** 2 + (c * x) ** 2)

    band = case.seismic.band_rad_s
    ref = 2 * quad(lambda x: h2(x) * float(cp.psd(x)), *band, points=[wn, 25.13], limit=400)[0]
    assert sdof["var"]["clough_penzien"][-1] == pytest.approx(sdof["gamma"] ** 2 * ref, rel=0.01)


def test_sdof_modulated_white_noise_matches_lyapunov(sdof):
    """Uniformly modulated white noise g(t) w(t) (Eq. 3, Table 1 parameters): the covariance P
    of z = [q, q̇] obeys Ṗ = A P + P Aᵀ + 2π S0 Γ² g(t)² B Bᵀ (Lin 1967, Probabilistic Theory
    of Structural Dynamics, §5.5); PEM σ(t) must agree within 1 % at all t once σ is
    non-negligible."""
    case = sdof["cases"]["modulated"]
    s0, sm = seismic_spectrum(case).s0, case.seismic
    wn, c, gamma = sdof["omega"], sdof["c"], sdof["gamma"]
    t = sdof["times"]

    def g(tt: float) -> float:
        return float(modulation(tt - sm.start_s, sm.tb_s, sm.tc_s, sm.c))

    A = np.array([[0.0, 1.0], [-(wn**2), -c]])
    BBt = np.array([[0.0, 0.0], [0.0, 1.0]])

    def rhs(tt: float, p: np.ndarray) -> np.ndarray:
        P = p.reshape(2, 2)
        return (A @ P + P @ A.T + 2 * np.pi * s0 * gamma**2 * g(tt) ** 2 * BBt).ravel()

    sol = solve_ivp(rhs, (0, t[-1]), np.zeros(4), t_eval=t, rtol=1e-9, atol=1e-22, max_step=0.01)
    sd_l = np.sqrt(np.maximum(sol.y[0], 0.0))
    sd_p = np.sqrt(sdof["var"]["modulated"])
    mask = sd_l > 0.05 * sd_l.max()
    assert mask.sum() > 0.5 * t.size  # build-up, strong phase and decay are compared
    assert np.max(np.abs(sd_p[mask] / sd_l[mask] - 1)) < 0.01


@pytest.mark.parametrize(
    ("formulation", "damping_term"),
    [("decomposition", False), ("decomposition", True), ("absolute", False)],
)
def test_multi_support_wave_passage_frequency_domain(paper_case, formulation, damping_term):
    """Two spans without a train, three supports reached at τ_j = (x_j − x_1)/V_app (Eq. 9),
    a stationary Clough–Penzien input: pem_driver's midspan SDs at the end equal the
    frequency-domain integral 2∫ |y(ω)|² S(ω) dω over the band, with the modal response
    q = (Ω² − ω̂² + iω̂ C_q)⁻¹ f(ω) to the seismic load of the formulation, computed here
    directly from the system's matrices (Der Kiureghian & Neuenhofer 1992 set-up):

    * decomposition (Eqs. 34–40): f = −Φᵀ(M R + M_fg) ü_g, plus −Φᵀ(C R + C_fg) u̇_g with
      the damping term (Eq. 39), y = O (R u_g + Φ q);
    * absolute (Eq. 33): f = −Φᵀ(K_fg + iω C_fg − ω² M_fg) u_g, y = O Φ q;

    with ü_g,j = e^{−iωτ_j} per unit √S, u̇_g = ü_g/(iω), u_g = −ü_g/ω² (Eqs. 12, 43–44),
    and q̈ = −ω̂² q.
    ω̂ = (2/Δt) tan(ωΔt/2): the average-acceleration Newmark step is the trapezoidal rule,
    whose steady-state response to e^{iωt} is the continuous one at that frequency (the
    bilinear transform; a shift of (ωΔt/2)², up to 1.2 % here, that the comparison would
    otherwise have to allow). What remains is the PEM frequency quadrature and the decayed
    start transient: 1e-4. The lag matters: the uniform input gives accelerations > 20 %
    apart."""
    v_app = 150.0
    case = paper_case.with_overrides(
        {
            "bridge.n_spans": 2,
            "train.cars": [],
            "analysis.sources": ["seismic"],
            "analysis.n_modes": 6,
            "analysis.run_in_s": 0.0,
            "analysis.seismic_formulation": formulation,
            "analysis.seismic_damping_term": damping_term,
            "analysis.t_end_s": 10.0,
            "analysis.n_frequencies": 600,
            "analysis.bridge_acceleration_cutoff_hz": "none",
            "seismic.v_app_m_s": v_app,
            **STATIONARY,
        }
    )
    system = build_system(case, with_seismic=True)
    ds = pem_driver(case, system=system)
    st, cols = system.structure, lateral_ground_columns(system)
    phi, cq = system.modes.phi, system.Cq
    oy = st.midspan_rows("y").toarray()
    tau = (st.x_supports - st.x_supports[0]) / v_app
    w = np.geomspace(*case.seismic.band_rad_s, 200_001)
    s = seismic_spectrum(case).psd(w)
    dt = case.analysis.dt_s
    wh = (2.0 / dt) * np.tan(0.5 * w * dt)

    def variances(lags: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        acc_g = np.exp(-1j * np.outer(w, lags))  # ü_g per unit √S, (n_ω, n_b)
        u_g = acc_g / -(w[:, None] ** 2)
        if formulation == "decomposition":
            rg = system.R[:, cols]
            f = acc_g @ -np.asarray(phi.T @ (st.M @ rg + st.M_fg[:, cols])).T
            if damping_term:
                vel_g = acc_g / (1j * w[:, None])
                f = f + vel_g @ -np.asarray(phi.T @ (st.C @ rg + st.C_fg[:, cols])).T
        else:
            k_g = np.asarray(phi.T @ st.K_fg[:, cols].toarray())
            c_g = np.asarray(phi.T @ st.C_fg[:, cols].toarray())
            m_g = np.asarray(phi.T @ st.M_fg[:, cols].toarray())
            f = -np.einsum(
                "wqb,wb->wq", k_g + 1j * w[:, None, None] * c_g - w[:, None, None] ** 2 * m_g, u_g
            )
        z = (
            np.diag(system.modes.omega**2)[None]
            - wh[:, None, None] ** 2 * np.eye(cq.shape[0])[None]
            + 1j * wh[:, None, None] * cq[None]
        )
        q = np.linalg.solve(z, f[..., None])[..., 0]
        disp = q @ (oy @ phi).T
        acc = -(wh[:, None] ** 2) * disp
        if formulation == "decomposition":
            disp = disp + u_g @ (oy @ rg).T
            acc = acc + acc_g @ (oy @ rg).T
        return tuple(  # type: ignore[return-value]
            2 * np.trapezoid(np.abs(y) ** 2 * s[:, None], w, axis=0) for y in (disp, acc)
        )

    ref_d, ref_a = variances(tau)
    np.testing.assert_allclose(ds["bridge_lateral_displacement"].values[-1] ** 2, ref_d, rtol=1e-4)
    np.testing.assert_allclose(ds["bridge_lateral_acceleration"].values[-1] ** 2, ref_a, rtol=1e-4)
    _, uniform_a = variances(np.zeros_like(tau))
    assert np.min(np.abs(uniform_a / ref_a - 1)) > 0.2

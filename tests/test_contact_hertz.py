"""Elastic wheel–rail contact, ``analysis.contact = "hertz_linear"`` (decisions.md D-38): a
linearized Hertzian spring at each wheel, in series with the rail's residual flexibility of
the static correction."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from tests._cli import cli

import vbipem
from vbipem.coupling.system import build_system, hertz_stiffness


@pytest.fixture(scope="module")
def slow_case(paper_case):
    """One motor car at 1 km/h on two spans: the convective (speed) terms of the contact
    are negligible, so K X = F is the static problem."""
    return paper_case.with_overrides(
        {
            "bridge.n_spans": 2,
            "train.cars": ["motor"],
            "train.speed_kmh": 1.0,
            "analysis.n_modes": 40,
            "analysis.rail_model": "modal",
            "analysis.sources": ["track"],
            "analysis.run_in_s": 0.0,
            "analysis.t_end_s": 0.1,
        }
    )


def test_hertz_stiffness_is_the_tangent_of_hertzs_law():
    """k_H = dP/dδ of P = (δ/G)^{3/2} at P_0, by a central difference of the law itself
    (Johnson, Contact Mechanics, §4.2; Zhai's constant G)."""
    G, p0 = 5.18e-8, 70e3
    delta0 = G * p0 ** (2.0 / 3.0)
    h = 1e-6 * delta0
    slope = (((delta0 + h) / G) ** 1.5 - ((delta0 - h) / G) ** 1.5) / (2 * h)
    assert float(hertz_stiffness(np.array([p0]), G)[0]) == pytest.approx(slope, rel=1e-8)
    # order of magnitude of Zhai's vehicle–track models: about 1.2e9 N/m at 70 kN
    assert 1e9 < slope < 1.5e9


def test_a_wheel_on_a_hertz_spring_sinks_by_load_over_stiffness(slow_case):
    """Series springs under a given force: a vertical force F on wheelset 1 (static) moves it
    F · ¼ (1/k_L + 1/k_R) further down with the Hertzian springs than on the rail's residual
    flexibility alone — the z row of Γ averages the two wheels — and moves the rail and the
    car exactly as before (the force they carry is the same)."""
    sc = build_system(slow_case.with_overrides({"analysis.contact": "static_correction"}))
    hz = build_system(slow_case.with_overrides({"analysis.contact": "hertz_linear"}))
    t = 0.05
    force = -50e3  # N, down
    out = {}
    for name, s in (("sc", sc), ("hz", hz)):
        kres = s.residual_stiffness(t)
        _, _, K, _ = s.matrices_at(t, kres)
        F = np.zeros(s.n)
        F[s.n_v + 1] = force  # z of wheelset 1, the first wheelset row after the vehicle
        out[name] = np.linalg.solve(K, F)
    kl = hertz_stiffness(hz.train.P_L[:1], hz.case.analysis.hertz_constant)[0]
    kr = hertz_stiffness(hz.train.P_R[:1], hz.case.analysis.hertz_constant)[0]
    extra = force * 0.25 * (1.0 / kl + 1.0 / kr)
    dz = out["hz"][hz.n_v + 1] - out["sc"][sc.n_v + 1]
    assert dz == pytest.approx(extra, rel=1e-4)
    o = sc.q_offset
    q_scale = np.max(np.abs(out["sc"][o:]))
    np.testing.assert_allclose(out["hz"][o:], out["sc"][o:], rtol=0, atol=1e-4 * q_scale)


def _wheelset_bounce(system, t: float, ws: int) -> tuple[float, float]:
    """ω (rad/s) of the undamped coupled mode at t whose kinetic energy lies most in the
    vertical DOF of wheelset ``ws``, and that energy share (mass-normalised shapes)."""
    kres = system.residual_stiffness(t)
    M, _, K, _ = system.matrices_at(t, kres)
    w2, shapes = scipy.linalg.eigh(K, M)
    iz = system.n_v + 3 * ws + 1
    share = shapes[iz] ** 2 * M[iz, iz]
    k = int(np.argmax(share))
    return float(np.sqrt(w2[k])), float(share[k])


def test_the_hertz_spring_lowers_the_wheelset_bounce_as_series_springs_do(slow_case):
    """The wheelset bouncing on the rail (the P2-like mode: unsprung mass on the track's
    stiffness under the wheel with the contact spring in series; Knothe & Grassie, Vehicle
    System Dynamics 22, 1993, §2–3; Zhai, Vehicle–Track Coupled Dynamics, 2020, ch. 2): in the
    single-DOF limit, mass m_w on k_r + k_p (k_r the rail's residual stiffness under the
    wheelset's z, the model's own K_res; k_p the primary suspension to a bogie held still),
    with the two wheels' Hertzian springs 2 k_H in series with k_r,
    k_eff = k_r · 2k_H/(k_r + 2k_H), so ω_H/ω_sc = √((k_eff + k_p)/(k_r + k_p)).

    What the single DOF leaves out, measured here: the wheelset's z holds ≥ 99.5 % of the
    mode's kinetic energy (the rest: the bogie, through k_p/(ω² m_bogie) ≈ 0.5 % in amplitude,
    and the bridge modes at the abutment; the approach rail is rigid in the retained modes
    and the residual flexibility is massless, so no rail mass takes part; k_p/k_eff ≈ 0.9 %
    is kept in the closed form). An admixture of energy share ε moves ω² by at most about ε
    (Rayleigh's quotient), nearly alike with either contact: 1e-3 on the ratio (measured
    6e-5). The shift itself is 40 times that (k_r/2k_H ≈ 0.10: −4.7 %, 53.5 → 51.0 Hz), so a
    Hertz spring per wheelset instead of per wheel (−8.8 %), on the lateral rows, or missing
    (0 %), fails."""
    sc = build_system(slow_case.with_overrides({"analysis.contact": "static_correction"}))
    hz = build_system(slow_case.with_overrides({"analysis.contact": "hertz_linear"}))
    t = 0.05
    G = hz.case.analysis.hertz_constant
    tr = sc.train
    for ws in range(sc.n_wheelsets):
        z = 3 * ws + 1
        kres = sc.residual_stiffness(t)
        k_r = float(kres[z, z])
        k_p = float(tr.K_ww[z, z])
        m_w = float(tr.M_w[z, z])
        # z uncoupled from y and the roll under equal wheel loads: one DOF
        np.testing.assert_allclose(kres[z, [z - 1, z + 1]], 0.0, atol=1e-6 * k_r)
        k_h = float(hertz_stiffness(tr.P_L, G)[ws] + hertz_stiffness(tr.P_R, G)[ws])
        k_eff = k_r * k_h / (k_r + k_h)
        assert k_p / k_eff < 0.02  # the suspension a small addition, kept in the closed form
        w_sc, share_sc = _wheelset_bounce(sc, t, ws)
        w_hz, share_hz = _wheelset_bounce(hz, t, ws)
        assert min(share_sc, share_hz) >= 0.995, (ws, share_sc, share_hz)
        assert w_sc == pytest.approx(np.sqrt((k_r + k_p) / m_w), rel=1e-3)
        closed = np.sqrt((k_eff + k_p) / (k_r + k_p))
        assert 1.0 - closed > 0.04
        assert w_hz / w_sc == pytest.approx(closed, abs=1e-3), ws


def test_elastic_contact_runs_and_softens_nothing_it_should_not(small_case):
    """The track-driven car-body accelerations (a few Hz) do not feel a spring a thousand
    times stiffer than the suspension; the wheel forces (tens of Hz and up) do."""
    case = small_case.with_overrides(
        {
            "analysis.sources": ["track"],
            "analysis.t_end_s": 0.6,
            "analysis.dt_s": 0.002,
            "analysis.rail_model": "modal",
        }
    )
    sc = vbipem.run_pem(case.with_overrides({"analysis.contact": "static_correction"}))
    hz = vbipem.run_pem(case.with_overrides({"analysis.contact": "hertz_linear"}))
    car = "car_vertical_acceleration"
    np.testing.assert_allclose(hz[car].max(), sc[car].max(), rtol=0.01)
    f_sc, f_hz = float(sc["wheel_vertical_force"].max()), float(hz["wheel_vertical_force"].max())
    assert f_hz != pytest.approx(f_sc, rel=1e-3)


def test_a_hertz_constant_without_elastic_contact_is_refused(tmp_path):
    r = cli("case", "show", "--set", "analysis.hertz_constant=6e-8", cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert "analysis.hertz_constant" in r.stderr and "Traceback" not in r.stderr
    hertz = ['analysis.contact="hertz_linear"', "analysis.hertz_constant=6e-8"]
    ok = cli("case", "show", "--set", hertz[0], "--set", hertz[1], cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr
    assert "hertz_constant = 6e-08" in ok.stdout

"""Elastic wheel–rail contact, ``analysis.contact = "hertz_linear"`` (decisions.md D-38): a
linearized Hertzian spring at each wheel, in series with the rail's residual flexibility of
the static correction."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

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
    r = subprocess.run(
        [sys.executable, "-m", "vbipem", "case", "show", "--set", "analysis.hertz_constant=6e-8"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert r.returncode == 2, r.stderr
    assert "analysis.hertz_constant" in r.stderr and "Traceback" not in r.stderr
    ok = subprocess.run(
        [
            sys.executable,
            "-m",
            "vbipem",
            "case",
            "show",
            "--set",
            'analysis.contact="hertz_linear"',
            "--set",
            "analysis.hertz_constant=6e-8",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert ok.returncode == 0, ok.stderr
    assert "hertz_constant = 6e-08" in ok.stdout

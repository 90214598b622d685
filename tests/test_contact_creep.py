"""``analysis.contact = "creep"``: linear Kalker creep on the wheelsets' lateral and yaw
motion in the coupled system (decisions.md D-205, D-206), its inputs and its validity."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg
from tests._cli import cli

import vbipem
from vbipem.coupling.system import build_system
from vbipem.errors import CaseError
from vbipem.response.results import creep_validity
from vbipem.solvers.drivers.case_runner import case_driver
from vbipem.vehicle.car import build_car
from vbipem.vehicle.creep import car_lateral_model, profile_of_case


@pytest.fixture(scope="module")
def creep_case(small_case):
    return small_case.with_overrides(
        {
            "analysis.sources": ["track"],
            "analysis.t_end_s": 0.1,
            "analysis.dt_s": 0.004,
            "analysis.n_frequencies": 4,
            "train.speed_kmh": 160.0,
            "analysis.method": "pem",
        }
    )


def test_the_yaw_model_changes_nothing_but_yaw(paper_case):
    """The wheelsets' yaw and the longitudinal elements (D-203) act on yaw only: with every
    yaw row and column removed (bodies' and wheelsets'), M, K, C are those of the 27-DOF car,
    and so are the static wheel loads."""
    params = paper_case.vehicles["motor"]
    plain, yaw = build_car(params), build_car(params, wheelset_yaw=True)
    assert yaw.n_v == 19 and yaw.v_labels[15:] == tuple(f"wheelset{i}.yaw" for i in range(1, 5))
    body_yaw = {4, 9, 14}
    keep_plain = [k for k in range(27) if k not in body_yaw]
    keep = [k for k in range(31) if k not in body_yaw and not 15 <= k < 19]
    for a, b in ((plain.M, yaw.M), (plain.K, yaw.K), (plain.C, yaw.C)):
        a = a[np.ix_(keep_plain, keep_plain)]
        np.testing.assert_allclose(b[np.ix_(keep, keep)], a, rtol=0, atol=1e-9 * abs(a).max())
    f = plain.F_static_w
    np.testing.assert_allclose(yaw.F_static_w, f, rtol=0, atol=1e-9 * abs(f).max())
    # the primary longitudinal springs give each wheelset the yaw stiffness 2 k₁ˣ a²
    k1x, a = params.primary_longitudinal_stiffness_n_m, params.primary_half_span_m
    assert yaw.K[15, 15] == pytest.approx(2 * k1x * a**2, rel=1e-12)


def test_a_stiff_lateral_creep_tie_is_the_hertzian_contact(creep_case):
    """Two routes to one system: the creep tie (rows D = [w̃_y − W_y s; ψ]) with only a
    lateral stiffness of 10⁴ fastener stiffnesses (the laterally rigid tie of hertz_linear on
    the residual rail) and the yaw held apart, with the longitudinal elements made
    negligible, gives every SD of hertz_linear."""
    hz = case_driver(creep_case.with_overrides({"analysis.contact": "hertz_linear"}))
    case = creep_case.with_overrides(
        {
            "analysis.contact": "creep",
            "vehicles.motor.primary_longitudinal_stiffness_n_m": 1e-3,
            "vehicles.motor.secondary_longitudinal_stiffness_n_m": 1e-3,
        }
    )
    system = build_system(case)
    nw = system.n_wheelsets
    k = np.zeros((nw, 2, 2))
    k[:, 0, 0] = 1e4 * case.track.fastener_vertical_stiffness_n_m
    k[:, 1, 1] = 1e7
    system = dataclasses.replace(system, creep_k=k, creep_c=np.zeros((nw, 2, 2)))
    cr = case_driver(case, system=system)
    for name in ("wheel_lateral_force", "car_lateral_acceleration", "bridge_lateral_acceleration"):
        np.testing.assert_allclose(cr[name].values, hz[name].values, rtol=1e-8, atol=0)


def test_no_creep_force_on_a_wheelset_that_follows_the_rail(creep_case):
    """ξ_y = (ẏ_w − ∂_t y_rail)/V − ψ and ξ_x ∝ b₀ψ̇/V + λ_e y_rel/r₀ vanish for a wheelset
    that moves with the rail point under it (w̃ = W s, w̃̇ = W ṡ + Ẇ s) and yaws with the
    rail's heading ψ = (Ẇ_y s + ṙ_y)/V, ṙ_y the alignment's rate: the lateral contact force
    is zero, whatever the rail and the alignment do. A wheelset displaced by δ from there
    feels −k_gy δ."""
    system = build_system(creep_case.with_overrides({"analysis.contact": "creep"}))
    t = 0.1
    _, _, _, (W, Wd, Wdd) = system.matrices_at(t)
    rng = np.random.default_rng(3)
    n, nv, o, nw, V = system.n, system.n_v, system.s_offset, system.n_wheelsets, system.speed
    s, sd = rng.standard_normal(W.shape[1]) * 1e-3, rng.standard_normal(W.shape[1]) * 1e-2
    rdy = rng.standard_normal(nw) * 1e-2
    rd = np.zeros(3 * nw)
    rd[0::3] = rdy
    x, v = np.zeros(n), np.zeros(n)
    x[o:], v[o:] = s, sd
    x[nv:o] = W @ s
    v[nv:o] = W @ sd + Wd @ s
    x[system.train.wheelset_yaw_v_index] = ((Wd @ s)[0::3] + rdy) / V
    kres = system.residual_stiffness(t)
    zero = np.zeros(3 * nw)

    def lateral(x_: np.ndarray) -> np.ndarray:
        f = system.contact_force(
            W,
            Wd,
            Wdd,
            x_[:, None],
            v[:, None],
            np.zeros((n, 1)),
            zero[:, None],
            rd[:, None],
            zero[:, None],
            kres,
        )
        return f[0::3, 0]

    # against the size of one term, 2 f22 ψ
    scale = np.abs(system.creep_k[:, 0, 1] * x[system.train.wheelset_yaw_v_index]).max()
    assert np.abs(lateral(x)).max() < 1e-9 * scale
    delta = 1e-3
    x1 = x.copy()
    x1[nv] += delta  # the first wheelset's lateral motion
    k_gy = system.creep_k[0, 0, 0]
    assert lateral(x1)[0] == pytest.approx(-k_gy * delta, rel=1e-9)


def test_critical_speed_marks_the_sds(paper_case):
    """Above the linear critical speed of a car type the result carries a warning with
    that speed and ``sd_valid = 0``; below it ``sd_valid = 1``."""
    case = paper_case.with_overrides({"analysis.contact": "creep", "train.cars": ["motor"]})
    fast = creep_validity(case.with_overrides({"train.speed_kmh": 300.0}))
    assert fast["sd_valid"] == 0
    assert "236 km/h" in fast["warnings"] and "'motor'" in fast["warnings"]
    assert fast["creep_critical_speed_kmh"] == pytest.approx(236.0, abs=0.5)
    slow = creep_validity(case.with_overrides({"train.speed_kmh": 200.0}))
    assert slow["sd_valid"] == 1 and "warnings" not in slow


@pytest.mark.parametrize(
    ("overrides", "key"),
    [
        ({"analysis.contact": "creep", "analysis.rail_model": "modal"}, "contact"),
        (
            {"analysis.contact": "creep", "analysis.creep_coefficients": [1e7, -1.0, 0, 0]},
            "creep_coefficients",
        ),
        (
            {"analysis.contact": "creep", "analysis.creep_coefficients": [1e7, 1e7]},
            "creep_coefficients",
        ),
        ({"analysis.contact": "hertz_linear", "analysis.creep_conicity": 0.1}, "creep_conicity"),
    ],
)
def test_bad_creep_input_is_refused(paper_case, overrides, key):
    with pytest.raises(CaseError) as err:
        paper_case.with_overrides(overrides)
    assert err.value.key.endswith(key)


def test_creep_on_the_modal_rail_exits_2(tmp_path):
    sets = ["--set", "analysis.contact=creep", "--set", "analysis.rail_model=modal"]
    r = cli("case", "show", *sets, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert "analysis.contact" in r.stderr and "Traceback" not in r.stderr
    assert not any(tmp_path.iterdir())


def _least_damped(M: np.ndarray, C: np.ndarray, K: np.ndarray) -> complex:
    """The oscillatory eigenvalue below 20 Hz with the largest real part of M ẍ + C ẋ + K x."""
    n = M.shape[0]
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -C]])
    b = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), M]])
    lam = scipy.linalg.eigvals(a, b)
    lam = lam[np.isfinite(lam) & (lam.imag > 1e-3) & (lam.imag < 2 * np.pi * 20)]
    return complex(lam[np.argmax(lam.real)])


@pytest.mark.parametrize("speed_kmh", [200.0, 260.0])
def test_coupled_hunting_on_a_stiff_track_is_the_cars(paper_case, speed_kmh):
    """Two routes to the hunting mode: the coupled train–track–bridge operator under creep
    (wheelsets, rails, residual coordinates, bridge modes), with fasteners 1000 times stiffer
    so that the rail under the wheels stands still, against the car on a rigid track of
    vbipem.vehicle.creep — the least damped oscillatory eigenvalue below 20 Hz: damped at
    200 km/h, growing at 260 (the critical speed is 236 km/h)."""
    case = paper_case.with_overrides(
        {
            "bridge.n_spans": 2,
            "train.cars": ["motor"],
            "bridge.elements_per_span": 8,
            "analysis.n_modes": 40,
            "track.rail_elements_per_spacing": 1,
            "analysis.run_in_s": 0.0,
            "analysis.sources": ["track"],
            "analysis.t_end_s": 0.2,
            "train.speed_kmh": speed_kmh,
            "train.front_position_m": 20.0,
            "analysis.contact": "creep",
            "track.fastener_lateral_stiffness_n_m": 3e10,
            "track.fastener_vertical_stiffness_n_m": 5e10,
        }
    )
    M, C, K, _ = build_system(case).matrices_at(0.0)
    coupled = _least_damped(M, C, K)
    car = car_lateral_model(case.vehicles["motor"], profile_of_case(case))
    lam = np.linalg.eigvals(car.state_matrix(speed_kmh / 3.6))
    lam = lam[lam.imag > 1e-3]
    rigid = complex(lam[np.argmax(lam.real)])
    assert coupled.imag == pytest.approx(rigid.imag, rel=2e-3)
    assert coupled.real == pytest.approx(rigid.real, abs=0.01)
    assert (coupled.real > 0) == (speed_kmh > 236.0)


CREEP_SAMPLES = 1000
#: relative standard error of a sample SD 1/√(2N) (Kendall & Stuart, Advanced Theory of
#: Statistics, §10.8), 3.5 of them, plus 2 % for either route's frequency quadrature, as
#: tests/test_pem_mcm_travelling_wave.py allows
CREEP_TOL = 3.5 / math.sqrt(2 * CREEP_SAMPLES) + 0.02


@pytest.mark.slow
def test_pem_and_mcm_agree_under_creep(paper_case):
    """Two routes to one answer under creep: PEM and MCM (the same coupled operator, the
    track's irregularities as a pseudo-excitation or as sampled histories) on one motor car
    crossing two spans at 160 km/h (below its 236 km/h critical speed); for every wheel and
    the car, the lateral and vertical outputs at the time of their largest PEM SD agree within
    the sampling error of MCM's SD, and the bridge's lateral acceleration likewise."""
    case = paper_case.with_overrides(
        {
            "bridge.n_spans": 2,
            "train.cars": ["motor"],
            "train.speed_kmh": 160.0,
            "analysis.contact": "creep",
            "analysis.sources": ["track"],
            "analysis.n_modes": 40,
            "analysis.n_frequencies": "rule",
            "analysis.dt_s": 0.002,
            "analysis.run_in_s": 0.5,
            "analysis.t_end_s": 1.0,
            "analysis.samples": CREEP_SAMPLES,
            "analysis.seed": 5,
            "analysis.workers": 1,
            "analysis.frequency_prewarp": False,  # MCM's samples are not prewarped (D-48)
        }
    )
    model = vbipem.build_model(case)
    p, m = model.run_pem(case, progress=False), model.run_mcm(case, progress=False)
    assert p.attrs["sd_valid"] == 1
    worst = 0.0
    for name in (
        "wheel_lateral_force",
        "wheel_vertical_force",
        "car_lateral_acceleration",
        "car_vertical_acceleration",
        "bridge_lateral_acceleration",
    ):
        sp = p[name].transpose("time", ...).values.reshape(p["time"].size, -1)
        sm = m[name].transpose("time", ...).values.reshape(p["time"].size, -1)
        for j in range(sp.shape[1]):
            k = int(np.argmax(sp[:, j]))
            r = sm[k, j] / sp[k, j] - 1.0
            worst = max(worst, abs(r))
            assert abs(r) <= CREEP_TOL, (name, j, r)
    assert worst > 0

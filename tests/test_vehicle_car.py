"""Tests of vbipem.vehicle.car: the 27-DOF car (paper §2.3, Eq. 24, Table 2).

Hand models below use the project's axes (x forward, y left, z up, rotations right-handed) and
the spring layout of docs/conventions.md, "Vehicle": per car body 4 secondary springs (2 per bogie,
at the bogie centre x = ±s, lateral ±b, h1 below the body CG and h2 above the bogie CG), per
bogie 4 primary springs (2 per wheelset, at the wheelset x = ±d from the bogie centre,
lateral ±a, at wheelset-centre height, h3 below the bogie CG).
"""

from __future__ import annotations

import tomllib
from importlib import resources

import numpy as np
import pytest
import scipy.linalg

from vbipem.config import G_ACC, VehicleParams
from vbipem.vehicle.car import BODY_DOFS, BOGIE_DOFS, N_V, WHEELSET_DOFS, build_car
from vbipem.vehicle.wheel_loads import wheel_loads

GAUGE = 1.506  # Table 3


def _preset_vehicles() -> dict[str, VehicleParams]:
    data = tomllib.loads(resources.files("vbipem.presets").joinpath("paper.toml").read_text())
    return {k: VehicleParams.model_validate(v) for k, v in data["vehicles"].items()}


VEHICLES = _preset_vehicles()


@pytest.fixture(params=["motor", "trailer"])
def params(request: pytest.FixtureRequest) -> VehicleParams:
    return VEHICLES[request.param]


def _hz(omega2: np.ndarray | float) -> np.ndarray:
    return np.sqrt(np.asarray(omega2)) / (2 * np.pi)


def _two_dof_hz(k11: float, k12: float, k22: float, m1: float, m2: float) -> np.ndarray:
    """Frequencies of [[k11, k12], [k12, k22]] on diag(m1, m2): roots of
    m1 m2 ω⁴ − (k11 m2 + k22 m1) ω² + (k11 k22 − k12²) = 0, ascending, Hz."""
    bq = k11 * m2 + k22 * m1
    disc = np.sqrt(bq**2 - 4 * m1 * m2 * (k11 * k22 - k12**2))
    return _hz(np.array([bq - disc, bq + disc]) / (2 * m1 * m2))


# ---- structure of the matrices -------------------------------------------------------------


def test_matrices_symmetric_mass_diagonal_positive(params):
    car = build_car(params)
    assert car.M.shape == car.K.shape == car.C.shape == (27, 27)
    np.testing.assert_array_equal(car.M, np.diag(np.diag(car.M)))
    assert np.all(np.diag(car.M) > 0)
    np.testing.assert_array_equal(car.K, car.K.T)
    np.testing.assert_array_equal(car.C, car.C.T)
    # partition of Eq. 24 reassembles the whole
    np.testing.assert_array_equal(np.block([[car.K_vv, car.K_vw], [car.K_wv, car.K_ww]]), car.K)
    np.testing.assert_array_equal(np.block([[car.C_vv, car.C_vw], [car.C_wv, car.C_ww]]), car.C)
    np.testing.assert_array_equal(car.K_wv, car.K_vw.T)
    assert car.M_v.shape == (15, 15) and car.M_w.shape == (12, 12)
    np.testing.assert_array_equal(
        np.diag(car.M_w),
        np.tile([params.wheelset_mass_kg] * 2 + [params.wheelset_roll_inertia_kg_m2], 4),
    )


def test_dof_order_and_offsets(params):
    car = build_car(params)
    assert car.labels[:5] == ("body.y", "body.z", "body.roll", "body.pitch", "body.yaw")
    assert car.labels[5] == "bogie1.y" and car.labels[14] == "bogie2.yaw"
    assert car.labels[N_V:] == tuple(
        f"wheelset{i}.{d}" for i in range(1, 5) for d in ("y", "z", "roll")
    )
    assert [car.labels[i] for i in BOGIE_DOFS[1]] == [
        f"bogie2.{d}" for d in ("y", "z", "roll", "pitch", "yaw")
    ]
    assert [car.w_labels[i] for i in WHEELSET_DOFS[2]] == [
        "wheelset3.y",
        "wheelset3.z",
        "wheelset3.roll",
    ]
    s, d = params.half_bogie_spacing_m, params.half_wheelbase_m
    np.testing.assert_allclose(car.wheelset_offsets_m, [s + d, s - d, -s + d, -s - d])
    # front bogie (bogie1) sits at +s: its wheelsets are wheelsets 1 and 2
    assert car.assembly.bodies[1].cg[0] == s
    # arrays are read-only (a shared model must not be changed by a user)
    with pytest.raises(ValueError, match="read-only"):
        car.K[0, 0] = 1.0


# ---- static loads on a rigid, perfect track --------------------------------------------------


def test_static_wheel_loads_split_equally(params):
    """Statics of the symmetric car (hand derivation): each bogie carries half the body,
    each wheelset half of (half body + bogie) plus its own weight; per wheel:
    P = (M_c/8 + M_t/4 + M_w/2)·g = W/8 with W the car weight; no roll moment, no lateral
    force (left–right symmetry)."""
    car = build_car(params)
    w = params.total_mass_kg * G_ACC
    np.testing.assert_allclose(car.F_z.sum(), w, rtol=1e-12)
    np.testing.assert_allclose(car.F_z, w / 4, rtol=1e-12)
    loads = car.wheel_loads(GAUGE)
    per_wheel = (
        params.body_mass_kg / 8 + params.bogie_mass_kg / 4 + params.wheelset_mass_kg / 2
    ) * G_ACC
    np.testing.assert_allclose(loads.P_L, per_wheel, rtol=1e-12)
    np.testing.assert_allclose(loads.P_R, per_wheel, rtol=1e-12)
    np.testing.assert_allclose(loads.P_bar, w / 8, rtol=1e-12)
    np.testing.assert_allclose(car.M_x, 0.0, atol=1e-9 * w)
    np.testing.assert_allclose(car.F_static_w.reshape(4, 3)[:, 0], 0.0, atol=1e-9 * w)


def test_static_deflection_is_series_springs(params):
    """Hand derivation: the secondary springs of one bogie (2 × k2v) carry M_c g/2, the
    primary springs of one bogie (4 × k1v) carry (M_c/2 + M_t) g, so the body sinks by
    M_c g/(4 k2v) + (M_c/2 + M_t) g/(4 k1v) and the bogies by the second term."""
    car = build_car(params)
    mc, mt = params.body_mass_kg, params.bogie_mass_kg
    sink_t = (mc / 2 + mt) * G_ACC / (4 * params.primary_vertical_stiffness_n_m)
    sink_c = mc * G_ACC / (4 * params.secondary_vertical_stiffness_n_m) + sink_t
    np.testing.assert_allclose(car.u_static_v[1], -sink_c, rtol=1e-12)
    np.testing.assert_allclose(car.u_static_v[BOGIE_DOFS[:, 1]], -sink_t, rtol=1e-12)
    np.testing.assert_allclose(np.delete(car.u_static_v, [1, 6, 11]), 0.0, atol=1e-12)


def test_static_loads_independent_of_stiffness(params):
    """The symmetric car is statically determinate in the vertical plane: scaling the
    suspension stiffness changes the deflections, not the wheel loads."""
    soft = params.model_copy(
        update={
            "primary_vertical_stiffness_n_m": params.primary_vertical_stiffness_n_m * 0.1,
            "secondary_vertical_stiffness_n_m": params.secondary_vertical_stiffness_n_m * 7.0,
        }
    )
    np.testing.assert_allclose(build_car(soft).F_z, build_car(params).F_z, rtol=1e-12)


def test_wheel_loads_follow_roll_moment():
    """docs/conventions.md, "Wheel loads and the offload factor": P_L,R = F_z/2 ± M_x/G
    (left wheel at y = +G/2, so a positive roll moment loads it)."""
    car = build_car(VEHICLES["motor"])
    loads = car.wheel_loads(GAUGE)
    np.testing.assert_allclose(loads.P_L + loads.P_R, car.F_z)
    with pytest.raises(ValueError, match="gauge"):
        car.wheel_loads(0.0)
    out = wheel_loads(np.array([100.0]), np.array([15.06]), 1.506)
    np.testing.assert_allclose([out.P_L[0], out.P_R[0], out.P_bar[0]], [60.0, 40.0, 50.0])


def test_lateral_load_transfers_to_the_leaning_side(params):
    """Sign check of the roll convention end to end (statics): a lateral force F (+y, to the
    left) on the body CG, at H = h1 + h2 + h3 above the wheelset centres, must be balanced by
    contact forces ΣF_y = −F and ΣM_x = +H·F (moment of (0, F, 0) at (0, 0, H) is −H·F about
    x), so the left wheels (y = +G/2) gain load: ΣP_L − ΣP_R = 2·H·F/G."""
    car = build_car(params)
    force = 1.0e4
    f_v = np.zeros(N_V)
    f_v[0] = force
    f_c = (car.K_wv @ np.linalg.solve(car.K_vv, f_v)).reshape(4, 3)
    height = (
        params.body_cg_above_secondary_m
        + params.secondary_above_bogie_cg_m
        + params.bogie_cg_above_wheelset_m
    )
    np.testing.assert_allclose(f_c[:, 0].sum(), -force, rtol=1e-10)
    np.testing.assert_allclose(f_c[:, 1].sum(), 0.0, atol=1e-8 * force)
    np.testing.assert_allclose(f_c[:, 2].sum(), height * force, rtol=1e-10)
    dyn = wheel_loads(f_c[:, 1], f_c[:, 2], GAUGE)
    np.testing.assert_allclose((dyn.P_L - dyn.P_R).sum(), 2 * height * force / GAUGE, rtol=1e-10)


# ---- null space -----------------------------------------------------------------------------


def test_null_space_is_rigid_motions(params):
    """Wheelsets free, no ground (27 DOFs). Derivation of the null space of K:

    The five rigid motions of the whole car (lateral, vertical, roll, pitch, yaw) strain no
    spring: every spring's two ends coincide, so they move alike, and the only components
    that a rigid rotation gives and the model lacks (longitudinal displacement, wheelset
    pitch/yaw) have no spring acting on them (no longitudinal springs; primary springs attach
    at the wheelset x, so they have no moment arm about the wheelset's y and z axes).

    Table 2 has no longitudinal springs, and the secondary springs are at the bogie centre x.
    So a bogie can also pitch or yaw *together with its two wheelsets* (a rigid motion of the
    bogie–wheelset sub-assembly about the bogie centre: wheelsets move ∓d·θ vertically or ±d·ψ
    laterally) while the body stays: the primary springs move rigidly with the sub-assembly,
    the secondary springs see pitch/yaw of the bogie at zero moment arm. That adds 2 per
    bogie. Everything else is restrained: dim null(K) = 5 + 2·2 = 9 (rank 18).

    Check: K annihilates these 9 independent rigid motions and its numerical rank is 18.
    """
    car = build_car(params)
    asm = car.assembly
    eye = np.eye(3)
    rigid = [asm.rigid_motion(eye[i], np.zeros(3)) for i in (1, 2)]
    rigid += [asm.rigid_motion(np.zeros(3), eye[i], origin=(0.3, 0, 1.0)) for i in range(3)]
    for j, bogie in enumerate(("bogie1", "bogie2")):
        sub = [bogie, f"wheelset{2 * j + 1}", f"wheelset{2 * j + 2}"]
        centre = asm.bodies[asm.body_position(bogie)].cg
        rigid += [asm.rigid_motion(np.zeros(3), eye[i], centre, sub) for i in (1, 2)]
    r = np.column_stack(rigid)
    assert np.linalg.matrix_rank(r) == 9
    scale = np.abs(car.K).max()
    assert np.abs(car.K @ r).max() < 1e-12 * scale * np.abs(r).max()
    assert np.abs(car.C @ r).max() < 1e-12 * np.abs(car.C).max() * np.abs(r).max()
    sv = np.linalg.svd(car.K, compute_uv=False)
    assert np.sum(sv > 1e-10 * sv[0]) == 18
    # the 9-dimensional null space is spanned by exactly these rigid motions
    null = scipy.linalg.null_space(car.K, rcond=1e-10)
    assert null.shape[1] == 9
    residual = null - r @ np.linalg.lstsq(r, null, rcond=None)[0]
    assert np.abs(residual).max() < 1e-8


def test_wheelsets_fixed_kvv_positive_definite(params):
    """With the wheelsets held (perfect rigid track) every body/bogie DOF is restrained."""
    car = build_car(params)
    assert np.linalg.eigvalsh(car.K_vv).min() > 0
    assert np.linalg.eigvalsh(car.C_vv).min() > 0
    scipy.linalg.cholesky(car.K_vv)


# ---- free vibration vs hand models -------------------------------------------------------------


def _body_on_secondary(p: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """Hand-written car-body stiffness on the 4 secondary springs with the bogies fixed.

    DOFs (y, z, roll φ, pitch θ, yaw ψ) of the body CG. A lateral spring h1 below the CG at
    x = ±s moves by y + h1·φ ± s·ψ; a vertical spring at (±s, ±b) by z ± b·φ ∓ s·θ
    (right-handed pitch lowers the front). Energy ½Σk·δ² gives
    K_yy = 4k2h, K_yφ = 4k2h·h1, K_φφ = 4k2h·h1² + 4k2v·b², K_zz = 4k2v, K_θθ = 4k2v·s²,
    K_ψψ = 4k2h·s², all other terms cancel between front and rear or left and right.
    """
    kh, kv = p.secondary_lateral_stiffness_n_m, p.secondary_vertical_stiffness_n_m
    h1, b, s = p.body_cg_above_secondary_m, p.secondary_half_span_m, p.half_bogie_spacing_m
    k = np.zeros((5, 5))
    k[0, 0], k[0, 2], k[2, 0] = 4 * kh, 4 * kh * h1, 4 * kh * h1
    k[2, 2] = 4 * kh * h1**2 + 4 * kv * b**2
    k[1, 1], k[3, 3], k[4, 4] = 4 * kv, 4 * kv * s**2, 4 * kh * s**2
    m = np.array(
        [
            p.body_mass_kg,
            p.body_mass_kg,
            p.body_roll_inertia_kg_m2,
            p.body_pitch_inertia_kg_m2,
            p.body_yaw_inertia_kg_m2,
        ]
    )
    return k, m


def _body_hand_hz(p: VehicleParams) -> dict[str, float]:
    k, m = _body_on_secondary(p)
    lower, upper = _two_dof_hz(k[0, 0], k[0, 2], k[2, 2], m[0], m[2])
    return {
        "bounce": float(_hz(k[1, 1] / m[1])),  # (1/2π)√(4k2v/M_c)
        "pitch": float(_hz(k[3, 3] / m[3])),  # (1/2π)√(4k2v s²/J_pitch)
        "yaw": float(_hz(k[4, 4] / m[4])),  # (1/2π)√(4k2h s²/J_yaw)
        "lower_sway": float(lower),
        "upper_sway": float(upper),
    }


def test_body_on_fixed_bogies_matches_hand_model(params):
    """Exact limit: bogies (and wheelsets) held, i.e. the body rows/columns of the assembled
    K. Its matrix and its five frequencies — bounce, pitch, yaw and the coupled lateral–roll
    pair (lower and upper sway) — equal the hand model of :func:`_body_on_secondary`."""
    car = build_car(params)
    k_hand, m_hand = _body_on_secondary(params)
    kb = car.K[np.ix_(BODY_DOFS, BODY_DOFS)]
    np.testing.assert_allclose(kb, k_hand, rtol=1e-12, atol=1e-9 * np.abs(k_hand).max())
    np.testing.assert_array_equal(np.diag(car.M)[BODY_DOFS], m_hand)
    f = _hz(scipy.linalg.eigh(kb, np.diag(np.diag(car.M)[BODY_DOFS]), eigvals_only=True))
    np.testing.assert_allclose(f, sorted(_body_hand_hz(params).values()), rtol=1e-10)


def test_body_modes_converge_with_stiff_primary(params):
    """Second route to the same limit: the full 15-DOF model (wheelsets held) with the
    primary suspension stiffened by λ. The bogies then stop moving and the five lowest
    frequencies tend to the hand values; the error falls like 1/λ (first-order perturbation
    in the compliance of the primary springs)."""
    hand = np.array(sorted(_body_hand_hz(params).values()))
    errors = []
    for lam in (1e3, 1e4, 1e5):
        stiff = params.model_copy(
            update={
                "primary_vertical_stiffness_n_m": params.primary_vertical_stiffness_n_m * lam,
                "primary_lateral_stiffness_n_m": params.primary_lateral_stiffness_n_m * lam,
            }
        )
        f, _ = build_car(stiff).natural_frequencies_hz()
        errors.append(np.max(np.abs(f[:5] / hand - 1)))
    assert errors[-1] < 1e-4
    rates = np.log10(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(rates, 1.0, atol=0.05)


def _bogie_on_springs(p: VehicleParams) -> np.ndarray:
    """Hand-written stiffness of one bogie with the body and its wheelsets held.

    DOFs (y, z, φ, θ, ψ) of the bogie CG. Primary lateral springs (4) h3 below the CG at
    x = ±d: y + h3·φ ± d·ψ; primary vertical (4) at (±d, ±a): z ± a·φ ∓ d·θ; secondary
    lateral (2) h2 above the CG at the bogie centre: y − h2·φ; secondary vertical (2) at
    (0, ±b): z ± b·φ. Hence K_yy = 4k1h + 2k2h, K_yφ = 4k1h·h3 − 2k2h·h2,
    K_φφ = 4k1h·h3² + 2k2h·h2² + 4k1v·a² + 2k2v·b², K_zz = 4k1v + 2k2v, K_θθ = 4k1v·d²,
    K_ψψ = 4k1h·d².
    """
    k1h, k1v = p.primary_lateral_stiffness_n_m, p.primary_vertical_stiffness_n_m
    k2h, k2v = p.secondary_lateral_stiffness_n_m, p.secondary_vertical_stiffness_n_m
    h2, h3 = p.secondary_above_bogie_cg_m, p.bogie_cg_above_wheelset_m
    a, b, d = p.primary_half_span_m, p.secondary_half_span_m, p.half_wheelbase_m
    k = np.zeros((5, 5))
    k[0, 0] = 4 * k1h + 2 * k2h
    k[0, 2] = k[2, 0] = 4 * k1h * h3 - 2 * k2h * h2
    k[2, 2] = 4 * k1h * h3**2 + 2 * k2h * h2**2 + 4 * k1v * a**2 + 2 * k2v * b**2
    k[1, 1] = 4 * k1v + 2 * k2v
    k[3, 3] = 4 * k1v * d**2
    k[4, 4] = 4 * k1h * d**2
    return k


@pytest.mark.parametrize("bogie", [0, 1])
def test_bogie_with_body_fixed_matches_hand_model(params, bogie):
    """Bogie bounce with body and wheelsets held: f = (1/2π)√((4k1v + 2k2v)/M_t), and the
    whole 5 × 5 bogie block equals the hand model of :func:`_bogie_on_springs`."""
    car = build_car(params)
    idx = BOGIE_DOFS[bogie]
    kb = car.K[np.ix_(idx, idx)]
    k_hand = _bogie_on_springs(params)
    np.testing.assert_allclose(kb, k_hand, rtol=1e-12, atol=1e-9 * np.abs(k_hand).max())
    mb = np.diag(car.M)[idx]
    f = _hz(scipy.linalg.eigh(kb, np.diag(mb), eigvals_only=True))
    bounce = _hz(
        (4 * params.primary_vertical_stiffness_n_m + 2 * params.secondary_vertical_stiffness_n_m)
        / params.bogie_mass_kg
    )
    assert np.min(np.abs(f - bounce)) < 1e-10 * bounce
    sway = _two_dof_hz(k_hand[0, 0], k_hand[0, 2], k_hand[2, 2], mb[0], mb[2])
    pitch, yaw = _hz(k_hand[3, 3] / mb[3]), _hz(k_hand[4, 4] / mb[4])
    np.testing.assert_allclose(f, np.sort([bounce, pitch, yaw, *sway]), rtol=1e-10)


def test_damping_layout_mirrors_stiffness(params):
    """C is assembled from the same elements: replacing every c by its k gives K exactly."""
    swapped = params.model_copy(
        update={
            "primary_lateral_damping_ns_m": params.primary_lateral_stiffness_n_m,
            "primary_vertical_damping_ns_m": params.primary_vertical_stiffness_n_m,
            "secondary_lateral_damping_ns_m": params.secondary_lateral_stiffness_n_m,
            "secondary_vertical_damping_ns_m": params.secondary_vertical_stiffness_n_m,
        }
    )
    car = build_car(swapped)
    np.testing.assert_allclose(car.C, car.K, rtol=0, atol=1e-9 * np.abs(car.K).max())

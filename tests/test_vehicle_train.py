"""Tests of vbipem.vehicle.train: the train of a case (paper §4: 6 cars, M-T-M-M-T-M)."""

from __future__ import annotations

import numpy as np
import pytest

from vbipem.config import G_ACC, Case, load_case
from vbipem.vehicle import build_car, build_train
from vbipem.vehicle.car import N_V, N_W


@pytest.fixture(scope="module")
def case() -> Case:
    return load_case("paper")


def test_sizes_and_block_structure(case):
    train = build_train(case)
    n = len(case.train.cars)
    assert n == 6 and train.n_cars == 6
    assert train.n_v + train.n_w == 27 * n
    assert train.M_v.shape == train.K_vv.shape == train.C_vv.shape == (15 * n, 15 * n)
    assert train.M_w.shape == train.K_ww.shape == train.C_ww.shape == (12 * n, 12 * n)
    assert train.K_vw.shape == train.C_vw.shape == (15 * n, 12 * n)
    assert train.K_wv.shape == train.C_wv.shape == (12 * n, 15 * n)
    np.testing.assert_array_equal(train.K_wv, train.K_vw.T)
    np.testing.assert_array_equal(train.C_wv, train.C_vw.T)
    # car i's blocks are that car's matrices; nothing couples different cars
    for i, name in enumerate(case.train.cars):
        car = build_car(case.vehicles[name])
        v = slice(N_V * i, N_V * (i + 1))
        w = slice(N_W * i, N_W * (i + 1))
        for attr, rows, cols in [
            ("K_vv", v, v),
            ("K_vw", v, w),
            ("K_ww", w, w),
            ("C_vv", v, v),
            ("C_vw", v, w),
            ("C_ww", w, w),
            ("M_v", v, v),
            ("M_w", w, w),
        ]:
            big = getattr(train, attr)
            np.testing.assert_array_equal(big[rows, cols], getattr(car, attr))
            rest = big.copy()
            rest[rows, :] = 0.0
            assert not np.any(rest[:, cols]), attr
    assert train.car_types == tuple(case.train.cars)
    assert train.cars[0] is train.cars[2]  # one model per vehicle type


def test_wheelset_positions_in_order(case):
    """x_w0 = front_position + wheelset offsets (docs/conventions.md, "Time origin and
    analysis window"): car c's wheelsets at −c·spacing + (s+d, s−d, −s+d, −s−d) − (s+d)
    behind the front wheelset."""
    train = build_train(case)
    assert train.x_w0.shape == (24,)
    assert np.all(np.diff(train.x_w0) < 0)
    assert train.x_w0[0] == case.train.front_position_m
    v = case.vehicles["motor"]
    s, d, spacing = v.half_bogie_spacing_m, v.half_wheelbase_m, case.train.car_spacing_m
    np.testing.assert_allclose(train.x_w0[:4], [0.0, -2 * d, -2 * s, -2 * s - 2 * d])
    np.testing.assert_allclose(train.x_w0[4], -spacing)  # all cars have the same s, d
    np.testing.assert_allclose(train.wheelset_x(0.5), train.x_w0 + 0.5 * train.speed_m_s)
    assert train.wheelset_x(np.array([0.0, 1.0])).shape == (2, 24)
    assert train.speed_m_s == pytest.approx(210.0 / 3.6)
    shifted = build_train(case.with_overrides({"train.front_position_m": 12.5}))
    np.testing.assert_allclose(shifted.x_w0, train.x_w0 + 12.5)


def test_static_loads_sum_to_train_weight(case):
    train = build_train(case)
    weight = sum(case.vehicles[c].total_mass_kg for c in case.train.cars) * G_ACC
    assert train.weight_n == pytest.approx(weight, rel=1e-14)
    np.testing.assert_allclose(train.F_static_w[1::3].sum(), weight, rtol=1e-12)
    np.testing.assert_allclose((train.P_L + train.P_R).sum(), weight, rtol=1e-12)
    np.testing.assert_allclose(train.P_bar, (train.P_L + train.P_R) / 2)
    # each wheel of car c carries 1/8 of that car's weight (symmetric car)
    car_w = np.array([case.vehicles[c].total_mass_kg * G_ACC for c in case.train.cars])
    np.testing.assert_allclose(train.P_bar, np.repeat(car_w / 8, 4), rtol=1e-12)
    # gravity vectors: the whole weight, −m·g on z DOFs only
    np.testing.assert_allclose(-(train.F_g_v.sum() + train.F_g_w.sum()), weight, rtol=1e-12)
    assert not np.any(np.delete(train.F_g_w, np.s_[1::3]))
    masses = [case.vehicles[c].wheelset_mass_kg for c in case.train.cars]
    np.testing.assert_array_equal(train.wheelset_masses_kg, np.repeat(masses, 4))


def test_index_arrays_find_dofs(case):
    train = build_train(case)
    assert train.body_v_index.shape == (6, 5)
    assert train.bogie_v_index.shape == (6, 2, 5)
    assert train.wheelset_w_index.shape == (24, 3)
    assert [train.v_labels[i] for i in train.body_lateral_v_index] == [
        f"car{c}.body.y" for c in range(1, 7)
    ]
    assert [train.v_labels[i] for i in train.body_vertical_v_index] == [
        f"car{c}.body.z" for c in range(1, 7)
    ]
    assert train.v_labels[train.bogie_v_index[3, 1, 4]] == "car4.bogie2.yaw"
    assert [train.w_labels[i] for i in train.wheelset_w_index[9]] == [
        "car3.wheelset2.y",
        "car3.wheelset2.z",
        "car3.wheelset2.roll",
    ]
    np.testing.assert_array_equal(train.wheelset_car, np.repeat(np.arange(6), 4))
    np.testing.assert_array_equal(np.diag(train.M_v)[train.body_v_index[1, :2]], 44000.0)


def test_empty_train_is_valid(case):
    train = build_train(case.with_overrides({"train.cars": []}))
    assert train.n_cars == 0 and train.n_wheelsets == 0
    assert train.K_vv.shape == (0, 0) and train.K_vw.shape == (0, 0)
    assert train.x_w0.shape == train.P_bar.shape == train.F_g_v.shape == (0,)
    assert train.body_v_index.shape == (0, 5)
    assert train.bogie_v_index.shape == (0, 2, 5)
    assert train.wheelset_w_index.shape == (0, 3)
    assert train.weight_n == 0.0
    assert train.v_labels == () and train.w_labels == ()
    assert train.wheelset_x(1.0).shape == (0,)


def test_single_car_train_matches_car(case):
    train = build_train(case.with_overrides({"train.cars": ["trailer"]}))
    car = build_car(case.vehicles["trailer"])
    np.testing.assert_array_equal(train.K_vv, car.K_vv)
    np.testing.assert_array_equal(train.F_static_w, car.F_static_w)
    np.testing.assert_allclose(train.P_L, car.wheel_loads(case.track.gauge_m).P_L)

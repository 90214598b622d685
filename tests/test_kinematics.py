"""Wheelset positions and the end of the analysis (vbipem.kinematics), the one home of both."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vbipem.coupling.system import build_system
from vbipem.kinematics import (
    Kinematics,
    analysis_end,
    front_position_at_end,
    start_positions,
    wheelset_positions,
)
from vbipem.vehicle import build_train


def test_positions_move_at_the_train_speed():
    x0 = np.array([10.0, 7.5, -5.0])
    np.testing.assert_array_equal(wheelset_positions(x0, 20.0, 0.5), x0 + 10.0)
    t = np.array([0.0, 1.0, 2.0])
    got = wheelset_positions(x0, 20.0, t)
    assert got.shape == (3, 3)
    np.testing.assert_array_equal(got, x0[None, :] + 20.0 * t[:, None])


def test_the_train_and_the_coupled_system_use_the_same_positions(small_case):
    train = build_train(small_case)
    np.testing.assert_array_equal(
        train.x_w0,
        start_positions(small_case.train.front_position_m, small_case.wheelset_offsets_m()),
    )
    system = build_system(small_case.with_overrides({"analysis.n_modes": 5}))
    for t in (-0.3, 0.0, 1.7):
        np.testing.assert_array_equal(system.wheel_positions(t), train.wheelset_x(t))


def test_the_analysis_ends_when_the_last_wheelset_has_left_the_bridge(small_case):
    x0 = start_positions(small_case.train.front_position_m, small_case.wheelset_offsets_m())
    t_end = analysis_end(small_case)
    assert t_end == analysis_end(small_case, x0, (0.0, small_case.bridge.length_m))
    margin = small_case.analysis.end_margin_s
    x_end = wheelset_positions(x0, small_case.train.speed_m_s, t_end - margin)
    assert x_end.min() == pytest.approx(small_case.bridge.length_m, rel=1e-12)
    front = wheelset_positions(x0[:1], small_case.train.speed_m_s, t_end)[0]
    assert front_position_at_end(small_case) == pytest.approx(front, rel=1e-12)
    fixed = small_case.with_overrides({"analysis.t_end_s": 1.25})
    assert analysis_end(fixed) == 1.25
    assert (
        front_position_at_end(fixed) == wheelset_positions(x0[:1], fixed.train.speed_m_s, 1.25)[0]
    )


def test_without_a_train_the_analysis_ends_with_the_ground_motion(small_case):
    case = small_case.with_overrides(
        {"train.cars": [], "analysis.sources": ["seismic"], "seismic.v_app_m_s": 400.0}
    )
    s = case.seismic
    lag = case.bridge.length_m / s.v_app_m_s
    expected = s.start_s + lag + s.tc_s + math.log(100.0) / s.c + case.analysis.end_margin_s
    assert analysis_end(case) == pytest.approx(expected, rel=1e-14)
    # the lag runs from the first to the last support given
    assert analysis_end(case, [], (5.0, 5.0)) == pytest.approx(expected - lag, rel=1e-14)


def test_one_kinematics_object_holds_speed_positions_and_window(small_case):
    kin = Kinematics.from_case(small_case)
    x0 = start_positions(small_case.train.front_position_m, small_case.wheelset_offsets_m())
    np.testing.assert_array_equal(kin.x_w0, x0)
    assert not kin.x_w0.flags.writeable
    assert kin.speed_m_s == small_case.train.speed_m_s
    assert kin.t_end_s == analysis_end(small_case)
    assert kin.t_start_s == -small_case.analysis.run_in_s
    for t in (-0.3, 0.0, 1.7):
        np.testing.assert_array_equal(kin.positions(t), wheelset_positions(x0, kin.speed_m_s, t))
    np.testing.assert_array_equal(kin.lags, (x0[0] - x0) / kin.speed_m_s)
    # the window follows the case run; speed and positions stay the same objects
    assert kin.with_window(small_case) is kin
    short = kin.with_window(small_case.with_overrides({"analysis.t_end_s": 0.5}))
    assert short.t_end_s == 0.5 and short.x_w0 is kin.x_w0


def test_the_train_and_the_system_share_the_systems_kinematics(small_case):
    system = build_system(small_case.with_overrides({"analysis.n_modes": 5}))
    assert system.train.kinematics is system.kinematics
    assert system.train.x_w0 is system.kinematics.x_w0
    assert system.speed == system.train.speed_m_s == system.kinematics.speed_m_s

"""A wheelset rolling over a harmonic irregularity on a rigid-base track against the
moving-load receptance of a rail on a continuous viscoelastic foundation (Knothe & Grassie
1993; the closed form and the setting in :mod:`tests.crosscheck.moving_load`)."""

from __future__ import annotations

import numpy as np
import pytest
from tests.crosscheck.moving_load import closed_form_forces, rigid_base_case, vbipem_wheel_forces


@pytest.mark.parametrize(
    "damping, order, f_hz",
    [
        # a tenth of the paper's fastener damping: the rail's mass and stiffness on both
        # sides of the wheel-on-track (P2) resonance near 55 Hz
        (7500.0, 1, [20.0, 35.0, 70.0, 90.0]),
        # the paper's fastener damping (c ω / k ≈ 0.5 at 55 Hz): below the resonance; above
        # it the single residual vector's receptance overestimates |α| (docs/validation.md)
        pytest.param(None, 1, [20.0, 35.0, 45.0], marks=pytest.mark.slow),
        # with the damping's Krylov direction as a second vector (D-45): on both sides
        pytest.param(None, 2, [20.0, 35.0, 45.0, 55.0, 70.0, 90.0], marks=pytest.mark.slow),
    ],
    ids=["light damping", "paper damping", "paper damping, two residual vectors"],
)
def test_wheel_force_on_a_harmonic_irregularity_is_the_moving_load_closed_form(
    damping, order, f_hz
):
    case = rigid_base_case(damping, **{"analysis.residual_order": order})
    assert case.analysis.rail_model == "residual"
    got = vbipem_wheel_forces(case, f_hz)
    want = closed_form_forces(case, f_hz)
    np.testing.assert_allclose(got, want, rtol=0.025)


@pytest.mark.slow
def test_the_speed_effect_on_the_wheel_force_is_the_moving_load_closed_forms():
    """The rail's own motion under a moving wheel: the force ratio between 420 and 100 km/h,
    vbipem's against the closed form's α(Ω, V), with a tenth of the paper's fastener
    damping. The closed form moves by up to 8 % at the wheel-on-track resonance; the ratio
    cancels the discrete fasteners' offset from the smeared foundation, and it needs the
    terms of the residual shapes' motion (decisions.md D-47: without them it is 9 % off at
    55 Hz)."""
    f_hz = [35.0, 45.0, 55.0, 70.0, 90.0]
    more = {"train.front_position_m": -100.0, "track.left_approach_m": 200.0}
    fast, slow = (rigid_base_case(7500.0, **more, **{"train.speed_kmh": v}) for v in (420.0, 100.0))
    want = closed_form_forces(fast, f_hz) / closed_form_forces(slow, f_hz)
    assert np.abs(want - 1).max() > 0.05
    got = vbipem_wheel_forces(fast, f_hz) / vbipem_wheel_forces(slow, f_hz)
    np.testing.assert_allclose(got, want, rtol=0.02)

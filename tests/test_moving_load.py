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
        (None, 1, [20.0, 35.0, 45.0]),
        # with the damping's Krylov direction as a second vector (D-45): on both sides
        (None, 2, [20.0, 35.0, 45.0, 55.0, 70.0, 90.0]),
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

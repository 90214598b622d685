"""Why the residual rail's lateral wheel force is below the full finite-element model's
(docs/validation.md, "Why the lateral force is low"; the setting and the closed forms in
:mod:`tests.crosscheck.lateral_deficit`).

The residual rail carries the rail's deflection under a wheel in the static shape ψ and
the terms of its motion to first order (decisions.md D-47). Under a moving load the
fasteners' damping, seen from the moving frame, is an odd operator −cV ∂/∂ξ (and the rail's
inertia adds −2iΩmV ∂/∂ξ): on the symmetric ψ its first-order work is zero, and its
second-order effect — the antisymmetric deflection it drags behind the wheel, which no
symmetric shape holds — stiffens the rail under the wheel by
V² (c + 2iΩm)² ψ'ᵀ (K + iΩC − Ω²M)⁻¹ ψ'. The residual rail leaves it out, so its rail is too
soft under a moving wheel by an amount ∝ V² c².
"""

from __future__ import annotations

import numpy as np
import pytest
from tests.crosscheck.lateral_deficit import (
    lateral_sds,
    moving_load_stiffness,
    rigid_ground_case,
    second_order_convective_term,
    static_shape_stiffness,
)

import vbipem

V_300 = 300.0 / 3.6
F_HZ = (35.0, 50.0, 75.0)


def _speed_effect(case, f_hz, speed, c=None):
    """(exact, static shape with the D-47 terms, the same plus the second-order term): the
    change of the rail's stiffness under the load from rest to ``speed``, over |1/α(Ω, 0)|."""
    w = 2.0 * np.pi * f_hz
    rest = moving_load_stiffness(case, w, 0.0, c)
    exact = (moving_load_stiffness(case, w, speed, c) - rest) / abs(rest)
    kept = static_shape_stiffness(case, w, speed, c) - static_shape_stiffness(case, w, 0.0, c)
    second = second_order_convective_term(case, w, speed, c)
    return exact.real, kept.real / abs(rest), (kept + second).real / abs(rest)


@pytest.mark.parametrize("f_hz", F_HZ)
def test_a_moving_load_on_damped_fasteners_stiffens_the_rail_where_the_static_shape_softens_it(
    f_hz,
):
    """The paper's lateral rail on smeared fasteners (Knothe & Grassie 1993, §3: the exact
    moving-load receptance α(Ω, V) by its Fourier integral): at 300 km/h the rail under the
    load is stiffer than at rest (+1.6 %), the static shape's Galerkin with the terms of its
    motion says softer (−1.3 to −1.4 %), and the second-order convective term accounts for
    the difference within 0.2 points. The stiffening is the fasteners' damping's: with
    c = 0 what the static shape misses changes sign (the inertia's (2Ωm)² part alone, a
    softening), and the second-order term accounts for it too. It scales as V²."""
    case = vbipem.load_case("paper")
    exact, kept, with_second = _speed_effect(case, f_hz, V_300)
    assert exact > 0.01 and kept < -0.01
    assert with_second == pytest.approx(exact, abs=0.002)
    exact_h, kept_h, _ = _speed_effect(case, f_hz, V_300 / 2.0)
    assert (exact - kept) / (exact_h - kept_h) == pytest.approx(4.0, rel=0.03)
    exact_0, kept_0, with_second_0 = _speed_effect(case, f_hz, V_300, c=0.0)
    assert exact_0 - kept_0 < 0.0 < exact - kept
    assert with_second_0 == pytest.approx(exact_0, abs=0.004)


@pytest.mark.slow
def test_the_lateral_deficit_against_the_full_model_is_the_fasteners_damping_dragged_by_the_wheel():
    """One motor car on rails on discrete fasteners on rigid ground, vbipem (two residual
    vectors) against the full finite-element model at the same time step
    (:mod:`tests.crosscheck.lateral_deficit`), a harmonic alignment at 50 Hz (above the
    wheelset's lateral resonance on the rails, where the force follows the rail's stiffness
    under the wheel): at 300 km/h vbipem's force is 4–5 % low with the paper's lateral
    fastener damping, more with twice the damping, and within 1 % without it; with the
    damping the shortfall grows as V² over an offset at rest, so that
    (d(300) − d(100)) / (d(200) − d(100)) is (9 − 1)/(4 − 1) = 2.67 (asserted 2.2–3.1)."""

    def deficit(**over):
        got, ref = lateral_sds(rigid_ground_case(**over), f_hz=(50.0,))
        return float(got[0] / ref[0] - 1.0)

    c_key = "track.fastener_lateral_damping_ns_m"
    d300 = deficit()
    assert d300 < -0.03
    assert abs(deficit(**{c_key: 0.0})) < 0.01
    assert deficit(**{c_key: 1.2e5}) < d300
    d200, d100 = deficit(speed_kmh=200.0), deficit(speed_kmh=100.0)
    assert 2.2 < (d300 - d100) / (d200 - d100) < 3.1

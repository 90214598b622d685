"""Tests of vbipem.vehicle.rigid: rigid bodies and spring–dashpot assembly."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vbipem.vehicle.rigid import DOF_NAMES, Assembly, RigidBody, SpringDamper

EZ = np.array([0.0, 0.0, 1.0])
EY = np.array([0.0, 1.0, 0.0])


def _beam_on_two_springs(x1: float, x2: float, k1: float, k2: float) -> Assembly:
    beam = RigidBody("beam", 100.0, (1.0, 50.0, 1.0), np.zeros(3), ("z", "pitch"))
    springs = [
        SpringDamper(f"s{i}", "beam", (x, 0.0, 0.0), None, (x, 0.0, 0.0), EZ, k, 10.0 * k)
        for i, (x, k) in enumerate([(x1, k1), (x2, k2)])
    ]
    return Assembly([beam], springs)


def test_bounce_pitch_beam_matches_textbook():
    """Rigid bar on two vertical springs (bounce–pitch car model).

    Source: hand derivation, as in Thomson & Dahleh, *Theory of Vibration with Applications*,
    §6 (automobile bounce–pitch example). With z up and pitch θ right-handed about y, a point
    at x moves by z − θ x, so the potential energy ½Σk(z − θx)² gives
    K = [[k1+k2, −(k1x1+k2x2)], [−(k1x1+k2x2), k1x1²+k2x2²]].
    """
    x1, x2, k1, k2 = 1.3, -2.1, 3.0e5, 5.0e5
    asm = _beam_on_two_springs(x1, x2, k1, k2)
    kc = -(k1 * x1 + k2 * x2)
    expected = np.array([[k1 + k2, kc], [kc, k1 * x1**2 + k2 * x2**2]])
    np.testing.assert_allclose(asm.stiffness_matrix(), expected, rtol=1e-14)
    np.testing.assert_allclose(asm.damping_matrix(), 10.0 * expected, rtol=1e-14)
    np.testing.assert_array_equal(asm.mass_matrix(), np.diag([100.0, 50.0]))
    assert asm.labels == ("beam.z", "beam.pitch")


def test_static_reactions_follow_lever_rule():
    """A weight on a bar on two springs splits by the lever rule (statics, any textbook):
    R1 = W·x2/(x2 − x1) for a load at the CG (x = 0) and supports at x1 > 0 > x2."""
    x1, x2 = 2.0, -3.0
    asm = _beam_on_two_springs(x1, x2, 4.0e5, 9.0e5)
    f = asm.gravity_vector(9.81)
    u = np.linalg.solve(asm.stiffness_matrix(), f)
    b = asm.kinematic_matrix()
    reactions = -np.array([4.0e5, 9.0e5]) * (b @ u)  # spring force on the bar, upward +
    weight = 100.0 * 9.81
    np.testing.assert_allclose(reactions, [weight * -x2 / (x1 - x2), weight * x1 / (x1 - x2)])


def _small_rotation_displacement(rot: np.ndarray, r: np.ndarray, eps: float) -> np.ndarray:
    """Exact displacement of a point at r for a finite rotation eps·rot (Rodrigues)."""
    theta = eps * np.linalg.norm(rot)
    if theta == 0:
        return np.zeros(3)
    k = rot / np.linalg.norm(rot)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    rmat = np.eye(3) + np.sin(theta) * kx + (1 - np.cos(theta)) * kx @ kx
    return rmat @ r - r


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-2.0, 2.0), min_size=12, max_size=12),
    st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6),
)
def test_kinematic_row_is_linearised_point_displacement(geom, motion):
    """Second route: the element row b equals the first-order displacement of its end point
    along n computed from an exact finite rotation matrix (Rodrigues), to O(ε)."""
    cg, p, n = np.array(geom[:3]), np.array(geom[3:6]), np.array(geom[6:9])
    if np.linalg.norm(n) < 0.1:
        n = n + np.array([0.3, 0.2, 0.9])
    body = RigidBody("a", 1.0, (1.0, 1.0, 1.0), cg, DOF_NAMES)
    asm = Assembly([body], [SpringDamper("e", "a", p, None, p, n, 1.0)])
    q = np.array(motion)
    eps = 1e-6
    exact = eps * q[:3] + _small_rotation_displacement(q[3:], p - cg, eps)
    unit_n = n / np.linalg.norm(n)
    np.testing.assert_allclose(
        eps * asm.kinematic_matrix()[0] @ q, unit_n @ exact, atol=1e-11 * (1 + np.abs(q).sum())
    )


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0), min_size=21, max_size=21))
def test_free_chain_has_rigid_null_space(coords):
    """Three 6-DOF bodies joined (no ground) by springs whose two ends coincide: K is
    symmetric, positive semi-definite, and every rigid motion of the whole assembly strains
    no spring (K q = 0), since both ends of each spring move alike."""
    c = np.array(coords).reshape(7, 3)
    bodies = [RigidBody(f"b{i}", 1.0 + i, (1.0, 2.0, 3.0), c[i], DOF_NAMES) for i in range(3)]
    dirs = [EZ, EY, np.array([1.0, 0.0, 0.0]), np.array([1.0, 1.0, 1.0])]
    elements = [
        SpringDamper(f"e{j}", f"b{j % 3}", c[3 + j], f"b{(j + 1) % 3}", c[3 + j], dirs[j], 1e5)
        for j in range(4)
    ]
    asm = Assembly(bodies, elements)
    k = asm.stiffness_matrix()
    np.testing.assert_array_equal(k, k.T)
    assert np.linalg.eigvalsh(k).min() > -1e-8 * np.abs(k).max()
    for axis in range(3):
        for rigid in (
            asm.rigid_motion(np.eye(3)[axis], np.zeros(3)),
            asm.rigid_motion(np.zeros(3), np.eye(3)[axis], origin=(0.4, -1.0, 2.0)),
        ):
            assert np.abs(k @ rigid).max() <= 1e-9 * np.abs(k).max() * (1 + np.abs(c).max())


def test_numbering_gravity_and_absent_dofs():
    """DOFs are numbered body by body in DOF_NAMES order; gravity is −m·g on z DOFs; a body
    without a z DOF takes no weight."""
    a = RigidBody("a", 2.0, (1.0, 1.0, 1.0), np.zeros(3), ("yaw", "y", "z"))
    b = RigidBody("b", 3.0, (4.0, 5.0, 6.0), np.zeros(3), ("roll",))
    asm = Assembly([a, b], [])
    assert asm.labels == ("a.y", "a.z", "a.yaw", "b.roll")
    assert asm.dof("b", "roll") == 3
    np.testing.assert_array_equal(asm.body_dofs("a"), [0, 1, 2])
    np.testing.assert_array_equal(asm.gravity_vector(10.0), [0.0, -20.0, 0.0, 0.0])
    np.testing.assert_array_equal(np.diag(asm.mass_matrix()), [2.0, 2.0, 1.0, 4.0])
    assert asm.kinematic_matrix().shape == (0, 4)
    np.testing.assert_array_equal(asm.stiffness_matrix(), np.zeros((4, 4)))
    with pytest.raises(KeyError):
        asm.dof("b", "z")


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: RigidBody("a", 0.0, (1.0, 1.0, 1.0), np.zeros(3)), "mass"),
        (lambda: RigidBody("a", 1.0, (1.0, 1.0, 1.0), np.zeros(3), ("q",)), "dofs"),
        (lambda: SpringDamper("e", "a", np.zeros(3), None, np.zeros(3), np.zeros(3), 1.0), "dir"),
        (lambda: SpringDamper("e", "a", np.zeros(3), None, np.zeros(3), EZ, -1.0), "stiff"),
        (lambda: SpringDamper("e", "a", np.zeros(3), "a", np.zeros(3), EZ, 1.0), "itself"),
        (
            lambda: Assembly(
                [RigidBody("a", 1.0, (1.0, 1.0, 1.0), np.zeros(3))],
                [SpringDamper("e", "a", np.zeros(3), "zz", np.zeros(3), EZ, 1.0)],
            ),
            "unknown body",
        ),
    ],
)
def test_bad_input_raises(make, match):
    with pytest.raises(ValueError, match=match):
        make()

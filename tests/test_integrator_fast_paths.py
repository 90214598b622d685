"""The integrator's fast paths are exact rewrites of the plain Newmark step.

The structured product M u + C w (wheel-local rows instead of n × n matrices) and the
explicit inverse must reproduce the dense operator of Eq. 32 and the LU-based step to
round-off; if an index or a block of the structured product were wrong these fail.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg as sla

from vbipem.solvers.columns.engine import Engine, time_grid
from vbipem.solvers.drivers.deterministic import self_weight_block
from vbipem.solvers.drivers.pem import pem_blocks
from vbipem.solvers.integration.modal_trapezoid import mc_apply, prepared_system, trapezoid_operator


@pytest.fixture(scope="module")
def system(small_case):
    case = small_case.with_overrides(
        {
            "analysis.n_modes": 40,
            "analysis.rail_model": "modal",
            # the plain Newmark reference below takes the engine's outputs unfiltered
            "analysis.bridge_acceleration_cutoff_hz": "none",
        }
    )
    return prepared_system(case)


@pytest.mark.parametrize("t", [0.0, 0.37, 1.1])
def test_structured_product_equals_dense(system, t):
    rng = np.random.default_rng(3)
    M, C, _K, (W, Wd, _Wdd) = system.matrices_at(t)
    u = rng.standard_normal((system.n, 7))
    w = rng.standard_normal((system.n, 7))
    ref = M @ u + C @ w
    got = mc_apply(system, W, Wd, u, w)
    assert np.abs(W).max() > 0  # wheels on the modal rail: the coupling terms are active
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_fast_step_equals_plain_lu_newmark(system):
    """Engine run (inverse + structured product) = a plain dense LU Newmark written here."""
    case = system.case.with_overrides({"analysis.t_end_s": 0.2})
    sys_ = dataclasses.replace(system, case=case)
    wheel, ground = pem_blocks(case, sys_)
    eng = Engine(sys_, [*wheel, *ground])
    times = time_grid(sys_)
    got: list[np.ndarray] = []
    eng.run(times, lambda k, Y: got.append(np.array(Y)))

    # reference: textbook average-acceleration Newmark with the dense M, C, K and LU solves
    dt = float(times[1] - times[0])
    a0, a1, a2 = 4 / dt**2, 2 / dt, 4 / dt
    ref_eng = Engine(sys_, [*wheel, *ground])
    c0 = ref_eng.inputs(0, 0.0)
    x = np.zeros(c0.F.shape, complex)
    v = np.zeros_like(x)
    a = np.linalg.solve(c0.M, c0.F)
    ref = [ref_eng.outputs(0, 0.0, x, v, a)]
    for k in range(1, times.size):
        c = ref_eng.inputs(k, k * dt)
        lu = sla.lu_factor(c.K + a0 * c.M + a1 * c.C)
        rhs = c.F + c.M @ (a0 * x + a2 * v + a) + c.C @ (a1 * x + v)
        xn = sla.lu_solve(lu, rhs)
        an = a0 * (xn - x) - a2 * v - a
        v = v + 0.5 * dt * (a + an)
        x, a = xn, an
        ref.append(ref_eng.outputs(k, k * dt, x, v, a))
    assert len(got) == len(ref) == times.size
    scale = np.abs(np.array(ref)).max(axis=(0, 2), keepdims=True)[0]
    for yk, rk in zip(got, ref, strict=True):
        np.testing.assert_allclose(yk / scale, rk / scale, rtol=0, atol=1e-8)


@pytest.mark.parametrize("t", [0.0, 0.37, 1.1])
def test_trapezoid_operator_inverse_equals_dense_inverse(system, t):
    """The Woodbury + Schur-complement inverse of the trapezoidal step = inv(K + c2 M + c1 C)
    of the dense Eq. 32 matrices; its wheel-local rows B, B_v = d(contact force)/dy."""
    dt = 0.004
    c1, c2 = 2 / dt, 4 / dt**2
    M, C, K, (W, _Wd, _Wdd) = system.matrices_at(t)
    op = trapezoid_operator(system, t, dt)
    ref = np.linalg.inv(K + c2 * M + c1 * C)
    assert np.abs(W).max() > 0
    np.testing.assert_allclose(op.inv, ref, rtol=0, atol=1e-10 * np.abs(ref).max())
    # A_qq = A0 + Wᵀ B and A_qv = Wᵀ B_v: the coupling rows of A are Wᵀ times these
    A = K + c2 * M + c1 * C
    nv = system.n_v
    np.testing.assert_allclose(A[nv:, :nv], W.T @ op.Bv, atol=1e-9 * np.abs(A).max())
    q = A[nv:, nv:] - W.T @ op.B
    np.testing.assert_allclose(q, q.T, atol=1e-9 * np.abs(A).max())  # A0 is symmetric


def _outputs(sys_, blocks, times, fast):
    got: list[np.ndarray] = []
    Engine(sys_, blocks, fast=fast).run(times, lambda k, Y: got.append(np.array(Y)))
    return np.array(got)


def _runs(sys_, blocks, times):
    """Every output of every step on the fast (trapezoidal) and the general path."""
    return _outputs(sys_, blocks, times, True), _outputs(sys_, blocks, times, False)


@pytest.mark.parametrize(
    ("formulation", "damping_term"), [("decomposition", True), ("absolute", False)]
)
def test_trapezoid_run_equals_general_newmark(system, formulation, damping_term):
    """The damping-free trapezoidal run (engine default) = the general Newmark path (explicit
    inverse of K + a0 M + a1 C and the structured M u + C w load), PEM blocks of both sources
    plus the self-weight column, with a run-in: every output to round-off. A wrong sign or
    block in s, p, Z or the contact-force rows fails this."""
    case = system.case.with_overrides(
        {
            "analysis.t_end_s": 0.15,
            "analysis.run_in_s": 0.05,
            "analysis.seismic_formulation": formulation,
            "analysis.seismic_damping_term": damping_term,
        }
    )
    sys_ = prepared_system(case)
    wheel, ground = pem_blocks(case, sys_)
    blocks = [*wheel, *ground, self_weight_block(case, sys_)]
    fast, ref = _runs(sys_, blocks, time_grid(sys_))
    assert fast.shape == ref.shape and np.abs(ref).max() > 0
    scale = np.abs(ref).max(axis=(0, 2), keepdims=True)
    np.testing.assert_allclose(fast / scale, ref / scale, rtol=0, atol=1e-9)


def test_trapezoid_run_equals_general_newmark_mcm(system):
    """The same on real MCM sample blocks (track profiles and ground histories)."""
    from vbipem.solvers.drivers.mcm import sample_block

    case = system.case.with_overrides({"analysis.t_end_s": 0.15, "analysis.run_in_s": 0.05})
    sys_ = dataclasses.replace(system, case=case)
    times = time_grid(sys_)
    rngs = [np.random.default_rng(s) for s in range(5)]
    blk = sample_block(case, sys_, times, rngs, n_terms=64)
    fast, ref = _runs(sys_, [blk], times)
    assert not np.iscomplexobj(fast) and np.abs(ref).max() > 0
    scale = np.abs(ref).max(axis=(0, 2), keepdims=True)
    np.testing.assert_allclose(fast / scale, ref / scale, rtol=0, atol=1e-9)


@pytest.mark.parametrize("formulation", ["decomposition", "absolute"])
def test_residual_rail_trapezoid_run_equals_general_newmark(system, formulation):
    """The residual rail's damping-free trapezoidal step (solvers.integration.residual_trapezoid:
    the whole operator inverted per step, the load from the block-diagonal structure blocks and the
    wheel rows) = the general Newmark path on the same system: PEM blocks of both sources plus the
    self-weight column, with a run-in, and MCM samples; every output to round-off."""
    from vbipem.solvers.drivers.mcm import sample_block

    case = system.case.with_overrides(
        {
            "analysis.rail_model": "residual",
            "analysis.n_modes": 30,
            "analysis.t_end_s": 0.15,
            "analysis.run_in_s": 0.05,
            "analysis.seismic_formulation": formulation,
        }
    )
    sys_ = prepared_system(case)
    assert sys_.n_z == 12
    times = time_grid(sys_)
    wheel, ground = pem_blocks(case, sys_)
    rngs = [np.random.default_rng(s) for s in range(3)]
    for blocks in (
        [*wheel, *ground, self_weight_block(case, sys_)],
        [sample_block(case, sys_, times, rngs, n_terms=64)],
    ):
        fast, ref = _runs(sys_, blocks, times)
        assert fast.shape == ref.shape and np.abs(ref).max() > 0
        scale = np.abs(ref).max(axis=(0, 2), keepdims=True)
        np.testing.assert_allclose(fast / scale, ref / scale, rtol=0, atol=1e-9)


@pytest.mark.parametrize("order", [1, 2])
def test_residual_operator_matrix_equals_the_assembled_matrices(system, order):
    """The residual step's directly assembled A = K + c1 C + c2 M (one contact product,
    vehicle blocks combined once) equals the sum of matrices_at's M, C, K, with the same
    contact rows, at times when the wheelsets stand on different rail elements, with one
    and with two residual vectors per wheelset DOF."""
    from vbipem.coupling.residual_coordinates import OperatorMatrix

    case = system.case.with_overrides(
        {
            "analysis.rail_model": "residual",
            "analysis.n_modes": 30,
            "analysis.residual_order": order,
        }
    )
    sys_ = prepared_system(case)
    assert sys_.n_z == 3 * order * sys_.n_wheelsets
    dt = case.analysis.dt_s
    c1, c2 = 2.0 / dt, 4.0 / dt**2
    op = OperatorMatrix(sys_, c1, c2)
    for t in (0.0, 0.137, 0.61):
        M, C, K, rows = sys_.matrices_at(t)
        want = K + c1 * C + c2 * M
        got, got_rows, got_b = op(t)
        assert np.abs(want[: sys_.n_v, sys_.n_v :]).max() > 0  # the coupling is there
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
        for a, b in zip(got_rows, rows, strict=True):
            np.testing.assert_array_equal(a, b)
        # B_s: the wheel rows' (K_w + c1 C_w + c2 M_w) W_s + (C_w + 2 c1 M_w) Ẇ_s + M_w Ẅ_s,
        # term by term from the train's matrices
        W, Wd, Wdd = rows
        tr = sys_.train
        b_want = tr.K_ww @ W + tr.C_ww @ (Wd + c1 * W) + tr.M_w @ (Wdd + 2.0 * c1 * Wd + c2 * W)
        np.testing.assert_allclose(got_b, b_want, rtol=0, atol=1e-12 * np.abs(b_want).max())

"""The trapezoidal step's factored route (vbipem.solvers.integration.factored, decisions.md D-243 –
D-247) against its dense route: two routes to one answer.

The dense route forms the step operator T = [A⁻¹, −A⁻¹[0; Wᵀ]; B̂ A⁻¹, …; O A⁻¹_q, …] and
multiplies it into the columns; the factored route applies the Woodbury and Schur pieces
that T is made of and never forms it. Both are exact rewritings of one linear solve, so
they must agree to round-off (1e-12 of each quantity's largest value), on the operator
itself and on whole runs of both rail models, including the forked workers that share the
per-step operator.
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from tests._regression import BASE, CASES

from vbipem.solvers.integration import factored as fac
from vbipem.solvers.integration import modal_trapezoid, residual_trapezoid
from vbipem.solvers.integration.modal_trapezoid import prepared_system, trapezoid_operator

RTOL = 1e-12


def _close(a: np.ndarray, b: np.ndarray) -> float:
    """The largest difference relative to the largest magnitude of b."""
    return float(np.abs(a - b).max() / np.abs(b).max())


@pytest.fixture(scope="module")
def modal_system(paper_case):
    over = {**BASE, "analysis.rail_model": "modal", "train.cars": ["motor", "trailer"]}
    return prepared_system(paper_case.with_overrides(over))


@pytest.mark.parametrize("t", [0.05, 0.4])
def test_the_factored_modal_step_applies_the_dense_operator(modal_system, t):
    """T [b; Z] (T formed) equals the factored application of T's pieces, for y, the
    contact forces F_c and the output rows O y_q, with the train on the bridge."""
    sys_, dt = modal_system, 0.01
    rng = np.random.default_rng(1)
    O = rng.standard_normal((7, sys_.n_q))
    dense = trapezoid_operator(sys_, t, dt, O)
    op = trapezoid_operator(sys_, t, dt, O, factored=True)
    assert op.T.shape[0] == 0 and op.factors is not None
    R = rng.standard_normal((dense.T.shape[1], 5))
    ref = dense.T @ R
    got = np.empty_like(ref)
    ps = modal_trapezoid.trapezoid_constants(sys_, dt).psolve
    fac.apply_modal(op.factors, ps, O, R, got, sys_.n_v, outputs=True)
    n, r = sys_.n, R.shape[0] - sys_.n
    for rows in (slice(0, n), slice(n, n + r), slice(n + r, None)):  # y, F_c, O y_q
        assert _close(got[rows], ref[rows]) < RTOL


def test_p_is_applied_as_a_diagonal_plus_the_coupled_block():
    """With modes 2 and 5 coupled (a damping term between them) and the rest uncoupled, P
    is applied as a diagonal and one 2 × 2 block, and equals A₀⁻¹ x."""
    rng = np.random.default_rng(2)
    A0 = np.diag(rng.uniform(1.0, 3.0, 8))
    A0[2, 5] = A0[5, 2] = 0.4
    ps = fac.ModeSolve.of(A0, np.asarray(np.linalg.inv(A0), dtype=np.float64))
    assert ps.coupled.tolist() == [2, 5] and ps.dense == 2
    x = rng.standard_normal((8, 3))
    assert _close(ps.apply(x, out=np.empty_like(x)), np.linalg.solve(A0, x)) < RTOL


RUNS = {c.name: c for c in CASES}
APPLY = fac.apply_modal, fac.apply_residual


def _run(case_name: str, route: bool | None, monkeypatch) -> tuple[xr.Dataset, list[bool]]:
    """The reduced case's result with the route forced (None: chosen), and the routes its
    integrations took."""
    taken: list[bool] = []
    modal_apply, residual_apply = APPLY

    def spy_modal(*a, **k):
        taken.append(True)
        return modal_apply(*a, **k)

    def spy_residual(*a, **k):
        taken.append(True)
        return residual_apply(*a, **k)

    monkeypatch.setattr(fac, "FACTORED", route)
    monkeypatch.setattr(fac, "apply_modal", spy_modal)
    monkeypatch.setattr(fac, "apply_residual", spy_residual)
    return RUNS[case_name].result(), taken


@pytest.mark.filterwarnings("ignore")
@pytest.mark.parametrize(
    "name", ["pem_modal_against_run_in", "pem_residual_with_train", "pem_residual_two_workers"]
)
def test_both_routes_give_one_result(name, monkeypatch):
    """A PEM run (the modal rail with a run-in; the residual rail in one process and in two
    forked workers that share each step's operator) gives the same SDs on the dense and the
    factored route, to 1e-12 of each variable's largest value."""
    dense, taken_d = _run(name, False, monkeypatch)
    factored, taken_f = _run(name, True, monkeypatch)
    assert not taken_d
    # forked workers' calls are not seen here; the result shows they took the route
    assert taken_f or "workers" in name
    for v in dense.data_vars:
        a, b = np.asarray(factored[v].values), np.asarray(dense[v].values)
        if np.issubdtype(b.dtype, np.number) and b.size and np.abs(b).max() > 0:
            assert _close(a, b) < RTOL, v


@pytest.mark.filterwarnings("ignore")
def test_the_dry_run_estimates_the_route_the_run_takes(monkeypatch):
    """The dry-run's time model times the kernels of the route that the run takes, which it
    works out from the case's sizes alone (no modes solved)."""
    from vbipem.solvers.sizing import run_estimate as sizing

    case = RUNS["pem_residual_with_train"].case()
    routes: list[bool | None] = []
    start = residual_trapezoid.ResidualTrapezoid.start

    def spy(self):
        start(self)
        routes.append(self.factored)

    monkeypatch.setattr(residual_trapezoid.ResidualTrapezoid, "start", spy)
    from vbipem import api

    api.run_pem(case, progress=False)
    est = sizing.estimate_run(case, measure=False)
    assert routes and set(routes) == {est.route == "factored"}

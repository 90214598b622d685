"""Forked workers of one PEM run share the per-step operator
(:mod:`vbipem.solvers.integration.shared_operator`): every worker reads every step's operator, each
is computed once, and the results are those of workers that compute their own."""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np
import pytest

from vbipem.forked import fork_available, map_forked
from vbipem.solvers.columns import accumulate
from vbipem.solvers.drivers.pem import pem_driver
from vbipem.solvers.integration.shared_operator import OperatorRing

pytestmark = pytest.mark.skipif(not fork_available(), reason="needs fork")


def test_every_worker_reads_every_steps_operator_computed_once():
    """Three workers over 40 steps at uneven speeds (worker w sleeps w ms per step, so a
    slot written again too early would show another step's values): each reads, for every
    step k, the arrays computed for k; the three compute 40 operators between them."""
    n_steps, workers = 40, 3
    ring = OperatorRing(workers, {"a": (4, 5), "b": (3,)})

    def compute(k: int) -> dict[str, np.ndarray]:
        return {"a": np.full((4, 5), float(k)), "b": np.arange(3.0) + k}

    def work(w: int) -> tuple[int, list[int]]:
        member = ring.member(w, n_steps, compute)
        bad = []
        for k in range(1, n_steps + 1):
            op = member.get(k)
            time.sleep(1e-3 * w)
            if not (np.all(op["a"] == k) and np.all(op["b"] == np.arange(3.0) + k)):
                bad.append(k)
            member.done(k)
        return member.computed, bad

    out = map_forked(work, workers)
    assert [bad for _, bad in out] == [[], [], []]
    assert sum(c for c, _ in out) == n_steps
    assert all(c > 0 for c, _ in out)


def test_workers_share_the_operator_only_where_their_steps_agree(small_case):
    """A ring where every worker runs the same steps; none where one worker's columns all
    start at rest after the window opens and another's need the run-in."""
    from vbipem.coupling.system import build_system

    case = small_case.with_overrides({"analysis.run_in_s": 0.2, "analysis.n_modes": 30})
    sys_ = build_system(case)
    times = np.arange(5) * case.analysis.dt_s
    track = SimpleNamespace(at_rest_before_zero=False, m=1)
    quake = SimpleNamespace(at_rest_before_zero=True, m=1)
    assert accumulate._operator_ring(sys_, [[track, quake], [track, quake]], None, times)
    assert accumulate._operator_ring(sys_, [[track], [quake]], None, times) is None


def test_a_shared_operator_run_equals_workers_that_compute_their_own(small_case, monkeypatch):
    """Both sources with a run-in over 2 workers: bit for bit the same SDs with the shared
    operator as without it (the same code computes the same operator), and the ring was
    used."""
    case = small_case.with_overrides(
        {
            "analysis.run_in_s": 0.1,
            "analysis.t_end_s": 0.3,
            "analysis.n_modes": 30,
            "analysis.n_frequencies": 12,
            "analysis.workers": 2,
        }
    )
    made = []
    ring_of = accumulate._operator_ring

    def counted(*args):
        ring = ring_of(*args)
        made.append(ring)
        return ring

    monkeypatch.setattr(accumulate, "_operator_ring", counted)
    shared = pem_driver(case)
    assert made and all(r is not None for r in made)
    monkeypatch.setattr(accumulate, "SHARE_OPERATOR", False)
    own = pem_driver(case)
    assert made[-1] is None
    for v in ("wheel_lateral_force", "offload_factor", "bridge_lateral_acceleration"):
        np.testing.assert_array_equal(shared[v].values, own[v].values)

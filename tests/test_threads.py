"""The one threading policy of the time stepping (vbipem.forked.blas_threads, decisions.md
D-240): the case key, the environment variable, the default from the cores, and the loop
that applies it."""

from __future__ import annotations

import pytest
from threadpoolctl import threadpool_info

from vbipem import forked
from vbipem.errors import CaseError
from vbipem.solvers.integration.stepper import StepGrid, run_steps


@pytest.fixture
def cores(monkeypatch):
    """Set the usable core count the policy sees; no VBIPEM_THREADS, not a shared process."""
    monkeypatch.delenv(forked.THREADS_ENV, raising=False)
    monkeypatch.setattr(forked, "_SHARED", [False])

    def set_cores(n: int) -> None:
        monkeypatch.setattr(forked, "usable_cores", lambda: n)

    return set_cores


@pytest.mark.parametrize(
    ("n_cores", "workers", "want"),
    [(2, 1, 1), (2, 2, 1), (4, 1, 4), (8, 4, 1), (12, 4, 3), (16, 4, 4), (64, 1, 64)],
)
def test_auto_shares_the_cores_out_over_the_processes(cores, n_cores, workers, want):
    """⌊cores / processes⌋ where a process has at least BLAS_MIN_CORES, else one thread."""
    cores(n_cores)
    assert forked.blas_threads("auto", workers) == want


def test_a_count_and_the_environment_override_auto(cores, monkeypatch):
    cores(16)
    assert forked.blas_threads(2, 4) == 2  # the case key's count as it is
    monkeypatch.setenv(forked.THREADS_ENV, "6")
    assert forked.blas_threads("auto", 1) == 6
    assert forked.blas_threads(3, 1) == 3  # a count in the case wins over the environment
    monkeypatch.setenv(forked.THREADS_ENV, "two")
    with pytest.raises(CaseError, match="VBIPEM_THREADS='two'") as err:
        forked.blas_threads("auto", 1)
    assert err.value.key == forked.THREADS_ENV


def test_a_process_beside_others_takes_one_thread(cores):
    cores(32)
    forked.share_cores()
    assert forked.blas_threads("auto", 1) == 1


def test_the_loop_runs_on_the_threads_it_is_given():
    """run_steps holds BLAS at ``threads`` for every step and restores it after."""
    seen: list[int] = []

    def blas_now() -> int:
        return min(i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas")

    class Counting:
        def start(self) -> None: ...

        def initial_outputs(self) -> int:
            return 0

        def operator(self, k: int, t: float) -> None:
            seen.append(blas_now())

        def load(self, op: None, k: int, t: float) -> None: ...

        def solve(self, op: None, outputs: bool) -> int:
            return 0

        def advance(self) -> None: ...

    before = blas_now()
    other = 2 if before == 1 else 1
    run_steps(Counting(), StepGrid(0.0, 0.1, 3), lambda k, y: None, threads=other)
    assert seen == [other] * 3
    assert blas_now() == before

"""Shared fixtures: reduced cases that keep the default suite fast."""

from __future__ import annotations

import pytest
from threadpoolctl import threadpool_limits

from vbipem.config import load_case

#: the suite runs one process per core (pytest-xdist, pyproject's addopts): each holds BLAS
#: at one thread, as the stepping loop does for a run's workers (decisions.md D-240), so
#: that the processes do not oversubscribe the cores (12 % of the wall time on 2 cores)
_ONE_BLAS_THREAD = threadpool_limits(limits=1, user_api="blas")


@pytest.fixture(scope="session")
def paper_case():
    return load_case("paper")


@pytest.fixture(scope="session")
def small_case(paper_case):
    """Two spans, one motor car, few modes and frequencies: the reduced coupled case."""
    return paper_case.with_overrides(
        {
            "bridge.n_spans": 2,
            "train.cars": ["motor"],
            "bridge.elements_per_span": 8,
            "analysis.n_modes": 60,
            "analysis.n_frequencies": 24,
            "analysis.dt_s": 0.005,
            "track.rail_elements_per_spacing": 1,  # rail nodes at the fasteners only
            # start at rest: the invariants and cross-checks below hold either way, and the
            # run-in (default 1 s) would double their short runs; tests/test_run_in.py tests it
            "analysis.run_in_s": 0.0,
            # one process: the suite already runs one test process per core, so forked
            # workers would only add their start and per-step cost (about twice the CPU time
            # of these short runs); the split over workers is tested where a test asks for it
            # (tests/test_pem_invariants.py, tests/test_mcm.py, tests/test_forked.py)
            "analysis.workers": 1,
        }
    )

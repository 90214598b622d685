"""One case's PEM columns on a Dask cluster (``analysis.scheduler``, decisions.md D-266):
the variances equal the single-process run's to round-off, an unreachable scheduler is a
bad input found within seconds, and a worker that dies mid-run has its block run again."""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

import vbipem
from vbipem.errors import CaseError

distributed = pytest.importorskip("distributed")

SD = (
    "bridge_lateral_acceleration",
    "bridge_vertical_displacement",
    "car_vertical_acceleration",
    "wheel_lateral_force",
    "offload_factor",
)


@pytest.fixture(scope="module")
def cluster():
    from vbipem.solvers.columns import dask_columns as cl

    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as c:
        yield c
        cl.close_all()


@pytest.fixture(scope="module")
def case(small_case):
    """The reduced coupled case with both sources and a wave at 500 m/s: 4 × 8 columns."""
    return small_case.with_overrides(
        {
            "analysis.n_frequencies": 8,
            "analysis.t_end_s": 0.4,
            "seismic.v_app_m_s": 500.0,
            "analysis.workers": 1,
        }
    )


def _max_rel(a, b, names):
    return max(float(np.max(np.abs(a[v] - b[v])) / np.max(np.abs(b[v]))) for v in names)


@pytest.mark.filterwarnings("ignore")
def test_a_case_split_over_a_cluster_equals_the_single_process_run(case, cluster):
    """Two worker processes, each integrating half of the columns with its own per-step
    operators: every SD and spectral moment within 1e-12 of the in-process run (the group
    sums of a split are the sums of the parts)."""
    ref = vbipem.run_pem(case)
    got = vbipem.run_pem(
        case.with_overrides({"analysis.scheduler": f"dask:{cluster.scheduler_address}"})
    )
    names = [v for v in ref.data_vars if ref[v].dtype.kind == "f" and float(abs(ref[v]).max())]
    assert set(SD) <= set(names)
    assert _max_rel(got, ref, names) < 1e-12


def test_an_unreachable_scheduler_is_refused_within_seconds(case):
    """No scheduler at the address: a CaseError naming analysis.scheduler, raised before
    the model is built, within the connect timeout (5 s) and a margin."""
    t0 = time.perf_counter()
    with pytest.raises(CaseError) as exc:
        vbipem.run_pem(case.with_overrides({"analysis.scheduler": "dask:tcp://127.0.0.1:9"}))
    assert time.perf_counter() - t0 < 12
    assert exc.value.key == "analysis.scheduler" and "cannot reach" in str(exc.value)


@pytest.mark.parametrize("value", ["tcp://127.0.0.1:8786", "dask:", "pool:2"])
def test_a_scheduler_not_of_the_form_dask_address_is_refused(case, value):
    with pytest.raises(CaseError, match="scheduler"):
        case.with_overrides({"analysis.scheduler": value})


def test_the_scheduler_is_for_pem(case):
    with pytest.raises(CaseError, match="PEM"):
        case.with_overrides(
            {"analysis.scheduler": "dask:local:1", "analysis.method": "mcm", "analysis.samples": 4}
        )


@pytest.mark.filterwarnings("ignore")
def test_a_worker_killed_mid_run_has_its_block_run_again(case, cluster):
    """SIGKILL to the first worker process found computing a block: the nanny starts a new
    worker, the scheduler runs the lost block again, and the result still equals the
    in-process run (no partial sum is returned)."""
    ref = vbipem.run_pem(case)
    client = distributed.Client(cluster)
    killed: list[int] = []

    pids = client.run(os.getpid)  # worker address -> process id, before the run

    def kill_one() -> None:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not killed:
            busy = [w for w, tasks in client.processing().items() if tasks and w in pids]
            if busy:
                os.kill(pids[busy[0]], signal.SIGKILL)
                killed.append(pids[busy[0]])
            time.sleep(0.02)

    th = threading.Thread(target=kill_one, daemon=True)
    th.start()
    try:
        got = vbipem.run_pem(
            case.with_overrides({"analysis.scheduler": f"dask:{cluster.scheduler_address}"})
        )
    finally:
        th.join(timeout=5)
        client.close()
    assert killed, "no worker was busy to kill"
    assert _max_rel(got, ref, SD) < 1e-12

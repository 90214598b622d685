"""``vbipem run --dry-run`` (decisions.md D-263 – D-265): the sizes of a run before anything
is computed, estimates of its time and memory that hold against the run itself, and the
refusal of a run whose memory estimate exceeds the machine's."""

from __future__ import annotations

import time

import pytest

import vbipem
from vbipem import cli
from vbipem.solvers import sizing

#: one span, one motor car, both sources, few frequencies: runs in a few seconds
REDUCED = {
    "bridge.n_spans": 1,
    "bridge.elements_per_span": 8,
    "train.cars": ["motor"],
    "track.rail_elements_per_spacing": 1,
    "analysis.n_frequencies": 16,
    "analysis.dt_s": 0.004,
    "analysis.run_in_s": 0.0,
    "analysis.workers": 1,
}
SETS = [
    "--set=bridge.n_spans=1",
    "--set=bridge.elements_per_span=8",
    '--set=train.cars=["motor"]',
    "--set=track.rail_elements_per_spacing=1",
    "--set=analysis.n_frequencies=16",
    "--set=analysis.dt_s=0.004",
    "--set=analysis.run_in_s=0",
    "--set=analysis.workers=1",
]


@pytest.fixture(scope="module")
def reduced(paper_case):
    return paper_case.with_overrides(REDUCED)


@pytest.fixture(scope="module")
def measured(reduced):
    """The estimate and the run of the reduced case, one after the other."""
    est = sizing.estimate_run(reduced)
    t0 = time.perf_counter()
    ds = vbipem.run_pem(reduced)
    return est, ds, time.perf_counter() - t0


@pytest.mark.filterwarnings("ignore")
def test_the_sizes_are_those_of_the_run(measured):
    """The counted modes, the operator's size, the columns and the steps are those the run
    reports (its n_modes, n_columns attributes and time axis)."""
    est, ds, _ = measured
    assert est.n_modes == ds.attrs["n_modes"]
    # one self-weight column rides along with the PEM columns
    assert est.n_columns == ds.attrs["n_columns"]
    assert est.steps == ds.sizes["time"] - 1
    assert est.operator_size == est.n_modes + 15 + 12


@pytest.mark.filterwarnings("ignore")
def test_the_mcm_time_estimate_holds_within_a_factor_of_three(reduced):
    """MCM: the estimate (the steps on a block of real sample columns, the build and the
    samples' track-profile synthesis, D-264) is within a factor of 3 of the measured wall
    time of the run (the FFTs of the profiles are most of a small case's run)."""
    case = reduced.with_overrides({"analysis.method": "mcm", "analysis.samples": 24})
    est = sizing.estimate_run(case)
    t0 = time.perf_counter()
    vbipem.run_mcm(case, seed=3)
    wall = time.perf_counter() - t0
    assert wall / 3 < est.total_s < 3 * wall, (est.total_s, est.synthesis_s, wall)
    assert est.synthesis_s > 0.0


@pytest.mark.filterwarnings("ignore")
def test_the_time_estimate_holds_within_a_factor_of_three(measured):
    """The estimate (kernels timed here × the calibrated overhead, the build's constants) is
    within a factor of 3 of the measured wall time of the run (D-264)."""
    est, ds, wall = measured
    assert wall / 3 < est.total_s < 3 * wall, (est.total_s, wall, ds.attrs["build_time_s"])


def test_dry_run_prints_the_sizes_and_writes_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = cli.main(["run", "--dry-run", *SETS])
    out = capsys.readouterr().out
    assert code == 0
    for word in ("modes:", "operator:", "columns:", "steps:", "time:", "memory:"):
        assert word in out
    assert list(tmp_path.iterdir()) == []


def test_a_run_beyond_the_machines_memory_is_refused_with_its_estimate(
    tmp_path, monkeypatch, capsys
):
    """With the machine's available memory taken as 1 MiB, the run is refused before it
    starts: exit 2, the estimate in the message, nothing written (the dry-run too)."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sizing, "machine_memory_bytes", lambda: float(2**20))
    out = tmp_path / "r.nc"
    assert cli.main(["run", *SETS, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "would need about" in err and "GiB" in err and "available" in err
    assert cli.main(["run", "--dry-run", *SETS]) == 2
    assert list(tmp_path.iterdir()) == []


# slow: the same refusal of `vbipem run` is in the default suite (tests/test_cli_output.py,
# tests/test_cluster_columns.py); this is the dry run's path to it
@pytest.mark.slow
def test_an_unreachable_scheduler_exits_2_within_seconds(tmp_path, capsys):
    out = tmp_path / "r.nc"
    t0 = time.perf_counter()
    code = cli.main(["run", *SETS, "--scheduler", "dask:tcp://127.0.0.1:9", "--out", str(out)])
    assert code == 2 and time.perf_counter() - t0 < 15
    assert "analysis.scheduler" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []

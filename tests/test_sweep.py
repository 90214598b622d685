"""Sweeps: the same numbers in-process and in a process pool;
--resume skips finished points; bad --vary specs exit 2."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from vbipem.cli import main
from vbipem.forked import AUTO_WORKERS_MAX, fork_available, resolve_workers, usable_cores
from vbipem.io import read_dataset
from vbipem.studies.sweep import parse_vary, run_sweep


@pytest.fixture(scope="module")
def tiny(paper_case):
    return paper_case.with_overrides(
        {
            "bridge.n_spans": 1,
            "bridge.elements_per_span": 4,
            "analysis.rail_model": "modal",
            "train.cars": ["motor"],
            "analysis.n_modes": 20,
            "analysis.n_frequencies": 6,
            "analysis.dt_s": 0.01,
            # a 1 s run-in: the automatic one lengthens every point's approach
            "analysis.run_in_s": 1.0,
            # one process per point everywhere: a run split over workers sums its columns in
            # another order, and the points are compared bit for bit
            "analysis.workers": 1,
        }
    )


def test_auto_workers_are_one_per_point_in_a_pool_and_the_cores_in_process(tiny, tmp_path):
    """``analysis.workers = "auto"``: an in-process sweep splits each point over the cores
    (at most AUTO_WORKERS_MAX); a pool's point workers share the cores, so each runs in one
    process, and the stored case keeps "auto" (resume compares it unchanged)."""
    case = tiny.with_overrides({"analysis.workers": "auto"})
    vary = ["train.speed_kmh=150,200"]
    inproc = run_sweep(case, vary, tmp_path / "a")
    pool = run_sweep(case, vary, tmp_path / "b", scheduler="pool:2")
    cores = resolve_workers("auto")
    assert cores == (min(usable_cores(), AUTO_WORKERS_MAX) if fork_available() else 1)
    for fa, fb in zip(inproc, pool, strict=True):
        da, db = read_dataset(fa), read_dataset(fb)
        assert da.attrs["workers"] == cores
        assert db.attrs["workers"] == 1
        assert 'workers = "auto"' in db.attrs["case_toml"]
        np.testing.assert_allclose(
            da["wheel_lateral_force"], db["wheel_lateral_force"], rtol=1e-10, atol=0.0
        )
    assert run_sweep(case, vary, tmp_path / "b", scheduler="pool:2", resume=True) == pool


def test_parse_vary():
    assert parse_vary("train.speed_kmh=110:130:10") == ("train.speed_kmh", [110, 120, 130])
    assert parse_vary('seismic.intensity="0","VI"')[1] == ["0", "VI"]
    assert parse_vary("seismic.v_app_m_s=100,inf")[1] == [100, float("inf")]


@pytest.mark.slow
def test_inprocess_equals_pool_and_resume(tiny, tmp_path):
    vary = ["train.speed_kmh=150:250:50"]
    a = run_sweep(tiny, vary, tmp_path / "a")
    b = run_sweep(tiny, vary, tmp_path / "b", scheduler="pool:2")
    c = run_sweep(tiny, vary, tmp_path / "c", scheduler="local:2")  # Dask LocalCluster
    assert len(a) == 3
    for fa, fb, fc in zip(a, b, c, strict=True):
        da, db, dc = read_dataset(fa), read_dataset(fb), read_dataset(fc)
        np.testing.assert_array_equal(da["wheel_lateral_force"], db["wheel_lateral_force"])
        np.testing.assert_array_equal(da["wheel_lateral_force"], dc["wheel_lateral_force"])
    rows = list(csv.DictReader((tmp_path / "a" / "sweep.csv").open()))
    assert [float(r["train.speed_kmh"]) for r in rows] == [150, 200, 250]
    idx = read_dataset(tmp_path / "a" / "sweep.nc")
    np.testing.assert_array_equal(idx["train.speed_kmh"].values, [150, 200, 250])
    np.testing.assert_allclose(
        idx["wheel_lateral_force"].sel(point=2).values,
        read_dataset(a[2])["wheel_lateral_force"].max("time").values,
    )
    # the on-bridge maxima of every car and wheelset output, in both index files
    point = read_dataset(a[2])
    name = "offload_factor_max_on_bridge"
    np.testing.assert_array_equal(idx[name].sel(point=2).values, point[name].values)
    assert idx[name].attrs["long_name"] == point[name].attrs["long_name"]
    assert float(rows[2][f"{name}[1]"]) == pytest.approx(float(point[name].values[0]))
    assert "car_lateral_acceleration_max_on_bridge[1]" in rows[0]
    # resume: delete one point, rerun; the others are not recomputed (mtime unchanged)
    mtimes = [f.stat().st_mtime_ns for f in a]
    a[1].unlink()
    run_sweep(tiny, vary, tmp_path / "a", resume=True)
    assert a[1].is_file()
    assert a[0].stat().st_mtime_ns == mtimes[0] and a[2].stat().st_mtime_ns == mtimes[2]
    assert not list((tmp_path / "a").glob("*.part"))


@pytest.mark.parametrize("spec", ["train.speed_kmh=300:100:10", "nokey", "train.speed_kmh=-5,10"])
def test_bad_vary_exit_2(spec, tmp_path, capsys):
    assert main(["sweep", "--vary", spec, "--out", str(tmp_path / "s")]) == 2
    assert "Traceback" not in capsys.readouterr().err


@pytest.mark.slow
def test_sigkill_then_resume(tiny, tmp_path):
    """A sweep killed with SIGKILL loses at most the point in flight; --resume completes it
    and the index equals an uninterrupted run's; no partial file remains."""
    import signal
    import subprocess
    import sys
    import time

    case_file = tmp_path / "tiny.toml"
    case_file.write_text(tiny.to_toml())
    vary = "train.speed_kmh=150,175,200,225"
    args = [
        sys.executable,
        "-m",
        "vbipem.cli",
        "sweep",
        "--case",
        str(case_file),
        "--vary",
        vary,
        "--quiet",
    ]
    out = tmp_path / "killed"
    proc = subprocess.Popen([*args, "--out", str(out)])
    t0 = time.time()
    while not list(out.glob("*=*.nc")) and time.time() - t0 < 120:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert len(list(out.glob("*=*.nc"))) < 4
    subprocess.run([*args, "--out", str(out), "--resume"], check=True)
    ref = tmp_path / "ref"
    subprocess.run([*args, "--out", str(ref)], check=True)
    assert (out / "sweep.csv").read_text().replace("killed", "") == (
        ref / "sweep.csv"
    ).read_text().replace("ref", "")
    assert not list(out.glob(".*.part")) and not list(out.glob("*.part"))


def test_inprocess_reports_steps_within_a_point(tiny, tmp_path):
    """The in-process backend reports each point's time steps (the inner progress bar)."""
    from vbipem.coupling.system import build_system
    from vbipem.solvers.columns.engine import time_grid

    calls: list[tuple[int, int]] = []
    run_sweep(
        tiny,
        ["train.speed_kmh=200,250"],
        tmp_path / "s",
        step_progress=lambda d, t: calls.append((d, t)),
    )
    n_steps = {
        time_grid(build_system(tiny.with_overrides({"train.speed_kmh": v}))).size - 1
        for v in (200, 250)
    }
    finals = {t for d, t in calls if d == t}
    assert finals == n_steps  # both points ran to their last step, each with its own total


def test_a_speed_sweep_straddling_the_residual_order_switch_runs_one_model(tiny, tmp_path):
    """``analysis.residual_order = "auto"`` takes one residual vector below 222.6 km/h and two
    above on the paper's track (D-50); a sweep over 210 and 240 km/h resolves it once, to the
    order of its highest speed, so every point runs (and records) the same model: the speed
    study shows no step at the switch (D-65)."""
    from vbipem.coupling.residual_coordinates import residual_order

    case = tiny.with_overrides(
        {
            "analysis.rail_model": "residual",
            "analysis.residual_order": "auto",
            "analysis.sources": ["track"],
            "analysis.n_modes": 8,
            # what is checked is the model each point runs, not its numbers: a short rail
            # (no run-in, rail nodes at the fasteners) and a short window keep the residual
            # band's build small
            "analysis.run_in_s": 0.0,
            "track.rail_elements_per_spacing": 1,
            "analysis.t_end_s": 0.1,
        }
    )
    assert [residual_order(case.with_overrides({"train.speed_kmh": v})) for v in (210, 240)] == [
        1,
        2,
    ]
    files = run_sweep(case, ["train.speed_kmh=210,240"], tmp_path / "s")
    for f in files:
        ds = read_dataset(f)
        assert ds.attrs["residual_order"] == 2, f.name
        assert "residual_order = 2" in ds.attrs["case_toml"], f.name
    # a sweep whose points all resolve alike keeps "auto" as it is (the run above shows the
    # resolved case is the one each point runs and records)
    from vbipem.studies.sweep import resolve_for_sweep, sweep_points

    low = sweep_points(case, ["train.speed_kmh=200,210"])
    assert resolve_for_sweep(case, low).analysis.residual_order == "auto"
    both = sweep_points(case, ["train.speed_kmh=210,240"])
    assert resolve_for_sweep(case, both).analysis.residual_order == 2

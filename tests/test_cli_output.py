"""Results are never lost or replaced unasked: concurrent writers of one file, a full disk,
output names that are not result files, and a Dask scheduler that cannot be reached. Every
test runs the real program: :func:`vbipem.cli.main` in this process (:func:`tests._cli.cli`),
or a subprocess where a second process is the point (a concurrent writer) or where the
exit code must be the process's own (an unreachable scheduler)."""

from __future__ import annotations

import contextlib
import errno
import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from tests._cli import Ran, cli
from tests.test_cli import TINY, assert_usage_error, vbipem
from tests.test_io import dead_pid

from vbipem import io
from vbipem.cli import main
from vbipem.io import Reservation, read_dataset, reservation_path, write_dataset

PY = sys.executable
#: TINY in one process, seismic only: a point takes a few seconds
QUICK = [*TINY, "--set", "analysis.workers=1", "--sources", "seismic"]


def with_set(args: list[str], key: str, value: str) -> list[str]:
    """``args`` with the ``--set key=...`` it holds giving ``value`` instead."""
    return [f"{key}={value}" if a.startswith(f"{key}=") else a for a in args]


def files(folder: Path) -> list[str]:
    """Every entry below ``folder`` (dot files included), relative, sorted."""
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def error_lines(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ln.startswith("vbipem: error:")]


# ---- two writers of one file -----------------------------------------------------------------


def test_two_runs_to_the_same_file_one_wins_the_other_is_refused(tmp_path):
    """The second run is refused at once (not after computing), naming the file; the first
    run's result is the one in the file."""
    out = tmp_path / "same" / "r.nc"
    # some 4 s of time steps: the second run, in this process, is refused within 0.1 s
    slow = with_set(QUICK, "analysis.dt_s", "0.002")
    env = {k: v for k, v in os.environ.items() if k != "VBIPEM_LOG"}
    first = subprocess.Popen(
        [PY, "-m", "vbipem", "run", *slow, "--speed", "200", "--out", str(out)],
        stderr=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )
    assert first.stderr is not None
    t0 = time.monotonic()
    while "vbipem: PEM" not in first.stderr.readline():  # the first run is computing
        assert first.poll() is None and time.monotonic() - t0 < 120, "first run did not start"
    second = cli("run", *QUICK, "--speed", "300", "--out", str(out), "-q")
    still_running = first.poll() is None
    _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    assert_usage_error(second, str(out), "being written by", "--out")
    assert still_running, "the second run was not refused before the first one ended"
    assert read_dataset(out).attrs["speed_kmh"] == 200
    assert files(tmp_path) == ["same", "same/r.nc"]  # no reservation, no part left


def test_a_run_after_a_finished_one_is_refused_and_keeps_the_file(tmp_path):
    out = tmp_path / "r.nc"
    assert cli("run", *QUICK, "--speed", "200", "--out", str(out), "-q").returncode == 0
    r = cli("run", *QUICK, "--speed", "300", "--out", str(out), "-q")
    assert_usage_error(r, str(out), "exists", "--overwrite")
    assert read_dataset(out).attrs["speed_kmh"] == 200
    r = cli("run", *QUICK, "--speed", "300", "--out", str(out), "-q", "--overwrite")
    assert r.returncode == 0, r.stderr
    assert read_dataset(out).attrs["speed_kmh"] == 300
    assert files(tmp_path) == ["r.nc"]


def test_reservation_of_a_live_writer_refuses_a_run_and_a_sweep_point(tmp_path):
    out = tmp_path / "r.nc"
    with Reservation(out):  # this test process is the live writer
        r = cli("run", *QUICK, "--out", str(out), "-q")
        assert_usage_error(r, str(out), f"process {os.getpid()}")
        sweep = tmp_path / "s"
        point = sweep / "speed_kmh=150.nc"
        with Reservation(point):
            r = cli("sweep", *QUICK, "--vary", "train.speed_kmh=150", "--out", str(sweep), "-q")
            assert_usage_error(r, str(point), "being written by")
    assert not out.exists() and not point.exists()
    assert not reservation_path(out).exists() and not reservation_path(point).exists()


def test_stale_reservations_are_removed_and_other_hosts_kept(tmp_path):
    out = tmp_path / "r.nc"
    lock = reservation_path(out)
    lock.write_text(f"{io._host()} {dead_pid()} -\n")  # a writer killed with SIGKILL
    r = cli("run", *QUICK, "--out", str(out), "-q")
    assert r.returncode == 0, r.stderr
    assert files(tmp_path) == ["r.nc"]
    other = tmp_path / "o.nc"
    reservation_path(other).write_text("elsewhere-7 1234 -\n")
    r = cli("run", *QUICK, "--out", str(other), "-q")
    assert_usage_error(r, "process 1234 on host elsewhere-7", str(reservation_path(other)))
    assert reservation_path(other).exists() and not other.exists()


def test_write_dataset_keeps_an_existing_file_unless_asked(tmp_path):
    out = write_dataset(tiny_dataset(), tmp_path / "r.nc")
    before = out.read_bytes()
    with pytest.raises(ValueError, match="exists"):
        write_dataset(tiny_dataset(2.0), out)
    assert out.read_bytes() == before
    write_dataset(tiny_dataset(2.0), out, overwrite=True)
    assert read_dataset(out)["x"].values.tolist() == [0.0, 2.0, 4.0]
    assert files(tmp_path) == ["r.nc"]


def test_a_file_that_appears_while_reserved_is_not_replaced(tmp_path):
    """A writer outside the reservations (another program) creates the file meanwhile: the
    placement by link fails instead of replacing it."""
    out = tmp_path / "r.nc"
    with Reservation(out) as slot:
        out.write_bytes(b"someone else's")
        with pytest.raises(ValueError, match="exists"):
            slot.write(tiny_dataset())
    assert out.read_bytes() == b"someone else's"
    assert files(tmp_path) == ["r.nc"]


def tiny_dataset(scale: float = 1.0):
    import numpy as np
    import xarray as xr

    return xr.Dataset({"x": ("time", scale * np.arange(3.0))})


# ---- a full disk -----------------------------------------------------------------------------


@contextlib.contextmanager
def small_tmpfs(folder: Path, size: str) -> Iterator[Path]:
    folder.mkdir()
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    r = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
        capture_output=True,
        text=True,
        check=False,
    )
    if r.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs: {r.stderr.strip()}")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], check=False)


def assert_disk_full(r: Ran, path: Path) -> None:
    """Exit 1, one error line ``no space left on device writing PATH`` (a hint may follow
    after a semicolon), no traceback."""
    assert r.returncode == 1, (r.returncode, r.stderr[-2000:])
    assert "Traceback" not in r.stderr and "HDF5" not in r.stderr, r.stderr[-2000:]
    (line,) = error_lines(r.stderr)
    expected = f"vbipem: error: no space left on device writing {path}"
    assert line == expected or line.startswith(expected + ";"), line


def test_run_on_a_full_disk_exits_1_with_one_line_and_leaves_nothing(tmp_path):
    with small_tmpfs(tmp_path / "FULL", "200k") as full:  # a result is about 270 kB
        out = full / "x.nc"
        r = cli("run", *QUICK, "--out", str(out), "-q")
        assert_disk_full(r, out)
        assert files(full) == []


def test_sweep_on_a_full_disk_keeps_the_points_written_and_resumes(tmp_path):
    """The first point (300 km/h, about 220 kB) fits, the second (150 km/h, about 340 kB)
    does not: the sweep ends cleanly, the first point is kept, and --resume completes."""
    with small_tmpfs(tmp_path / "FULL", "300k") as full:
        out = full / "s"
        base = ["sweep", *QUICK, "--vary", "train.speed_kmh=300,150", "--out", str(out), "-q"]
        r = cli(*base)
        assert_disk_full(r, out / "speed_kmh=150.nc")
        assert "--resume" in error_lines(r.stderr)[0]
        assert files(out) == [".sweep.lock", "speed_kmh=300.nc"]
        kept = (out / "speed_kmh=300.nc").stat().st_mtime_ns
        assert read_dataset(out / "speed_kmh=300.nc").attrs["speed_kmh"] == 300
        subprocess.run(["mount", "-o", "remount,size=4m", str(full)], check=True)
        r = cli(*base, "--resume")
        assert r.returncode == 0, r.stderr
        assert (out / "speed_kmh=300.nc").stat().st_mtime_ns == kept
        assert read_dataset(out / "sweep.nc").sizes["point"] == 2


@pytest.fixture
def disk_full_at(monkeypatch):
    """``disk_full_at(name)``: every write of result bytes into a temporary file of ``name``
    fails as on a full disk (ENOSPC)."""
    real = os.write

    def arm(name: str) -> None:
        def write(fd: int, data: object) -> int:
            target = os.readlink(f"/proc/self/fd/{fd}")
            if Path(target).name.startswith(f".{name}.") and target.endswith(".part"):
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            return real(fd, data)  # type: ignore[arg-type]

        monkeypatch.setattr(io.os, "write", write)

    return arm


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="reads /proc")
def test_run_with_a_full_disk_injected(tmp_path, capsys, disk_full_at):
    disk_full_at("x.nc")
    out = tmp_path / "x.nc"
    assert main(["run", *QUICK, "-q", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert error_lines(err) == [f"vbipem: error: no space left on device writing {out}"], err
    assert "Traceback" not in err
    assert files(tmp_path) == []


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="reads /proc")
def test_sweep_with_a_full_disk_injected_keeps_the_points_written(tmp_path, capsys, disk_full_at):
    disk_full_at("speed_kmh=200.nc")
    out = tmp_path / "s"
    args = ["sweep", *QUICK, "--vary", "train.speed_kmh=150,200", "-q", "--out", str(out)]
    assert main(args) == 1
    (line,) = error_lines(capsys.readouterr().err)
    assert line.startswith(f"vbipem: error: no space left on device writing {out}/speed_kmh=200")
    assert "--resume" in line
    assert files(out) == [".sweep.lock", "speed_kmh=150.nc"]
    assert read_dataset(out / "speed_kmh=150.nc").attrs["speed_kmh"] == 150


# ---- output names that are not result files --------------------------------------------------


@pytest.mark.parametrize("kind", ["trailing_separator", "existing_folder"])
def test_out_naming_a_folder_is_refused(tmp_path, kind):
    if kind == "existing_folder":
        (tmp_path / "newdir").mkdir()
    text = str(tmp_path / "newdir") + (os.sep if kind == "trailing_separator" else "")
    r = cli("run", *QUICK, "--out", text, "-q", "--overwrite")
    assert_usage_error(r, "--out", text, "is a folder", ".nc")
    assert files(tmp_path) == (["newdir"] if kind == "existing_folder" else [])


@pytest.mark.parametrize("name", ["x.txt", "x", "x.nc4", "x.nc.bak"])
def test_out_without_the_nc_suffix_is_refused(tmp_path, name):
    r = cli("run", *QUICK, "--out", str(tmp_path / name), "-q")
    assert_usage_error(r, "--out", name, ".nc")
    assert files(tmp_path) == []


def test_out_suffix_in_any_case_is_accepted(tmp_path):
    from vbipem.io import check_writable

    check_writable(tmp_path / "X.NC", overwrite=False)
    assert files(tmp_path) == []


# ---- a Dask scheduler that cannot be reached -------------------------------------------------


def free_port() -> int:
    """A loopback port that nobody listens on."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_unreachable_scheduler_is_refused_quickly_and_leaves_nothing(tmp_path):
    pytest.importorskip("distributed")
    address = f"tcp://127.0.0.1:{free_port()}"
    out = tmp_path / "s"
    t0 = time.monotonic()
    r = vbipem(
        PY, "sweep", *QUICK, "--vary", "train.speed_kmh=150", "--scheduler", address,
        "--out", str(out), "-q",
    )  # fmt: skip
    elapsed = time.monotonic() - t0
    assert_usage_error(r, "--scheduler", address, "cannot reach")
    assert elapsed < 25, f"{elapsed:.0f} s to give up"  # a 5 s connect timeout, not 30 s
    assert files(tmp_path) == []

"""Result files: permissions of a written file, clean-up of the temporary files of killed
writers, and the checks that a result can be written before any work is done."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from vbipem import io
from vbipem.errors import CaseError
from vbipem.io import check_writable, check_writable_dir, read_dataset, write_dataset

ROOT = os.geteuid() == 0


def tiny() -> xr.Dataset:
    return xr.Dataset({"x": ("time", np.arange(3.0), {"units": "m"})}, attrs={"method": "pem"})


@pytest.fixture
def umask():
    """Set the process umask for a test; the old one comes back afterwards."""
    old = os.umask(0o022)
    os.umask(old)
    yield os.umask
    os.umask(old)


def mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


@pytest.mark.parametrize(("mask", "expected"), [(0o022, 0o644), (0o002, 0o664), (0o077, 0o600)])
def test_written_file_has_ordinary_permissions(tmp_path, umask, mask, expected):
    umask(mask)
    out = write_dataset(tiny(), tmp_path / "r.nc")
    assert mode(out) == expected
    # the same as a file that open() creates under that umask
    plain = tmp_path / "plain"
    plain.write_text("")
    assert mode(plain) == expected == io.new_file_mode()
    # replacing an existing result gives it the same permissions
    os.chmod(out, 0o600)
    write_dataset(tiny(), out, overwrite=True)
    assert mode(out) == expected
    assert read_dataset(out)["x"].values.tolist() == [0.0, 1.0, 2.0]


def dead_pid() -> int:
    """The process id of a process that has exited (and been reaped)."""
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    try:
        os.kill(p.pid, 0)
    except ProcessLookupError:
        return p.pid
    pytest.skip("the exited process's id was reused at once")


def test_write_removes_only_stale_parts_of_the_same_file(tmp_path):
    host, dead, live = io._host(), dead_pid(), os.getpid()
    names = {
        "stale": f".r.nc.{host}.{dead}.abc123_x.part",
        "live": f".r.nc.{host}.{live}.def456yz.part",
        "other_host": f".r.nc.elsewhere-1.{dead}.ghi789ab.part",
        "other_file": f".s.nc.{host}.{dead}.jkl012cd.part",
        # a file whose name starts with r.nc's: its parts are not r.nc's
        "longer_name": f".r.nc.1.nc.{host}.{dead}.mno345ef.part",
        # no process id in the name: no way to tell whether its writer runs
        "no_pid": ".r.nc.zz9y8x7w.part",
    }
    for n in names.values():
        (tmp_path / n).write_bytes(b"partial")
    write_dataset(tiny(), tmp_path / "r.nc")
    left = {p.name for p in tmp_path.iterdir()}
    assert names["stale"] not in left
    assert {names[k] for k in names if k != "stale"} <= left
    assert left == {"r.nc", *(names[k] for k in names if k != "stale")}


def test_remove_stale_parts_reports_what_it_removed(tmp_path):
    host, dead = io._host(), dead_pid()
    stale = tmp_path / f".r.nc.{host}.{dead}.abcdefgh.part"
    stale.write_bytes(b"")
    assert io.remove_stale_parts(tmp_path / "r.nc") == [stale]
    assert io.remove_stale_parts(tmp_path / "r.nc") == []
    assert io.remove_stale_parts(tmp_path / "missing" / "r.nc") == []


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="reads /proc")
def test_temporary_name_carries_host_and_pid(tmp_path, monkeypatch):
    """While the file is written, its temporary name is .<name>.<host>.<pid>.<random>.part."""
    seen: list[str] = []
    real = io.os.write

    def spy(fd, data):
        seen.append(Path(os.readlink(f"/proc/self/fd/{fd}")).name)
        if seen[-1].endswith(".part"):
            raise RuntimeError("stop")
        return real(fd, data)

    monkeypatch.setattr(io.os, "write", spy)
    with pytest.raises(RuntimeError):
        write_dataset(tiny(), tmp_path / "r.nc")
    monkeypatch.setattr(io.os, "write", real)
    lock, part = seen  # the reservation's line, then the result's bytes
    assert lock == ".r.nc.lock"
    assert io._part_pattern("r.nc").fullmatch(part)
    assert part.startswith(f".r.nc.{io._host()}.{os.getpid()}.")
    assert list(tmp_path.iterdir()) == []  # the failed write left nothing


# --- check_writable ----------------------------------------------------------------------


def assert_out_error(exc: pytest.ExceptionInfo[CaseError], *words: str) -> None:
    assert exc.value.key == "out"
    for w in words:
        assert w in str(exc.value)


def test_check_writable_accepts_new_file_and_writes_nothing(tmp_path):
    check_writable(tmp_path / "r.nc", overwrite=False)
    check_writable(tmp_path / "new" / "deeper" / "r.nc", overwrite=False)
    assert list(tmp_path.iterdir()) == []


def test_check_writable_existing_file_needs_overwrite(tmp_path):
    f = tmp_path / "r.nc"
    f.write_bytes(b"")
    with pytest.raises(CaseError) as exc:
        check_writable(f, overwrite=False)
    assert_out_error(exc, "exists", "--overwrite")
    check_writable(f, overwrite=True)


def test_check_writable_target_is_a_folder(tmp_path):
    (tmp_path / "r.nc").mkdir()
    for overwrite in (False, True):
        with pytest.raises(CaseError) as exc:
            check_writable(tmp_path / "r.nc", overwrite=overwrite)
        assert_out_error(exc, "is a folder")


@pytest.mark.parametrize("sub", ["r.nc", "more/r.nc"])
def test_check_writable_parent_is_a_file(tmp_path, sub):
    """Fails for root too: nothing can be created below a regular file."""
    (tmp_path / "plain").write_text("")
    with pytest.raises(CaseError) as exc:
        check_writable(tmp_path / "plain" / sub, overwrite=True)
    assert_out_error(exc, "is a file", "plain")


@pytest.mark.skipif(ROOT, reason="root writes into read-only folders")
def test_check_writable_read_only_folder(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        for target in (ro / "r.nc", ro / "missing" / "r.nc"):
            with pytest.raises(CaseError) as exc:
                check_writable(target, overwrite=False)
            assert_out_error(exc, "not writable")
        with pytest.raises(CaseError):
            check_writable_dir(ro / "sweep", overwrite=False)
    finally:
        ro.chmod(0o755)


def test_check_writable_by_permission_bits(tmp_path, monkeypatch):
    monkeypatch.setattr(io.os, "access", lambda *a, **k: False)
    with pytest.raises(CaseError) as exc:
        check_writable(tmp_path / "r.nc", overwrite=False)
    assert_out_error(exc, "not writable")


def test_check_writable_by_a_probe_file(tmp_path, monkeypatch):
    """A folder whose bits allow writing but where no file can be created (a read-only
    mount, a full quota) is found by creating a probe file."""

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Read-only file system")

    monkeypatch.setattr(io.tempfile, "mkstemp", refuse)
    with pytest.raises(CaseError) as exc:
        check_writable(tmp_path / "r.nc", overwrite=False)
    assert_out_error(exc, "cannot create files", "Read-only file system")
    with pytest.raises(CaseError):
        check_writable_dir(tmp_path / "sweep", overwrite=False)


def test_check_writable_probe_is_created_in_the_nearest_existing_folder(tmp_path, monkeypatch):
    made: list[Path] = []
    real = io.tempfile.mkstemp

    def spy(*args, **kwargs):
        fd, name = real(*args, **kwargs)
        made.append(Path(name))
        return fd, name

    monkeypatch.setattr(io.tempfile, "mkstemp", spy)
    check_writable(tmp_path / "a" / "b" / "r.nc", overwrite=False)
    (probe,) = made
    assert probe.parent == tmp_path and not probe.exists()


# --- check_writable_dir ------------------------------------------------------------------


def test_check_writable_dir_new_and_empty(tmp_path):
    check_writable_dir(tmp_path / "sweep" / "a", overwrite=False)
    assert list(tmp_path.iterdir()) == []
    check_writable_dir(tmp_path, overwrite=False)


def test_check_writable_dir_is_a_file(tmp_path):
    (tmp_path / "sweep").write_text("")
    with pytest.raises(CaseError) as exc:
        check_writable_dir(tmp_path / "sweep", overwrite=True)
    assert_out_error(exc, "is a file")
    with pytest.raises(CaseError) as exc:
        check_writable_dir(tmp_path / "sweep" / "below", overwrite=True)
    assert_out_error(exc, "is a file")


@pytest.mark.parametrize("held", ["speed_kmh=210.nc", "sweep.csv"])
def test_check_writable_dir_with_results_needs_overwrite(tmp_path, held):
    (tmp_path / held).write_bytes(b"")
    with pytest.raises(CaseError) as exc:
        check_writable_dir(tmp_path, overwrite=False)
    assert_out_error(exc, "already holds results", held, "--resume")
    check_writable_dir(tmp_path, overwrite=True)


def test_check_writable_dir_ignores_other_files(tmp_path):
    (tmp_path / ".r.nc.h.1.abcdefgh.part").write_bytes(b"")
    (tmp_path / "notes.txt").write_text("")
    (tmp_path / "figures").mkdir()
    check_writable_dir(tmp_path, overwrite=False)

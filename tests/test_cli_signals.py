"""A signal whose exception is lost on the way still stops the command before it writes.

A Python signal handler's exception that lands in a ``__del__`` (or a weakref callback, or
a lock's release inside ``logging``) is reported as "Exception ignored" and the program
goes on; before the command checked its signal flags, such a SIGTERM let the run finish,
write its result and exit 0."""

from __future__ import annotations

import os
import signal
import sys

import pytest
from tests.test_cli import TINY

import vbipem.api
from vbipem import cli


class _SignalsInItsFinalizer:
    """Sends ``signum`` to this process from ``__del__``: the handler runs inside the
    finalizer, where its exception is ignored."""

    def __init__(self, signum: int) -> None:
        self.signum = signum

    def __del__(self) -> None:
        os.kill(os.getpid(), self.signum)
        for _ in range(1000):  # the handler runs at a bytecode boundary in this frame
            pass


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")  # the lost one
@pytest.mark.parametrize(("signum", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_lost_in_a_finalizer_still_stops_the_run_before_it_writes(
    tmp_path, monkeypatch, capsys, signum, code
):
    real = vbipem.api.run_case

    def run_case(case, progress=None):
        ds = real(case, progress=progress)
        _SignalsInItsFinalizer(signum)  # dropped at once: the signal arrives and is "lost"
        return ds

    monkeypatch.setattr(vbipem.api, "run_case", run_case)
    out = tmp_path / "r.nc"
    rc = cli.main(["run", *TINY, "-q", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == code, err
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir()] == []  # no part file, no reservation
    # the handlers are restored after the command
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler

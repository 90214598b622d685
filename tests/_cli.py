"""The ``vbipem`` command run in the test process: :func:`vbipem.cli.main`, the function that
the program's entry point calls and exits with, inside typer's ``CliRunner`` isolation (its
own stdin, stdout and stderr, ``VBIPEM_LOG`` unset, no colour). What the command changes
for the process is put back afterwards: the working folder, the levels and handlers of the
loggers it configures.

The exit code is :func:`main`'s return value, so the mapping of errors to codes (2 bad
input, 1 internal failure or a refused write) is the program's own; what only a separate
process shows (the signals' exit through ``os._exit``, the bare install, a killed run) is
tested with subprocesses in tests/test_cli.py and tests/test_cli_signals.py.
"""

from __future__ import annotations

import contextlib
import inspect
import logging
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from typer.testing import CliRunner

from vbipem.cli import main

#: the loggers whose level or handlers ``vbipem.cli.configure_logging`` and the progress
#: display set (the root logger first)
LOGGERS = ("", "vbipem", "vbipem.stages", "distributed", "dask", "tornado", "asyncio")


@dataclass(frozen=True)
class Ran:
    """What the command did, named as :class:`subprocess.CompletedProcess` names it."""

    returncode: int
    stdout: str
    stderr: str


@contextlib.contextmanager
def _loggers_kept() -> Iterator[None]:
    saved = [(lg, lg.level, list(lg.handlers)) for lg in map(logging.getLogger, LOGGERS)]
    try:
        yield
    finally:
        for lg, level, handlers in saved:
            lg.setLevel(level)
            lg.handlers[:] = handlers


def _runner() -> CliRunner:
    # stderr apart from stdout (click before 8.2 mixes them unless told)
    if "mix_stderr" in inspect.signature(CliRunner).parameters:
        return CliRunner(mix_stderr=False)  # type: ignore[call-arg]
    return CliRunner()


def cli(*args: str, cwd: Path | None = None) -> Ran:
    """``vbipem ARGS`` in this process, in ``cwd`` if given."""
    folder = contextlib.chdir(cwd) if cwd is not None else contextlib.nullcontext()
    with _loggers_kept(), folder, _runner().isolation(env={"VBIPEM_LOG": None}) as streams:
        code = main(list(args))
        out, err = streams[0].getvalue(), streams[1].getvalue()
    return Ran(code, out.decode(), err.decode())

"""SIGINT and SIGTERM for the command line: both take Ctrl-C's path (a
:class:`KeyboardInterrupt`, the same clean-up), and each is remembered, so that a signal
whose exception is lost on the way still stops the command before it writes a result.

A signal handler's exception is lost where it lands in code that cannot propagate it (a
``__del__``, a weakref callback, a lock's release inside ``logging``: Python reports
"Exception ignored" and goes on). The command therefore checks the flags at every progress
update (:func:`watched`) and before a result is placed (:func:`raise_if_signalled`).
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Iterator
from contextlib import contextmanager

STATE = {"terminated": False, "interrupted": False}


def _on_sigterm(signum: int, frame: object) -> None:
    STATE["terminated"] = True
    raise KeyboardInterrupt


def _on_sigint(signum: int, frame: object) -> None:
    STATE["interrupted"] = True
    raise KeyboardInterrupt


def raise_if_signalled() -> None:
    """Raise :class:`KeyboardInterrupt` (again) if SIGINT or SIGTERM arrived."""
    if STATE["terminated"] or STATE["interrupted"]:
        raise KeyboardInterrupt


def watched(cb: Callable[[int, int], None] | None) -> Callable[[int, int], None]:
    """A progress callback that first re-raises a lost signal, then calls ``cb``."""

    def call(done: int, total: int) -> None:
        raise_if_signalled()
        if cb is not None:
            cb(done, total)

    return call


@contextmanager
def handled() -> Iterator[None]:
    """Install the handlers for the command's duration (SIGINT only where Python's default
    handler is in place: an ignored SIGINT, as in a background job, stays ignored), then
    restore the previous ones. Outside the main thread (an embedding program) signals are
    left alone."""
    STATE["terminated"] = STATE["interrupted"] = False
    previous: dict[int, object] = {}
    try:
        previous[signal.SIGTERM] = signal.signal(signal.SIGTERM, _on_sigterm)
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            previous[signal.SIGINT] = signal.signal(signal.SIGINT, _on_sigint)
    except ValueError:  # not the main thread
        previous.clear()
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)  # type: ignore[arg-type]

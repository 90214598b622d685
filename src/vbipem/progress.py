"""Progress for long runs: a live bar on a terminal (or in Jupyter), plain lines elsewhere.

Used by the command line and the Python entry points; the solvers only call a
``progress(done, total)`` callback and never write to the terminal themselves.

The model build and other steps that take seconds before any count is known (the mesh, the
eigen solution, the residual band …) report their stages as INFO records of the logger
:data:`STAGE_LOGGER`; while a bar is shown those records become stage lines (batch) or the
bar's status (terminal) instead of log lines. The lower layers thus only log.
"""

from __future__ import annotations

import io
import logging
import os
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rich.console import Console
    from rich.progress import Task
    from rich.text import Text

Callback = Callable[[int, int], None]

#: the logger whose INFO records are the stages of the work (``vbipem.stages``)
STAGE_LOGGER = "vbipem.stages"


def interactive() -> bool:
    """Whether a person is watching: stderr is a terminal, or this runs in Jupyter (with
    ipywidgets, which rich needs there for a live bar)."""
    if sys.stderr.isatty():
        return True
    try:
        from rich.console import Console

        if not Console().is_jupyter:
            return False
        import ipywidgets  # noqa: F401  (rich draws live bars in Jupyter through it)
    except ImportError:
        return False
    return True


def _console() -> Console:
    """The console of the live bars: stderr."""
    from rich.console import Console

    return Console(stderr=True)


class StderrHandler(logging.StreamHandler):
    """A stream handler on ``sys.stderr`` as it is when a record comes, not as it was when
    the handler was made: a program that runs ``vbipem.cli.main`` more than once, or replaces
    stderr between runs, gets the records where it now looks. ``setStream`` sets another
    stream (the progress display's while a live bar is shown); setting ``sys.stderr`` itself
    follows it again."""

    def __init__(self) -> None:
        self._fixed: Any = None
        super().__init__(sys.stderr)

    @property
    def stream(self) -> Any:
        return sys.stderr if self._fixed is None else self._fixed

    @stream.setter
    def stream(self, value: Any) -> None:
        self._fixed = None if value is sys.stderr else value


class _StageHandler(logging.Handler):
    """Hands the messages of :data:`STAGE_LOGGER` to ``show``, in the process that made it
    only (a forked worker inherits the handler and drops its stages)."""

    def __init__(self, show: Callable[[str], None]) -> None:
        super().__init__(logging.INFO)
        self.show = show
        self.pid = os.getpid()

    def emit(self, record: logging.LogRecord) -> None:
        if os.getpid() != self.pid:
            return
        try:
            self.show(record.getMessage())
        except Exception:  # pragma: no cover - a broken terminal must not end the run
            self.handleError(record)


@contextmanager
def stages(show: Callable[[str], None]) -> Iterator[None]:
    """While inside: every stage (an INFO record of :data:`STAGE_LOGGER`) goes to
    ``show(message)`` and not to the log's other handlers."""
    logger = logging.getLogger(STAGE_LOGGER)
    handler = _StageHandler(show)
    level, propagate = logger.level, logger.propagate
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    logger.propagate = False
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)
        logger.propagate = propagate


class _Above(io.TextIOBase):
    """A text stream that prints its lines through a rich console, above a live display;
    in another process (a forked worker) it writes to ``fallback``."""

    def __init__(self, console: Console, fallback: Any) -> None:
        self.console, self.fallback, self.pid = console, fallback, os.getpid()
        self.buffer_ = ""

    def writable(self) -> bool:
        return True

    def write(self, s: str) -> int:
        if os.getpid() != self.pid:
            return int(self.fallback.write(s) or 0)
        self.buffer_ += s
        *lines, self.buffer_ = self.buffer_.split("\n")
        for line in lines:
            self.console.print(line, markup=False, highlight=False, emoji=False, soft_wrap=True)
        return len(s)

    def flush(self) -> None:
        if os.getpid() != self.pid:
            self.fallback.flush()


@contextmanager
def _logs_above(console: Console) -> Iterator[None]:
    """While inside: the log handlers that write to stderr (the command line's, a script's
    ``basicConfig``) print through ``console``, so that a warning appears on its own line
    above a live bar instead of inside it."""
    # sys.stderr itself, or the stream behind rich's stand-in for it while a bar is live
    proxied = getattr(sys.stderr, "rich_proxied_file", None)
    streams = {id(s) for s in (sys.stderr, proxied, sys.__stderr__) if s is not None}
    handlers = [
        h
        for name in (None, "vbipem")
        for h in logging.getLogger(name).handlers
        if isinstance(h, logging.StreamHandler)
        and not isinstance(h, logging.FileHandler)
        and id(h.stream) in streams
    ]
    swapped = [(h, h.setStream(_Above(console, h.stream))) for h in handlers]
    try:
        yield
    finally:
        for h, stream in swapped:
            h.setStream(stream)


def _columns() -> list[Any]:
    """The columns of the live bars: spinner, label, bar, ``done/total unit`` (nothing
    while the total is not known: the bar pulses then), elapsed and remaining time. The
    label and the bar share what the numbers leave of the width, the label cut short
    (``…``) where it does not fit, so that the numbers always show."""
    from rich.progress import (
        BarColumn,
        ProgressColumn,
        SpinnerColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    from rich.table import Column
    from rich.text import Text

    class Count(ProgressColumn):
        """``done/total unit``; nothing while the total is not known yet."""

        def render(self, task: Task) -> Text:
            if task.total is None:
                return Text("")
            unit = task.fields.get("unit", "")
            return Text(
                f"{int(task.completed)}/{int(task.total)} {unit}", style="progress.download"
            )

    label = Column(ratio=3, no_wrap=True, overflow="ellipsis")
    return [
        SpinnerColumn(),
        TextColumn(
            "{task.description}", style="progress.description", markup=False, table_column=label
        ),
        BarColumn(bar_width=None, table_column=Column(ratio=1, min_width=10)),
        Count(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    ]


@contextmanager
def bars(labels: list[tuple[str, str]], enabled: bool = True) -> Iterator[list[Callback | None]]:
    """One ``progress(done, total)`` callback per ``(label, unit)``.

    On a terminal or in Jupyter: live bars on stderr, a spinner and a pulsing bar while the
    total is not known; the current stage (:data:`STAGE_LOGGER`) follows the first label
    until the count goes on, and log records are printed above the bars. Elsewhere (a batch
    job, a pipe): a line on stderr at every tenth of the first (outermost) task, so a log
    shows that the work goes on without filling up, and a line per stage. Disabled:
    ``[None, ...]``.

    A total that grows while the count goes on is a further pass over the work (PEM with
    ``n_frequencies = "auto"`` adds one crossing per pass, :class:`Passes`): the label then
    names the pass, and the lines start again from the point reached.
    """
    if not enabled:
        yield [None for _ in labels]
        return
    if interactive():
        with _live(labels) as cbs:
            yield cbs
        return
    t0 = time.monotonic()
    last = [-1]
    label, unit = labels[0]
    passes = Passes()

    def write(text: str) -> None:
        sys.stderr.write(f"vbipem: {text} ({time.monotonic() - t0:.0f} s)\n")
        sys.stderr.flush()

    def line(done: int, total: int) -> None:
        if total <= 0:
            return
        tenth = (10 * done) // total
        if passes.update(done, total):
            last[0] = tenth - 1
        if tenth > last[0]:
            last[0] = tenth
            sys.stderr.write(
                f"vbipem: {passes.label(label)}: {done}/{total} {unit} "
                f"({100 * done // total} %, {time.monotonic() - t0:.0f} s)\n"
            )
            sys.stderr.flush()

    with stages(lambda msg: write(f"{label}: {msg}")):
        yield [line] + [None for _ in labels[1:]]


@contextmanager
def _live(labels: list[tuple[str, str]]) -> Iterator[list[Callback | None]]:
    """The live bars of :func:`bars`, with a status line under them for the current stage
    (its text and how long it has taken so far), shown until the count goes on."""
    from rich.progress import Progress
    from rich.text import Text

    class Bars(Progress):
        #: the current stage and when it began (time.monotonic), or None
        stage: tuple[str, float] | None = None

        def get_renderables(self) -> Iterator[Any]:
            yield self.make_tasks_table(self.tasks)
            if self.stage is not None:
                text, since = self.stage
                yield Text(
                    f"  {text} ({time.monotonic() - since:.0f} s)",
                    style="progress.description",
                    no_wrap=True,
                    overflow="ellipsis",
                )

    with Bars(*_columns(), console=_console(), expand=True) as bar:
        tasks = [
            bar.add_task(label, total=None, unit=unit, visible=i == 0)
            for i, (label, unit) in enumerate(labels)
        ]

        def show(msg: str) -> None:
            bar.stage = (msg, time.monotonic())
            bar.refresh()

        def make(i: int) -> Callback:
            passes = Passes()

            def update(done: int, total: int) -> None:
                passes.update(done, total)
                bar.stage = None  # the count goes on: the stage before it is over
                bar.update(
                    tasks[i],
                    description=passes.label(labels[i][0]),
                    completed=done,
                    total=total,
                    visible=i == 0 or done < total,
                )

            return update

        with _logs_above(bar.console), stages(show):
            yield [make(i) for i in range(len(labels))]


class Passes:
    """The pass a ``progress(done, total)`` stream is in: a total that grows while the count
    goes on (done at least the previous total) starts the next pass; a count that falls
    starts a new stream at pass 1."""

    def __init__(self) -> None:
        self.n, self.total, self.done = 1, 0, 0

    def update(self, done: int, total: int) -> bool:
        """Take one report; True where it starts a further pass."""
        further = self.total > 0 and total > self.total and done >= self.total
        if done < self.done:
            self.n = 1
        elif further:
            self.n += 1
        self.total, self.done = total, done
        return further

    def label(self, label: str) -> str:
        return label if self.n == 1 else f"{label}, pass {self.n}"


@contextmanager
def bar(label: str, unit: str = "steps", enabled: bool = True) -> Iterator[Callback | None]:
    """A single ``progress(done, total)`` callback (see :func:`bars`)."""
    with bars([(label, unit)], enabled) as cbs:
        yield cbs[0]

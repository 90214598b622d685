"""Progress for long runs: a live bar on a terminal (or in Jupyter), plain lines elsewhere.

Used by the command line and the Python entry points; the solvers only call a
``progress(done, total)`` callback and never write to the terminal themselves.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

Callback = Callable[[int, int], None]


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


@contextmanager
def bars(labels: list[tuple[str, str]], enabled: bool = True) -> Iterator[list[Callback | None]]:
    """One ``progress(done, total)`` callback per ``(label, unit)``.

    On a terminal or in Jupyter: live bars on stderr. Elsewhere (a batch job, a pipe): a
    line on stderr at every tenth of the first (outermost) task, so a log shows that the work
    goes on without filling up. Disabled: ``[None, ...]``.

    A total that grows while the count goes on is a further pass over the work (PEM with
    ``n_frequencies = "auto"`` adds one crossing per pass, :class:`Passes`): the label then
    names the pass, and the lines start again from the point reached.
    """
    if not enabled:
        yield [None for _ in labels]
        return
    if interactive():
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TimeElapsedColumn, TimeRemainingColumn

        with Progress(
            "[progress.description]{task.description}",
            BarColumn(),
            "{task.completed}/{task.total} {task.fields[unit]}",
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            console=Console(stderr=True),
        ) as bar:
            tasks = [
                bar.add_task(label, total=None, unit=unit, visible=i == 0)
                for i, (label, unit) in enumerate(labels)
            ]

            def make(i: int) -> Callback:
                passes = Passes()

                def update(done: int, total: int) -> None:
                    passes.update(done, total)
                    bar.update(
                        tasks[i],
                        description=passes.label(labels[i][0]),
                        completed=done,
                        total=total,
                        visible=i == 0 or done < total,
                    )

                return update

            yield [make(i) for i in range(len(labels))]
        return
    t0 = time.monotonic()
    last = [-1]
    label, unit = labels[0]
    passes = Passes()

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

    yield [line] + [None for _ in labels[1:]]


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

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
                def update(done: int, total: int) -> None:
                    bar.update(
                        tasks[i], completed=done, total=total, visible=i == 0 or done < total
                    )

                return update

            yield [make(i) for i in range(len(labels))]
        return
    t0 = time.monotonic()
    last = [-1]
    label, unit = labels[0]

    def line(done: int, total: int) -> None:
        if total <= 0:
            return
        tenth = (10 * done) // total
        if tenth > last[0]:
            last[0] = tenth
            sys.stderr.write(
                f"vbipem: {label}: {done}/{total} {unit} ({100 * done // total} %, "
                f"{time.monotonic() - t0:.0f} s)\n"
            )
            sys.stderr.flush()

    yield [line] + [None for _ in labels[1:]]


@contextmanager
def bar(label: str, unit: str = "steps", enabled: bool = True) -> Iterator[Callback | None]:
    """A single ``progress(done, total)`` callback (see :func:`bars`)."""
    with bars([(label, unit)], enabled) as cbs:
        yield cbs[0]

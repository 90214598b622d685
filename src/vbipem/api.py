"""The Python entry points behind the CLI: run a case by PEM or MCM."""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import xarray as xr

from vbipem.config import Case

log = logging.getLogger(__name__)


@contextmanager
def _progress_bar(enabled: bool, label: str) -> Iterator[Callable[[int, int], None] | None]:
    if not enabled:
        yield None
        return
    from rich.progress import BarColumn, Progress, TimeElapsedColumn, TimeRemainingColumn

    with Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        "{task.completed}/{task.total} steps",
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    ) as bar:
        task = bar.add_task(label, total=None)

        def update(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield update


def run_pem(case: Case, progress: bool = False) -> xr.Dataset:
    """Standard deviations of every output by the pseudo-excitation method (paper §3)."""
    from vbipem.solvers.pem import run_pem as _run

    with _progress_bar(progress, f"PEM {case.name}") as cb:
        return _run(case, progress=cb)


def run_mcm(
    case: Case, samples: int | None = None, seed: int | None = None, progress: bool = False
) -> xr.Dataset:
    """Ensemble standard deviations by Monte Carlo (same model and integrator as PEM)."""
    from vbipem.solvers.mcm import run_mcm as _run

    over = {}
    if samples is not None:
        over["analysis.samples"] = samples
    if seed is not None:
        over["analysis.seed"] = seed
    c = case.with_overrides(over) if over else case
    with _progress_bar(progress, f"MCM {case.name}") as cb:
        return _run(c, progress=cb)


def run_case(case: Case, progress: bool = False) -> xr.Dataset:
    """Run ``case`` by its ``analysis.method``."""
    if case.analysis.method == "mcm":
        return run_mcm(case, progress=progress)
    return run_pem(case, progress=progress)

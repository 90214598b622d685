"""The Python entry points behind the CLI: run a case by PEM or MCM.

``progress``: ``None`` (the default) shows a progress bar when a person is watching (stderr
is a terminal, or Jupyter), ``True``/``False`` force it on/off, and a callable
``progress(done, total)`` receives the time steps itself.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

from vbipem.config import Case

if TYPE_CHECKING:
    import xarray as xr

log = logging.getLogger(__name__)

Progress = bool | None | Callable[[int, int], None]


def case_label(case: Case) -> str:
    """What a progress line says about a case: method, speed, intensity, V_app, sources."""
    vapp = case.seismic.v_app_m_s
    v = "inf" if vapp == float("inf") else f"{vapp:g} m/s"
    return (
        f"{case.analysis.method.upper()} {case.name}: {case.train.speed_kmh:g} km/h, "
        f"intensity {case.seismic.intensity}, V_app {v}, {'+'.join(case.analysis.sources)}"
    )


@contextmanager
def _progress(progress: Progress, case: Case) -> Iterator[Callable[[int, int], None] | None]:
    if callable(progress):
        yield progress
        return
    from vbipem import progress as bars

    enabled = bars.interactive() if progress is None else bool(progress)
    with bars.bar(case_label(case), "steps", enabled) as cb:
        yield cb


def _run(case: Case, progress: Progress) -> xr.Dataset:
    from vbipem.config import log_plausibility_warnings
    from vbipem.solvers.run import run_case as solve

    log.info("%s run: %s", case.analysis.method.upper(), case_label(case))
    log_plausibility_warnings(case)
    with _progress(progress, case) as cb:
        return solve(case, progress=cb)


def run_pem(case: Case, progress: Progress = None) -> xr.Dataset:
    """Standard deviations of every output by the pseudo-excitation method (paper §3)."""
    return _run(case.with_overrides({"analysis.method": "pem"}), progress)


def run_mcm(
    case: Case, samples: int | None = None, seed: int | None = None, progress: Progress = None
) -> xr.Dataset:
    """Ensemble standard deviations by Monte Carlo (same model and integrator as PEM);
    ``samples`` and ``seed`` override ``analysis.samples`` and ``analysis.seed``."""
    over: dict[str, object] = {"analysis.method": "mcm"}
    if samples is not None:
        over["analysis.samples"] = samples
    if seed is not None:
        over["analysis.seed"] = seed
    return _run(case.with_overrides(over), progress)


def run_case(case: Case, progress: Progress = None) -> xr.Dataset:
    """Run ``case`` by its ``analysis.method`` (PEM or MCM)."""
    return _run(case, progress)

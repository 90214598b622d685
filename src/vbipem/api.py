"""The Python entry points behind the CLI: run a case by PEM or MCM, or build a model once
and run it for many cases (:func:`build_model`, decisions.md D-34).

``progress``: ``None`` (the default) shows a progress bar when a person is watching (stderr
is a terminal, or Jupyter), ``True``/``False`` force it on/off, and a callable
``progress(done, total)`` receives the time steps itself.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, NamedTuple

from vbipem.config import Case

if TYPE_CHECKING:
    import xarray as xr

    from vbipem.coupling.system import CoupledSystem
    from vbipem.kinematics import Kinematics
    from vbipem.solvers.model import Model as _SolverModel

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


def _run(case: Case, progress: Progress, system: CoupledSystem | None = None) -> xr.Dataset:
    from vbipem.config import log_plausibility_warnings
    from vbipem.solvers.run import run_case as solve

    log.info("%s run: %s", case.analysis.method.upper(), case_label(case))
    log_plausibility_warnings(case)
    with _progress(progress, case) as cb:
        return solve(case, progress=cb, system=system)


def run_pem(case: Case, progress: Progress = None) -> xr.Dataset:
    """Standard deviations of every output by the pseudo-excitation method (paper §3)."""
    return _run(case.with_overrides({"analysis.method": "pem"}), progress)


def _mcm_overrides(samples: int | None, seed: int | None) -> dict[str, object]:
    over: dict[str, object] = {"analysis.method": "mcm"}
    if samples is not None:
        over["analysis.samples"] = samples
    if seed is not None:
        over["analysis.seed"] = seed
    return over


def run_mcm(
    case: Case, samples: int | None = None, seed: int | None = None, progress: Progress = None
) -> xr.Dataset:
    """Ensemble standard deviations by Monte Carlo (same model and integrator as PEM);
    ``samples`` and ``seed`` override ``analysis.samples`` and ``analysis.seed``."""
    return _run(case.with_overrides(_mcm_overrides(samples, seed)), progress)


def run_case(case: Case, progress: Progress = None) -> xr.Dataset:
    """Run ``case`` by its ``analysis.method`` (PEM or MCM)."""
    return _run(case, progress)


class Model:
    """A model built once (:func:`build_model`): run it for its own case or for any case that
    implies the same model (another seismic intensity, apparent velocity, irregularity,
    method, time step or window; decisions.md D-34). Results equal those of
    :func:`run_pem` / :func:`run_mcm` on the same case; a case that needs another model
    raises :class:`~vbipem.errors.CaseError` naming the key (e.g. ``bridge.n_spans``)."""

    def __init__(self, built: _SolverModel) -> None:
        self._built = built

    @property
    def case(self) -> Case:
        """The case the model was built from."""
        return self._built.case

    @property
    def system(self) -> CoupledSystem:
        """The prepared coupled system (Eq. 32) that every run shares."""
        return self._built.system

    @property
    def kinematics(self) -> Kinematics:
        """Speed, wheelset start positions and analysis window of the model's case."""
        return self._built.kinematics

    def run_pem(self, case: Case | None = None, progress: Progress = None) -> xr.Dataset:
        """:func:`run_pem` of ``case`` (default the model's) on the model."""
        run = self._built.case_for(case, {"analysis.method": "pem"})
        return _run(run, progress, self._built.system)

    def run_mcm(
        self,
        case: Case | None = None,
        samples: int | None = None,
        seed: int | None = None,
        progress: Progress = None,
    ) -> xr.Dataset:
        """:func:`run_mcm` of ``case`` (default the model's) on the model."""
        run = self._built.case_for(case, _mcm_overrides(samples, seed))
        return _run(run, progress, self._built.system)

    def pem_size(self, case: Case | None = None) -> PemSize:
        """The size of a PEM run of ``case`` (default the model's) before it runs
        (:class:`PemSize`); builds the pseudo-excitations, not the run."""
        from vbipem.coupling.system import with_case
        from vbipem.solvers.deterministic import self_weight_block
        from vbipem.solvers.engine import run_in_steps, time_grid
        from vbipem.solvers.pem import pem_blocks

        run = self._built.case_for(case, {"analysis.method": "pem"})
        system = with_case(self._built.system, run)
        wheel, ground = pem_blocks(run, system)
        blocks = [*wheel, *ground]
        sw = self_weight_block(run, system) if blocks else None
        k0 = run_in_steps(run, [*blocks, *([sw] if sw is not None else [])], run.analysis.dt_s)
        return PemSize(sum(b.m for b in blocks), time_grid(system).size - 1, k0)


class PemSize(NamedTuple):
    """What a PEM run integrates (:meth:`Model.pem_size`)."""

    #: complex pseudo-excitation columns carried together (paper §3): one per frequency and
    #: excitation eigenvector of each source; the result's ``n_columns`` attribute
    columns: int
    #: time steps of the output window (the result's time points less one)
    steps: int
    #: steps integrated before the window (``analysis.run_in_s``; 0 where nothing moves
    #: before it)
    run_in_steps: int


def build_model(case: Case) -> Model:
    """Build the model of ``case`` once (structure, modes, train, the constant part of Eq. 32
    and the time step's constants) for runs of it and of cases of the same model
    (:class:`Model`). Seismic runs need a model built from a case with the seismic source."""
    from vbipem.solvers.model import build_model as build

    return Model(build(case))

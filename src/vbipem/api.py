"""The Python entry points behind the CLI: run a case by PEM or MCM, or build a model once
and run it for many cases (:func:`build_model`, decisions.md D-34).

``progress``: ``None`` (the default) shows a progress bar when a person is watching (stderr
is a terminal, or Jupyter), ``True``/``False`` force it on/off, and a callable
``progress(done, total)`` receives the count itself: time steps of a PEM run, samples of an
MCM run.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, NamedTuple, overload

from vbipem.config import Case, case_display_name

if TYPE_CHECKING:
    from pathlib import Path

    import xarray as xr

    from vbipem.coupling.system import CoupledSystem
    from vbipem.excitation.record import Record
    from vbipem.kinematics import Kinematics
    from vbipem.solvers.drivers.solver_model import SolverModel as _SolverModel

log = logging.getLogger(__name__)

Progress = bool | None | Callable[[int, int], None]


def case_label(case: Case) -> str:
    """What a progress line says about a case: method, name (``paper+3 overrides`` for a
    preset with overrides, :func:`vbipem.config.case_display_name`), speed, intensity,
    V_app, sources."""
    vapp = case.seismic.v_app_m_s
    v = "inf" if vapp == float("inf") else f"{vapp:g} m/s"
    return (
        f"{case.analysis.method.upper()} {case_display_name(case)}: "
        f"{case.train.speed_kmh:g} km/h, "
        f"intensity {case.seismic.intensity}, V_app {v}, {'+'.join(case.analysis.sources)}"
    )


@contextmanager
def _progress(progress: Progress, case: Case) -> Iterator[Callable[[int, int], None] | None]:
    if callable(progress):
        yield progress
        return
    import vbipem.progress as bars

    enabled = bars.interactive() if progress is None else bool(progress)
    unit = "samples" if case.analysis.method == "mcm" else "steps"
    with bars.bar(case_label(case), unit, enabled) as cb:
        yield cb


def _announce(case: Case) -> None:
    from vbipem.config import log_plausibility_warnings

    log.info("%s run: %s", case.analysis.method.upper(), case_label(case))
    log_plausibility_warnings(case)


def _run(case: Case, progress: Progress, system: CoupledSystem | None = None) -> xr.Dataset:
    from vbipem.solvers.drivers.case_runner import case_driver as solve

    _announce(case)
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


def _check_mcm_options(
    samples: int | None, nested: Sequence[int] | None, peaks: bool, peak_offset: object
) -> None:
    if samples is not None and nested is not None:
        raise ValueError("give either samples or nested sample counts, not both")
    if peak_offset is not None and not peaks:
        raise ValueError("peak_offset is added to the tracked peaks: it needs peaks=True")


def _mcm(
    case: Case,
    progress: Progress,
    system: CoupledSystem | None,
    nested: Sequence[int] | None,
    block_size: int | None,
    peaks: bool,
    peak_offset: Mapping[str, Any] | None,
) -> xr.Dataset | dict[int, xr.Dataset]:
    """An MCM run of ``case`` with the options of :func:`run_mcm`, on ``system`` if given."""
    from vbipem.solvers.drivers import mcm

    options: dict[str, Any] = {"peaks": peaks, "peak_offset": peak_offset}
    if block_size is not None:
        if block_size < 1:
            raise ValueError(f"block_size must be >= 1, got {block_size}")
        options["block_size"] = block_size
    _announce(case)
    with _progress(progress, case) as cb:
        if nested is None:
            return mcm.mcm_driver(case, system=system, progress=cb, **options)
        return mcm.mcm_nested_driver(case, list(nested), system=system, progress=cb, **options)


@overload
def run_mcm(
    case: Case,
    samples: int | None = None,
    seed: int | None = None,
    progress: Progress = None,
    *,
    nested: None = None,
    block_size: int | None = None,
    peaks: bool = False,
    peak_offset: Mapping[str, Any] | None = None,
) -> xr.Dataset: ...


@overload
def run_mcm(
    case: Case,
    samples: None = None,
    seed: int | None = None,
    progress: Progress = None,
    *,
    nested: Sequence[int],
    block_size: int | None = None,
    peaks: bool = False,
    peak_offset: Mapping[str, Any] | None = None,
) -> dict[int, xr.Dataset]: ...


def run_mcm(
    case: Case,
    samples: int | None = None,
    seed: int | None = None,
    progress: Progress = None,
    *,
    nested: Sequence[int] | None = None,
    block_size: int | None = None,
    peaks: bool = False,
    peak_offset: Mapping[str, Any] | None = None,
) -> xr.Dataset | dict[int, xr.Dataset]:
    """Ensemble standard deviations by Monte Carlo (same model and integrator as PEM).

    Parameters
    ----------
    case
        The case; ``analysis.samples`` samples with seed ``analysis.seed``.
    samples, seed
        Override ``analysis.samples`` and ``analysis.seed``.
    progress
        See the module docstring; a callable receives (samples done, samples in all).
    nested
        Sample counts N (each >= 2): one run of the largest gives the statistics of its
        first N samples for every N, each equal to a separate run with ``samples = N`` and
        the same seed (a convergence study at the cost of one run). Returns a dict
        N → Dataset; ``samples`` must then be left out.
    block_size
        Samples integrated together as the columns of one block (default 100). Memory and
        speed depend on it, the result does not: sample i has its own generator.
    peaks
        Also return, per sample, the maximum and minimum over time of every output (the
        discrete extremes refined by a parabola through the neighbouring steps) as
        ``<output>_sample_max`` / ``<output>_sample_min`` (sample, span/car/wheelset; the
        output's units), for first-passage checks. Runs in one process.
    peak_offset
        Added to the outputs before their extremes are taken (``peaks`` only): output name
        → (n_t, n) array in the output's units, e.g. the self-weight mean ``<output>_mean``
        of a PEM result; outputs not named get 0.

    Returns
    -------
    xarray.Dataset or dict of int to xarray.Dataset
        The result-file schema with ``method = "mcm"``; a dict by sample count for
        ``nested``.
    """
    _check_mcm_options(samples, nested, peaks, peak_offset)
    run = case.with_overrides(_mcm_overrides(samples, seed))
    return _mcm(run, progress, None, nested, block_size, peaks, peak_offset)


def _simulate(
    case: Case, system: CoupledSystem | None, seed: int | None, sample: int, self_weight: bool
) -> xr.Dataset:
    """One sample's time histories (:func:`simulate_sample`), on ``system`` if given."""
    import numpy as np

    from vbipem.coupling.system import with_case
    from vbipem.solvers.columns.engine import time_grid
    from vbipem.solvers.drivers.deterministic import simulate
    from vbipem.solvers.drivers.mcm import sample_block, sample_rngs
    from vbipem.solvers.integration.modal_trapezoid import prepare, prepared_system

    if sample < 0:
        raise ValueError(f"sample must be >= 0, got {sample}")
    seed = case.analysis.seed if seed is None else seed
    # the system of the case as an MCM run takes it, so that the sample is the run's column
    if system is None:
        sys_ = prepared_system(case)
    else:
        sys_ = with_case(prepare(system, case.analysis.dt_s), case)
    times = time_grid(sys_)
    blk = sample_block(case, sys_, times, sample_rngs(seed, sample + 1)[sample:])
    track = next((b for b in blk.blocks if b.drives_wheels), None)
    ground = next((b for b in blk.blocks if b.drives_ground), None)
    ds = simulate(case, track, ground, self_weight=self_weight, system=sys_, times=times)
    attrs = {
        "seed": seed,
        "sample": sample,
        "sources": "+".join(b.name for b in blk.blocks),
        "self_weight": int(self_weight),
    }
    numbers = {
        dim: (dim, np.arange(1, ds.sizes[dim] + 1), {"long_name": f"{dim} number"})
        for dim in ("span", "pier", "car", "wheelset")
        if dim in ds.dims
    }
    return ds.isel(run=0).assign_coords(numbers).assign_attrs(attrs)


def simulate_sample(
    case: Case, seed: int | None = None, sample: int = 0, self_weight: bool = False
) -> xr.Dataset:
    """Time histories of every output for one realisation of the random inputs of ``case``.

    The inputs are those of sample ``sample`` of :func:`run_mcm` with ``seed``: the
    irregularity profiles and support ground motions of the sources in
    ``analysis.sources`` (Eq. 62), through the same model and integrator; the sample SD of
    samples 0 … N − 1 is the SD of ``run_mcm(case, samples=N, seed=seed)`` (up to
    round-off).

    Parameters
    ----------
    case
        The case (its method is not used).
    seed
        Seed of the sample generators; default ``analysis.seed``.
    sample
        Index of the sample in the MCM run of that seed (0 the first).
    self_weight
        Add the train's weight as moving loads (the vehicle starting in static equilibrium):
        the outputs are then the total response, static wheel loads included.

    Returns
    -------
    xarray.Dataset
        Every output of the result schema as a time history (time, span/car/wheelset; spans,
        cars and wheelsets numbered from 1 as in the result files), in the units of the
        result files (m, m/s², N, –), and the modal coordinates ``q`` (time, mode;
        kg^1/2 m); time in s. Attributes ``seed``, ``sample``, ``sources`` (the random
        inputs drawn) and ``self_weight``.
    """
    return _simulate(case, None, seed, sample, self_weight)


def run_history(
    case: Case,
    record: str | Path | Record,
    *,
    units: str = "g",
    scale: float = 1.0,
    progress: Progress = None,
) -> xr.Dataset:
    """One deterministic time history of ``case`` under a recorded accelerogram.

    The record (a PEER AT2 or two-column file read with ``units`` and ``scale``
    (:func:`vbipem.excitation.record.read_record`), or a
    :class:`~vbipem.excitation.record.Record`, whose own units and scale stand) is the
    ground acceleration of every support, each reached at its wave-passage arrival time
    (``seismic.v_app_m_s``, ``seismic.propagation``, ``seismic.start_s``), with its
    baseline-corrected velocity and displacement (docs/decisions.md D-140); with the track
    source and a train, the irregularity of sample 0 of ``run_mcm`` with ``analysis.seed``.
    ``seismic.direction`` names the component the record drives (lateral or vertical).

    Returns
    -------
    xarray.Dataset
        The result file's variables as time histories (``statistic = "value"``), the
        per-wheel loads, and per wheelset the peaks of the offload factor, the derailment
        quotient and the lateral force (``*_peak``, ``*_peak_time``); ``method =
        "history"`` and the record's attributes (docs/result-files.md).

    Raises
    ------
    CaseError
        An unreadable record (the message names the file and line), unknown units, a record
        step coarser than the seismic band needs, a record shorter than the window, or a
        case a single record cannot drive (the key is named).
    """
    from vbipem.excitation.record import Record, read_record
    from vbipem.solvers.drivers.history import history_driver as solve

    rec = record if isinstance(record, Record) else read_record(record, units, scale)
    log.info("history: %s under record %s", case_label(case), rec.path)
    from vbipem.config import log_plausibility_warnings

    log_plausibility_warnings(case)
    with _progress(progress, case) as cb:
        return solve(case, rec, progress=cb)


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

    @overload
    def run_mcm(
        self,
        case: Case | None = None,
        samples: int | None = None,
        seed: int | None = None,
        progress: Progress = None,
        *,
        nested: None = None,
        block_size: int | None = None,
        peaks: bool = False,
        peak_offset: Mapping[str, Any] | None = None,
    ) -> xr.Dataset: ...

    @overload
    def run_mcm(
        self,
        case: Case | None = None,
        samples: None = None,
        seed: int | None = None,
        progress: Progress = None,
        *,
        nested: Sequence[int],
        block_size: int | None = None,
        peaks: bool = False,
        peak_offset: Mapping[str, Any] | None = None,
    ) -> dict[int, xr.Dataset]: ...

    def run_mcm(
        self,
        case: Case | None = None,
        samples: int | None = None,
        seed: int | None = None,
        progress: Progress = None,
        *,
        nested: Sequence[int] | None = None,
        block_size: int | None = None,
        peaks: bool = False,
        peak_offset: Mapping[str, Any] | None = None,
    ) -> xr.Dataset | dict[int, xr.Dataset]:
        """:func:`run_mcm` of ``case`` (default the model's) on the model, with the same
        options."""
        _check_mcm_options(samples, nested, peaks, peak_offset)
        run = self._built.case_for(case, _mcm_overrides(samples, seed))
        return _mcm(run, progress, self._built.system, nested, block_size, peaks, peak_offset)

    def simulate_sample(
        self,
        case: Case | None = None,
        seed: int | None = None,
        sample: int = 0,
        self_weight: bool = False,
    ) -> xr.Dataset:
        """:func:`simulate_sample` of ``case`` (default the model's) on the model."""
        run = self._built.case_for(case)
        return _simulate(run, self._built.system, seed, sample, self_weight)

    def pem_size(self, case: Case | None = None) -> PemSize:
        """The size of a PEM run of ``case`` (default the model's) before it runs
        (:class:`PemSize`); builds the pseudo-excitations, not the run."""
        from vbipem.coupling.system import with_case
        from vbipem.solvers.columns.engine import run_in_steps, time_grid
        from vbipem.solvers.drivers.deterministic import self_weight_block
        from vbipem.solvers.drivers.pem import pem_blocks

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


def build_model(case: Case, progress: bool | None = None) -> Model:
    """Build the model of ``case`` once (structure, modes, train, the constant part of Eq. 32
    and the time step's constants) for runs of it and of cases of the same model
    (:class:`Model`). Seismic runs need a model built from a case with the seismic source.

    ``progress``: the stages of the build (mesh, eigen solution, residual band …) on
    stderr, as the runs show them (:mod:`vbipem.progress`); ``None`` (the default) where a
    person is watching (a terminal, Jupyter)."""
    import vbipem.progress as bars
    from vbipem.solvers.drivers.solver_model import build_solver_model as build

    enabled = bars.interactive() if progress is None else bool(progress)
    with bars.bar(f"model of {case.name}", "steps", enabled):
        return Model(build(case))

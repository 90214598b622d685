"""What a run of a case will be, before anything is computed (``vbipem run --dry-run``):
the modes, the operator's size, the PEM columns, the time steps, and estimates of its time
and peak memory on this machine; the refusal of a case whose memory estimate exceeds the
machine's (docs/decisions.md D-263 – D-265).

The structure is assembled (its sparse matrices, a second or so even on a hundred spans)
and the modes of the basis are counted by Sylvester's law of inertia
(:func:`vbipem.structure.modal.count_modes_below`), not solved for. The frequency rule's
counts (``analysis.n_frequencies = "rule"``) are formed as
:mod:`vbipem.solvers.sizing.frequency_rule` forms them, with a floor of the lightest modal damping
instead of the damping at the solved modes. The time is the measured cost of the step's two
kernels at the case's sizes (the operator's dense inverse and the product of the columns;
:func:`kernel_times`) times the engine's overhead over them, plus the build from constants
measured on the project's machine; the memory is the sum of the arrays a run holds, times
the interpreter's and the libraries' share, both calibrated in docs/performance.md
("Sizes before a run").
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from vbipem.config import Case
from vbipem.config.size import analysis_size, frequency_count_estimate
from vbipem.coupling.residual_coordinates import residual_order
from vbipem.errors import CaseError
from vbipem.excitation import band_from_wavelengths
from vbipem.excitation.samples import (
    DEFAULT_N_TERMS,
    profile_grid,
    series_grid,
)
from vbipem.forked import resolve_workers, usable_cores
from vbipem.kinematics import Kinematics
from vbipem.solvers.blocks.source_blocks import lag_crossover, seismic_lag_span_s, track_band_rad_s
from vbipem.solvers.sizing.frequency_rule import SourceRule
from vbipem.structure import build_structure
from vbipem.structure.assembled import Structure
from vbipem.structure.modal import count_modes_below

log = logging.getLogger(__name__)

#: the step's wall time over its kernels, measured on the project's machine (D-264): the
#: operator's inverse once (on the residual rail shared by the workers) and this many
#: products of its size with the columns (the solve, the load, the outputs, the ground
#: motion's columns and the accumulation each cost about one): 5.4 from the two-car case
#: at 10 spans (25 ms per step, kernels 2.4 ms and 3.2 ms) and 30 spans (161 ms; 32 ms and
#: 23 ms)
PRODUCTS_PER_STEP = 5.4
#: s per step whatever the sizes: the step's Python and small-array work (5 ms per step on
#: one span with one car)
STEP_FIXED_S = 3.0e-3
#: s per wheelset and step: the residual rail's matrices at the wheels' positions
RESIDUAL_S_PER_WHEELSET = 3.0e-4
#: s per (free DOF × mode): the eigen solution by spectrum slicing (5.6 s for the 250 modes
#: of 10,038 DOFs, 37 s for those of the paper case's 40,438 with the run-in's rail)
EIGEN_S_PER_DOF_MODE = 3.0e-6
#: s per (rail node × free DOF) and residual vector: the residual band's sparse solves, one
#: per rail DOF over the whole structure (13.7 s for 1,079 rail nodes of 10,038 DOFs)
BAND_S_PER_NODE_DOF = 1.27e-6
#: s per run whatever the sizes: the excitation blocks, the result dataset, the
#: first-passage statistics
RUN_FIXED_S = 0.5
#: MCM samples integrated together by a worker (vbipem.solvers.drivers.mcm's block_size)
MCM_BLOCK = 100
#: bytes of the interpreter and the libraries before any array (numpy, scipy, xarray)
BASE_BYTES = 180 * 2**20
#: peak over the arrays a run holds: the eigen solver's and the band's workspaces, copies
#: in the step (measured, D-265)
MEMORY_FACTOR = 1.6


@dataclass(frozen=True)
class RunSize:
    """The sizes of a run and the estimates of its time (s) and memory (bytes)."""

    method: str
    samples: int
    #: integrations of the whole time grid per worker (MCM: its blocks of samples; PEM: 1)
    passes: int
    spans: int
    structure_dofs: int
    n_modes: int
    band_hz: float | None
    vehicle_dofs: int
    residual_coordinates: int
    operator_size: int
    columns: dict[str, int]
    columns_floor: bool
    steps: int
    run_in_steps: int
    workers: int
    #: the step's route: "dense" (T formed) or "factored" (vbipem.solvers.integration.factored)
    route: str
    kernel_inverse_s: float
    kernel_product_s: float
    build_s: float
    step_s: float
    memory_bytes: float
    machine_memory_bytes: float
    #: MCM: the samples' track profiles, synthesised by FFT (:func:`synthesis_time`), s
    synthesis_s: float = 0.0

    @property
    def n_columns(self) -> int:
        return int(sum(self.columns.values()))

    @property
    def total_s(self) -> float:
        return self.build_s + self.synthesis_s + self.passes * self.steps * self.step_s

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["n_columns"], out["total_s"] = self.n_columns, self.total_s
        return out

    def lines(self) -> list[str]:
        """The report of ``vbipem run --dry-run``, one line per quantity."""
        band = f"every mode below {self.band_hz:g} Hz" if self.band_hz else "a count"
        cols = ", ".join(f"{k} {v}" for k, v in self.columns.items()) or "none"
        floor = " (at least: n_frequencies = auto refines)" if self.columns_floor else ""
        return [
            f"structure: {self.spans} spans, {self.structure_dofs:,} free DOFs",
            f"modes: {self.n_modes} ({band}; counted, not solved)",
            f"operator: {self.operator_size} = {self.n_modes} modes + {self.vehicle_dofs} "
            f"vehicle DOFs + {self.residual_coordinates} residual coordinates",
            f"columns: {self.n_columns} ({cols}){floor}"
            if self.method == "pem"
            else f"samples: {self.samples} (MCM, in blocks of {MCM_BLOCK} per worker)",
            f"steps: {self.steps:,} ({self.run_in_steps:,} of them the run-in), "
            f"{self.workers} worker(s)",
            f"time: about {_duration(self.total_s)} (build {_duration(self.build_s)}, "
            + (f"samples' synthesis {_duration(self.synthesis_s)}, " if self.synthesis_s else "")
            + f"{1e3 * self.step_s:.3g} ms per step, {self.route} operator; kernels here: "
            f"operator {1e3 * self.kernel_inverse_s:.3g} ms, "
            f"product {1e3 * self.kernel_product_s:.3g} ms)",
            f"memory: about {_gib(self.memory_bytes)} of {_gib(self.machine_memory_bytes)} "
            "available",
        ]


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB"


def _duration(s: float) -> str:
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    return f"{s / 3600:.1f} h"


def machine_memory_bytes() -> float:
    """Memory a run may take on this machine now: ``MemAvailable`` of /proc/meminfo (Linux),
    else the physical memory."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024.0
    except OSError:  # pragma: no cover - not Linux
        pass
    import os

    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover
        return math.inf


def _best(fn: Any, repeat: int = 3) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def kernel_times(
    n: int, real_columns: int, factored: tuple[int, int, float] | None = None
) -> tuple[float, float]:
    """Measured here, s: the per-step operator's kernel and the product with the columns
    (complex columns count twice), best of three. The dense route: the inverse of a dense
    n × n matrix (``scipy.linalg.inv``, the residual rail's per-step operator) and its
    product with n × ``real_columns``. The factored route (``factored = (n_q, k, ρ)``): P
    (n_q × n_q) on k columns and the inverse of the n − n_q block, and the product timed
    as the dense one times ρ, the factored route's flops per column over the dense one's
    (the product stands for all of a column's work in :data:`PRODUCTS_PER_STEP`)."""
    import scipy.linalg as sla

    rng = np.random.default_rng(0)
    a = rng.standard_normal((n, n)) + n * np.eye(n)
    b = rng.standard_normal((n, max(real_columns, 1)))
    t_prod = _best(lambda: a @ b)
    if factored is None:
        return _best(lambda: sla.inv(a, check_finite=False)), t_prod
    nq, k, ratio = factored
    ne = n - nq
    e = rng.standard_normal((ne, ne)) + max(ne, 1) * np.eye(ne)
    p = a[:nq, :nq]
    t_op = _best(lambda: p @ b[:nq, :k]) + _best(lambda: sla.inv(e, check_finite=False))
    return t_op, ratio * t_prod


def synthesis_time(case: Case, structure: Structure, steps: int, workers: int) -> float:
    """MCM: the time, s, to synthesise the samples' track profiles (the largest part of a
    sample's excitation): three FFTs (r, r', r'') per component and sample on the samples'
    profile grid (:func:`vbipem.excitation.samples.profile_grid`), one FFT timed here at the
    grid's length."""
    a = case.analysis
    if a.method != "mcm" or "track" not in a.sources or not case.train.cars:
        return 0.0
    irr = case.track.irregularity
    kin = Kinematics.from_case(case, structure.x_supports).with_window(case)
    t0 = kin.t_start_s
    _, h, n_x = profile_grid(
        np.asarray(kin.x_w0), kin.speed_m_s, t0, t0 + steps * a.dt_s, irr.wavelength_m[0]
    )
    _, _, n_fft = series_grid(band_from_wavelengths(*irr.wavelength_m), h, DEFAULT_N_TERMS, n_x)
    row = np.ones(n_fft, dtype=np.complex128)
    per_fft = _best(lambda: np.fft.ifft(row))
    return per_fft * 3 * len(irr.components) * a.samples / max(workers, 1)


def _rail_cut_on_hz(case: Case) -> float:
    """The rails' lowest cut-on √(k_f / (s m)) / 2π over the lateral and vertical fasteners,
    Hz: the residual rail's bridge basis stops below the structure's lowest rail mode, just
    under it (D-49)."""
    tr = case.track
    k = min(tr.fastener_lateral_stiffness_n_m, tr.fastener_vertical_stiffness_n_m)
    return math.sqrt(k / (tr.fastener_spacing_m * tr.rail_mass_per_length_kg_m)) / (2 * math.pi)


def count_basis(case: Case, structure: Structure) -> tuple[int, float | None]:
    """The modes of the case's basis (counted, not solved) and the band they fill, Hz."""
    a = case.analysis
    residual = a.effective_rail_model == "residual" and bool(case.train.cars)
    band = a.mode_band_hz
    # the residual rail's basis stops at the rails' lowest mode, a hair below the cut-on
    top = 0.99 * _rail_cut_on_hz(case) if residual else math.inf
    cap = a.mode_cap(structure.n_free)
    if band is None:
        below_top = count_modes_below(structure, top) if math.isfinite(top) else cap
        return min(cap, below_top), None
    f = min(band, top)
    return min(cap, count_modes_below(structure, f)), f


def _damping_floor(structure: Structure, high: float) -> float:
    """A floor of the lightest Rayleigh damping a₀/(2ω) + a₁ω/2 at modes below ``high``
    rad/s: its minimum √(a₀a₁) at ω = √(a₀/a₁) where that is below ``high``."""
    a0, a1 = structure.rayleigh
    if a0 <= 0 or a1 <= 0:
        return max(a0 / (2 * high) + a1 * high / 2, 0.0)
    w = math.sqrt(a0 / a1)
    return math.sqrt(a0 * a1) if w <= high else a0 / (2 * high) + a1 * high / 2


def column_counts(case: Case, structure: Structure, window_s: float) -> tuple[dict[str, int], bool]:
    """PEM columns per source block (track: one per irregularity component; seismic: one
    per ground-motion component) and whether they are a floor (``"auto"``)."""
    a = case.analysis
    out: dict[str, int] = {}
    if a.method != "pem":
        return out, False
    track = "track" in a.sources and bool(case.train.cars)
    seismic = "seismic" in a.sources and case.seismic.intensity != "0"
    n = a.n_frequencies
    comps = list(case.track.irregularity.components)
    dirs = 2 if case.seismic.direction == "lateral+vertical" else 1
    if track:
        lo, hi = track_band_rad_s(case)
        if n == "rule":
            kin = Kinematics.from_case(case, structure.x_supports).with_window(case)
            x = np.asarray(kin.x_w0, dtype=np.float64)
            lag = float(np.ptp(x)) / kin.speed_m_s if x.size > 1 else 0.0
            rule = SourceRule(
                "track", lo, hi, lag, _damping_floor(structure, hi), window_s + case.run_in_s,
                a.track_grid, lag_crossover(lag),
            )  # fmt: skip
            per = rule.count()
        else:
            per = int(frequency_count_estimate(n, (lo, hi)))
        out.update({f"track_{c}": per for c in comps})
    if seismic:
        lo, hi = case.seismic.band_rad_s
        if n == "rule":
            lag = seismic_lag_span_s(case, structure.x_supports)
            rule = SourceRule(
                "seismic", lo, hi, lag, _damping_floor(structure, hi), window_s, "hybrid",
                lag_crossover(lag),
            )  # fmt: skip
            per = rule.count()
        else:
            per = int(frequency_count_estimate(n, (lo, hi)))
        out["seismic"] = per * dirs
    return out, n == "auto"


def estimate_run(case: Case, *, measure: bool = True) -> RunSize:
    """The sizes of a run of ``case`` and the estimates of its time and memory; ``measure``
    times the step's kernels here (else the project machine's rate, 40 GFLOP/s)."""
    t0 = time.perf_counter()
    structure = build_structure(case, part="structure")
    n_modes, band = count_basis(case, structure)
    t_count = time.perf_counter() - t0
    size = analysis_size(case)
    a = case.analysis
    n_cars = len(case.train.cars)
    n_ws = 4 * n_cars
    residual = a.effective_rail_model == "residual" and n_ws > 0
    order = residual_order(case) if residual else 0
    n_z = 3 * n_ws * order
    n_v = 15 * n_cars
    n = n_modes + n_v + n_z
    window = size.window_s
    columns, floor = column_counts(case, structure, window)
    m = sum(columns.values()) + (1 if columns else 0)  # the self-weight column
    if a.method == "mcm":  # a block of samples per worker at a time, real
        m = MCM_BLOCK * max(1, min(resolve_workers(a.workers), a.samples)) // 2
    workers = max(1, min(resolve_workers(a.workers), max(m, 1)))
    steps = int(size.time_steps)
    track_on = "track" in a.sources and bool(case.train.cars)
    run_in = round(case.run_in_s / a.dt_s) if track_on else 0
    real_cols = 2 * math.ceil(m / workers)
    fact = _factored(case, structure, (n_modes, n_v, n_z, 3 * n_ws), real_cols, residual)
    if measure:
        t_inv, t_prod = kernel_times(n, real_cols, fact)
    elif fact is None:
        t_inv, t_prod = 2.0 * n**3 / 40e9, 2.0 * n * n * real_cols / 40e9
    else:
        t_inv = 2.0 * (n_modes**2 * fact[1] + (n - n_modes) ** 3) / 40e9
        t_prod = fact[2] * 2.0 * n * n * real_cols / 40e9
    share = workers if residual and workers > 1 and a.method == "pem" else 1
    step_s = (t_inv + RESIDUAL_S_PER_WHEELSET * n_ws) / share
    step_s += PRODUCTS_PER_STEP * t_prod + STEP_FIXED_S
    rail_dofs = int(np.count_nonzero(structure.dof_part == _rail_part()))
    build_s = t_count + RUN_FIXED_S + EIGEN_S_PER_DOF_MODE * structure.n_free * n_modes
    if residual:
        nodes = structure.rail_x.size
        build_s += (
            BAND_S_PER_NODE_DOF * order * nodes * structure.n_free / min(workers, usable_cores())
        )
    sizes = (n_modes, n, m, workers, steps, order, rail_dofs)
    memory = _memory_bytes(case, structure, sizes, factored=fact is not None)
    synthesis = synthesis_time(case, structure, steps, workers) if measure else 0.0
    return RunSize(
        method=a.method,
        samples=int(a.samples) if a.method == "mcm" else 0,
        passes=math.ceil(a.samples / (MCM_BLOCK * workers)) if a.method == "mcm" else 1,
        spans=case.bridge.span_count,
        structure_dofs=int(structure.n_free),
        n_modes=int(n_modes),
        band_hz=band,
        vehicle_dofs=n_v,
        residual_coordinates=n_z,
        operator_size=n,
        columns=columns,
        columns_floor=floor,
        steps=steps,
        run_in_steps=max(run_in, 0),
        workers=workers,
        route="dense" if fact is None else "factored",
        kernel_inverse_s=t_inv,
        kernel_product_s=t_prod,
        build_s=build_s,
        step_s=step_s,
        memory_bytes=memory,
        machine_memory_bytes=machine_memory_bytes(),
        synthesis_s=synthesis,
    )


def _factored(
    case: Case, structure: Structure, sizes: tuple[int, int, int, int], columns: int, residual: bool
) -> tuple[int, int, float] | None:
    """The route the run's step takes (:mod:`vbipem.solvers.integration.factored`, by its flop
    count,
    P taken dense: the native damping couples every mode): None for the dense one, else
    (n_q, the columns P meets per step: 2 r + n_z on the residual rail, 0 on the modal, and
    the factored route's flops per column over the dense route's)."""
    from vbipem.response.relative import relative_row_count
    from vbipem.solvers.integration import factored as fac

    nq, nv, nz, r = sizes
    if r == 0 or case.analysis.effective_contact != "perfect":  # the general path
        return None
    no = sum(structure.deck_rows(d).shape[0] for d in "yz") + relative_row_count(
        case.bridge.span_count
    )

    def flops(m: int) -> tuple[float, float]:
        if residual:
            return fac.residual_flops(nq, nv + nz, nz, r, no, m, nq)
        return fac.modal_flops(nq, nv, r, no, m, nq)

    if not fac.choose(flops(columns)):
        return None
    (d0, f0), (d1, f1) = flops(0), flops(1)
    return nq, (2 * r + nz if residual else 0), (f1 - f0) / (d1 - d0)


def _rail_part() -> int:
    from vbipem.structure.mesh import PART_RAIL

    return int(PART_RAIL)


def _memory_bytes(
    case: Case,
    structure: Structure,
    sizes: tuple[int, int, int, int, int, int, int],
    factored: bool = False,
) -> float:
    """The arrays a run holds at its peak, bytes (module docstring); ``sizes``: the modes,
    the operator's size, the columns, workers, steps, residual order and rail DOFs;
    ``factored``: the step's route (:mod:`vbipem.solvers.integration.factored`) forms no
    n × n arrays."""
    n_modes, n, m, workers, steps, order, rail_dofs = sizes
    n_free = structure.n_free
    modal = 8.0 * n_free * n_modes * 2  # Φ and the structure's products with it
    quasi_static = 8.0 * n_free * structure.n_ground
    band = 0.0
    if order:
        nodes = rail_dofs / 8.0
        width = int(np.ceil(6.0 / float(np.min(np.diff(structure.rail_x))))) + 2
        band = 8.0 * nodes * (2 * width + 1) * 64 * (3 + 4 * (order - 1))
        band += 8.0 * n_free * n_modes  # K⁻¹ C Φ
    n_spans = case.bridge.span_count
    n_out = 4 * n_spans + 2 * len(case.train.cars) + 4 * 4 * len(case.train.cars)
    # the operator, its inverse, the products of a step; factored: P (twice while it is
    # formed) and the pieces of n_q × (n − n_q) and n_q × r
    per_worker = 8.0 * 6 * n * n
    if factored:
        per_worker = 8.0 * (2 * n_modes**2 + 8 * n_modes * (n - n_modes))
    per_worker += 16.0 * 8 * (n + n_out) * math.ceil(max(m, 1) / workers)  # states, outputs
    per_worker += 8.0 * 3 * 4 * steps * n_out  # λ0, λ1, λ2 per source block, output, time
    total = modal + quasi_static + band + workers * per_worker
    return BASE_BYTES + MEMORY_FACTOR * total


def check_fits(size: RunSize) -> None:
    """Refuse a run whose memory estimate exceeds the machine's available memory: a
    :class:`CaseError` with the estimate, naming the key that drives it."""
    if size.memory_bytes <= size.machine_memory_bytes:
        return
    key = "analysis.n_modes" if size.n_modes > 0.5 * size.operator_size else "analysis.workers"
    raise CaseError(
        f"the run would need about {_gib(size.memory_bytes)}, more than the "
        f"{_gib(size.machine_memory_bytes)} available on this machine ({size.n_modes} modes, "
        f"operator {size.operator_size}, {size.n_columns} columns, {size.steps:,} steps, "
        f"{size.workers} worker(s)): reduce {key}, the band (analysis.max_mode_frequency_hz) "
        "or bridge.n_spans",
        key=key,
    )

"""One deterministic time history of the coupled system under a recorded accelerogram.

The record is the ground acceleration of every support, reached at its own arrival time
along the wave's path (wave passage at ``seismic.v_app_m_s``, ``seismic.propagation``,
``seismic.start_s`` at the first support reached, decisions.md D-36); velocity and
displacement are its baseline-corrected integrals (:func:`vbipem.excitation.record.
record_support_motion`, D-140). With the track source and a train, the irregularity is one
sample: that of Monte-Carlo sample 0 of ``analysis.seed``. The history runs through the
engine and integrator of PEM and MCM (:func:`vbipem.solvers.drivers.deterministic.simulate`) and
is written in the result schema with values instead of standard deviations
(``statistic = "value"``), plus the running-safety indices' peaks (D-142).
"""

from __future__ import annotations

import logging
import math
import time as _time
from collections.abc import Callable
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from vbipem.config import Case
from vbipem.coupling.directions import seismic_directions
from vbipem.coupling.system import CoupledSystem, with_case
from vbipem.errors import CaseError
from vbipem.excitation.record import Record, record_support_motion
from vbipem.kinematics import analysis_end, analysis_start
from vbipem.response.first_passage import lateral_force_limit
from vbipem.response.outputs import DIRECT_SD, OFFLOAD_FACTOR_NAME, OUTPUTS, offload_factor
from vbipem.response.results import on_bridge_intervals, result_attrs, result_coordinates
from vbipem.solvers.blocks.source_blocks import wave_path
from vbipem.solvers.columns.engine import time_grid
from vbipem.solvers.drivers.deterministic import GroundHistories, TrackProfiles, simulate
from vbipem.solvers.drivers.mcm import _ground_grid, sample_block, sample_rngs
from vbipem.solvers.integration.modal_trapezoid import prepare, prepared_system

log = logging.getLogger(__name__)

Array = NDArray[np.float64]

#: relative slack when the record's Nyquist frequency is compared with the seismic band
_BAND_SLACK = 1e-9


def support_arrivals(case: Case, x_supports: Array) -> Array:
    """Time the wave reaches every support, s: ``seismic.start_s`` at the first support it
    meets, then (ξ_j − ξ_1)/V_app later along its path ξ (:func:`wave_path`; 0 lag for
    V_app = ∞)."""
    xi, start = wave_path(case, x_supports)
    v_app = case.seismic.v_app_m_s
    lags = np.zeros(xi.size) if math.isinf(v_app) else (xi - xi[0]) / v_app
    return np.asarray(start + lags, dtype=np.float64)


def check_record_case(case: Case, record: Record) -> None:
    """Refuse what a single record cannot drive (CaseError naming the key or the file)."""
    s = case.seismic
    if "seismic" not in case.analysis.sources:
        raise CaseError(
            f"analysis.sources = {list(case.analysis.sources)!r}: a record is a seismic input; "
            "add seismic",
            "analysis.sources",
        )
    if s.intensity == "0":
        raise CaseError(
            "seismic.intensity = '0' means no earthquake, which contradicts a record (the "
            "record sets the level; leave the intensity at any other value)",
            "seismic.intensity",
        )
    if s.direction == "lateral+vertical":
        raise CaseError(
            "seismic.direction = 'lateral+vertical': one record is one component; set "
            "seismic.direction to lateral or vertical",
            "seismic.direction",
        )
    if s.coherency != "wave_passage":
        raise CaseError(
            f"seismic.coherency = {s.coherency!r}: a record is one motion, delayed along the "
            "bridge (wave passage); loss of coherency needs a random field (vbipem run)",
            "seismic.coherency",
        )
    nyquist = math.pi / record.dt
    hi = float(s.band_rad_s[1])
    if nyquist < hi * (1.0 - _BAND_SLACK):
        raise CaseError(
            f"record {record.path}: its time step {record.dt:g} s resolves frequencies up to "
            f"π/dt = {nyquist:.4g} rad/s, below the seismic band's upper end "
            f"seismic.band_rad_s = {hi:.4g} rad/s; give a finer record or set "
            f"seismic.band_rad_s = [{float(s.band_rad_s[0]):.4g}, {nyquist:.4g}]",
            "record",
        )


def history_case(case: Case, record: Record) -> Case:
    """The case as the history runs it: without a train and without ``analysis.t_end_s``
    the window ends with the record at the first support it reaches (D-141)."""
    if case.train.cars or case.analysis.t_end_s is not None:
        return case
    end = float(case.seismic.start_s) + record.end_s
    dt = case.analysis.dt_s
    return case.with_overrides({"analysis.t_end_s": math.floor(end / dt + 1e-9) * dt})


def check_window(case: Case, record: Record, end: float | None = None) -> None:
    """Refuse a record that ends, at the first support it reaches (``seismic.start_s``),
    before the analysis window does (``end``: the last time of the grid; default that of
    the case's own window, known before the model is built)."""
    if end is None:
        dt = case.analysis.dt_s
        t_first = analysis_start(case)
        n_steps = max(1, math.ceil((analysis_end(case) - t_first) / dt - 1e-9))
        end = t_first + n_steps * dt
    first = float(case.seismic.start_s)
    covered = first + record.end_s
    if end > covered + 1e-9 * max(1.0, abs(end)):
        raise CaseError(
            f"record {record.path} lasts {record.end_s:.4g} s: at the first support it "
            f"reaches (t = {first:.4g} s) it ends at t = {covered:.4g} s, before "
            f"the analysis window ends at t = {end:.4g} s; give a longer record or set "
            f"analysis.t_end_s <= {covered:.4g}",
            "record",
        )


def ground_block(
    case: Case, system: CoupledSystem, record: Record, times: Array
) -> GroundHistories:
    """The record at every support (arrival :func:`support_arrivals`) as an engine block, on
    the window extended past its end where the approach ground needs it (D-36)."""
    arrivals = support_arrivals(case, system.structure.x_supports)
    check_window(case, record, float(times[-1]))
    grid = _ground_grid(case, times)
    ratio = case.analysis.dt_s / record.dt
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
        log.info(
            "record step %g s does not divide the analysis step %g s: the record is resampled "
            "(its acceleration linear between samples, D-140)",
            record.dt,
            case.analysis.dt_s,
        )
    d, v, a = record_support_motion(record, arrivals, grid)
    dirs = seismic_directions(case)
    dt = float(times[1] - times[0])
    return GroundHistories(
        dt, d[:, :, None], v[:, :, None], a[:, :, None], directions=dirs, t0=float(times[0])
    )


def track_block(case: Case, system: CoupledSystem, times: Array) -> TrackProfiles | None:
    """The irregularity of Monte-Carlo sample 0 of ``analysis.seed`` (the same profiles
    :func:`vbipem.solvers.drivers.mcm.mcm_driver` draws for its first sample), or ``None`` without
    the track source or a train."""
    if "track" not in case.analysis.sources or not system.n_wheelsets:
        return None
    blk = sample_block(case, system, times, sample_rngs(case.analysis.seed, 1))
    return next((b for b in blk.blocks if isinstance(b, TrackProfiles)), None)


def history_driver(
    case: Case,
    record: Record,
    system: CoupledSystem | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> xr.Dataset:
    """Time histories of every output under ``record`` (and one irregularity sample).

    ``progress(i, n)`` follows the time steps integrated (the run-in's included).

    Returns
    -------
    xarray.Dataset
        The result schema's variables as values (time, span/pier/car/wheelset;
        ``statistic = "value"``), the per-wheel loads, the running-safety peaks
        (:func:`safety_peaks`) and the global attributes of a result file with
        ``method = "history"`` and the record's file, units, scale, step and length.
    """
    t_start = _time.perf_counter()
    check_record_case(case, record)
    run = history_case(case, record)
    check_window(run, record)
    if system is None:
        sys_ = prepared_system(run, with_seismic=True)
    else:
        sys_ = with_case(prepare(system, run.analysis.dt_s), run)
    times = time_grid(sys_)
    ground = ground_block(run, sys_, record, times)
    track = track_block(run, sys_, times)
    log.info(
        "history: record %s (%d samples of %g s, peak %.4g m/s²), %d time steps%s",
        record.path,
        record.n,
        record.dt,
        record.pga,
        times.size - 1,
        ", one irregularity sample" if track is not None else "",
    )
    raw = simulate(run, track, ground, system=sys_, times=times, steps=progress).isel(run=0)
    ds = history_dataset(run, sys_, times, raw, record, track is not None)
    ds.attrs["wall_time_s"] = _time.perf_counter() - t_start
    return ds


def history_dataset(
    case: Case,
    system: CoupledSystem,
    times: Array,
    raw: xr.Dataset,
    record: Record,
    with_track: bool,
) -> xr.Dataset:
    """The result file of a history from :func:`simulate`'s output (one run)."""
    nw = system.n_wheelsets
    pbar = np.asarray(system.train.P_bar if nw else np.zeros(0), dtype=np.float64)
    data: dict[str, Any] = {}
    for name in (*DIRECT_SD, "wheel_left_load", "wheel_right_load"):
        dim, units, long = OUTPUTS[name]
        data[name] = (
            ("time", dim),
            np.asarray(raw[name].transpose("time", ...).values),
            {"units": units, "long_name": long, "statistic": "value"},
        )
    pl = data["wheel_left_load"][1]
    pr = data["wheel_right_load"][1]
    offload = offload_factor(-pl, -pr, pbar)
    data["offload_factor"] = (
        ("time", "wheelset"),
        offload,
        {
            "units": "1",
            "long_name": f"{OFFLOAD_FACTOR_NAME}: unloading (P̄ − P)/P̄ of the more unloaded wheel",
            "statistic": "value",
        },
    )
    data["static_wheel_load"] = (
        ("wheelset",),
        pbar,
        {"units": "N", "long_name": "mean static wheel load P̄ of the wheelset"},
    )
    data.update(on_bridge_intervals(system, len(case.train.cars)))
    data.update(safety_peaks(case, times, offload, data["wheel_lateral_force"][1], pbar))
    sources = ["seismic", *(["track"] if with_track else [])]
    coords = result_coordinates(case, times, nw, [])
    coords.pop("source")
    attrs = result_attrs(case, system, "history", {})
    attrs.update(
        {
            "sources": ",".join(sources),
            # the record sets the level; the case's intensity is not used (D-143)
            "intensity": "record",
            "title": f"vbipem time history under record {record.path}",
            "record_file": record.path,
            "record_format": record.format,
            "record_units": record.units,
            "record_scale": record.scale,
            "record_dt_s": record.dt,
            "record_npts": record.n,
            "record_duration_s": record.end_s,
            "record_pga_m_s2": record.pga,
            "baseline_correction": "D-140",
        }
    )
    if with_track:
        attrs["seed"] = case.analysis.seed
        attrs["track_sample"] = 0
    lift = float(np.max(offload)) if offload.size else 0.0
    if lift > 1.0:
        msg = (
            f"a wheel unloads by {lift:.2f} of its static load: it would leave the rail, "
            "which the linear contact model does not let it do; the history is outside "
            "the model's validity there"
        )
        log.warning(msg)
        attrs["warnings"] = f"{attrs['warnings']}; {msg}" if "warnings" in attrs else msg
    return xr.Dataset(data, coords=coords, attrs=attrs)


def safety_peaks(
    case: Case, times: Array, offload: Array, lateral: Array, pbar: Array
) -> dict[str, Any]:
    """Peaks over the window of the running-safety indices per wheelset (D-142): the offload
    factor (unloading, one-sided), |Q|/P̄ (the derailment quotient linearised about the
    static load, as the first-passage check) and |H| against a + b·P0, with the times."""
    sp = case.safety
    out: dict[str, Any] = {}
    if pbar.size:
        q_over_p = np.abs(lateral) / pbar[None, :]
        h_abs = np.abs(lateral)
    else:
        q_over_p = h_abs = np.zeros((times.size, 0))
    items = (
        (
            "offload_factor",
            offload,
            "1",
            "offload factor (unloading of either wheel)",
            sp.offload_limit,
        ),
        ("derailment_quotient", q_over_p, "1", "derailment quotient |Q|/P̄", sp.derailment_limit),
        ("lateral_force", h_abs, "N", "wheelset lateral force |H|", None),
    )
    for name, arr, units, text, limit in items:
        k = np.argmax(arr, axis=0) if arr.shape[1] else np.zeros(0, dtype=np.intp)
        peak = arr[k, np.arange(arr.shape[1])] if arr.shape[1] else np.zeros(0)
        attrs: dict[str, Any] = {
            "units": units,
            "long_name": f"peak over the analysis window of the {text}",
            "statistic": "peak",
        }
        if limit is not None:
            attrs["limit"] = limit
        out[f"{name}_peak"] = (("wheelset",), peak, attrs)
        out[f"{name}_peak_time"] = (
            ("wheelset",),
            times[k] if k.size else np.zeros(0),
            {"units": "s", "long_name": f"time of the peak {text}"},
        )
    out["lateral_force_limit"] = (
        ("wheelset",),
        lateral_force_limit(pbar, sp.lateral_force_a_kn, sp.lateral_force_b),
        {"units": "N", "long_name": "wheelset lateral force limit a + b P0 (P0 static axle load)"},
    )
    return out

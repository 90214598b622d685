"""The size of the analysis a case asks for, and the refusal of cases too large to run.

:func:`analysis_size` estimates from the case alone, before anything is built, the time
steps, the structure's degrees of freedom and a lower bound of the memory of a run;
:class:`~vbipem.config.Case` refuses a case beyond ``MAX_TIME_STEPS``,
``MAX_STRUCTURE_DOFS`` or ``MAX_MEMORY_BYTES`` with a message naming the key to change.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vbipem.config.case_view import CaseView
from vbipem.config.limits import (
    AUTO_PILOT_STEP,
    MAX_MEMORY_BYTES,
    MAX_STRUCTURE_DOFS,
    MAX_TIME_STEPS,
)
from vbipem.config.plausibility import _active_sources
from vbipem.errors import CaseError
from vbipem.kinematics import analysis_end, analysis_start


@dataclass(frozen=True)
class AnalysisSize:
    """Lower-bound estimates of what a run of a case integrates and holds in memory.

    The byte counts are of arrays that surely exist, at their smallest shape, so a case
    refused for its memory could not have run on a workstation. The structure DOFs are those of
    the beam nodes before the bearing constraints (≈ 1–2 % above the free DOFs).
    """

    #: the analysis window: t = 0 to the end of the analysis, s
    window_s: float
    #: integrated time steps, the run-in included where the track source is active
    time_steps: float
    #: rail degrees of freedom (2 rails × 4 DOFs per fastener node)
    rail_dofs: float
    #: girder and pier degrees of freedom (6 per node)
    bridge_dofs: float
    #: bytes: modal basis (structure DOFs × modes, float64)
    modal_bytes: float
    #: bytes: the dense coupled operator of one step ((modes + train DOFs)², float64)
    operator_bytes: float
    #: bytes: two state arrays of (system rows + outputs) × PEM columns, complex128
    column_bytes: float
    #: bytes: the variances per source, output and output time, float64
    result_bytes: float

    @property
    def structure_dofs(self) -> float:
        return self.rail_dofs + self.bridge_dofs

    @property
    def memory_bytes(self) -> float:
        return self.modal_bytes + self.operator_bytes + self.column_bytes + self.result_bytes


def analysis_window_s(case: CaseView) -> float:
    """Length of the analysis window (from its start, ≤ 0, to its end), s, as the engine
    computes it from the case alone.

    The end: ``analysis.t_end_s`` if set; else the time the last wheelset leaves the bridge
    (+ margin); with no train, the time the modulation of the last support falls below 1 %
    (+ margin). ``inf`` where the window is unbounded (a vanishing speed or decay rate). The
    start: :func:`vbipem.kinematics.analysis_start`.
    """
    return analysis_end(case) - analysis_start(case)


def frequency_count_estimate(n: int | str, band: tuple[float, float]) -> float:
    """Frequency nodes of one source: the count, or for ``"auto"`` and ``"rule"`` the pilot
    pass's least (the rule's count needs the modes' damping; this is an estimate)."""
    if n in ("auto", "rule"):
        if not 0.0 < band[0] < band[1]:  # a band that vanishes (a train at rest)
            return 2.0
        return math.log(band[1] / band[0]) / AUTO_PILOT_STEP
    return float(n)


def _track_band(case: CaseView) -> tuple[float, float]:
    """ω = V Ω over the irregularity's wavelength range, rad/s."""
    lo, hi = case.track.irregularity.wavelength_m
    v = case.train.speed_m_s
    return 2.0 * math.pi * v / hi, 2.0 * math.pi * v / lo


def band_modes_floor(case: CaseView) -> float:
    """A floor of the modes ``analysis.n_modes = "auto"`` keeps, from the case alone: the
    vertical and lateral bending modes below the band of each span as a simply supported
    Euler–Bernoulli girder, f_n = (n π / L)² √(EI / m) / 2π (the piers, the torsion and the
    rails add more: 60 against the 250 the paper case keeps). The size check's estimates are
    lower bounds; ``vbipem run --dry-run`` counts the modes exactly (D-262)."""
    band = case.analysis.mode_band_hz
    if band is None:
        return 1.0
    omega = 2.0 * math.pi * band
    br = case.bridge
    total = 0.0
    for i, length in enumerate(br.spans):
        g = br.girder_of_span(i)
        m = g.area_m2 * g.density_kg_m3
        for inertia in (g.vertical_inertia_m4, g.lateral_inertia_m4):
            k = (omega**2 * m / (g.elastic_modulus_pa * inertia)) ** 0.25
            total += math.floor(min(length * k / math.pi, 1e9))  # inf: a vanishing EI
    return max(total, 1.0)


def analysis_size(case: CaseView) -> AnalysisSize:
    """Lower-bound estimates of the time steps, structure size and memory of a run of ``case``.

    Mirrors the engine's window (:func:`analysis_window_s`), the rail nodes at the fasteners
    along both approaches and the bridge, girder and pier beam nodes, the modal basis, the
    dense operator of a step, the PEM columns (track: n_frequencies per irregularity
    component; seismic: n_frequencies per ground-motion component, one coherency vector;
    ``"auto"``: the least pilot pass) and
    the result variances (one per source, output and output time).
    """
    a = case.analysis
    dt = a.dt_s
    track_on, seismic_on = _active_sources(case)
    window = analysis_window_s(case)
    # as the engine's time grid: ceil(window / dt) output steps and round(run_in / dt) before
    raw = window / dt
    out_steps = float(max(1, math.ceil(raw - 1e-9))) if math.isfinite(raw) else raw
    run_in = float(round(case.run_in_s / dt)) if track_on else 0.0
    steps = out_steps + run_in

    br = case.bridge
    left, right = case.approach_lengths_m()
    rail_length = left + br.length_m + right
    rail_nodes = (
        rail_length / case.track.fastener_spacing_m * case.track.rail_elements_per_spacing + 1.0
    )
    rail_dofs = 2.0 * 4.0 * rail_nodes
    bridge_dofs = 6.0 * (
        br.span_count * (br.elements_per_span + 1) + (br.span_count - 1) * (br.pier.elements + 1)
    )
    dofs = rail_dofs + bridge_dofs

    n_cars = len(case.train.cars)
    n_wheelsets = 4 * n_cars
    n_modes = min(float(a.n_modes) if a.n_modes != "auto" else band_modes_floor(case), dofs)
    n_sys = n_modes + 15.0 * n_cars + 3.0 * n_wheelsets  # modal + car DOFs + contact rows
    n_out = 4.0 * br.span_count + 2.0 * n_cars + 4.0 * n_wheelsets
    columns = 0.0
    if a.method == "pem":
        if track_on:
            columns += frequency_count_estimate(a.n_frequencies, _track_band(case)) * len(
                case.track.irregularity.components
            )
        if seismic_on:
            n_dirs = 2 if case.seismic.direction == "lateral+vertical" else 1
            columns += frequency_count_estimate(a.n_frequencies, case.seismic.band_rad_s) * n_dirs
    n_sources = int(track_on) + int(seismic_on)
    return AnalysisSize(
        window_s=window,
        time_steps=steps,
        rail_dofs=rail_dofs,
        bridge_dofs=bridge_dofs,
        modal_bytes=8.0 * dofs * n_modes,
        operator_bytes=8.0 * n_sys * n_sys,
        column_bytes=2.0 * 16.0 * (n_sys + n_out) * columns,
        result_bytes=8.0 * (out_steps + 1.0) * n_out * n_sources,
    )


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB"


def _window_culprit(case: CaseView) -> tuple[str, str]:
    """The key (and its value, as text) to blame for too many time steps: ``analysis.dt_s``
    if the window is ordinary (its steps at the preset's 2 ms are within MAX_TIME_STEPS),
    else what makes the window long."""
    a = case.analysis
    dt_ref = 0.002
    if analysis_window_s(case) / dt_ref <= MAX_TIME_STEPS:
        return "analysis.dt_s", f"{a.dt_s:g}"
    if a.t_end_s is not None:
        return "analysis.t_end_s", f"{a.t_end_s:g}"
    if a.end_margin_s / dt_ref > MAX_TIME_STEPS:
        return "analysis.end_margin_s", f"{a.end_margin_s:g}"
    length = case.bridge.length_m
    tr = case.train
    if tr.cars:
        # the window is the distance the last wheelset travels to leave the bridge over V
        train_len = -min(case.wheelset_offsets_m())
        distances: dict[str, tuple[float, str]] = {
            "bridge.n_spans": (length, f"{case.bridge.span_count}"),
            "train.front_position_m": (max(-tr.front_position_m, 0.0), f"{tr.front_position_m:g}"),
            "train.cars": (train_len, f"{len(tr.cars)} cars"),
        }
        total = sum(d for d, _ in distances.values())
        if total / (210.0 / 3.6) / dt_ref <= MAX_TIME_STEPS:  # ordinary at the paper's speed
            return "train.speed_kmh", f"{tr.speed_kmh:g}"
        key = max(distances, key=lambda k: distances[k][0])
        return key, distances[key][1]
    s = case.seismic
    lag = 0.0 if math.isinf(s.v_app_m_s) else length / s.v_app_m_s
    terms: dict[str, tuple[float, str]] = {
        "seismic.v_app_m_s": (lag, f"{s.v_app_m_s:g}"),
        "seismic.start_s": (s.start_s, f"{s.start_s:g}"),
        "seismic.tc_s": (s.tc_s, f"{s.tc_s:g}"),
        "seismic.c": (math.log(100.0) / s.c, f"{s.c:g}"),
    }
    key = max(terms, key=lambda k: terms[k][0])
    return key, terms[key][1]


def _check_size(case: CaseView) -> None:
    """Refuse a case whose run would exceed the limits MAX_TIME_STEPS, MAX_STRUCTURE_DOFS or
    MAX_MEMORY_BYTES; the CaseError names the key to reduce."""
    s = analysis_size(case)
    a = case.analysis
    if not s.time_steps <= MAX_TIME_STEPS:  # also catches inf and nan
        key, value = _window_culprit(case)
        if key == "analysis.dt_s":
            fix = "raise analysis.dt_s"
        else:
            fix = f"change {key}={value}, which makes the window long, or raise analysis.dt_s"
        raise CaseError(
            f"analysis.dt_s={a.dt_s:g} s over an analysis window of {s.window_s:.4g} s "
            f"(+ analysis.run_in_s={case.run_in_s:.4g} s) gives {s.time_steps:.3g} time steps, "
            f"more than {MAX_TIME_STEPS:,}: {fix}",
            key=key,
        )
    if not s.structure_dofs <= MAX_STRUCTURE_DOFS:
        br = case.bridge
        left, right = case.approach_lengths_m()
        if s.rail_dofs >= s.bridge_dofs:
            key = "track.fastener_spacing_m"
            what = (
                f"{left + br.length_m + right:.4g} m of rail (approaches {left:.4g} m and "
                f"{right:.4g} m) at track.fastener_spacing_m="
                f"{case.track.fastener_spacing_m:g} m"
            )
            fix = (
                "raise track.fastener_spacing_m or shorten the rail (bridge.n_spans, "
                "bridge.span_m, the approaches: train.speed_kmh, analysis.run_in_s, "
                "train.front_position_m, the train length)"
            )
        else:
            key = "bridge.elements_per_span"
            what = (
                f"bridge.n_spans={br.span_count} × bridge.elements_per_span="
                f"{br.elements_per_span} girder elements and "
                f"bridge.pier.elements={br.pier.elements} per pier"
            )
            fix = "reduce bridge.elements_per_span, bridge.pier.elements or bridge.n_spans"
        raise CaseError(
            f"the structure would have {s.structure_dofs:.3g} degrees of freedom ({what}), "
            f"more than {MAX_STRUCTURE_DOFS:,}: {fix}",
            key=key,
        )
    if not s.memory_bytes <= MAX_MEMORY_BYTES:
        parts: dict[str, tuple[float, str, object]] = {
            "modal basis": (s.modal_bytes, "analysis.n_modes", a.n_modes),
            "step operator": (s.operator_bytes, "analysis.n_modes", a.n_modes),
            "PEM columns": (s.column_bytes, "analysis.n_frequencies", a.n_frequencies),
            "results": (s.result_bytes, "analysis.dt_s", a.dt_s),
        }
        worst = max(parts, key=lambda k: parts[k][0])
        _, mem_key, mem_value = parts[worst]
        shares = ", ".join(f"{k} {_gib(v[0])}" for k, v in parts.items())
        raise CaseError(
            f"the run would need at least {_gib(s.memory_bytes)} ({shares}), more than "
            f"{_gib(MAX_MEMORY_BYTES)}; the largest part is the {worst}: "
            f"{'raise' if mem_key == 'analysis.dt_s' else 'reduce'} {mem_key}={mem_value}",
            key=mem_key,
        )

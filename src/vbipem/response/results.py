"""Result datasets in the schema of docs/result-files.md."""

from __future__ import annotations

import json
import logging
import math
import re
from collections.abc import Sequence
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from vbipem._version import __version__
from vbipem.config import (
    Case,
    case_display_name,
    case_overrides,
    case_preset,
    described_case,
    effective_sources,
    plausibility_warnings,
)
from vbipem.coupling.system import CoupledSystem
from vbipem.response.on_bridge import (
    bridge_entry_exit_times,
    car_entry_exit_times,
    on_bridge_maxima,
)
from vbipem.response.outputs import (
    DIRECT_SD,
    OFFLOAD_FACTOR_NAME,
    OUTPUTS,
    OutputLayout,
    offload_factor,
    on_bridge_interval_names,
    output_layout,
)
from vbipem.structure.mesh import support_x
from vbipem.vehicle.creep import case_critical_speeds

log = logging.getLogger(__name__)

Array = NDArray[np.float64]

#: global attribute ``coordinate_system``: units and axes of every result
COORDINATE_SYSTEM = "SI units; x along track, y lateral (left), z up"

_FACTOR = re.compile(r"([A-Za-z_]+)(?:\^|\*\*)?([+-]?\d+)?")


def unit_power(unit: str, exponent: int) -> str:
    """``unit`` raised to an integer power, as a UDUNITS-2 product of symbols.

    ``unit`` is a space-separated product of symbols with optional integer exponents
    (``"m s-2"``, ``"N"``, ``"rad s-1"``) or ``"1"``; equal symbols are merged, the first
    occurrence fixing the order, and a dimensionless result is ``"1"``::

        unit_power("m s-2", 2) == "m2 s-4"
        unit_power("N", 2) == "N2"
        unit_power("1", 2) == "1"
    """
    powers: dict[str, int] = {}
    for token in unit.split():
        if token == "1":
            continue
        m = _FACTOR.fullmatch(token)
        if m is None:
            raise ValueError(f"unit {unit!r}: {token!r} is not a symbol with an integer exponent")
        sym, exp = m.group(1), int(m.group(2) or 1)
        powers[sym] = powers.get(sym, 0) + exp * exponent
    parts = [sym if e == 1 else f"{sym}{e}" for sym, e in powers.items() if e != 0]
    return " ".join(parts) or "1"


def unit_product(*units: str) -> str:
    """The product of several units, each normalised by :func:`unit_power`; the factors keep
    their own symbols (``unit_product("m2 s-4", "rad s-1") == "m2 s-4 rad s-1"``, a variance
    times an angular frequency) and ``"1"`` factors drop out."""
    parts = [u for u in (unit_power(x, 1) for x in units) if u != "1"]
    return " ".join(parts) or "1"


def variance_units(units: str) -> str:
    """Units of the variance of a quantity in ``units``."""
    return unit_power(units, 2)


def moment_units(units: str, order: int) -> str:
    """Units of the spectral moment λ_order = ∫ ω^order S(ω) dω of a quantity in ``units``
    (ω in rad s-1): ``moment_units("m s-2", 2) == "m2 s-4 rad2 s-2"``."""
    return unit_product(variance_units(units), unit_power("rad s-1", order))


def sd_long_name(name: str) -> str:
    """``long_name`` of the SD variable of output ``name`` (``OUTPUTS``): "standard deviation
    of bridge lateral acceleration at span midpoint"."""
    return f"standard deviation of {quantity_name(name)}"


def quantity_name(name: str) -> str:
    """What output ``name`` of ``OUTPUTS`` is, in words (bridge outputs say so)."""
    long = OUTPUTS[name][2]
    return f"bridge {long}" if name.startswith("bridge_") else long


def build_dataset(
    case: Case,
    system: CoupledSystem,
    times: Array,
    sources: list[str],
    variance: Array,
    moments: Array | None,
    method: str,
    extra_attrs: dict[str, Any],
    layout: OutputLayout | None = None,
) -> xr.Dataset:
    """Assemble the result Dataset (docs/result-files.md): SDs, per-source variances and
    moments, the times each wheelset and car is on the bridge and the SD maxima over them.

    Parameters
    ----------
    variance
        (n_sources, n_t, n_out) variance of every output per source (Eq. 53 sums them).
    moments
        (3, n_sources, n_t, n_out) spectral moments λ0, λ1, λ2 (PEM) or None (MCM).
    """
    nw = system.n_wheelsets
    lay = layout or output_layout(
        case.bridge.span_count, len(case.train.cars), nw, n_points=len(case.outputs.bridge_points_m)
    )
    total = variance.sum(axis=0) if sources else np.zeros((times.size, lay.size))
    sd = np.sqrt(np.maximum(total, 0.0))
    pbar = system.train.P_bar if nw else np.zeros(0)
    data = {
        **_sd_variables(sd, lay, pbar),
        **_variance_variables(variance, moments, lay),
        **on_bridge_intervals(system, len(case.train.cars)),
    }
    coords = result_coordinates(case, times, nw, sources)
    if system.structure.pier_top_raw is not None:  # an imported bridge: its own piers
        dim, _, attrs_h = coords["pier_height_m"]
        coords["pier_height_m"] = (dim, system.structure.pier_heights, attrs_h)
    attrs = result_attrs(case, system, method, extra_attrs)
    attrs.update(contact_validity(data["offload_factor"][1], attrs.get("warnings")))
    if system.contact == "creep":
        attrs.update(creep_validity(case, attrs.get("warnings")))
    ds = xr.Dataset(data, coords=coords, attrs=attrs)
    return ds.assign(on_bridge_maxima(ds))


#: the linear contact holds while P(ΔP > P̄) (a wheel unloaded beyond its static load) stays
#: below this at every time and wheelset (decisions.md D-41)
UNLOADING_PROBABILITY_LIMIT = 1e-3


def contact_validity(offload_sd: Array, warnings: str | None = None) -> dict[str, Any]:
    """The attributes that say whether the linear (never separating) contact holds: the
    largest probability that a wheel's dynamic unloading exceeds its static load, Φ(−1/σ)
    for the Gaussian offload factor of SD σ (its largest over time and wheelsets), and, above
    :data:`UNLOADING_PROBABILITY_LIMIT`, a warning (also logged)."""
    sig = float(np.max(offload_sd)) if np.size(offload_sd) else 0.0
    prob = 0.5 * math.erfc(1.0 / (sig * math.sqrt(2.0))) if sig > 0 else 0.0
    out: dict[str, Any] = {"max_wheel_unloading_probability": prob}
    if prob > UNLOADING_PROBABILITY_LIMIT:
        msg = (
            f"wheels unload: the offload-factor SD reaches {sig:.3f}, so a wheel's dynamic "
            f"unloading exceeds its static load with probability {prob:.1e} (> "
            f"{UNLOADING_PROBABILITY_LIMIT:g}); the linear contact model, which never lets a "
            "wheel leave the rail, is outside its validity there"
        )
        log.warning(msg)
        out["warnings"] = f"{warnings}; {msg}" if warnings else msg
    return out


def creep_validity(case: Case, warnings: str | None = None) -> dict[str, Any]:
    """contact "creep": the attributes that say whether the train runs below the linear
    critical speed of every car type (vbipem.vehicle.creep.case_critical_speeds, D-204):
    ``creep_critical_speed_kmh`` (the lowest), and above it a warning (also logged) that
    marks the SDs invalid (``sd_valid = 0``): a linear model above its critical speed has a
    growing mode and no stationary response."""
    speeds = case_critical_speeds(case)
    if not speeds:  # no train
        return {}
    name = min(speeds, key=lambda k: speeds[k])
    vc = speeds[name]
    out: dict[str, Any] = {"creep_critical_speed_kmh": vc * 3.6 if math.isfinite(vc) else np.inf}
    if case.train.speed_m_s >= vc:
        msg = (
            f"the train runs at {case.train.speed_kmh:g} km/h, above the linear critical speed "
            f"{vc * 3.6:.0f} km/h of car type {name!r} on creep (analysis.contact = "
            '"creep"): the hunting mode grows, the SDs of this run are not valid'
        )
        log.warning(msg)
        out["warnings"] = f"{warnings}; {msg}" if warnings else msg
        out["sd_valid"] = 0
    else:
        out["sd_valid"] = 1
    return out


def _layout_coordinates(case: Case) -> dict[str, Any]:
    """Where each span, pier and deck output point is: the span's start x, length and
    midpoint x, the pier's x and height, the point's x (non-index coordinates on the
    ``span``, ``pier`` and ``point`` dimensions)."""
    br = case.bridge
    xs = support_x(case)
    lengths = np.diff(xs)
    mid = 0.5 * (xs[:-1] + xs[1:])
    if br.uniform_span_m is not None:  # as the structure's span_midpoints
        mid = (np.arange(br.span_count) + 0.5) * br.uniform_span_m
    points = np.asarray(case.outputs.bridge_points_m, dtype=float)
    deck: dict[str, Any] = {}
    if points.size:  # the point dimension only where the case has deck output points
        deck = {
            "point": (
                "point",
                np.arange(1, points.size + 1),
                {"units": "1", "long_name": "deck output point number"},
            ),
            "bridge_point_x_m": (
                "point",
                points,
                {"units": "m", "long_name": "x of the deck output point"},
            ),
        }
    return {
        **deck,
        "span_start_m": ("span", xs[:-1], {"units": "m", "long_name": "x of the span's left end"}),
        "span_length_m": ("span", lengths, {"units": "m", "long_name": "span length"}),
        "span_midpoint_m": ("span", mid, {"units": "m", "long_name": "x of the span midpoint"}),
        "pier_x_m": ("pier", xs[1:-1], {"units": "m", "long_name": "x of the pier"}),
        "pier_height_m": (
            "pier",
            np.asarray(br.pier_heights, dtype=float),
            {"units": "m", "long_name": "pier height, base to top"},
        ),
    }


def result_coordinates(case: Case, times: Array, nw: int, sources: list[str]) -> dict[str, Any]:
    return {
        "time": (
            "time",
            times,
            {
                "units": "s",
                "long_name": "time (t = 0: the wave reaches the bridge)",
            },
        ),
        # index coordinates are counts, dimensionless: CF wants units = "1" on them
        "span": (
            "span",
            np.arange(1, case.bridge.span_count + 1),
            {"units": "1", "long_name": "span number"},
        ),
        "pier": (
            "pier",
            np.arange(1, max(case.bridge.span_count - 1, 0) + 1),
            {"units": "1", "long_name": "pier number (pier p under support p + 1)"},
        ),
        **_layout_coordinates(case),
        "car": (
            "car",
            np.arange(1, len(case.train.cars) + 1),
            {"units": "1", "long_name": "car number"},
        ),
        "wheelset": (
            "wheelset",
            np.arange(1, nw + 1),
            {"units": "1", "long_name": "wheelset number from the front"},
        ),
        # labels, no units; the file stores them as a char array (vbipem.io.string_encoding)
        "source": (
            "source",
            np.array(sources, dtype=object) if sources else np.array([], "U1"),
            {"long_name": "random source"},
        ),
    }


def present_outputs(names: Sequence[str], lay: OutputLayout) -> list[str]:
    """The outputs a result holds: all, but those on the ``point`` dimension only where the
    case has deck output points (``outputs.bridge_points_m``)."""
    return [
        n for n in names if OUTPUTS[n][0] != "point" or lay.slices[n].stop > lay.slices[n].start
    ]


def _sd_variables(sd: Array, lay: OutputLayout, pbar: Array) -> dict[str, Any]:
    """The SD variables (``SD_VARIABLES``) and the static wheel load behind the offload factor;
    ``sd``: (n_t, n_out) in the layout ``lay``."""
    data: dict[str, Any] = {}
    for name in present_outputs(DIRECT_SD, lay):
        units = OUTPUTS[name][1]
        data[name] = (
            ("time", OUTPUTS[name][0]),
            sd[:, lay.slices[name]],
            {"units": units, "long_name": sd_long_name(name), "statistic": "standard deviation"},
        )
    sl, sr = sd[:, lay.slices["wheel_left_load"]], sd[:, lay.slices["wheel_right_load"]]
    data["offload_factor"] = (
        ("time", "wheelset"),
        offload_factor(sl, sr, pbar),
        {
            "units": "1",
            "long_name": f"standard deviation of {OFFLOAD_FACTOR_NAME}",
            "statistic": "standard deviation",
        },
    )
    data["static_wheel_load"] = (
        ("wheelset",),
        pbar,
        {"units": "N", "long_name": "mean static wheel load P̄ of the wheelset"},
    )
    return data


def _variance_variables(
    variance: Array, moments: Array | None, lay: OutputLayout
) -> dict[str, Any]:
    """``<output>_variance`` per source and, from PEM, ``<output>_lambda1``/``_lambda2``."""
    data: dict[str, Any] = {}
    for name in present_outputs((*DIRECT_SD, "wheel_left_load", "wheel_right_load"), lay):
        units, long = OUTPUTS[name][1], quantity_name(name)
        d = OUTPUTS[name][0]
        data[f"{name}_variance"] = (
            ("source", "time", d),
            variance[:, :, lay.slices[name]],
            {"units": variance_units(units), "long_name": f"variance of {long}, per source"},
        )
        if moments is not None:
            for order in (1, 2):
                data[f"{name}_lambda{order}"] = (
                    ("source", "time", d),
                    moments[order][:, :, lay.slices[name]],
                    {
                        "units": moment_units(units, order),
                        "long_name": f"spectral moment lambda{order} of {long}, per source",
                    },
                )
    return data


def result_attrs(
    case: Case, system: CoupledSystem, method: str, extra_attrs: dict[str, Any]
) -> dict[str, Any]:
    v_app = case.seismic.v_app_m_s
    attrs: dict[str, Any] = {
        "method": method,
        # the sources that act (a track source without a train excites nothing)
        "sources": ",".join(effective_sources(case)),
        "speed_kmh": case.train.speed_kmh,
        "intensity": case.seismic.intensity,
        # the spectrum that set the level with a design spectrum or pga_g (D-125)
        "seismic_spectrum": case.seismic.spectrum,
        "v_app_m_s": v_app if not math.isinf(v_app) else np.inf,
        "dt_s": case.analysis.dt_s,
        # the run-in before t = 0 as run, s (analysis.run_in_s resolved: "auto" sized from
        # the slowest vehicle mode, D-69)
        "run_in_s": case.run_in_s,
        "n_modes": system.n_q,
        "rail_model": system.rail_model,
        "n_residual": system.n_z,
        "residual_order": system.residual_order if system.n_z else 0,
        # Hz, or "none": the low-pass of the bridge accelerations (D-43)
        "bridge_acceleration_cutoff_hz": case.analysis.bridge_acceleration_cutoff_hz,
        # 1: the track's pseudo-excitation ran at prewarped frequencies (PEM only, D-48)
        "frequency_prewarp": int(method == "pem" and case.analysis.frequency_prewarp),
        "vbipem_version": __version__,
        # the description says how the case differs from the preset it is named after
        "case_toml": described_case(case).to_toml(),
        "seismic_formulation": case.analysis.seismic_formulation,
        "title": f"vbipem {method.upper()} standard deviations: {case_display_name(case)}",
        "Conventions": "CF-1.8",
        "coordinate_system": COORDINATE_SYSTEM,
        # where the structure came from: "native", or an imported model's files, their
        # SHA-256 and DOF counts (docs/imported.md)
        **system.structure.source,
    }
    if case.seismic.pga_g is not None:
        attrs["pga_g"] = case.seismic.pga_g
    if case_preset(case) is not None:  # the keys in which the case differs from its preset
        attrs["overrides"] = json.dumps(case_overrides(case), ensure_ascii=False)
    warnings = plausibility_warnings(case)
    extra = dict(extra_attrs)
    own = extra.pop("warnings", None)  # the solver's (a fixed frequency count below its rule)
    if own:
        warnings = [*warnings, str(own)]
    if warnings:  # values that run but defeat the model (also logged by the command line)
        attrs["warnings"] = "; ".join(warnings)
    attrs.update(extra)
    return attrs


# ---- the time each car and wheelset is on the bridge (decisions.md D-35) ---------------------


def on_bridge_intervals(system: CoupledSystem, n_cars: int) -> dict[str, Any]:
    """Entry and exit times of every wheelset and car (the bridge: first to last support)."""
    xs = system.structure.x_supports
    entry, exit_ = bridge_entry_exit_times(
        system.kinematics.x_w0, system.kinematics.speed_m_s, float(xs[0]), float(xs[-1])
    )
    wheelset_car = np.asarray(system.train.wheelset_car if n_cars else [], dtype=np.intp)
    car = car_entry_exit_times(entry, exit_, wheelset_car, n_cars)
    what = {
        "wheelset": ("the wheelset", "the wheelset"),
        "car": ("the first wheelset of the car", "the last wheelset of the car"),
    }
    data: dict[str, Any] = {}
    for dim, (t_in, t_out) in (("wheelset", (entry, exit_)), ("car", car)):
        first, last = what[dim]
        name_in, name_out = on_bridge_interval_names(dim)
        note = "from x(t) = x_w0 + V t; may lie outside the time axis"
        data[name_in] = (
            (dim,),
            t_in,
            {
                "units": "s",
                "long_name": f"time {first} reaches the first support of the bridge",
                "comment": note,
            },
        )
        data[name_out] = (
            (dim,),
            t_out,
            {
                "units": "s",
                "long_name": f"time {last} passes the last support of the bridge",
                "comment": note,
            },
        )
    return data

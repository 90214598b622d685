"""The time each car and wheelset is on the bridge, and the SD maxima over it.

A wheelset at x(t) = x_w0 + V t is on the bridge from the time it is over the first support
to the time it is over the last one; a car is on the bridge while any of its wheelsets is,
from its first wheelset's entry to its last wheelset's exit (decisions.md D-35). A result
file holds these times (``wheelset_bridge_entry_time`` …) and, per car and wheelset output,
the maximum of its SD over the samples of the time axis within them
(``<output>_max_on_bridge``, docs/result-files.md).
"""

from __future__ import annotations

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray

from vbipem.response.outputs import (
    OFFLOAD_FACTOR_NAME,
    ON_BRIDGE_OUTPUTS,
    OUTPUTS,
    on_bridge_interval_names,
    on_bridge_max_name,
)

Array = NDArray[np.float64]

__all__ = [
    "ON_BRIDGE_STATISTIC",
    "bridge_entry_exit_times",
    "car_entry_exit_times",
    "element_maxima",
    "on_bridge_interval",
    "on_bridge_max",
    "on_bridge_maxima",
]

#: ``statistic`` of the ``<output>_max_on_bridge`` variables (and the start of their long name)
ON_BRIDGE_STATISTIC = "maximum over the time on the bridge of the standard deviation"


def bridge_entry_exit_times(
    x_w0: ArrayLike, speed_m_s: float, x_first: float, x_last: float
) -> tuple[Array, Array]:
    """``(entry, exit)``: when each wheelset, at x(t) = x_w0 + V t, is over the first support
    ``x_first`` and over the last support ``x_last``, s (between them it is on the bridge).

    The times follow from the motion alone and may lie outside the analysis window. A train
    at rest (V = 0) is on the bridge for all time where it stands on it (entry −∞, exit +∞)
    and never elsewhere (NaN).
    """
    x0 = np.asarray(x_w0, dtype=np.float64)
    if speed_m_s == 0.0:
        on = (x0 >= x_first) & (x0 <= x_last)
        return np.where(on, -np.inf, np.nan), np.where(on, np.inf, np.nan)
    t_first, t_last = (x_first - x0) / speed_m_s, (x_last - x0) / speed_m_s
    return np.minimum(t_first, t_last), np.maximum(t_first, t_last)


def car_entry_exit_times(
    entry: Array, exit_: Array, wheelset_car: NDArray[np.intp], n_cars: int
) -> tuple[Array, Array]:
    """``(entry, exit)`` of each car, s: from the first of its wheelsets entering the bridge
    to the last of them leaving it (D-35); ``wheelset_car`` gives the car index (0-based) of
    every wheelset. NaN for a car none of whose wheelsets is ever on the bridge."""
    car_entry, car_exit = np.full(n_cars, np.inf), np.full(n_cars, -np.inf)
    np.minimum.at(car_entry, wheelset_car, np.where(np.isnan(entry), np.inf, entry))
    np.maximum.at(car_exit, wheelset_car, np.where(np.isnan(exit_), -np.inf, exit_))
    never = ~(car_entry <= car_exit)
    return np.where(never, np.nan, car_entry), np.where(never, np.nan, car_exit)


def on_bridge_max(sd: Array, times: Array, entry: Array, exit_: Array) -> Array:
    """Maximum of each column of ``sd`` (n_t, n) over the samples ``times`` with
    entry ≤ t ≤ exit of that column; NaN where no sample lies in the interval."""
    if sd.shape[1] == 0:
        return np.zeros(0)
    t = np.asarray(times, dtype=np.float64)[:, None]
    inside = (t >= entry[None, :]) & (t <= exit_[None, :])
    peak = np.max(np.where(inside, sd, -np.inf), axis=0)
    return np.asarray(np.where(inside.any(axis=0), peak, np.nan), dtype=np.float64)


def _dim(name: str) -> str:
    return "wheelset" if name == "offload_factor" else OUTPUTS[name][0]


def _sd(ds: xr.Dataset, name: str) -> xr.DataArray | None:
    """The SD of output ``name``: its variable, or √(Σ_source variance) of the per-wheel
    loads, which a result keeps as variances only; None where ``ds`` has neither."""
    if name in ds:
        return ds[name]
    if f"{name}_variance" in ds:
        variance = ds[f"{name}_variance"].sum("source").clip(min=0.0)
        return xr.apply_ufunc(np.sqrt, variance, keep_attrs=False)
    return None


def on_bridge_maxima(ds: xr.Dataset) -> dict[str, xr.DataArray]:
    """The variables ``<output>_max_on_bridge`` of every output of ``ON_BRIDGE_OUTPUTS`` that
    ``ds`` holds: the maximum of the SD over the samples of ``ds``'s ``time`` coordinate
    within the element's entry and exit times (``car_bridge_entry_time`` …), NaN for an
    element not on the bridge within the record. Nothing where ``ds`` lacks those times."""
    out: dict[str, xr.DataArray] = {}
    times = np.asarray(ds["time"].values, dtype=np.float64)
    for name in ON_BRIDGE_OUTPUTS:
        dim = _dim(name)
        name_in, name_out = on_bridge_interval_names(dim)
        sd = _sd(ds, name)
        if sd is None or name_in not in ds or name_out not in ds:
            continue
        peak = on_bridge_max(
            np.asarray(sd.transpose("time", dim).values, dtype=np.float64),
            times,
            np.asarray(ds[name_in].values, dtype=np.float64),
            np.asarray(ds[name_out].values, dtype=np.float64),
        )
        what = OFFLOAD_FACTOR_NAME if name == "offload_factor" else OUTPUTS[name][2]
        out[on_bridge_max_name(name)] = xr.DataArray(
            peak,
            dims=(dim,),
            coords={dim: ds[dim]},
            attrs={
                "units": OUTPUTS[name][1] if name in OUTPUTS else "1",
                "long_name": f"{ON_BRIDGE_STATISTIC} of {what}",
                "statistic": ON_BRIDGE_STATISTIC,
                "ancillary_variables": f"{name_in} {name_out}",
            },
        )
    return out


def on_bridge_interval(ds: xr.Dataset, dim: str, number: int) -> tuple[float, float] | None:
    """``(start, end)`` of the time element ``number`` of ``dim`` is on the bridge within the
    record (its entry and exit times clipped to the time axis), s; None where ``ds`` has no
    such times for ``dim`` or the element is not on the bridge within the record."""
    name_in, name_out = on_bridge_interval_names(dim)
    if name_in not in ds or name_out not in ds or number not in ds[dim].values:
        return None
    t = np.asarray(ds["time"].values, dtype=np.float64)
    if t.size == 0:
        return None
    lo = max(float(ds[name_in].sel({dim: number})), float(t[0]))
    hi = min(float(ds[name_out].sel({dim: number})), float(t[-1]))
    return (lo, hi) if lo <= hi else None


def element_maxima(ds: xr.Dataset, variable: str, number: int) -> tuple[float, float] | None:
    """``(whole record, on the bridge)``: the maxima over time of the SD of one car or
    wheelset (``number``) of ``variable``, the second NaN where it is not on the bridge
    within the record; None for an output that has no on-bridge maximum or a result without
    the on-bridge times (written before they existed)."""
    if variable not in ON_BRIDGE_OUTPUTS:
        return None
    dim = _dim(variable)
    sd = _sd(ds, variable)
    if sd is None or number not in ds[dim].values:
        return None
    name = on_bridge_max_name(variable)
    if name in ds:
        on = ds[name]
    else:
        computed = on_bridge_maxima(ds)
        if name not in computed:
            return None
        on = computed[name]
    whole = float(sd.sel({dim: number}).max("time", skipna=True))
    return whole, float(on.sel({dim: number}))

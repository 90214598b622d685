"""Figures of SD curves and max-SD profiles (matplotlib, PNG and PDF, SI units on the axes)."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from vbipem.compare import SD_VARIABLES

log = logging.getLogger(__name__)

LABELS = {
    "bridge_lateral_acceleration": ("SD of lateral acceleration", "m s$^{-2}$"),
    "bridge_vertical_acceleration": ("SD of vertical acceleration", "m s$^{-2}$"),
    "bridge_lateral_displacement": ("SD of lateral displacement", "m"),
    "bridge_vertical_displacement": ("SD of vertical displacement", "m"),
    "car_lateral_acceleration": ("SD of car-body lateral acceleration", "m s$^{-2}$"),
    "car_vertical_acceleration": ("SD of car-body vertical acceleration", "m s$^{-2}$"),
    "wheel_lateral_force": ("SD of lateral wheel–rail force", "N"),
    "wheel_vertical_force": ("SD of vertical wheel–rail force", "N"),
    "offload_factor": ("SD of offload factor", "–"),
}
DIM_LABEL = {"span": "span number", "car": "car number", "wheelset": "wheelset number"}
#: above this many curves a figure colours them along a colormap (in the order given, e.g.
#: by speed) and puts one legend outside the panels instead of one per panel
MANY_CURVES = 10


def _colors(n: int) -> list[object]:
    """One colour per curve: matplotlib's cycle for a few, viridis in order for many."""
    if n <= MANY_CURVES:
        return [None] * n
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    return [cmap(i / (n - 1)) for i in range(n)]


def _legend(fig: Figure, ax: Axes, n: int) -> None:
    """A legend in ``ax`` for a few curves; one figure legend at the right for many."""
    if n <= MANY_CURVES:
        ax.legend(fontsize="small")
    else:
        handles, labels = ax.get_legend_handles_labels()
        fig.legend(
            handles, labels, loc="outside right upper", fontsize="x-small", ncols=1 + n // 40
        )


def _ylabel(v: str) -> str:
    name, unit = LABELS[v]
    return f"{name} ({unit})"


def sd_curves(
    datasets: Sequence[xr.Dataset],
    labels: Sequence[str],
    variable: str,
    element: int,
) -> Figure:
    """SD time curves of one output element (e.g. span 6) for several results."""
    fig = Figure(figsize=(6.4, 3.6), layout="constrained")
    ax = fig.subplots()
    for ds, lab in zip(datasets, labels, strict=True):
        da = ds[variable]
        dim = next(d for d in da.dims if d != "time")
        ax.plot(ds["time"].values, da.sel({dim: element}).values, label=lab)
    dim = next(d for d in datasets[0][variable].dims if d != "time")
    ax.set_xlabel("time (s)")
    ax.set_ylabel(_ylabel(variable))
    ax.set_title(f"{variable.replace('_', ' ')}, {DIM_LABEL[str(dim)].split()[0]} {element}")
    ax.grid(alpha=0.3)
    ax.legend()
    return fig


def max_profiles(datasets: Sequence[xr.Dataset], labels: Sequence[str]) -> Figure:
    """The paper's Fig. 4–6 layout: max over time of the SD of (a) lateral and (b) vertical
    span-midpoint acceleration, (c, d) car-body accelerations, (e) lateral wheel–rail force,
    (f) offload factor, one curve per result."""
    panels = [
        "bridge_lateral_acceleration",
        "bridge_vertical_acceleration",
        "car_lateral_acceleration",
        "car_vertical_acceleration",
        "wheel_lateral_force",
        "offload_factor",
    ]
    fig = Figure(figsize=(10, 10), layout="constrained")
    axes = fig.subplots(3, 2)
    for ax, v, letter in zip(axes.ravel(), panels, "abcdef", strict=True):
        for ds, lab, color in zip(datasets, labels, _colors(len(labels)), strict=True):
            if v not in ds or ds[v].size == 0:
                continue
            da = ds[v].max("time")
            dim = da.dims[0]
            ax.plot(ds[dim].values, da.values, marker="o", ms=3, label=lab, color=color)
            ax.set_xlabel(DIM_LABEL[str(dim)])
        ax.set_ylabel("max " + _ylabel(v))
        ax.set_title(f"({letter}) {v.replace('_', ' ')}")
        ax.grid(alpha=0.3)
    _legend(fig, axes[0, 0], len(labels))
    return fig


def study_time_curves(datasets: Sequence[xr.Dataset], labels: Sequence[str]) -> Figure:
    """The paper's V_app-study time curves: SD of the 10th span midpoint lateral acceleration,
    the 5th car's lateral acceleration, the 18th wheelset's lateral force and offload factor
    (or the last span/car/wheelset when the case is smaller), one curve per result."""
    panels = [
        ("bridge_lateral_acceleration", "span", 10),
        ("car_lateral_acceleration", "car", 5),
        ("wheel_lateral_force", "wheelset", 18),
        ("offload_factor", "wheelset", 18),
    ]
    fig = Figure(figsize=(10, 7), layout="constrained")
    axes = fig.subplots(2, 2)
    for ax, (v, dim, want) in zip(axes.ravel(), panels, strict=True):
        for ds, lab, color in zip(datasets, labels, _colors(len(labels)), strict=True):
            if v not in ds or ds.sizes.get(dim, 0) == 0:
                continue
            el = min(want, int(ds[dim].values[-1]))
            ax.plot(ds["time"].values, ds[v].sel({dim: el}).values, label=lab, color=color)
            ax.set_title(f"{v.replace('_', ' ')}, {dim} {el}")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(_ylabel(v))
        ax.grid(alpha=0.3)
    _legend(fig, axes[0, 0], len(labels))
    return fig


#: first-passage checks written by vbipem.response.first_passage.add_safety
SAFETY_CHECKS = {
    "offload": "offload factor ΔP/P̄",
    "derailment": "derailment coefficient Q/P",
    "lateral_force": "wheelset lateral force H",
}

#: probabilities below this are drawn at it on the logarithmic axis
PROBABILITY_FLOOR = 1e-12


def exceedance_probabilities(datasets: Sequence[xr.Dataset], labels: Sequence[str]) -> Figure:
    """Running safety by first passage: (top) probability that each check fails at least once
    during the analysis, per wheelset, one marker line per result (log axis; values below
    ``PROBABILITY_FLOOR`` drawn at it); (bottom) the out-crossing rate (1/s) over time of the
    wheelset with the largest probability. With more than ``MANY_CURVES`` results the curves
    follow a colormap, the limit goes into the panel title and one legend names the results."""
    n = len(labels)
    many = n > MANY_CURVES
    fig = Figure(figsize=(14 if many else 12, 6.5), layout="constrained")
    axes = fig.subplots(2, 3)
    for col, (key, title) in enumerate(SAFETY_CHECKS.items()):
        top, bottom = axes[0, col], axes[1, col]
        pvar, rvar = f"{key}_exceedance_probability", f"{key}_upcrossing_rate"
        limit = "?"
        for ds, lab, color in zip(datasets, labels, _colors(n), strict=True):
            if pvar not in ds or ds[pvar].size == 0:
                continue
            pf = ds[pvar]
            limit = pf.attrs.get("limit", "?")
            top.plot(
                ds["wheelset"].values,
                np.maximum(pf.values, PROBABILITY_FLOOR),
                marker="o",
                ms=3,
                color=color,
                label=lab if many else f"{lab} (limit {limit})",
            )
            worst = int(pf.idxmax("wheelset").values)
            rate = ds[rvar].sel(wheelset=worst)
            bottom.plot(
                ds["time"].values, rate.values, color=color, label=f"{lab}, wheelset {worst}"
            )
        top.set_yscale("log")
        top.set_ylim(PROBABILITY_FLOOR / 2, 2.0)
        top.set_xlabel(DIM_LABEL["wheelset"])
        top.xaxis.set_major_locator(MaxNLocator(integer=True))
        top.set_ylabel("exceedance probability (–)")
        top.set_title(f"({'abc'[col]}) {title}" + (f" (limit {limit})" if many else ""))
        top.grid(alpha=0.3, which="both")
        bottom.set_xlabel("time (s)")
        bottom.set_ylabel("out-crossing rate (s$^{-1}$)")
        bottom.set_title(f"({'def'[col]}) out-crossing rate, worst wheelset")
        bottom.grid(alpha=0.3)
        if top.get_lines() and not many:
            top.legend(fontsize="small")
            bottom.legend(fontsize="small")
    if many and axes[0, 0].get_lines():
        _legend(fig, axes[0, 0], n)
    return fig


def save(fig: Figure, stem: Path) -> list[Path]:
    """Write ``stem.png`` and ``stem.pdf``."""
    stem.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for ext in ("png", "pdf"):
        p = stem.with_suffix(f".{ext}")
        fig.savefig(p, dpi=150)
        out.append(p)
    return out


def plot_result(ds: xr.Dataset, out: Path, label: str = "") -> list[Path]:
    """All standard figures of one result: SD curves of the most-loaded element of every
    output, and the max-SD profiles."""
    written: list[Path] = []
    for v in SD_VARIABLES:
        if v not in ds or ds[v].size == 0 or not np.any(ds[v].values > 0):
            continue
        da = ds[v]
        dim = next(d for d in da.dims if d != "time")
        element = int(da.max("time").idxmax(dim).values)
        written += save(
            sd_curves([ds], [label or ds.attrs.get("method", "")], v, element), out / f"{v}"
        )
    written += save(max_profiles([ds], [label or ds.attrs.get("method", "")]), out / "max_sd")
    if "offload_exceedance_probability" in ds and ds.sizes.get("wheelset", 0):
        fig = exceedance_probabilities([ds], [label or ds.attrs.get("method", "")])
        written += save(fig, out / "exceedance_probability")
    return written

"""Relative differences of the SD curves of two result files (``vbipem compare``)."""

from __future__ import annotations

import csv
import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import xarray as xr

from vbipem.response.on_bridge import element_maxima
from vbipem.response.outputs import SD_VARIABLES

if TYPE_CHECKING:
    from matplotlib.figure import Figure

log = logging.getLogger(__name__)

#: why a compare figure shows its element (see :func:`differences`)
LARGEST_DIFFERENCE = "largest difference"


@dataclass(frozen=True)
class Difference:
    """How far curve A is from the reference curve B for one output element.

    ``max_rel``: max over time of |σ_A − σ_B| / max_t σ_B; ``peak_rel``: (σ_A − σ_B)/σ_B at
    the time where σ_B peaks; ``peak_time_s``: that time. For a car or wheelset output, the
    maxima of the element's SD in A and in B over the whole record (``max_a``, ``max_b``) and
    over the time it is on the bridge (``bridge_max_a``, ``bridge_max_b``; NaN where it is
    not on the bridge within the record); NaN for other outputs and for results without
    on-bridge times.
    """

    variable: str
    element: int
    max_rel: float
    peak_rel: float
    peak_time_s: float
    peak_b: float
    max_a: float = math.nan
    max_b: float = math.nan
    bridge_max_a: float = math.nan
    bridge_max_b: float = math.nan


def _maxima(ds: xr.Dataset, variable: str, element: int) -> tuple[float, float]:
    """Whole-record and on-bridge maximum of the SD of one car or wheelset (NaN: none)."""
    m = element_maxima(ds, variable, element)
    return m if m is not None else (math.nan, math.nan)


def _unit_peaks(b: xr.Dataset) -> dict[str, float]:
    """The largest SD of B per unit."""
    peaks: dict[str, float] = {}
    for v in SD_VARIABLES:
        if v in b and b[v].size:
            u = str(b[v].attrs.get("units", ""))
            peaks[u] = max(peaks.get(u, 0.0), float(np.nanmax(b[v].values)))
    return peaks


def differences(a: xr.Dataset, b: xr.Dataset, negligible: float | None = None) -> list[Difference]:
    """Per variable, the element of largest ``max_rel`` (B is the reference).

    ``negligible``: leave out elements whose largest SD in B is below this fraction of B's
    largest SD of the same unit (the norm of ``analysis.frequency_tolerance``, D-46).
    """
    unit_peaks = _unit_peaks(b) if negligible is not None else {}
    out: list[Difference] = []
    for v in SD_VARIABLES:
        if v not in a or v not in b:
            continue
        da, db = a[v], b[v]
        if da.size == 0 or db.size == 0:
            continue
        if not np.array_equal(da["time"].values, db["time"].values):
            da = da.interp(time=db["time"].values)
        dim = next(d for d in db.dims if d != "time")
        arr_a = np.asarray(da.transpose("time", dim).values)
        arr_b = np.asarray(db.transpose("time", dim).values)
        scale = np.max(arr_b, axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            rel = np.nanmax(np.abs(arr_a - arr_b), axis=0) / scale
        rel = np.where(scale > 0, rel, 0.0)
        if negligible is not None:
            floor = negligible * unit_peaks.get(str(db.attrs.get("units", "")), 0.0)
            rel = np.where(scale >= floor, rel, 0.0)
        j = int(np.argmax(rel))
        k = int(np.argmax(arr_b[:, j]))
        pb = float(arr_b[k, j])
        element = int(db[dim].values[j])
        max_a, bridge_a = _maxima(a, v, element)
        max_b, bridge_b = _maxima(b, v, element)
        out.append(
            Difference(
                variable=v,
                element=element,
                max_rel=float(rel[j]),
                peak_rel=float((arr_a[k, j] - pb) / pb) if pb > 0 else 0.0,
                peak_time_s=float(db["time"].values[k]),
                peak_b=pb,
                max_a=max_a,
                max_b=max_b,
                bridge_max_a=bridge_a,
                bridge_max_b=bridge_b,
            )
        )
    return out


#: columns of the maxima in :func:`report` and :func:`write_csv`
MAXIMA_COLUMNS = ("max_a", "max_b", "bridge_max_a", "bridge_max_b")


def _number(x: float) -> str:
    return f"{x:11.4g}" if math.isfinite(x) else f"{'–':>11s}"


def report(diffs: list[Difference], name_a: str, name_b: str) -> str:
    """The comparison as a text table: per variable the element of largest difference and,
    for car and wheelset outputs, the maxima of its SD in A and B over the whole record and
    over the time it is on the bridge ("–" where there is none), in the variable's units."""
    lines = [
        f"A = {name_a}",
        f"B = {name_b} (reference)",
        f"{'variable':38s} {'elem':>4s} {'max|A-B|/maxB':>14s} {'(A-B)/B@peak':>13s} "
        f"{'t_peak s':>9s} {'max A':>11s} {'max B':>11s} {'bridge A':>11s} {'bridge B':>11s}",
    ]
    lines += [
        f"{d.variable:38s} {d.element:4d} {d.max_rel:14.4%} {d.peak_rel:13.4%} "
        f"{d.peak_time_s:9.3f} " + " ".join(_number(getattr(d, c)) for c in MAXIMA_COLUMNS)
        for d in diffs
    ]
    lines.append(
        "max A/B: maximum over the record of the element's SD; bridge A/B: maximum over the "
        "time the car or wheelset is on the bridge"
    )
    return "\n".join(lines)


def write_csv(diffs: list[Difference], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            ["variable", "element", "max_rel", "peak_rel", "peak_time_s", "peak_b", *MAXIMA_COLUMNS]
        )
        for d in diffs:
            w.writerow(
                [d.variable, d.element, d.max_rel, d.peak_rel, d.peak_time_s, d.peak_b]
                + [getattr(d, c) for c in MAXIMA_COLUMNS]
            )


def figures(
    a: xr.Dataset, b: xr.Dataset, diffs: list[Difference], name_a: str, name_b: str
) -> dict[str, Figure]:
    """Per difference, the SD curves of A and B for its element, keyed by variable.

    Titled with what A and B share (:func:`vbipem.plots.case_title`); the curves are
    labelled ``"A: <name_a>"`` and ``"B: <name_b>, reference"``, followed by the case fields
    in which A and B differ; each panel says that its element is the one of largest
    difference."""
    from vbipem.plots import case_title, sd_curves

    _, (diff_a, diff_b) = case_title([a, b])
    labels = [
        f"A: {name_a}" + (f" ({diff_a})" if diff_a else ""),
        f"B: {name_b}, reference" + (f" ({diff_b})" if diff_b else ""),
    ]
    return {
        d.variable: sd_curves([a, b], labels, d.variable, d.element, reason=LARGEST_DIFFERENCE)
        for d in diffs
    }

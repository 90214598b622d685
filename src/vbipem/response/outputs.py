"""The quantities users read (docs/result-files.md) and their stacked layout.

Every solver writes its outputs in this layout and every result file names them so: the
definitions are part of the model that the solvers compute, below them in the layers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: output groups: name -> (dimension, units, long name)
OUTPUTS: dict[str, tuple[str, str, str]] = {
    "bridge_lateral_acceleration": ("span", "m s-2", "lateral acceleration at span midpoint"),
    "bridge_vertical_acceleration": ("span", "m s-2", "vertical acceleration at span midpoint"),
    "bridge_lateral_displacement": ("span", "m", "lateral displacement at span midpoint"),
    "bridge_vertical_displacement": ("span", "m", "vertical displacement at span midpoint"),
    # relative to the supports: free of the ground's rigid-body motion (D-67, D-68)
    "bridge_lateral_relative_displacement": (
        "span",
        "m",
        "lateral displacement at span midpoint relative to the span's girder ends",
    ),
    "bridge_vertical_relative_displacement": (
        "span",
        "m",
        "vertical displacement at span midpoint relative to the span's girder ends",
    ),
    "pier_lateral_drift": ("pier", "m", "lateral pier-top displacement relative to the pier base"),
    "pier_longitudinal_drift": (
        "pier",
        "m",
        "longitudinal pier-top displacement relative to the pier base",
    ),
    "pier_top_lateral_displacement": ("pier", "m", "lateral displacement of the pier top"),
    "bridge_point_lateral_acceleration": (
        "point",
        "m s-2",
        "lateral acceleration of the girder at the deck output point",
    ),
    "bridge_point_vertical_acceleration": (
        "point",
        "m s-2",
        "vertical acceleration of the girder at the deck output point",
    ),
    "bridge_point_lateral_displacement": (
        "point",
        "m",
        "lateral displacement of the girder at the deck output point",
    ),
    "bridge_point_vertical_displacement": (
        "point",
        "m",
        "vertical displacement of the girder at the deck output point",
    ),
    "car_lateral_acceleration": ("car", "m s-2", "car-body lateral acceleration at CG"),
    "car_vertical_acceleration": ("car", "m s-2", "car-body vertical acceleration at CG"),
    "wheel_lateral_force": ("wheelset", "N", "lateral wheel-rail contact force of wheelset"),
    "wheel_vertical_force": ("wheelset", "N", "vertical wheel-rail contact force of wheelset"),
    "wheel_left_load": ("wheelset", "N", "dynamic vertical load of the left wheel"),
    "wheel_right_load": ("wheelset", "N", "dynamic vertical load of the right wheel"),
}

#: outputs written directly as SD variables (the per-wheel loads feed the offload factor)
DIRECT_SD = tuple(n for n in OUTPUTS if not n.startswith("wheel_") or "force" in n)

#: every SD variable of a result file (docs/result-files.md)
SD_VARIABLES = (*DIRECT_SD, "offload_factor")

#: what the offload factor is, in words (its SD variable's long name is "standard deviation
#: of" this)
OFFLOAD_FACTOR_NAME = "offload factor (Eq. 61, larger of the two wheels)"


def offload_factor(left: Any, right: Any, pbar: Any) -> Any:
    """The offload factor of every wheelset, the larger of its two wheels' unloadings over
    the mean static wheel load P̄ (Eq. 61): ``max(left, right) / P̄`` for the wheels'
    unloadings (P̄ − P, or their standard deviations), (n_t, n_w) each, P̄ (n_w,), N. The one
    place it is formed (the PEM and MCM SDs, a history's values; D-241); (n_t, 0) without
    wheelsets."""
    if not np.size(pbar):
        return np.zeros((np.shape(left)[0], 0))
    return np.maximum(left, right) / np.asarray(pbar)[None, :]


#: the per-car and per-wheelset outputs whose SD a result also gives as its maximum over the
#: time the car or wheelset is on the bridge (docs/result-files.md, decisions.md D-35)
ON_BRIDGE_OUTPUTS = (
    *(n for n, (dim, _, _) in OUTPUTS.items() if dim in ("car", "wheelset")),
    "offload_factor",
)


def on_bridge_max_name(name: str) -> str:
    """The variable of the maximum over the time on the bridge of the SD of output ``name``
    (``"car_lateral_acceleration"`` → ``"car_lateral_acceleration_max_on_bridge"``)."""
    return f"{name}_max_on_bridge"


def on_bridge_interval_names(dim: str) -> tuple[str, str]:
    """The variables of the time each element of dimension ``dim`` (``"car"`` or
    ``"wheelset"``) enters and leaves the bridge, s."""
    return f"{dim}_bridge_entry_time", f"{dim}_bridge_exit_time"


@dataclass
class OutputLayout:
    """Row ranges of every output group in the stacked output vector."""

    slices: dict[str, slice] = field(default_factory=dict)
    size: int = 0

    def add(self, name: str, n: int) -> None:
        self.slices[name] = slice(self.size, self.size + n)
        self.size += n


def output_layout(n_spans: int, n_cars: int, n_wheelsets: int, n_points: int = 0) -> OutputLayout:
    """The stacked layout of all output groups for a case of this size (a pier under every
    inner support: n_spans − 1 of them; ``n_points`` deck output points)."""
    lay = OutputLayout()
    sizes = {
        "span": n_spans,
        "pier": max(n_spans - 1, 0),
        "point": n_points,
        "car": n_cars,
        "wheelset": n_wheelsets,
    }
    for name, (dim, _, _) in OUTPUTS.items():
        lay.add(name, sizes[dim])
    return lay


def case_layout(case: Any, system: Any) -> OutputLayout:
    """:func:`output_layout` of a case and its coupled system (spans, cars, wheelsets and
    the deck output points ``outputs.bridge_points_m``)."""
    return output_layout(
        case.bridge.span_count,
        len(system.train.body_vertical_v_index),
        system.n_wheelsets,
        len(case.outputs.bridge_points_m),
    )

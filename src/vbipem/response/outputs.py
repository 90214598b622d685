"""The quantities users read (docs/result-files.md) and their stacked layout.

Every solver writes its outputs in this layout and every result file names them so: the
definitions are part of the model that the solvers compute, below them in the layers.
"""

from __future__ import annotations

from dataclasses import dataclass, field

#: output groups: name -> (dimension, units, long name)
OUTPUTS: dict[str, tuple[str, str, str]] = {
    "bridge_lateral_acceleration": ("span", "m s-2", "lateral acceleration at span midpoint"),
    "bridge_vertical_acceleration": ("span", "m s-2", "vertical acceleration at span midpoint"),
    "bridge_lateral_displacement": ("span", "m", "lateral displacement at span midpoint"),
    "bridge_vertical_displacement": ("span", "m", "vertical displacement at span midpoint"),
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


@dataclass
class OutputLayout:
    """Row ranges of every output group in the stacked output vector."""

    slices: dict[str, slice] = field(default_factory=dict)
    size: int = 0

    def add(self, name: str, n: int) -> None:
        self.slices[name] = slice(self.size, self.size + n)
        self.size += n


def output_layout(n_spans: int, n_cars: int, n_wheelsets: int) -> OutputLayout:
    """The stacked layout of all output groups for a case of this size."""
    lay = OutputLayout()
    sizes = {"span": n_spans, "car": n_cars, "wheelset": n_wheelsets}
    for name, (dim, _, _) in OUTPUTS.items():
        lay.add(name, sizes[dim])
    return lay

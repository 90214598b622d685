"""What the residual coordinates and the creep tie read of the coupled system.

:class:`~vbipem.coupling.system.CoupledSystem` assembles Eq. 32 from the blocks of
:mod:`vbipem.coupling.residual_coordinates` and :mod:`vbipem.coupling.creep_tie`; those
modules read the system through :class:`SystemView`, which it satisfies, so that they need
not import the module that imports them.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from vbipem.structure import Modes, Structure
from vbipem.structure.residual_band import ResidualBand
from vbipem.vehicle import TrainModel

Array = NDArray[np.float64]


class SystemView(Protocol):
    """The parts of the coupled system that its residual-coordinate blocks and its creep tie
    are built from (every one :class:`~vbipem.coupling.system.CoupledSystem`'s)."""

    @property
    def structure(self) -> Structure: ...

    @property
    def modes(self) -> Modes: ...

    @property
    def train(self) -> TrainModel: ...

    @property
    def Cq(self) -> Array: ...

    @property
    def Kq(self) -> Array: ...

    @property
    def residual(self) -> ResidualBand | None: ...

    @property
    def residual_order(self) -> int: ...

    @property
    def creep_k(self) -> Array | None: ...

    @property
    def creep_c(self) -> Array | None: ...

    @property
    def keeps_wheelsets(self) -> bool: ...

    @property
    def gamma(self) -> Array: ...

    @property
    def speed(self) -> float: ...

    @property
    def n(self) -> int: ...

    @property
    def n_v(self) -> int: ...

    @property
    def n_z(self) -> int: ...

    @property
    def n_wheelsets(self) -> int: ...

    @property
    def s_offset(self) -> int: ...

    def wheel_positions(self, t: float) -> Array:
        """x of every wheelset at time t, m."""
        ...

    def contact_rows(self, t: float, basis: Array) -> tuple[Array, Array, Array]:
        """Γ N B, V Γ N_x B, V² Γ N_xx B for a basis B at time t."""
        ...

"""The contract of an excitation block: a set of integrator columns and what drives them.

A block (:class:`ExcitationBlock`) is ``m`` columns with a ``name`` that drive any of: the
wheelsets (the effective irregularity r, ṙ, r̈ at every wheelset, 3 N_w × m:
:meth:`~ExcitationBlock.wheel_inputs_into`), the supports (their ground motions u_g, u̇_g,
ü_g, n_g × m: :meth:`~ExcitationBlock.ground_inputs`, n_b rows per seismic component in the
order of ``directions``), and loads carried with the wheelsets (3 N_w × m, N:
:meth:`~ExcitationBlock.wheel_loads`). Each block says which in its flags (``drives_wheels``,
``drives_ground``, ``carries_loads``) and the engine asks for those only. The flags and the
methods a block does not drive come from :class:`BlockDefaults`, which the blocks of the
package derive from: a new kind of excitation is one class that sets its flags and writes
its methods.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = ["BlockDefaults", "ExcitationBlock"]

Motions = tuple[Any, Any, Any]


class ExcitationBlock(Protocol):
    """What the engine (:class:`vbipem.solvers.columns.engine.Engine`) reads from a block."""

    @property
    def name(self) -> str: ...

    @property
    def m(self) -> int:
        """Columns of the block."""
        ...

    @property
    def complex(self) -> bool:
        """Complex columns (PEM pseudo-excitations); False: real (MCM samples, loads)."""
        ...

    @property
    def drives_wheels(self) -> bool: ...

    @property
    def drives_ground(self) -> bool: ...

    @property
    def carries_loads(self) -> bool: ...

    @property
    def ground_off_grid(self) -> bool:
        """Whether :meth:`ground_at` gives the ground motions off the support grid (needed
        under the travelling approach ground, D-36)."""
        ...

    @property
    def at_rest_before_zero(self) -> bool:
        """Nothing moves before the window starts: a run-in has nothing to integrate."""
        ...

    @property
    def static_start(self) -> bool:
        """The columns start in static equilibrium under the block's loads (D-42)."""
        ...

    @property
    def prewarped(self) -> bool:
        """The columns run at prewarped frequencies (D-48)."""
        ...

    @property
    def directions(self) -> tuple[int, ...] | None:
        """Ground DOF offsets (y 1, z 2) of the ground rows, or None: the system's."""
        ...

    def wheel_inputs_into(self, t: float, r: Any, rd: Any, rdd: Any) -> None:
        """r, ṙ, r̈ at time t into the views r, rd, rdd (3 N_w × m)."""
        ...

    def ground_inputs(self, t: float) -> Motions: ...

    def ground_at(self, times: NDArray[np.float64], rows: NDArray[np.intp]) -> Motions: ...

    def wheel_loads(self, t: float) -> Any: ...


class BlockDefaults:
    """The flags and methods of a block that drives nothing and has complex columns; the
    blocks override what they drive. :meth:`wheel_inputs_into` writes :meth:`wheel_inputs`,
    which a wheel block gives."""

    complex = True
    drives_wheels = False
    drives_ground = False
    carries_loads = False
    ground_off_grid = False
    at_rest_before_zero = False
    static_start = False
    directions: tuple[int, ...] | None = None

    @property
    def prewarped(self) -> bool:
        return False

    def _not(self, what: str) -> NotImplementedError:
        return NotImplementedError(f"a {type(self).__name__} block has no {what}")

    def wheel_inputs(self, t: float) -> Motions:
        raise self._not("wheel inputs")

    def wheel_inputs_into(self, t: float, r: Any, rd: Any, rdd: Any) -> None:
        r[...], rd[...], rdd[...] = self.wheel_inputs(t)

    def ground_inputs(self, t: float) -> Motions:
        raise self._not("ground inputs")

    def ground_at(self, times: NDArray[np.float64], rows: NDArray[np.intp]) -> Motions:
        raise self._not("ground motions off the support grid")

    def wheel_loads(self, t: float) -> Any:
        raise self._not("wheel loads")

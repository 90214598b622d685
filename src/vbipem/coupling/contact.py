"""Small pieces of the wheel–rail contact models: Γ, the Hertzian stiffness and the table
of the static correction's residual flexibility (decisions.md D-13, D-18, D-38)."""

from __future__ import annotations

import logging
import time

import numpy as np
from numpy.typing import NDArray

from vbipem.config import Case
from vbipem.kinematics import Kinematics
from vbipem.structure import Modes, Structure, residual_flexibility

Array = NDArray[np.float64]
#: the stages of the model build, for the progress display (:mod:`vbipem.progress`)
stage = logging.getLogger("vbipem.stages")


def gamma_matrix(gauge: float) -> Array:
    """Γ (3 × 4): rail contact displacements (y_L, z_L, y_R, z_R) → wheelset (y, z, φ).

    y_w = (y_L + y_R)/2, z_w = (z_L + z_R)/2, φ_w = (z_L − z_R)/G (right-handed roll about x,
    left rail at y = +G/2; docs/conventions.md "Wheel–rail coupling"). Forces go back to the
    rails with Γᵀ (virtual work, D-13).
    """
    return np.array(
        [
            [0.5, 0.0, 0.5, 0.0],
            [0.0, 0.5, 0.0, 0.5],
            [0.0, 1.0 / gauge, 0.0, -1.0 / gauge],
        ]
    )


def hertz_stiffness(load_n: Array, hertz_constant: float) -> Array:
    """k_H = 3 P_0^{1/3} / (2 G), N/m: the tangent of Hertz's law P = (δ/G)^{3/2} at the
    static wheel load P_0 (N, > 0; G in m N^-2/3)."""
    p0 = np.asarray(load_n, dtype=np.float64)
    if np.any(p0 <= 0.0):
        raise ValueError("hertz_linear needs positive static wheel loads")
    return np.asarray(1.5 * np.cbrt(p0) / hertz_constant, dtype=np.float64)


#: table points per fastener spacing for the residual contact flexibility
FRES_POINTS_PER_SPACING = 4


def residual_table(
    case: Case, structure: Structure, modes: Modes, kinematics: Kinematics
) -> tuple[Array, Array]:
    """F_res(x) on a uniform grid covering every position a wheelset visits over the
    kinematics' window (D-18)."""
    t0 = time.perf_counter()
    x_w0 = kinematics.x_w0
    lo = float(x_w0.min())
    hi = float(kinematics.positions(kinematics.t_end_s).max())
    h = case.track.fastener_spacing_m / FRES_POINTS_PER_SPACING
    n = int(np.ceil((hi - lo) / h)) + 2
    xs = lo + h * np.arange(n)
    xs = np.clip(xs, structure.rail_x[0], structure.rail_x[-1])
    table = residual_flexibility(structure, modes, xs)
    table = 0.5 * (table + np.transpose(table, (0, 2, 1)))
    stage.info("residual flexibility: %d rail positions, in %.1f s", n, time.perf_counter() - t0)
    return np.asarray(lo + h * np.arange(n), dtype=np.float64), np.asarray(table)

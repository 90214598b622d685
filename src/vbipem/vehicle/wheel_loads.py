"""The vertical loads of a wheelset's two wheels: P = F_z/2 ± M_x/G (docs/conventions.md
"Wheel loads and the offload factor", D-10), written once (:func:`wheel_pair`) for the
static loads of the cars and for the engine's per-step response blocks (D-241)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["WheelLoads", "wheel_loads", "wheel_pair"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class WheelLoads:
    """Static vertical wheel loads of a car's (or train's) wheelsets, N (positive = pressing
    the wheel onto the rail, i.e. upward on the wheel).

    Attributes
    ----------
    P_L, P_R : ndarray, shape (n_wheelsets,)
        Left (y = +G/2) and right (y = −G/2) wheel, P = F_z/2 ± M_x/G, N.
    P_bar : ndarray, shape (n_wheelsets,)
        Mean static wheel load of the wheelset, (P_L + P_R)/2 = F_z/2, N (Eq. 55's P̄).
    """

    P_L: FloatArray
    P_R: FloatArray
    P_bar: FloatArray


def wheel_pair(F_z: Any, M_x: Any, gauge_m: float) -> tuple[Any, Any]:
    """The left and right wheels' vertical loads P_L = F_z/2 + M_x/G, P_R = F_z/2 − M_x/G
    of wheelsets' vertical forces F_z and roll moments M_x (N, N m; gauge G, m): arrays of
    any shape, real or complex (PEM's pseudo-responses)."""
    half = 0.5 * F_z
    roll = M_x / gauge_m
    return half + roll, half - roll


def wheel_loads(F_z: FloatArray, M_x: FloatArray, gauge_m: float) -> WheelLoads:
    """Per-wheel loads from a wheelset's vertical force and roll moment (docs/conventions.md
    "Wheel loads and the offload factor", D-10).

    Parameters
    ----------
    F_z : ndarray, shape (n,)
        Vertical contact force on each wheelset, upward positive, N.
    M_x : ndarray, shape (n,)
        Contact roll moment on each wheelset about x (right-handed), N m.
    gauge_m : float
        Distance G between the two contact points, m (contact at y = ±G/2).

    Returns
    -------
    WheelLoads
        ``P_L = F_z/2 + M_x/G``, ``P_R = F_z/2 − M_x/G``, ``P_bar = F_z/2``, N.
    """
    if not gauge_m > 0:
        raise ValueError(f"gauge_m must be > 0, got {gauge_m}")
    fz = np.asarray(F_z, dtype=float)
    mx = np.asarray(M_x, dtype=float)
    left, right = wheel_pair(fz, mx, gauge_m)
    return WheelLoads(P_L=left, P_R=right, P_bar=0.5 * fz)

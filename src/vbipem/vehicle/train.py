"""The train: the cars of a case assembled side by side (no inter-car coupling).

Cars are independent (the paper models no couplers), so every matrix is block-diagonal over
the cars. The v/w partition of Eq. 24 is kept globally:

- v (15·n_cars): car 1 [body (y, z, roll, pitch, yaw), bogie 1 (5), bogie 2 (5)], car 2, …
- w (12·n_cars): wheelsets in global order from the front of the train, 3 DOFs each
  (y, z, roll); wheelset l of the train is wheelset l mod 4 of car l // 4.

Units: SI (m, rad, kg, N, s); axes x forward, y left, z up (docs/conventions.md, D-1).
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vbipem.config import G_ACC, Case
from vbipem.kinematics import Kinematics
from vbipem.vehicle.car import (
    BODY_DOFS,
    BOGIE_DOFS,
    N_V,
    N_W,
    CarModel,
    build_car,
)
from vbipem.vehicle.wheel_loads import wheel_loads

__all__ = ["TrainModel", "build_train"]

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


@dataclass(frozen=True, eq=False)
class TrainModel:
    """All cars of a train, block-diagonal in the v/w partition of Eq. 24. Arrays are read-only.

    Attributes
    ----------
    cars : tuple of CarModel
        One model per car, front car first (cars of one type share a model).
    car_types : tuple of str
        Vehicle type name of each car (``case.train.cars``).
    kinematics : Kinematics
        Speed and wheelset start positions (decisions.md D-34), shared with the coupled
        system; ``speed_m_s`` and ``x_w0`` read it.
    gauge_m : float
        Track gauge G used for the wheel loads, m.
    M_v, K_vv, C_vv : ndarray, shape (15n, 15n)
        Body/bogie blocks, kg (kg m²), N/m, N s/m.
    M_w, K_ww, C_ww : ndarray, shape (12n, 12n)
        Wheelset blocks.
    K_vw, C_vw : ndarray, shape (15n, 12n)
        Body/bogie rows, wheelset columns.
    K_wv, C_wv : ndarray, shape (12n, 15n)
        Wheelset rows, body/bogie columns (transposes of the above).
    F_g_v : ndarray, shape (15n,)
        Gravity on the v DOFs (−m·g on z DOFs), N.
    F_g_w : ndarray, shape (12n,)
        Gravity on the w DOFs (−m·g on z DOFs), N.
    F_static_w : ndarray, shape (12n,)
        Static rail-on-wheelset contact force with the wheelsets held (y N, z N upward,
        roll N m).
    P_bar, P_L, P_R : ndarray, shape (4n,)
        Static wheel loads per wheelset: mean, left (y = +G/2), right (y = −G/2), N.
    wheelset_masses_kg : ndarray, shape (4n,)
        Mass of each wheelset, kg.
    body_v_index : ndarray of int, shape (n, 5)
        v indices of each car body's y, z, roll, pitch, yaw (CG motion).
    bogie_v_index : ndarray of int, shape (n, 2, 5)
        v indices of each car's front and rear bogie DOFs.
    wheelset_w_index : ndarray of int, shape (4n, 3)
        w indices of each wheelset's y, z, roll (global wheelset order).
    wheelset_car : ndarray of int, shape (4n,)
        Car (0-based) that each wheelset belongs to.
    v_labels, w_labels : tuple of str
        DOF labels, e.g. ``"car1.body.y"``, ``"car2.wheelset3.roll"``.
    """

    cars: tuple[CarModel, ...]
    car_types: tuple[str, ...]
    kinematics: Kinematics
    gauge_m: float
    M_v: FloatArray
    M_w: FloatArray
    K_vv: FloatArray
    K_vw: FloatArray
    K_wv: FloatArray
    K_ww: FloatArray
    C_vv: FloatArray
    C_vw: FloatArray
    C_wv: FloatArray
    C_ww: FloatArray
    F_g_v: FloatArray
    F_g_w: FloatArray
    F_static_w: FloatArray
    P_bar: FloatArray
    P_L: FloatArray
    P_R: FloatArray
    wheelset_masses_kg: FloatArray
    body_v_index: IntArray
    bogie_v_index: IntArray
    wheelset_w_index: IntArray
    wheelset_car: IntArray
    v_labels: tuple[str, ...]
    w_labels: tuple[str, ...]
    #: v index of each wheelset's yaw, shape (4n,), under ``contact = "creep"`` (19 v DOFs
    #: per car); empty otherwise (15 per car, no wheelset yaw)
    wheelset_yaw_v_index: IntArray = dataclasses.field(
        default_factory=lambda: np.zeros(0, dtype=np.intp)
    )

    @property
    def speed_m_s(self) -> float:
        """Train speed V, m/s (``kinematics.speed_m_s``)."""
        return self.kinematics.speed_m_s

    @property
    def x_w0(self) -> FloatArray:
        """x of every wheelset at t = 0, front first (decreasing), m, shape (4n,):
        ``case.train.front_position_m + case.wheelset_offsets_m()`` (``kinematics.x_w0``)."""
        return self.kinematics.x_w0

    @property
    def n_cars(self) -> int:
        """Number of cars."""
        return len(self.cars)

    @property
    def n_wheelsets(self) -> int:
        """Number of wheelsets (4 per car)."""
        return 4 * len(self.cars)

    @property
    def n_v(self) -> int:
        """Number of v DOFs (15 per car, 19 with the wheelsets' yaw)."""
        return int(self.M_v.shape[0])

    @property
    def n_w(self) -> int:
        """Number of w DOFs (12 per car)."""
        return N_W * len(self.cars)

    @property
    def body_lateral_v_index(self) -> IntArray:
        """v index of each car body's lateral DOF y (at the CG), shape (n,)."""
        return self.body_v_index[:, 0]

    @property
    def body_vertical_v_index(self) -> IntArray:
        """v index of each car body's vertical DOF z (at the CG), shape (n,)."""
        return self.body_v_index[:, 1]

    @property
    def weight_n(self) -> float:
        """Weight of the whole train, N."""
        return float(sum(c.params.total_mass_kg for c in self.cars) * G_ACC)

    def wheelset_x(self, t: float | FloatArray) -> FloatArray:
        """Wheelset positions x_w0 + V t, m; t in s (scalar or (n_t,) -> (n_t, 4n))."""
        return self.kinematics.positions(t)


def _frozen(arr: NDArray[Any]) -> NDArray[Any]:
    """``arr`` made read-only (returned for chaining)."""
    arr.setflags(write=False)
    return arr


def _block_diag(blocks: Sequence[FloatArray], rows: int, cols: int) -> FloatArray:
    """Block-diagonal stack of equally sized ``rows × cols`` blocks (empty input allowed)."""
    out = np.zeros((rows * len(blocks), cols * len(blocks)))
    for i, blk in enumerate(blocks):
        out[i * rows : (i + 1) * rows, i * cols : (i + 1) * cols] = blk
    return out


def _yaw_index(first_v: IntArray) -> IntArray:
    """v index of every wheelset's yaw: the four after each car's 15 body and bogie DOFs."""
    return np.asarray((first_v[:, None] + N_V + np.arange(4)).reshape(-1), dtype=np.intp)


def build_train(case: Case, kinematics: Kinematics | None = None) -> TrainModel:
    """Assemble the train of ``case`` (``case.train.cars`` from ``case.vehicles``).

    Parameters
    ----------
    case : Case
        The analysis case; uses ``train`` (cars, speed, front position, car spacing),
        ``vehicles`` and ``track.gauge_m``.
    kinematics : Kinematics, optional
        The case's kinematics to hold (the coupled system passes its own); default
        ``Kinematics.from_case(case)``.

    Returns
    -------
    TrainModel
        Block-diagonal matrices and per-wheelset data; an empty ``case.train.cars`` gives an
        empty but valid model (all arrays 0-sized).
    """
    types = tuple(case.train.cars)
    yaw = case.analysis.effective_contact == "creep"
    models = {
        name: build_car(case.vehicles[name], wheelset_yaw=yaw) for name in dict.fromkeys(types)
    }
    n_vc = N_V + 4 if yaw else N_V  # v DOFs per car
    cars = tuple(models[name] for name in types)
    n = len(cars)
    gauge = case.track.gauge_m

    def blocks(attr: str) -> list[FloatArray]:
        return [getattr(c, attr) for c in cars]

    def cat(attr: str) -> FloatArray:
        return np.concatenate([getattr(c, attr) for c in cars]) if cars else np.zeros(0)

    F_static_w = cat("F_static_w")
    per_ws = F_static_w.reshape(-1, 3)
    loads = wheel_loads(per_ws[:, 1], per_ws[:, 2], gauge)
    first_v = n_vc * np.arange(n, dtype=np.intp)
    v_labels = tuple(f"car{i + 1}.{lab}" for i, c in enumerate(cars) for lab in c.v_labels)
    w_labels = tuple(f"car{i + 1}.{lab}" for i, c in enumerate(cars) for lab in c.w_labels)
    logger.debug(
        "train built: %d cars, %d v DOFs, %d w DOFs, V = %.3f m/s",
        n,
        n_vc * n,
        N_W * n,
        case.train.speed_m_s,
    )
    return TrainModel(
        cars=cars,
        car_types=types,
        kinematics=Kinematics.from_case(case) if kinematics is None else kinematics,
        gauge_m=gauge,
        M_v=_frozen(_block_diag(blocks("M_v"), n_vc, n_vc)),
        M_w=_frozen(_block_diag(blocks("M_w"), N_W, N_W)),
        K_vv=_frozen(_block_diag(blocks("K_vv"), n_vc, n_vc)),
        K_vw=_frozen(_block_diag(blocks("K_vw"), n_vc, N_W)),
        K_wv=_frozen(_block_diag(blocks("K_wv"), N_W, n_vc)),
        K_ww=_frozen(_block_diag(blocks("K_ww"), N_W, N_W)),
        C_vv=_frozen(_block_diag(blocks("C_vv"), n_vc, n_vc)),
        C_vw=_frozen(_block_diag(blocks("C_vw"), n_vc, N_W)),
        C_wv=_frozen(_block_diag(blocks("C_wv"), N_W, n_vc)),
        C_ww=_frozen(_block_diag(blocks("C_ww"), N_W, N_W)),
        F_g_v=_frozen(cat("F_g_v")),
        F_g_w=_frozen(cat("F_g_w")),
        F_static_w=_frozen(F_static_w),
        P_bar=_frozen(loads.P_bar),
        P_L=_frozen(loads.P_L),
        P_R=_frozen(loads.P_R),
        wheelset_masses_kg=_frozen(cat("wheelset_masses_kg")),
        body_v_index=_frozen(first_v[:, None] + BODY_DOFS),
        bogie_v_index=_frozen(first_v[:, None, None] + BOGIE_DOFS),
        # car after car, each car's WHEELSET_DOFS block: one running count
        wheelset_w_index=_frozen(np.arange(N_W * n, dtype=np.intp).reshape(4 * n, 3)),
        wheelset_car=_frozen(np.repeat(np.arange(n, dtype=np.intp), 4)),
        v_labels=v_labels,
        w_labels=w_labels,
        wheelset_yaw_v_index=_frozen(_yaw_index(first_v) if yaw else np.zeros(0, np.intp)),
    )

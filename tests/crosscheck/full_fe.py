"""A reference without modal truncation: the train on the full finite-element structure in
physical coordinates (decisions.md D-39, docs/validation.md "Converged wheel–rail forces").

Every DOF of the rails, fasteners, girders and piers is kept; the wheelsets are DOFs of their
own, tied to the rail's contact points Γ N(x(t)) u by a contact spring K_c: the linearized
Hertzian springs of ``analysis.contact = "hertz_linear"``, or, for perfect contact, the stiff
spring that the coupled system also uses where a contact direction has no flexibility
(10⁴ fastener stiffnesses, :meth:`~vbipem.coupling.system.CoupledSystem.residual_stiffness`).
Eqs. 30–32 are not used: no W, Ẇ, Ẅ, no modes. The average-acceleration Newmark rule
advances

    [M_v, 0, 0; 0, M_w, 0; 0, 0, M] ẍ + C ẋ + K(t) x = [0; K_c r; −N_cᵀ K_c r],
    K(t) = [K_vv, K_vw, 0; K_wv, K_ww + K_c, −K_c N_c; 0, −N_cᵀ K_c, K + N_cᵀ K_c N_c],

with a sparse LU of the operator at every step. It is slow (one factorisation per step) and
meant for reduced cases in the tests: an independent route to the wheel–rail forces.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spl
from numpy.typing import NDArray

from vbipem.coupling.system import CoupledSystem
from vbipem.solvers.columns.engine import run_in_steps, time_grid

__all__ = ["FullResponse", "simulate_full"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class FullResponse:
    """Time histories of the reference, (n_t, ·, m): time (s); car-body lateral and
    vertical accelerations (m/s², per car); wheelset lateral and vertical contact forces and
    the left and right wheel loads (N, per wheelset, dynamic: gravity excluded); bridge
    lateral and vertical accelerations at the span midpoints (m/s²)."""

    time: Array
    car_lateral_acceleration: Any
    car_vertical_acceleration: Any
    wheel_lateral_force: Any
    wheel_vertical_force: Any
    wheel_left_load: Any
    wheel_right_load: Any
    bridge_lateral_acceleration: Any
    bridge_vertical_acceleration: Any


def _contact_rows(system: CoupledSystem, t: float) -> sp.csr_matrix:
    """N_c = Γ N(x(t)) (3 N_w × n_free): the rail's contact points in wheelset coordinates."""
    it = system.structure.rail_interpolation(system.wheel_positions(t))
    Nm = it.matrix(system.structure.n_free)  # rows (y_L, z_L, y_R, z_R) per wheelset
    nw = system.n_wheelsets
    G = sp.kron(sp.identity(nw), sp.csr_matrix(system.gamma))
    return sp.csr_matrix(G @ Nm)


def _contact_stiffness(system: CoupledSystem, t: float, lateral: float) -> Array:
    """K_c (3 N_w × 3 N_w): the Hertzian springs (hertz_linear) or the stiff perfect contact,
    with the coupled system's floor where a direction has no flexibility, and the lateral
    stiffness ``lateral`` (N/m) of each wheelset."""
    tr = system.train
    g = system.gamma
    F = np.zeros((tr.P_L.size, 4, 4))
    if system.contact == "hertz_linear":
        F = system.hertz_flexibility()
    flex = np.einsum("dc,lce,fe->ldf", g, F, g)
    floor = 1e-4 / system.case.track.fastener_vertical_stiffness_n_m
    k = np.linalg.inv(flex + floor * np.eye(3))
    k[:, 0, :] = 0.0
    k[:, :, 0] = 0.0
    k[:, 0, 0] = lateral
    return np.asarray(sp.block_diag(list(k)).toarray())


#: lateral contact stiffness of the reference, N/m: a wheelset on a spring stiffer than
#: about 10¹⁰ N/m is fed energy by every rail node it crosses (the cubic rail's curvature
#: jumps there) and the undamped trapezoidal rule lets it grow
LATERAL_CONTACT_N_M = 1.0e9


def physical_matrices(system: CoupledSystem) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix]:
    """M, C and K of the train and the structure in physical coordinates, without the contact
    springs: DOFs [car bodies and bogies (v); wheelsets (w); structure's free DOFs]."""
    st, tr = system.structure, system.train
    M = sp.block_diag([sp.csr_matrix(tr.M_v), sp.csr_matrix(tr.M_w), st.M]).tocsr()
    Cv = sp.csr_matrix(np.block([[tr.C_vv, tr.C_vw], [tr.C_wv, tr.C_ww]]))
    Kv = sp.csr_matrix(np.block([[tr.K_vv, tr.K_vw], [tr.K_wv, tr.K_ww]]))
    C = sp.block_diag([Cv, st.C]).tocsr()
    K = sp.block_diag([Kv, st.K]).tocsr()
    return M, C, K


def simulate_full(
    system: CoupledSystem,
    track: Any,
    lateral_stiffness_n_m: float = LATERAL_CONTACT_N_M,
) -> FullResponse:
    """The response of the full finite-element model to the track irregularities of
    ``track`` (a block with ``wheel_inputs(t)``, e.g.
    :class:`vbipem.solvers.drivers.deterministic.TrackProfiles`, real or complex columns), over the
    analysis window of ``system`` with its run-in.

    ``system`` provides the structure (its sparse M, C, K; the modes are not used), the train,
    the kinematics and the contact model (``"perfect"`` or ``"hertz_linear"``), with the time step
    ``analysis.dt_s`` of its case. The wheelsets' lateral contact spring is
    ``lateral_stiffness_n_m``.
    """
    if system.contact not in ("perfect", "hertz_linear"):
        raise ValueError(
            f"the full model runs perfect or hertz_linear contact, not {system.contact!r}"
        )
    case = system.case
    st, tr = system.structure, system.train
    times = time_grid(system)
    h = float(times[1] - times[0])
    nv, nr, nf = system.n_v, 3 * system.n_wheelsets, st.n_free
    n = nv + nr + nf
    c1, c2 = 2.0 / h, 4.0 / (h * h)
    M, C, K0 = physical_matrices(system)
    k0 = run_in_steps(case, [track], h)
    t_first = float(times[0])
    n_steps = times.size - 1 + k0
    m = track.m
    # complex unless the block says otherwise, as the engine reads blocks (PEM blocks are complex)
    dtype = complex if getattr(track, "complex", True) else float
    x = np.zeros((n, m), dtype=dtype)
    v = np.zeros_like(x)
    a = np.zeros_like(x)
    out = _buffers(system, times.size, m, dtype)
    rows_y, rows_z = st.midspan_rows("y"), st.midspan_rows("z")
    body_y = np.asarray(tr.body_lateral_v_index, dtype=int)
    body_z = np.asarray(tr.body_vertical_v_index, dtype=int)
    sw, su = slice(nv, nv + nr), slice(nv + nr, n)
    for k in range(1, n_steps + 1):
        t = t_first + (k - k0) * h
        Nc = _contact_rows(system, t)
        Kc = sp.csr_matrix(_contact_stiffness(system, t, lateral_stiffness_n_m))
        KcN = Kc @ Nc
        Kt = K0 + _coupling(nv, nr, nf, Kc, KcN, Nc)
        r = np.asarray(track.wheel_inputs(t)[0])
        F = np.zeros((n, m), dtype=dtype)
        F[sw] = Kc @ r
        F[su] = -(KcN.T @ r)
        A = (Kt + c1 * C + c2 * M).tocsc()
        rhs = F + M @ (c2 * x + 2.0 * c1 * v + a) + C @ (c1 * x + v)
        xn = spl.splu(A).solve(rhs) if dtype is float else _solve_complex(A, rhs)
        vn = c1 * (xn - x) - v
        a = c2 * (xn - x) - 2.0 * c1 * v - a
        x, v = xn, vn
        if k < k0:
            continue
        fc = -(Kc @ (x[sw] - Nc @ x[su] - r))
        _record(out, k - k0, a[:nv], a[su], fc, system.gauge, (body_y, body_z, rows_y, rows_z))
    return FullResponse(
        time=times,
        car_lateral_acceleration=out["car_y"],
        car_vertical_acceleration=out["car_z"],
        wheel_lateral_force=out["fy"],
        wheel_vertical_force=out["fz"],
        wheel_left_load=out["pl"],
        wheel_right_load=out["pr"],
        bridge_lateral_acceleration=out["by"],
        bridge_vertical_acceleration=out["bz"],
    )


def _buffers(system: CoupledSystem, n_t: int, m: int, dtype: Any) -> dict[str, Any]:
    """Zeroed output histories (n_t, ·, m) of every output of :class:`FullResponse`."""
    tr, st = system.train, system.structure
    sizes = {
        "car_y": len(tr.body_lateral_v_index),
        "car_z": len(tr.body_vertical_v_index),
        **{k: system.n_wheelsets for k in ("fy", "fz", "pl", "pr")},
        "by": st.midspan_rows("y").shape[0],
        "bz": st.midspan_rows("z").shape[0],
    }
    return {k: np.zeros((n_t, size, m), dtype=dtype) for k, size in sizes.items()}


def _record(
    out: dict[str, Any], j: int, a_v: Any, a_u: Any, fc: Any, gauge: float, rows: tuple
) -> None:
    """The outputs of step j: car-body and bridge accelerations, contact forces and loads."""
    body_y, body_z, rows_y, rows_z = rows
    out["car_y"][j] = a_v[body_y]
    out["car_z"][j] = a_v[body_z]
    out["fy"][j] = fc[0::3]
    out["fz"][j] = fc[1::3]
    out["pl"][j] = 0.5 * fc[1::3] + fc[2::3] / gauge
    out["pr"][j] = 0.5 * fc[1::3] - fc[2::3] / gauge
    out["by"][j] = rows_y @ a_u
    out["bz"][j] = rows_z @ a_u


def _coupling(
    nv: int, nr: int, nf: int, Kc: sp.csr_matrix, KcN: sp.csr_matrix, Nc: sp.csr_matrix
) -> sp.csr_matrix:
    """The contact springs' part of K(t), on [u_v, u_w, u]."""
    zv = sp.csr_matrix((nv, nv))
    return sp.csr_matrix(
        sp.bmat(
            [
                [zv, None, None],
                [None, Kc, -KcN],
                [None, -KcN.T, Nc.T @ KcN],
            ],
            format="csr",
        )
    )


def _solve_complex(A: sp.csc_matrix, rhs: Array) -> Array:
    lu = spl.splu(A)
    return np.asarray(lu.solve(np.ascontiguousarray(rhs.real))) + 1j * np.asarray(
        lu.solve(np.ascontiguousarray(rhs.imag))
    )

"""The creep tie of ``analysis.contact = "creep"`` (decisions.md D-205): the rows D that pick
each wheelset's lateral motion relative to the rail under it and its yaw out of the coupled
system's state, the creep and gravitational stiffness K_c and damping C_c on them
(:mod:`vbipem.vehicle.creep`), and the input the alignment gives them.

The creep forces on wheelset l, [F_y, M_z] = −K_c [w̃_y − W_y s, ψ] − C_c [w̃̇_y − W_y ṡ + ṙ_y, ψ̇]
(w̃ = u_w − r_e, the coupled system's wheelset coordinates; ṙ_y the rate along the wheel's
path of the lateral effective irregularity, less the rails' own velocity in it), enter the
operator as K += Dᵀ K_c D, C += Dᵀ C_c D and the load as Dᵀ(−C_c [ṙ_y; 0]); Dᵀ returns −F_y
to the rail through W_yᵀ and M_z to the yaw alone.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from vbipem.config import Case
from vbipem.coupling.system_view import SystemView
from vbipem.linalg import rmatmul
from vbipem.vehicle import TrainModel
from vbipem.vehicle.creep import coefficients_of_case, profile_of_case, wheelset_creep_matrices

Array = NDArray[np.float64]
AnyArray = NDArray[Any]


def creep_rows(system: SystemView, W: Array) -> Array:
    """D (2 N_w × n): per wheelset its lateral motion relative to the rail under it,
    w̃_y − W_y s, and its yaw ψ, from the state X (contact "creep", D-205)."""
    nw, nv, o = system.n_wheelsets, system.n_v, system.s_offset
    D = np.zeros((2 * nw, system.n))
    rows = 2 * np.arange(nw)
    D[rows, nv + 3 * np.arange(nw)] = 1.0
    D[rows, o:] = -W[3 * np.arange(nw)]
    D[rows + 1, system.train.wheelset_yaw_v_index] = 1.0
    return D


def creep_blocks(system: SystemView) -> tuple[Array, Array]:
    """K_c and C_c of all wheelsets, block-diagonal (2 N_w × 2 N_w)."""
    if system.creep_k is None or system.creep_c is None:
        raise ValueError("contact 'creep' needs creep_k and creep_c (build_system)")
    nw = system.n_wheelsets
    kc = np.zeros((2 * nw, 2 * nw))
    cc = np.zeros((2 * nw, 2 * nw))
    for l in range(nw):
        kc[2 * l : 2 * l + 2, 2 * l : 2 * l + 2] = system.creep_k[l]
        cc[2 * l : 2 * l + 2, 2 * l : 2 * l + 2] = system.creep_c[l]
    return kc, cc


def creep_input(system: SystemView, rd_conv: AnyArray) -> AnyArray:
    """The creep forces' own input (2 N_w × m): −C_c [ṙ_y; 0] per wheelset, ṙ_y the rate of
    the lateral effective irregularity along the wheel's path (alignment; the convective
    part of the quasi-static rail motion), which the creepage ξ_y = (ẏ_w − ∂_t y_rail)/V
    − ψ holds besides the relative motion (D-205)."""
    if system.creep_c is None:
        raise ValueError("contact 'creep' needs creep_c (build_system)")
    ry = rd_conv[0::3]
    return -(system.creep_c[:, :, 0][:, :, None] * ry[:, None, :]).reshape(
        2 * system.n_wheelsets, -1
    )


def add_creep_tie(system: SystemView, W: Array, K: Array, C: Array) -> None:
    """K += Dᵀ K_c D, C += Dᵀ C_c D (in place) for the structure rows W of the step."""
    D = creep_rows(system, W)
    kc, cc = creep_blocks(system)
    K += D.T @ (kc @ D)
    C += D.T @ (cc @ D)


def creep_load(system: SystemView, W: Array, rd: AnyArray, rd_conv: AnyArray | None) -> AnyArray:
    """The creep forces' load on the coupled system, Dᵀ(−C_c [ṙ_y; 0]) (n × m); ṙ_y from
    ``rd_conv`` (ṙ_e less the rails' own velocity in it), or ``rd`` where that is None."""
    cin = creep_input(system, rd if rd_conv is None else rd_conv)
    return np.asarray(creep_rows(system, W).T @ cin)


def with_creep_force(
    system: SystemView,
    f_w: AnyArray,
    W: Array,
    x: AnyArray,
    v: AnyArray,
    rd: AnyArray,
    rd_conv: AnyArray | None,
) -> AnyArray:
    """The wheelsets' contact forces ``f_w`` (3 N_w × m) with their lateral rows replaced by
    the creep force F_y (the Hertzian tie carries no lateral force under creep); ṙ_y as in
    :func:`creep_load`."""
    f = creep_forces(system, W, x, v, rd if rd_conv is None else rd_conv)
    out = np.array(f_w, dtype=np.result_type(f_w, f))
    out[0::3] = f[0::2]
    return out


def creep_forces(
    system: SystemView, W: Array, x: AnyArray, v: AnyArray, rd_conv: AnyArray
) -> AnyArray:
    """[F_y, M_z] of every wheelset (2 N_w × m) for states x, ẋ (n × m)."""
    D = creep_rows(system, W)
    kc, cc = creep_blocks(system)
    out = -rmatmul(kc, rmatmul(D, x)) - rmatmul(cc, rmatmul(D, v))
    return np.asarray(out + creep_input(system, rd_conv))


def creep_matrices(case: Case, train: TrainModel) -> tuple[Array | None, Array | None]:
    """K_c, C_c of every wheelset (N_w × 2 × 2; contact "creep", vbipem.vehicle.creep), else
    None, None. The coefficients follow from each wheelset's mean static wheel load."""
    if case.analysis.effective_contact != "creep" or not train.n_wheelsets:
        return None, None
    profile = profile_of_case(case)
    kk, cc = [], []
    for l in range(train.n_wheelsets):
        coeffs = coefficients_of_case(case, float(train.P_bar[l]))
        k, c = wheelset_creep_matrices(
            coeffs, profile, train.speed_m_s, 2.0 * float(train.P_bar[l])
        )
        kk.append(k)
        cc.append(c)
    return np.array(kk), np.array(cc)

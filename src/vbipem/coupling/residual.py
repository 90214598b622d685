"""The moving residual coordinates of the ``"residual"`` rail model (decisions.md D-39).

X = [u_v, (u_w), z, q]: the structure's coordinates are s = [z; q], the residual coordinates
z (one per wheelset DOF y, z, φ: the rail's deflection under the wheels that the bridge modes
miss, :mod:`vbipem.structure.residual`) and the modal coordinates q. The rail under wheelset
l moves by W_s s = z_l + W_l q, so the contact rows of s are W_s = [I, W], Ẇ_s = [0, Ẇ],
Ẅ_s = [0, Ẅ] (the residual shapes move with the wheels; their convective terms are of order
(V/c_cr)² and left out, D-39), and the structure's own blocks are

    M_s = [M_r, 0; 0, I],  C_s = [C_r, C_zq; C_zqᵀ, C_q],  K_s = [K_r, 0; 0, Ω²]

with the residual stiffness, mass and damping of every wheelset pair closer than
:data:`RESIDUAL_COUPLING_M` (farther pairs: 0).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from vbipem.coupling.system import CoupledSystem

Array = NDArray[np.float64]

#: wheelsets closer than this share residual terms, m (the rail's static deflection under a
#: wheel decays as exp(−β x), 1/β ≈ 0.5–0.8 m: at 6 m below 10⁻³ of the wheel's own)
RESIDUAL_COUPLING_M = 6.0


@dataclass(frozen=True)
class StructureBlocks:
    """The structure's part of the operator at one time, on s = [z; q]: contact rows
    W_s, Ẇ_s, Ẅ_s (3 N_w × n_s) and M_s, C_s, K_s (n_s × n_s)."""

    W: Array
    Wd: Array
    Wdd: Array
    M: Array
    C: Array
    K: Array


def band_width_nodes(system: CoupledSystem) -> int:
    """Rail nodes within which residual terms are kept: the coupling distance over the
    shortest rail element, plus the element each wheel stands on."""
    dx = float(np.min(np.diff(system.structure.rail_x)))
    return int(np.ceil(RESIDUAL_COUPLING_M / dx)) + 2


def residual_matrices(
    system: CoupledSystem, t: float, W: Array
) -> tuple[Array, Array, Array, Array]:
    """K_r, C_r, M_r (3 N_w × 3 N_w) and C_zq (3 N_w × n_q) at time t (module docstring);
    W = Γ N Φ of the same time."""
    band = system.residual
    if band is None:
        raise ValueError("the residual coordinates need the residual band (rail_model residual)")
    nw = system.n_wheelsets
    x = system.wheel_positions(t)
    it = system.structure.rail_interpolation(x)
    g = system.gamma
    # Γ N rows of wheelset l over its 16 rail DOFs (contact c, shape function k)
    coef = np.einsum("dc,lck->ldck", g, it.N.reshape(nw, 4, 4)).reshape(nw, 3, 16)
    pairs = np.argwhere(np.abs(x[:, None] - x[None, :]) <= RESIDUAL_COUPLING_M)
    blocks = band.pair_blocks(it.dofs.reshape(nw, 16), coef, pairs)
    parts = []
    for blk in blocks:
        full = np.zeros((nw, 3, nw, 3))
        full[pairs[:, 0], :, pairs[:, 1], :] = blk
        parts.append(full.reshape(3 * nw, 3 * nw))
    f_full, g_full, d_full = parts
    om2 = system.modes.omega**-2.0
    Xc = system.contact_rows(t, band.kinv_c_phi)[0]  # Γ N K⁻¹ C Φ
    Wo = W * om2
    WoCq = Wo @ system.Cq
    F = f_full - Wo @ W.T
    G = g_full - (Wo * om2) @ W.T
    D = d_full - Xc @ Wo.T - Wo @ Xc.T + WoCq @ Wo.T
    xw = np.repeat(x, 3)
    near = np.abs(xw[:, None] - xw[None, :]) <= RESIDUAL_COUPLING_M
    F, G, D = (0.5 * (a + a.T) * near for a in (F, G, D))
    Kr = np.linalg.inv(F)
    Kr = 0.5 * (Kr + Kr.T)
    Mr = Kr @ G @ Kr
    Cr = Kr @ D @ Kr
    Czq = Kr @ (Xc - WoCq)
    return Kr, 0.5 * (Cr + Cr.T), 0.5 * (Mr + Mr.T), Czq


def last_structure_blocks(system: CoupledSystem, t: float) -> StructureBlocks:
    """The structure blocks :func:`structure_blocks` built last, which must be those of time
    ``t`` (``system.matrices_at(t)`` builds them under the residual rail)."""
    hit = system._blocks_cache
    if hit is None or hit[0] != t:
        raise ValueError(f"no structure blocks of t = {t:g} s: call system.matrices_at(t) first")
    blocks: StructureBlocks = hit[2]
    return blocks


def structure_blocks(
    system: CoupledSystem, t: float, W: Array, Wd: Array, Wdd: Array
) -> StructureBlocks:
    """W_s, Ẇ_s, Ẅ_s and M_s, C_s, K_s at time t from the modal rows W, Ẇ, Ẅ (cached per
    time: the engine asks for them once for the operator and again for the outputs)."""
    hit = system._blocks_cache
    if hit is not None and hit[0] == t and hit[1] is W:
        return hit[2]
    r, nq = W.shape
    Kr, Cr, Mr, Czq = residual_matrices(system, t, W)
    eye = np.eye(r)
    ns = r + nq
    M = np.zeros((ns, ns))
    C = np.zeros((ns, ns))
    K = np.zeros((ns, ns))
    M[:r, :r] = Mr
    M[r:, r:][np.diag_indices(nq)] = 1.0
    C[:r, :r] = Cr
    C[:r, r:] = Czq
    C[r:, :r] = Czq.T
    C[r:, r:] = system.Cq
    K[:r, :r] = Kr
    K[r:, r:] = system.Kq
    out = StructureBlocks(
        W=np.hstack([eye, W]),
        Wd=np.hstack([np.zeros_like(eye), Wd]),
        Wdd=np.hstack([np.zeros_like(eye), Wdd]),
        M=M,
        C=C,
        K=K,
    )
    system._blocks_cache = (t, W, out)
    return out

"""The moving residual coordinates of the ``"residual"`` rail model (decisions.md D-39).

X = [u_v, (u_w), z, q]: the structure's coordinates are s = [z; q], the residual coordinates
z (one per wheelset DOF y, z, φ: the rail's deflection under the wheels that the bridge modes
miss, :mod:`vbipem.structure.residual_band`) and the modal coordinates q. The rail under wheelset
l moves by W_s s = z_l + W_l q, so the contact rows of s are W_s = [I, W], Ẇ_s = [0, Ẇ],
Ẅ_s = [0, Ẅ], and the structure's own blocks are

    M_s = [M_r, 0; 0, I],  C_s = [C_r + C_v, C_zq; C_zqᵀ, C_q],  K_s = [K_r + K_v, 0; K_qz, Ω²]

with the residual stiffness, mass and damping of every wheelset pair closer than
:data:`RESIDUAL_COUPLING_M` (farther pairs: 0). The residual shapes move with the wheels:
C_v, K_v and K_qz are the terms of their motion (:func:`convective_terms`, D-47). With
``analysis.residual_order = 2`` (D-45) each wheelset DOF has a second coordinate along the
damping's Krylov direction R C ψ₁, made to leave the contact point still: z = [z₁; z₂],
W_s = [I, 0, W], K_r block-diagonal and M_r, C_r full (:func:`_second_order`; the terms of
the shapes' motion are those of the first coordinates).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from vbipem.coupling.system_view import SystemView

if TYPE_CHECKING:
    from vbipem.config import Case

Array = NDArray[np.float64]

log = logging.getLogger(__name__)

#: wheelsets closer than this share residual terms, m (the rail's static deflection under a
#: wheel decays as exp(−β x), 1/β ≈ 0.5–0.8 m: at 6 m below 10⁻³ of the wheel's own)
RESIDUAL_COUPLING_M = 6.0


#: the fasteners' loss factor c ω/k at the track band's top frequency above which
#: ``analysis.residual_order = "auto"`` takes the damping's Krylov direction (D-50)
LOSS_FACTOR_FOR_ORDER_2 = 0.7


def residual_order(case: Case) -> int:
    """Residual vectors per wheelset DOF for ``analysis.residual_order``: its value, or for
    ``"auto"`` 2 where the fasteners' loss factor c ω/k at the track band's top frequency,
    ω = 2π V/λ_min, exceeds :data:`LOSS_FACTOR_FOR_ORDER_2` laterally or vertically, else 1
    (decisions.md D-50: the single static vector's damped receptance error grows with
    c ω/k, D-45). It depends on the model's keys and the irregularity's shortest
    wavelength, not on the sources, so that one built system serves every source. 1 where
    no residual rail runs (the modal rail, or no train)."""
    order = case.analysis.residual_order
    if case.analysis.effective_rail_model != "residual" or not case.train.cars:
        return 1
    if order != "auto":
        return int(order)
    tr = case.track
    omega = 2.0 * np.pi * case.train.speed_kmh / 3.6 / tr.irregularity.wavelength_m[0]
    eta = omega * max(
        tr.fastener_lateral_damping_ns_m / tr.fastener_lateral_stiffness_n_m,
        tr.fastener_vertical_damping_ns_m / tr.fastener_vertical_stiffness_n_m,
    )
    chosen = 2 if eta > LOSS_FACTOR_FOR_ORDER_2 else 1
    log.debug(
        "analysis.residual_order = auto: %d (the fasteners' loss factor %.3g at the track "
        "band's top, %.4g Hz; 2 above %g)",
        chosen,
        eta,
        omega / (2.0 * np.pi),
        LOSS_FACTOR_FOR_ORDER_2,
    )
    return chosen


@dataclass(frozen=True)
class StructureBlocks:
    """The structure's part of the operator at one time, on s = [z; q]: contact rows
    W_s, Ẇ_s, Ẅ_s (3 N_w × n_s), M_s, C_s, K_s (n_s × n_s) and the residual shapes'
    coefficients S (:class:`ResidualMatrices`)."""

    W: Array
    Wd: Array
    Wdd: Array
    M: Array
    C: Array
    K: Array
    S: Array


def band_width_nodes(system: SystemView) -> int:
    """Rail nodes within which residual terms are kept: the coupling distance over the
    shortest rail element, plus the element each wheel stands on."""
    dx = float(np.min(np.diff(system.structure.rail_x)))
    return int(np.ceil(RESIDUAL_COUPLING_M / dx)) + 2


class ResidualMatrices(NamedTuple):
    """The residual coordinates' blocks at one time (:func:`residual_matrices`): their own
    K_r, C_r, M_r (n_z × n_z), the damping coupling C_zq (n_z × n_q), and the terms of the
    shapes' motion (:func:`convective_terms`, zero at rest): ``C_conv`` on ż, ``K_conv`` on
    z in the z rows, ``K_qz`` (n_q × n_z) on z in the modal rows; ``S`` maps z onto the
    static shapes: the structure's residual motion is [R Bᵀ, R C R Bᵀ] S z (K_r with one
    vector per wheelset DOF, the order-2 change of coordinates with two)."""

    K: Array
    C: Array
    M: Array
    Czq: Array
    C_conv: Array
    K_conv: Array
    K_qz: Array
    S: Array


def residual_matrices(
    system: SystemView, t: float, W: Array, Wd: Array, convective: bool = True
) -> ResidualMatrices:
    """The residual coordinates' blocks at time t (module docstring); W = Γ N Φ and
    Ẇ = V Γ N_x Φ of the same time. ``convective = False`` leaves the terms of the shapes'
    motion zero (a train at rest)."""
    band = system.residual
    if band is None:
        raise ValueError("the residual coordinates need the residual band (rail_model residual)")
    nw = system.n_wheelsets
    x = system.wheel_positions(t)
    it = system.structure.rail_interpolation(x)
    # Γ N rows of wheelset l over its 16 rail DOFs (contact c, shape function k)
    coef = np.einsum("dc,lck->ldck", system.gamma, it.N.reshape(nw, 4, 4)).reshape(nw, 3, 16)
    pairs = np.argwhere(np.abs(x[:, None] - x[None, :]) <= RESIDUAL_COUPLING_M)
    kry = band.krylov
    bands: tuple[Array, ...] = (band.flex, band.mass, band.damp)
    if kry is not None:
        bands += (kry.damp12, kry.mass12, kry.mass22, kry.damp22)
    dofs = it.dofs.reshape(nw, 16)
    parts = _full(band.pair_blocks(dofs, coef, pairs, bands), pairs, nw)
    lam = system.modes.omega**-2.0
    Xc, Xcd, _ = system.contact_rows(t, band.kinv_c_phi)  # Γ N K⁻¹ C Φ and its rate
    Wo = W * lam
    c1t = Xc - Wo @ system.Cq  # (Φᵀ C ψ₁)ᵀ
    F = parts[0] - Wo @ W.T
    G = parts[1] - (Wo * lam) @ W.T
    D = parts[2] - Xc @ Wo.T - Wo @ c1t.T
    xw = np.repeat(x, 3)
    near = np.abs(xw[:, None] - xw[None, :]) <= RESIDUAL_COUPLING_M
    F, G, D = (0.5 * (a + a.T) * near for a in (F, G, D))
    Kr = np.linalg.inv(F)
    Kr = 0.5 * (Kr + Kr.T)
    Mr = Kr @ G @ Kr
    Cr = Kr @ D @ Kr
    Mr, Cr = 0.5 * (Mr + Mr.T), 0.5 * (Cr + Cr.T)
    conv = (np.zeros_like(Kr), np.zeros_like(Kr), np.zeros_like(c1t.T))
    if convective and system.speed != 0.0:
        rows_d = system.speed * np.einsum(
            "dc,lck->ldck", system.gamma, it.N_x.reshape(nw, 4, 4)
        ).reshape(nw, 3, 16)
        d_parts = _full(
            band.pair_blocks(dofs, coef, pairs, bands[:3], coef_right=rows_d), pairs, nw
        )
        d_parts += _full(band.pair_blocks(dofs, rows_d, pairs, (band.mass,)), pairs, nw)
        conv = convective_terms((Kr, Mr, Cr), d_parts, (W, Wd, Xcd, c1t), lam, system.Cq, near)
    if kry is not None:
        Ks, Cs, Ms, Czq, T = _second_order(system, t, parts[3:], (F, G, D, Kr), (W, c1t), near)
        r = Kr.shape[0]
        pad = (np.zeros_like(Ks), np.zeros_like(Ks), np.zeros((W.shape[1], 2 * r)))
        pad[0][:r, :r], pad[1][:r, :r], pad[2][:, :r] = conv
        return ResidualMatrices(Ks, Cs, Ms, Czq, *pad, T)
    return ResidualMatrices(Kr, Cr, Mr, Kr @ c1t, *conv, Kr)


def _full(blocks: list[Array], pairs: NDArray[np.intp], nw: int) -> list[Array]:
    """(3 N_w × 3 N_w) arrays of the wheelset-pair blocks ``blocks`` (P, 3, 3) at ``pairs``
    (the other pairs 0)."""
    out = []
    for blk in blocks:
        full = np.zeros((nw, 3, nw, 3))
        full[pairs[:, 0], :, pairs[:, 1], :] = blk
        out.append(full.reshape(3 * nw, 3 * nw))
    return out


def convective_terms(
    krmc: tuple[Array, Array, Array],
    d_parts: list[Array],
    rows: tuple[Array, Array, Array, Array],
    lam: Array,
    Cq: Array,
    near: NDArray[np.bool_],
) -> tuple[Array, Array, Array]:
    """The terms of the residual shapes' motion ψ̇ = R (Ḃᵀ − Bᵀ K_r Ḟ) K_r (decisions.md
    D-47): 2 ψᵀMψ̇ on ż, ψᵀCψ̇ − ψ̇ᵀMψ̇ on z in the z rows, Φᵀ C ψ̇ on z in the modal rows.

    B = Γ N, Ḃ = V Γ N_x; ``d_parts`` are the band products B K⁻¹ Ḃᵀ, B K⁻¹MK⁻¹ Ḃᵀ,
    B K⁻¹CK⁻¹ Ḃᵀ and Ḃ K⁻¹MK⁻¹ Ḃᵀ, ``rows`` W, Ẇ, Ḃ K⁻¹CΦ and B R C Φ, from which
    the modal parts of R = K⁻¹ − Φ Ω⁻² Φᵀ are taken off. Galerkin on u = Φ q + ψ z with
    ΦᵀMψ = 0 at every position (so also ΦᵀMψ̇ = 0); ψᵀMψ̈ = d/dt(ψᵀMψ̇) − ψ̇ᵀMψ̇ is kept
    without d/dt(ψᵀMψ̇), which vanishes on a uniform rail and is periodic in the fastener
    spacing with mean zero on a discrete one."""
    Kr, Mr, Cr = krmc
    W, Wd, Xcd, c1t = rows
    Wo, Wdo = W * lam, Wd * lam
    f0d, g0d, d0d, gdd = d_parts
    F0d = (f0d - Wo @ Wd.T) * near
    G0d = (g0d - (Wo * lam) @ Wd.T) * near
    D0d = (d0d - c1t @ Wdo.T - Wo @ Xcd.T) * near  # B K⁻¹CΦ − W Ω⁻² C_q = B R C Φ
    Gdd = (gdd - (Wdo * lam) @ Wd.T) * near
    Fd = F0d + F0d.T  # Ḟ
    FK = Fd @ Kr
    S = Kr @ G0d @ Kr - Mr @ FK  # ψᵀMψ̇
    psi_c_psid = Kr @ D0d @ Kr - Cr @ FK  # ψᵀCψ̇
    E = Gdd - G0d.T @ Kr @ Fd - Fd @ Kr @ G0d + Fd @ Mr @ Fd
    psid_m_psid = Kr @ (0.5 * (E + E.T)) @ Kr  # ψ̇ᵀMψ̇
    c1d = Xcd - Wdo @ Cq  # Ḃ R C Φ
    Kqz = (c1d.T - c1t.T @ Kr @ Fd) @ Kr  # Φᵀ C ψ̇
    return 2.0 * S, psi_c_psid - psid_m_psid, Kqz


def _second_order(
    system: SystemView,
    t: float,
    full: list[Array],
    fgdk: tuple[Array, Array, Array, Array],
    wc: tuple[Array, Array],
    near: NDArray[np.bool_],
) -> tuple[Array, Array, Array, Array, Array]:
    """The order-2 blocks on [ψ₁ K_r, (ψ₂ − ψ₁ F⁻¹ D) σ] = [ψ₁, ψ₂] T (decisions.md D-45),
    and T.

    ψ₂ = R C ψ₁ (R = K⁻¹ − Φ Ω⁻² Φᵀ, u₁ = C ψ₁): the Ritz matrices on [ψ₁, ψ₂] are
    K̂ = [F, D; D, P], M̂ = [G, Q; Qᵀ, S], Ĉ = [D, P; P, U] with P = u₁ᵀ R u₁,
    Q = ψ₁ᵀ M R u₁, S = u₁ᵀ R M R u₁, U = u₁ᵀ R C R u₁, each the band part (``full``: p, q,
    s, u of :class:`~vbipem.structure.residual_band.KrylovBand`) less its modal parts. The second
    vector is shifted along ψ₁ until its contact rows vanish (contact rows [I, 0, W]) and
    scaled by σ so that its stiffness has the diagonal of K_r; K_s is then block-diagonal."""
    band = system.residual
    assert band is not None and band.krylov is not None
    kry = band.krylov
    F, G, D, Kr = fgdk  # Kr = F⁻¹
    W, c1t = wc
    nq = W.shape[1]
    lam = system.modes.omega**-2.0
    Wo = W * lam
    rows = system.contact_rows(t, kry.rows)[0]
    AX2, AXm, AY3, AX3 = (rows[:, k * nq : (k + 1) * nq] for k in range(4))
    c1 = c1t.T  # Φᵀ C ψ₁ (n_q × r)
    h = AX2.T - kry.e1 @ Wo.T  # Φᵀ C K⁻¹ u₁
    p_full, q_full, s_full, u_full = full
    P = p_full - AX2 @ Wo.T - Wo @ AX2.T + Wo @ kry.e1 @ Wo.T - (c1t * lam) @ c1
    Q = q_full - AXm @ Wo.T - (Wo * lam) @ c1
    S = s_full - AY3 @ Wo.T - Wo @ AY3.T + Wo @ kry.xmx @ Wo.T - (c1t * lam**2) @ c1
    lcl = u_full - AX3 @ Wo.T - Wo @ AX3.T + Wo @ kry.xcx @ Wo.T
    hl = h.T * lam
    U = lcl - hl @ c1 - (c1t * lam) @ h + (c1t * lam) @ system.Cq @ (lam[:, None] * c1)
    c2 = h - system.Cq @ (lam[:, None] * c1)  # Φᵀ C ψ₂
    P, S, U = (0.5 * (a + a.T) * near for a in (P, S, U))
    Q = Q * near
    KrD = Kr @ D
    K22 = P - D @ KrD
    K22 = 0.5 * (K22 + K22.T)
    d22 = np.diag(K22)
    if np.any(d22 <= 0):
        raise ValueError(
            f"t = {t:g} s: the damping's residual direction is not independent of the static "
            "one (P − D F⁻¹ D not positive); use analysis.residual_order = 1"
        )
    sig = np.sqrt(np.diag(Kr) / d22)
    r = F.shape[0]
    T = np.zeros((2 * r, 2 * r))
    T[:r, :r] = Kr
    T[:r, r:] = -KrD * sig
    T[r:, r:] = np.diag(sig)
    Mh = np.block([[G, Q], [Q.T, S]])
    Ch = np.block([[D, P], [P, U]])
    Ms, Cs = T.T @ Mh @ T, T.T @ Ch @ T
    Ks = np.zeros_like(Ms)
    Ks[:r, :r] = Kr
    Ks[r:, r:] = sig[:, None] * K22 * sig[None, :]
    Czq = T.T @ np.vstack([c1t, c2.T])
    return Ks, 0.5 * (Cs + Cs.T), 0.5 * (Ms + Ms.T), Czq, T


def structure_blocks_at(system: SystemView, t: float) -> StructureBlocks:
    """The structure blocks of time ``t`` (:func:`structure_blocks` of the modal rows at t,
    built once per time: what the operator, the load and the outputs of a step share)."""
    return structure_blocks(system, t, *system.contact_rows(t, system.modes.phi))


def structure_blocks(
    system: SystemView, t: float, W: Array, Wd: Array, Wdd: Array, convective: bool = True
) -> StructureBlocks:
    """W_s, Ẇ_s, Ẅ_s and M_s, C_s, K_s at time t from the modal rows W, Ẇ, Ẅ (built anew at
    every call: a run that needs them twice at one time keeps them itself,
    :meth:`vbipem.solvers.columns.engine.Engine.structure_blocks`). With
    ``convective = False`` the terms of the shapes' motion are left out (the blocks of a
    train at rest in the same position: the stationary receptance)."""
    nc, nq = W.shape
    rm = residual_matrices(system, t, W, Wd, convective)
    Kr, Cr, Mr, Czq = rm.K + rm.K_conv, rm.C + rm.C_conv, rm.M, rm.Czq
    r = Kr.shape[0]  # n_z: 3 N_w, or 6 N_w with the second residual vector
    eye = np.eye(nc, r)  # the contact rows of z: [I, 0]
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
    K[r:, :r] = rm.K_qz
    out = StructureBlocks(
        W=np.hstack([eye, W]),
        Wd=np.hstack([np.zeros_like(eye), Wd]),
        Wdd=np.hstack([np.zeros_like(eye), Wdd]),
        M=M,
        C=C,
        K=K,
        S=rm.S,
    )
    return out


class OperatorMatrix:
    """A(t) = K + c1 C + c2 M of the coupled system under the residual rail with the
    wheelsets condensed (perfect contact), assembled directly: the same matrix as from
    ``system.matrices_at(t)`` (Eq. 32 with the structure blocks of :func:`structure_blocks`),
    with the contact terms in one product W_sᵀ [(K_w + c1 C_w + c2 M_w) W_s + (C_w + 2 c1 M_w)
    Ẇ_s + M_w Ẅ_s] instead of one per matrix, and the time-invariant vehicle blocks combined
    once. Calling it at t gives (A, (W_s, Ẇ_s, Ẅ_s), B_s), :meth:`assemble` (A, the
    structure blocks of t, B_s); B_s = (K_w + c1 C_w + c2 M_w)
    W_s + (C_w + 2 c1 M_w) Ẇ_s + M_w Ẅ_s is the inner factor of the contact product, the
    wheel rows of the step's load (``solvers.integration.residual_trapezoid``)."""

    def __init__(self, system: SystemView, c1: float, c2: float) -> None:
        if system.keeps_wheelsets or not system.n_z:
            raise ValueError("OperatorMatrix needs the residual rail with condensed wheelsets")
        tr = system.train
        self.system, self.c1, self.c2 = system, c1, c2
        self.A_vv = tr.K_vv + c1 * tr.C_vv + c2 * tr.M_v
        self.A_wv = tr.K_wv + c1 * tr.C_wv
        self.C_vw = tr.C_vw
        self.K_vw = tr.K_vw
        self.w0 = tr.K_ww + c1 * tr.C_ww + c2 * tr.M_w
        self.w1 = tr.C_ww + 2.0 * c1 * tr.M_w
        self.w2 = tr.M_w

    def __call__(self, t: float) -> tuple[Array, tuple[Array, Array, Array], Array]:
        A, blk, Bs = self.assemble(t)
        return A, (blk.W, blk.Wd, blk.Wdd), Bs

    def assemble(self, t: float) -> tuple[Array, StructureBlocks, Array]:
        """A, the structure blocks of t it was assembled from, and B_s."""
        sys_, c1, c2 = self.system, self.c1, self.c2
        nv, n = sys_.n_v, sys_.n
        blk = structure_blocks_at(sys_, t)
        Ws, Wsd, Wsdd = blk.W, blk.Wd, blk.Wdd
        A = np.empty((n, n))
        A[:nv, :nv] = self.A_vv
        A[:nv, nv:] = self.K_vw @ Ws + self.C_vw @ (Wsd + c1 * Ws)
        A[nv:, :nv] = Ws.T @ self.A_wv
        A[nv:, nv:] = blk.K + c1 * blk.C + c2 * blk.M
        Bs = self.w0 @ Ws + self.w1 @ Wsd + self.w2 @ Wsdd
        A[nv:, nv:] += Ws.T @ Bs
        return A, blk, Bs


def output_rows(
    system: SystemView, t: float, blocks: StructureBlocks
) -> tuple[Array, Array, Array]:
    """The bridge outputs' rows of the residual coordinates at time t (decisions.md D-49):
    the residual motion [R Bᵀ, R C R Bᵀ] S z moves the output rows O (``Engine.Oyz``'s rows)
    by P z, P = [B R Oᵀ, B R C R Oᵀ]ᵀ S, and accelerates them by P z̈ + 2 Ṗ ż + P̈ z with
    Ṗ, P̈ the rates of the wheels' positions in B (Ḃ = V Γ N_x, B̈ = V² Γ N_xx); the rates of S
    (K_r changes as the wheels pass fasteners, above the bridge outputs' low-pass) are left
    out. Returns P, Ṗ, P̈ (n_out × n_z); ``blocks``: the structure blocks of t
    (:func:`structure_blocks_at`), whose S they take."""
    band = system.residual
    if band is None or band.outputs is None:
        raise ValueError("the residual output rows need the residual band (rail_model residual)")
    S = blocks.S
    r = 3 * system.n_wheelsets
    no = band.outputs.shape[1] // system.residual_order
    rows = system.contact_rows(t, band.outputs)  # each (r, order × n_out)
    out = []
    for L in rows:
        P = L[:, :no].T @ S[:r]
        if system.residual_order == 2:
            P += L[:, no:].T @ S[r:]
        out.append(P)
    return out[0], out[1], out[2]

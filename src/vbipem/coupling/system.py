"""The coupled vehicle–track–bridge system of Eq. 32 in reduced coordinates.

Unknowns X = [u_v, q]: the car-body and bogie DOFs of all cars (15 per car) and the modal
coordinates q of the track–bridge structure (rails + fasteners + bridge, Eqs. 27–29). The
wheelsets follow the rails plus the irregularity (perfect contact, Eq. 30):

    u_w = W q + r_e,   u̇_w = W q̇ + Ẇ q + ṙ_e,   ü_w = W q̈ + 2 Ẇ q̇ + Ẅ q + r̈_e,

with W(t) = Γ N(x(t)) Φ, Ẇ = V Γ N_x Φ, Ẅ = V² Γ N_xx Φ, and r_e the "effective
irregularity" seen by the wheelsets: the track irregularity and, in the quasi-static
decomposition (Eqs. 34–46), the quasi-static rail motion W_g u_g with W_g = Γ N R_r.
Eliminating the contact forces (shared/reference/coupled-system.md; paper Appendix a.5–a.9
with Γ⁻¹ read as Γᵀ):

    M = [M_v, 0; 0, I + Wᵀ M_w W]
    C = [C_vv, C_vw W; Wᵀ C_wv, C_q + Wᵀ C_ww W + 2 Wᵀ M_w Ẇ]
    K = [K_vv, K_vw W + C_vw Ẇ; Wᵀ K_wv, K_q + Wᵀ K_ww W + Wᵀ C_ww Ẇ + Wᵀ M_w Ẅ]
    F = [−C_vw ṙ_e − K_vw r_e;  −Wᵀ (M_w r̈_e + C_ww ṙ_e + K_ww r_e) + f_q]

f_q is the inertial seismic load on the structure (Eq. 40 / 39) or, in the absolute
formulation, −Φᵀ(K_fg u_g + C_fg u̇_g + M_fg ü_g). The operator's constant part (structure in
modal coordinates, vehicles) is built once; only the wheel-local W, Ẇ, Ẅ change per step.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vbipem.config import Case
from vbipem.structure import Modes, Structure, build_structure, modal_basis
from vbipem.structure import quasi_static_influence as _qsi
from vbipem.vehicle import TrainModel, build_train

log = logging.getLogger(__name__)

Array = NDArray[np.float64]
AnyArray = NDArray[Any]

DIRECTIONS = {"x": 0, "y": 1, "z": 2}


def gamma_matrix(gauge: float) -> Array:
    """Γ (3 × 4): rail contact displacements (y_L, z_L, y_R, z_R) → wheelset (y, z, φ).

    y_w = (y_L + y_R)/2, z_w = (z_L + z_R)/2, φ_w = (z_L − z_R)/G (right-handed roll about x,
    left rail at y = +G/2; conventions.md "Wheel–rail coupling"). Forces go back to the rails
    with Γᵀ (virtual work).
    """
    return np.array(
        [
            [0.5, 0.0, 0.5, 0.0],
            [0.0, 0.5, 0.0, 0.5],
            [0.0, 1.0 / gauge, 0.0, -1.0 / gauge],
        ]
    )


@dataclass
class CoupledSystem:
    """The coupled train–track–bridge operator of Eq. 32 and the data to evaluate outputs."""

    case: Case
    structure: Structure
    modes: Modes
    train: TrainModel
    speed: float
    gauge: float
    # constant parts
    Cq: Array
    Kq: Array
    # quasi-static influence (n_free × n_ground) or None when no seismic source
    R: Array | None = None
    seismic_direction: int = 1
    _gamma: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._gamma = gamma_matrix(self.gauge)

    # ---- sizes ------------------------------------------------------------------------------
    @property
    def n_v(self) -> int:
        return int(self.train.M_v.shape[0])

    @property
    def n_q(self) -> int:
        return int(self.modes.phi.shape[1])

    @property
    def n(self) -> int:
        return self.n_v + self.n_q

    @property
    def n_wheelsets(self) -> int:
        return int(self.train.x_w0.shape[0])

    @property
    def n_supports(self) -> int:
        return len(self.structure.x_supports)

    # ---- kinematics -------------------------------------------------------------------------
    def wheel_positions(self, t: float) -> Array:
        """x of every wheelset at time t, m."""
        return np.asarray(self.train.x_w0 + self.speed * t, dtype=float)

    def contact_rows(self, t: float, basis: Array) -> tuple[Array, Array, Array]:
        """Γ N B, V Γ N_x B, V² Γ N_xx B for a basis B (n_free × p): each (3 N_w, p).

        With B = Φ these are W, Ẇ, Ẅ; with B = R (ground columns) W_g, Ẇ_g, Ẅ_g.
        """
        nw = self.n_wheelsets
        p = basis.shape[1]
        if nw == 0:
            z = np.zeros((0, p))
            return z, z, z
        it = self.structure.rail_interpolation(self.wheel_positions(t))
        dofs = it.dofs.reshape(nw, 4, 4)  # (wheelset, contact [yL zL yR zR], shape fn)
        valid = dofs >= 0
        rows = basis[np.where(valid, dofs, 0)] * valid[..., None]  # (nw, 4, 4, p)
        out = []
        for shp, fac in ((it.N, 1.0), (it.N_x, self.speed), (it.N_xx, self.speed**2)):
            a = np.einsum("lck,lckp->lcp", shp.reshape(nw, 4, 4), rows)  # (nw, 4, p)
            w = np.einsum("dc,lcp->ldp", self._gamma, a) * fac  # (nw, 3, p)
            out.append(w.reshape(3 * nw, p))
        return out[0], out[1], out[2]

    # ---- operator ---------------------------------------------------------------------------
    def matrices_at(self, t: float) -> tuple[Array, Array, Array, tuple[Array, Array, Array]]:
        """Dense M, C, K (n × n) of Eq. 32 at time t, and (W, Ẇ, Ẅ)."""
        tr = self.train
        nv, nq = self.n_v, self.n_q
        n = nv + nq
        W, Wd, Wdd = self.contact_rows(t, self.modes.phi)
        M = np.zeros((n, n))
        C = np.zeros((n, n))
        K = np.zeros((n, n))
        M[:nv, :nv] = tr.M_v
        C[:nv, :nv] = tr.C_vv
        K[:nv, :nv] = tr.K_vv
        Mw, Cw, Kw = tr.M_w, tr.C_ww, tr.K_ww
        MwW = Mw @ W
        CwW = Cw @ W
        MwWd = Mw @ Wd
        Mqq = W.T @ MwW
        Mqq[np.diag_indices(nq)] += 1.0
        M[nv:, nv:] = Mqq
        C[:nv, nv:] = tr.C_vw @ W
        C[nv:, :nv] = W.T @ tr.C_wv
        C[nv:, nv:] = self.Cq + W.T @ (CwW + 2.0 * MwWd)
        K[:nv, nv:] = tr.K_vw @ W + tr.C_vw @ Wd
        K[nv:, :nv] = W.T @ tr.K_wv
        K[nv:, nv:] = self.Kq + W.T @ (Kw @ W + Cw @ Wd + Mw @ Wdd)
        return M, C, K, (W, Wd, Wdd)

    def forcing_from(
        self,
        W: Array,
        r: AnyArray,
        rd: AnyArray,
        rdd: AnyArray,
        fq: AnyArray | None = None,
    ) -> AnyArray:
        """F (n × m) of Eq. 32 for effective irregularities r_e, ṙ_e, r̈_e (3 N_w × m)."""
        tr = self.train
        m = r.shape[1]
        F = np.zeros((self.n, m), dtype=np.result_type(r, rd, rdd, float))
        if self.n_wheelsets:
            F[: self.n_v] = -(tr.C_vw @ rd + tr.K_vw @ r)
            F[self.n_v :] = -(W.T @ (tr.M_w @ rdd + tr.C_ww @ rd + tr.K_ww @ r))
        if fq is not None:
            F[self.n_v :] += fq
        return F

    def contact_force(
        self,
        W: Array,
        Wd: Array,
        Wdd: Array,
        x: AnyArray,
        v: AnyArray,
        a: AnyArray,
        r: AnyArray,
        rd: AnyArray,
        rdd: AnyArray,
    ) -> AnyArray:
        """Dynamic contact force on the wheelsets (Eq. 31 / Eq. 56), (3 N_w × m).

        F_d = M_w ü_w + C_wv u̇_v + C_ww u̇_w + K_wv u_v + K_ww u_w, per wheelset (F_y, F_z, M_x)
        in wheelset coordinates; gravity excluded (it gives the static loads).
        """
        tr = self.train
        nv = self.n_v
        q, qd, qdd = x[nv:], v[nv:], a[nv:]
        uw = W @ q + r
        uwd = W @ qd + Wd @ q + rd
        uwdd = W @ qdd + 2.0 * (Wd @ qd) + Wdd @ q + rdd
        return np.asarray(
            tr.M_w @ uwdd + tr.C_wv @ v[:nv] + tr.C_ww @ uwd + tr.K_wv @ x[:nv] + tr.K_ww @ uw
        )


def build_system(case: Case, with_seismic: bool | None = None) -> CoupledSystem:
    """Assemble structure, modal basis, train and the constant part of the operator."""
    structure = build_structure(case, part="structure")
    modes = modal_basis(structure, case.analysis.n_modes)
    train = build_train(case)
    phi = modes.phi
    Cq = np.asarray(phi.T @ (structure.C @ phi))
    Cq = 0.5 * (Cq + Cq.T)
    Kq = np.diag(modes.omega**2)
    if with_seismic is None:
        with_seismic = "seismic" in case.analysis.sources and case.seismic.intensity != "0"
    R = None
    if with_seismic and case.analysis.seismic_formulation == "decomposition":
        R = np.asarray(_qsi(structure))
    log.info(
        "coupled system: %d vehicle DOFs + %d modes (of %d structural DOFs), %d wheelsets",
        train.M_v.shape[0],
        phi.shape[1],
        structure.n_free,
        train.x_w0.shape[0],
    )
    return CoupledSystem(
        case=case,
        structure=structure,
        modes=modes,
        train=train,
        speed=case.train.speed_m_s,
        gauge=case.track.gauge_m,
        Cq=Cq,
        Kq=Kq,
        R=R,
        seismic_direction=DIRECTIONS["y"],
    )

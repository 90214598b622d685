"""The coupled vehicle–track–bridge system of Eq. 32 in reduced coordinates.

Unknowns X = [u_v, q]: the car-body and bogie DOFs of all cars (15 per car) and the modal
coordinates q of the track–bridge structure (rails + fasteners + bridge, Eqs. 27–29). The
wheelsets follow the rails plus the irregularity (perfect contact, Eq. 30):

    u_w = W q + r_e,   u̇_w = W q̇ + Ẇ q + ṙ_e,   ü_w = W q̈ + 2 Ẇ q̇ + Ẅ q + r̈_e,

with W(t) = Γ N(x(t)) Φ, Ẇ = V Γ N_x Φ, Ẅ = V² Γ N_xx Φ, and r_e the "effective
irregularity" seen by the wheelsets: the track irregularity and, in the quasi-static
decomposition (Eqs. 34–46), the quasi-static rail motion W_g u_g with W_g = Γ N R_r.
Eliminating the contact forces (paper Appendix a.5–a.9 with Γ⁻¹ read as Γᵀ, decisions.md
D-13; docs/conventions.md "Coupled equations of motion"):

    M = [M_v, 0; 0, I + Wᵀ M_w W]
    C = [C_vv, C_vw W; Wᵀ C_wv, C_q + Wᵀ C_ww W + 2 Wᵀ M_w Ẇ]
    K = [K_vv, K_vw W + C_vw Ẇ; Wᵀ K_wv, K_q + Wᵀ K_ww W + Wᵀ C_ww Ẇ + Wᵀ M_w Ẅ]
    F = [−C_vw ṙ_e − K_vw r_e;  −Wᵀ (M_w r̈_e + C_ww ṙ_e + K_ww r_e) + f_q]

f_q is the inertial seismic load on the structure (Eq. 40 / 39) or, in the absolute
formulation, −Φᵀ(K_fg u_g + C_fg u̇_g + M_fg ü_g). The operator's constant part (structure in
modal coordinates, vehicles) is built once; only the wheel-local W, Ẇ, Ẅ change per step.

This module is Eq. 32 and nothing of its integration (:mod:`vbipem.solvers.integration.stepper`).
"""

from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vbipem.config import Case
from vbipem.coupling import creep_tie
from vbipem.coupling.contact import gamma_matrix, hertz_stiffness, residual_table
from vbipem.coupling.directions import (  # noqa: F401  (re-exported: the solvers import them here)
    COMPONENT_DIRECTION,
    DIRECTIONS,
    seismic_components,
    seismic_directions,
)
from vbipem.coupling.residual_coordinates import (
    StructureBlocks,
    band_width_nodes,
    residual_order,
    structure_blocks_at,
)
from vbipem.kinematics import Kinematics
from vbipem.linalg import rmatmul
from vbipem.structure import Modes, Structure, build_structure, modal_basis
from vbipem.structure import quasi_static_influence as _qsi
from vbipem.structure.residual_band import ResidualBand, bridge_modes, residual_band
from vbipem.vehicle import TrainModel, build_train

log = logging.getLogger(__name__)

Array = NDArray[np.float64]
AnyArray = NDArray[Any]

#: the contact models (``analysis.contact``)
CONTACTS = ("perfect", "static_correction", "hertz_linear", "creep")


@dataclass
class CoupledSystem:
    """The coupled train–track–bridge operator of Eq. 32 and the data to evaluate outputs."""

    case: Case
    structure: Structure
    modes: Modes
    train: TrainModel
    #: speed, wheelset start positions and the analysis window (decisions.md D-34): the
    #: train's own object for the case it was built from (:func:`with_case` for another run)
    kinematics: Kinematics
    gauge: float
    # constant parts
    Cq: Array
    Kq: Array
    # quasi-static influence (n_free × n_ground) or None when no seismic source
    R: Array | None = None
    seismic_direction: int = 1
    #: ground DOF offsets of every seismic component (``seismic.direction``), in the order
    #: of the ground inputs: n_g = n_b · len(seismic_directions) rows, direction-major
    seismic_directions: tuple[int, ...] = (1,)
    #: "perfect" (Eq. 30–32), "static_correction" (wheelsets kept as DOFs on the rail's
    #: residual static flexibility, D-18) or "hertz_linear" (a Hertzian spring too, D-38)
    contact: str = "perfect"
    #: residual contact flexibility F_res tabulated along the track (static correction)
    fres_x: Array | None = None
    fres: Array | None = None
    #: "modal" (the lowest modes of the whole structure, the paper) or "residual" (the
    #: bridge's modes plus the moving residual coordinates z of D-39)
    rail_model: str = "modal"
    #: K⁻¹, K⁻¹MK⁻¹, K⁻¹CK⁻¹ between nearby rail DOFs (rail_model residual)
    residual: ResidualBand | None = None
    #: residual vectors per wheelset DOF: 1, or 2 with the damping's direction (D-45, D-50)
    residual_order: int = 1
    #: contact "creep": per wheelset K_c, C_c (N_w × 2 × 2) at the system's speed (D-205)
    creep_k: Array | None = None
    creep_c: Array | None = None
    _gamma: Array = field(init=False, repr=False)
    #: the interpolation coefficients of the last time asked (contact_rows_stacked)
    _coef_cache: tuple[tuple[float, float], Array, NDArray[np.intp]] | None = field(
        default=None, init=False, repr=False, compare=False
    )
    #: the last rows gathered from each basis (contact_rows_stacked)
    _rows_cache: dict[int, tuple[Array, NDArray[np.intp], Array]] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        self._gamma = gamma_matrix(self.gauge)
        if self.contact not in CONTACTS:
            raise ValueError(f"unknown contact model {self.contact!r}; known: {CONTACTS}")

    @property
    def keeps_wheelsets(self) -> bool:
        """Whether the wheelsets are DOFs of their own on a contact spring (static correction,
        elastic contact) rather than eliminated by perfect contact."""
        return self.contact != "perfect"

    # ---- sizes ------------------------------------------------------------------------------
    @property
    def n_v(self) -> int:
        return int(self.train.M_v.shape[0])

    @property
    def n_q(self) -> int:
        return int(self.modes.phi.shape[1])

    @property
    def n_w(self) -> int:
        """Wheelset DOFs that are unknowns (0 under perfect contact)."""
        return 3 * self.n_wheelsets if self.keeps_wheelsets else 0

    @property
    def n_z(self) -> int:
        """Residual coordinates: 3 per wheelset and residual order (rail_model residual)."""
        return 3 * self.n_wheelsets * self.residual_order if self.rail_model == "residual" else 0

    @property
    def s_offset(self) -> int:
        """Index of the first structure coordinate (s = [z; q]) in X."""
        return self.n_v + self.n_w

    @property
    def q_offset(self) -> int:
        """Index of the first modal coordinate in X."""
        return self.n_v + self.n_w + self.n_z

    @property
    def n(self) -> int:
        return self.n_v + self.n_w + self.n_z + self.n_q

    @property
    def gamma(self) -> Array:
        """Γ (3 × 4) of the gauge (:func:`gamma_matrix`)."""
        return self._gamma

    def residual_damping(self, kres: Array) -> Array:
        """C_res = D K_res D with D² = diag(η_y, η_z, η_z) per wheelset, η = ½ c_f/k_f.

        The residual (local) rail deflection under a wheel stores about half its energy in the
        fasteners (beam on elastic foundation under a point load: bending and foundation
        energies are equal), so its damping is taken stiffness-proportional with half the
        fasteners' ratio c_f/k_f in each direction (decisions.md D-18).
        """
        if self.rail_model == "residual":  # the residual coordinates carry the damping
            return np.zeros_like(kres)
        tk = self.case.track
        eta_y = 0.5 * tk.fastener_lateral_damping_ns_m / tk.fastener_lateral_stiffness_n_m
        eta_z = 0.5 * tk.fastener_vertical_damping_ns_m / tk.fastener_vertical_stiffness_n_m
        d = np.sqrt(np.tile([eta_y, eta_z, eta_z], kres.shape[0] // 3))
        return np.asarray(d[:, None] * kres * d[None, :])

    def hertz_flexibility(self) -> Array:
        """Flexibility of the linearized Hertzian springs at the contact points (y_L, z_L,
        y_R, z_R) of every wheelset, (n_w, 4, 4): 1/k_H on z_L and z_R, 0 laterally.

        P = (δ/G)^{3/2} (G = ``analysis.hertz_constant``) linearized at the static wheel
        load P_0: k_H = dP/dδ = 3 P_0^{1/3} / (2 G) (decisions.md D-38)."""
        G = self.case.analysis.hertz_constant
        tr = self.train
        out = np.zeros((tr.P_L.size, 4, 4))
        out[:, 1, 1] = 1.0 / hertz_stiffness(tr.P_L, G)
        out[:, 3, 3] = 1.0 / hertz_stiffness(tr.P_R, G)
        return out

    def residual_stiffness(self, t: float) -> Array:
        """K_res = (Γ F_res Γᵀ)⁻¹ per wheelset at time t, block-diagonal (3 N_w × 3 N_w).

        F_res(x) (4 × 4 at the contact points y_L, z_L, y_R, z_R) is the static flexibility of
        the rail under the wheel that the retained modes miss (structure.residual_flexibility),
        interpolated linearly from a table along the track.
        """
        if self.rail_model == "residual":  # the Hertzian springs alone (D-38, D-39, D-205)
            F = self.hertz_flexibility()
            x = self.wheel_positions(t)
        elif self.fres is None or self.fres_x is None:
            raise ValueError(
                "residual_stiffness needs the residual flexibility table (fres_x, fres) that "
                "build_system makes for analysis.contact = 'static_correction' or "
                "'hertz_linear'"
            )
        else:
            x = self.wheel_positions(t)
            h = self.fres_x[1] - self.fres_x[0]
            s = np.clip((x - self.fres_x[0]) / h, 0, self.fres_x.size - 1.000001)
            i = s.astype(int)
            f = (s - i)[:, None, None]
            F = (1 - f) * self.fres[i] + f * self.fres[i + 1]  # (nw, 4, 4)
            if self.contact == "hertz_linear":  # the wheel's Hertzian spring in series (D-38)
                F = F + self.hertz_flexibility()
        g = self._gamma
        flex = np.einsum("dc,lce,fe->ldf", g, F, g)  # (nw, 3, 3)
        # with (nearly) all modes kept the residual vanishes: cap K_res at 10⁴ fastener
        # stiffnesses so that the limit is a stiff, not a singular, contact
        floor = 1e-4 / self.case.track.fastener_vertical_stiffness_n_m
        kres = np.linalg.inv(flex + floor * np.eye(3))
        if self.contact == "creep":  # laterally the creep forces alone (D-205)
            kres[:, 0, :] = kres[:, :, 0] = 0.0
        nw = x.size
        out = np.zeros((3 * nw, 3 * nw))
        for j in range(3):
            for k in range(3):
                out[np.arange(nw) * 3 + j, np.arange(nw) * 3 + k] = kres[:, j, k]
        return out

    @property
    def n_wheelsets(self) -> int:
        return int(self.train.x_w0.shape[0])

    @property
    def n_supports(self) -> int:
        return len(self.structure.x_supports)

    # ---- kinematics -------------------------------------------------------------------------
    @property
    def speed(self) -> float:
        """Train speed V, m/s (``kinematics.speed_m_s``)."""
        return self.kinematics.speed_m_s

    def wheel_positions(self, t: float) -> Array:
        """x of every wheelset at time t, m."""
        return self.kinematics.positions(t)

    def contact_rows(self, t: float, basis: Array) -> tuple[Array, Array, Array]:
        """Γ N B, V Γ N_x B, V² Γ N_xx B for a basis B (n_free × p): each (3 N_w, p).

        With B = Φ these are W, Ẇ, Ẅ; with B = R (ground columns) W_g, Ẇ_g, Ẅ_g.
        """
        w = self.contact_rows_stacked(t, basis)
        r = w.shape[0] // 3
        return w[:r], w[r : 2 * r], w[2 * r :]

    def contact_rows_stacked(self, t: float, basis: Array) -> Array:
        """[Γ N B; V Γ N_x B; V² Γ N_xx B] as one (9 N_w, p) array (see contact_rows)."""
        nw = self.n_wheelsets
        p = basis.shape[1]
        if nw == 0:
            return np.zeros((0, p))
        hit = self._coef_cache
        if hit is not None and hit[0] == (t, self.speed):
            coef, idx = hit[1], hit[2]
        else:
            it = self.structure.rail_interpolation(self.wheel_positions(t))
            dofs = it.dofs.reshape(nw, 16)  # (wheelset, contact [yL zL yR zR] × shape fn)
            valid = dofs >= 0
            # coefficients of the 16 rail DOFs of each wheelset in its rows (y, z, φ) of W,
            # Ẇ, Ẅ: fac Γ[d, c] N[c, k], one batched (nw, 9, 16) @ (nw, 16, p) product
            shp = np.stack([it.N, it.N_x, it.N_xx], axis=1).reshape(nw, 3, 4, 4)
            fac = np.array([1.0, self.speed, self.speed**2])[None, :, None, None, None]
            coef = fac * np.einsum("dc,lsck->lsdck", self._gamma, shp)  # (nw, 3, 3, 4, 4)
            coef = coef.reshape(nw, 9, 16) * valid[:, None, :]
            idx = np.where(valid, dofs, 0)
            self._coef_cache = ((t, self.speed), coef, idx)  # the step's other bases
        rows = self._gathered_rows(basis, idx)  # (nw, 16, p)
        out = np.matmul(coef, rows).reshape(nw, 3, 3, p)  # (wheelset, shape, d, p)
        return np.ascontiguousarray(out.transpose(1, 0, 2, 3)).reshape(9 * nw, p)

    def _gathered_rows(self, basis: Array, idx: NDArray[np.intp]) -> Array:
        """basis[idx] for the wheelsets' rail DOFs idx (nw, 16). A wheelset stays on one rail
        element for several steps, so the rows of the last call are kept per basis and only
        the wheelsets that moved to another element are fetched again."""
        key = id(basis)
        hit = self._rows_cache.get(key)
        if hit is None or hit[0] is not basis or hit[1].shape != idx.shape:
            rows = basis[idx]
        else:
            rows = hit[2]
            moved = np.flatnonzero(np.any(hit[1] != idx, axis=1))
            if moved.size:
                rows[moved] = basis[idx[moved]]
        self._rows_cache[key] = (basis, idx, rows)
        if len(self._rows_cache) > 8:  # Φ, [Φ, Φ P], R_g, K⁻¹ C Φ, the Krylov rows
            self._rows_cache.pop(next(iter(self._rows_cache)))
        return rows

    # ---- operator ---------------------------------------------------------------------------
    def matrices_at(
        self, t: float, kres: Array | None = None, structure: StructureBlocks | None = None
    ) -> tuple[Array, Array, Array, tuple[Array, Array, Array]]:
        """Dense M, C, K (n × n) at time t and the contact rows (W, Ẇ, Ẅ) of the structure
        coordinates s (q, or [z; q] under the residual rail,
        :mod:`vbipem.coupling.residual_coordinates`): Eq. 32, or with the wheelsets kept
        X = [u_v, u_w, s], tied by K_res(t) (:meth:`_tie_wheelsets`). ``structure``: the
        structure blocks of t under the residual rail where the caller keeps them
        (:func:`~vbipem.coupling.residual_coordinates.structure_blocks_at`), else built here."""
        tr = self.train
        nv = self.n_v
        n = self.n
        if self.n_z:
            blk = structure_blocks_at(self, t) if structure is None else structure
            W, Wd, Wdd, Ms, Cs, Ks = blk.W, blk.Wd, blk.Wdd, blk.M, blk.C, blk.K
        else:
            W, Wd, Wdd = self.contact_rows(t, self.modes.phi)
            Ms, Cs, Ks = np.eye(self.n_q), self.Cq, self.Kq
        M = np.zeros((n, n))
        C = np.zeros((n, n))
        K = np.zeros((n, n))
        M[:nv, :nv] = tr.M_v
        C[:nv, :nv] = tr.C_vv
        K[:nv, :nv] = tr.K_vv
        o = self.s_offset
        M[o:, o:] = Ms
        C[o:, o:] = Cs
        K[o:, o:] = Ks
        if self.keeps_wheelsets:
            if self.n_w:
                self._tie_wheelsets(t, kres, (M, C, K), (W, Wd))
            return M, C, K, (W, Wd, Wdd)
        Mw, Cw, Kw = tr.M_w, tr.C_ww, tr.K_ww
        M[nv:, nv:] += W.T @ (Mw @ W)
        C[:nv, nv:] = tr.C_vw @ W
        C[nv:, :nv] = W.T @ tr.C_wv
        C[nv:, nv:] += W.T @ (Cw @ W + 2.0 * (Mw @ Wd))
        K[:nv, nv:] = tr.K_vw @ W + tr.C_vw @ Wd
        K[nv:, :nv] = W.T @ tr.K_wv
        K[nv:, nv:] += W.T @ (Kw @ W + Cw @ Wd + Mw @ Wdd)
        return M, C, K, (W, Wd, Wdd)

    def _tie_wheelsets(
        self,
        t: float,
        kres: Array | None,
        mck: tuple[Array, Array, Array],
        rows: tuple[Array, Array],
    ) -> None:
        """The wheelset blocks of M, C, K and their residual (or Hertzian) springs to the
        rail's contact rows W (matrices_at with the wheelsets kept)."""
        tr = self.train
        M, C, K = mck
        W, Wd = rows
        nv = self.n_v
        o = self.s_offset
        sl_w = slice(nv, o)
        M[sl_w, sl_w] = tr.M_w
        C[:nv, sl_w] = tr.C_vw
        C[sl_w, :nv] = tr.C_wv
        C[sl_w, sl_w] = tr.C_ww
        K[:nv, sl_w] = tr.K_vw
        K[sl_w, :nv] = tr.K_wv
        kr = self.residual_stiffness(t) if kres is None else kres
        krw = kr @ W
        K[sl_w, sl_w] = tr.K_ww + kr
        K[sl_w, o:] = -krw
        K[o:, sl_w] = -krw.T
        K[o:, o:] += W.T @ krw
        cr = self.residual_damping(kr)
        crw = cr @ W
        crwd = cr @ Wd
        C[sl_w, sl_w] += cr
        C[sl_w, o:] = -crw
        C[o:, sl_w] = -crw.T
        C[o:, o:] += W.T @ crw
        K[sl_w, o:] -= crwd
        K[o:, o:] += W.T @ crwd
        if self.contact == "creep":
            creep_tie.add_creep_tie(self, W, K, C)

    def forcing_from(
        self,
        W: Array,
        r: AnyArray,
        rd: AnyArray,
        rdd: AnyArray,
        fq: AnyArray | None = None,
        kres: Array | None = None,
        rd_conv: AnyArray | None = None,
    ) -> AnyArray:
        """F (n × m) for effective irregularities r_e, ṙ_e, r̈_e (3 N_w × m) (creep: rd_conv).

        Perfect contact (Eq. 32): [−C_vw ṙ − K_vw r; −Wᵀ(M_w r̈ + C_ww ṙ + K_ww r)].
        Static correction, with X = [u_v, w̃ = u_w − r_e, q]: [−C_vw ṙ − K_vw r;
        −(M_w r̈ + C_ww ṙ + K_ww r); 0]. ``fq`` adds to the modal rows.
        """
        tr = self.train
        m = r.shape[1]
        F = np.zeros((self.n, m), dtype=np.result_type(r, rd, rdd, float))
        nv, o = self.n_v, self.s_offset
        if self.n_wheelsets and self.keeps_wheelsets:
            # X holds the wheelset motion relative to the irregularity, w̃ = u_w − r_e, so the
            # wheels start on the (irregular) rail surface as under perfect contact
            F[:nv] = -(rmatmul(tr.C_vw, rd) + rmatmul(tr.K_vw, r))
            F[nv:o] = -(rmatmul(tr.M_w, rdd) + rmatmul(tr.C_ww, rd) + rmatmul(tr.K_ww, r))
        elif self.n_wheelsets:
            F[:nv] = -(rmatmul(tr.C_vw, rd) + rmatmul(tr.K_vw, r))
            wf = rmatmul(tr.M_w, rdd) + rmatmul(tr.C_ww, rd) + rmatmul(tr.K_ww, r)
            F[nv:] = -rmatmul(W.T, wf)
        if fq is not None:  # on the modal rows, or on all structure rows [z; q]
            F[self.n - fq.shape[0] :] += fq
        if self.contact == "creep" and self.n_wheelsets:
            F += creep_tie.creep_load(self, W, rd, rd_conv)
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
        kres: Array | None = None,
        rd_conv: AnyArray | None = None,
    ) -> AnyArray:
        """Dynamic contact force on the wheelsets (Eq. 31 / Eq. 56), (3 N_w × m).

        F_d = M_w ü_w + C_wv u̇_v + C_ww u̇_w + K_wv u_v + K_ww u_w, per wheelset (F_y, F_z, M_x)
        in wheelset coordinates; gravity excluded (it gives the static loads). Under the static
        correction this equals −K_res (w̃ − W q) − C_res (w̃̇ − W q̇ − Ẇ q), w̃ = u_w − r_e.
        """
        tr = self.train
        nv = self.n_v
        if self.keeps_wheelsets:
            if kres is None:
                msg = "contact_force under the static correction needs kres = K_res(t)"
                raise ValueError(msg)
            o = self.s_offset
            rel = x[nv:o] - rmatmul(W, x[o:])
            reld = v[nv:o] - rmatmul(W, v[o:]) - rmatmul(Wd, x[o:])
            cres = self.residual_damping(kres)
            out_w = -rmatmul(kres, rel) - rmatmul(cres, reld)
            if self.contact == "creep":  # the lateral force is the creep force F_y (D-205)
                return creep_tie.with_creep_force(self, out_w, W, x, v, rd, rd_conv)
            return np.asarray(out_w)
        # F_d = (M_w Ẅ + C_ww Ẇ + K_ww W) q + (2 M_w Ẇ + C_ww W) q̇ + M_w W q̈ + K_wv u_v
        #       + C_wv u̇_v + excitation; one product per state block (no stacked copy)
        a_q = tr.M_w @ Wdd + tr.C_ww @ Wd + tr.K_ww @ W
        a_v = 2.0 * (tr.M_w @ Wd) + tr.C_ww @ W
        a_a = tr.M_w @ W
        out = rmatmul(a_q, x[nv:])
        out += rmatmul(a_v, v[nv:])
        out += rmatmul(a_a, a[nv:])
        out += rmatmul(tr.K_wv, x[:nv])
        out += rmatmul(tr.C_wv, v[:nv])
        out += rmatmul(tr.M_w, rdd)
        out += rmatmul(tr.C_ww, rd)
        out += rmatmul(tr.K_ww, r)
        return np.asarray(out)


def build_system(case: Case, with_seismic: bool | None = None) -> CoupledSystem:
    """Assemble structure, modal basis, train and the constant part of the operator."""
    structure = build_structure(case, part="structure")
    an = case.analysis
    # the residual rail corrects the rail under the wheels: without a train it is the modal one
    rail_model = an.effective_rail_model if case.train.cars else "modal"
    basis = bridge_modes if rail_model == "residual" else modal_basis
    modes = basis(structure, an.mode_cap(structure.n_free), max_frequency_hz=an.mode_band_hz)
    kinematics = Kinematics.from_case(case, structure.x_supports)
    train = build_train(case, kinematics)
    phi = modes.phi
    Cq = np.asarray(phi.T @ (structure.C @ phi))
    Cq = 0.5 * (Cq + Cq.T)
    Kq = np.diag(modes.omega**2)
    if with_seismic is None:
        with_seismic = "seismic" in case.analysis.sources and case.seismic.intensity != "0"
    R = None
    if with_seismic and case.analysis.seismic_formulation == "decomposition":
        R = np.asarray(_qsi(structure))
    contact = an.effective_contact
    fres_x = fres = None
    if contact != "perfect" and rail_model == "modal" and train.x_w0.size:
        fres_x, fres = residual_table(case, structure, modes, kinematics)
    system = CoupledSystem(
        case=case,
        structure=structure,
        modes=modes,
        train=train,
        kinematics=kinematics,
        gauge=case.track.gauge_m,
        Cq=Cq,
        Kq=Kq,
        R=R,
        seismic_direction=seismic_directions(case)[0],
        seismic_directions=seismic_directions(case),
        contact=contact,
        fres_x=fres_x,
        fres=fres,
        rail_model=rail_model,
        residual_order=residual_order(case),
    )
    system.creep_k, system.creep_c = creep_tie.creep_matrices(case, train)
    if rail_model == "residual" and train.x_w0.size:
        width, order = band_width_nodes(system), system.residual_order
        system.residual = residual_band(structure, modes, width, order=order, workers=an.workers)
    log.info(
        "coupled system: %d vehicle DOFs + %d modes (of %d structural DOFs), %d wheelsets, "
        "%d residual coordinates (order %d)",
        *(train.M_v.shape[0], phi.shape[1], structure.n_free, train.x_w0.shape[0], system.n_z),
        system.residual_order,
    )
    return system


#: case keys whose value leaves the coupled system as it is (random inputs, method, output
#: statistics, time step, whose constants are rebuilt per run, and time window, which follows
#: the case run; the approaches it needs are compared separately); dotted prefixes
MODEL_FREE_KEYS = (
    "name",
    "description",
    "track.irregularity.",
    "seismic.",
    "safety.",
    "analysis.method",
    "analysis.sources",
    "analysis.samples",
    "analysis.seed",
    "analysis.workers",
    "analysis.blas_threads",
    "analysis.n_frequencies",
    "analysis.track_grid",
    "analysis.dt_s",
    "analysis.run_in_s",
    "analysis.t_end_s",
    "analysis.end_margin_s",
    "analysis.seismic_damping_term",
    "analysis.frequency_prewarp",
)


def model_differences(built: Case, wanted: Case) -> list[str]:
    """The case keys (dotted) in which ``wanted`` needs another coupled system than the one
    built from ``built``: the train, vehicles, track (not its irregularity), bridge, mode
    basis, contact, seismic formulation, and what ``"auto"`` resolves: the approach lengths
    (they grow with the run-in and the analysis's end) and the residual order."""
    keys = built.differing_keys(wanted, ignore=MODEL_FREE_KEYS)
    if built.approach_lengths_m() != wanted.approach_lengths_m():
        keys.append("track.left_approach_m/right_approach_m (resolved)")
    if residual_order(built) != residual_order(wanted):
        keys.append("analysis.residual_order (resolved)")
    return keys


def with_case(system: CoupledSystem, case: Case) -> CoupledSystem:
    """``system`` for a run of ``case``, a case of the same model (:func:`require_same_model`
    first): the same operator, ``case`` as its case and the kinematics
    over ``case``'s window (same speed and start positions; the object itself where the
    window is the same, D-34). The operator's matrices are shared, not copied."""
    require_same_model(system, case)
    return dataclasses.replace(system, case=case, kinematics=system.kinematics.with_window(case))


def require_same_model(system: CoupledSystem, case: Case) -> None:
    """Refuse to run ``case`` on a system built from a case that implies another model.

    Raises
    ------
    CaseError
        Naming the first key that differs (and how many do), or the missing seismic
        influence matrix when the system was built without the seismic source.
    """
    from vbipem.errors import CaseError

    diff = model_differences(system.case, case)
    if diff:
        key = diff[0].split(" ")[0]
        raise CaseError(
            f"the prebuilt system was made for another model: {', '.join(diff[:4])}"
            f"{' …' if len(diff) > 4 else ''} differ(s); build the system from this case",
            key=key,
        )
    seismic = "seismic" in case.analysis.sources and case.seismic.intensity != "0"
    if seismic and case.analysis.seismic_formulation == "decomposition" and system.R is None:
        raise CaseError(
            "the prebuilt system has no quasi-static influence matrix (built without the "
            "seismic source); build it from this case or with with_seismic=True",
            key="analysis.sources",
        )

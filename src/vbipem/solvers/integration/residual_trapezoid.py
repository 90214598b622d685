"""The damping-free trapezoidal step of the residual rail model under perfect contact
(decisions.md D-30, D-39).

The same step as :class:`vbipem.solvers.integration.modal_trapezoid.ModalTrapezoid`, a
formulation of the one stepping loop (:func:`vbipem.solvers.integration.stepper.run_steps`): the
state is carried as
s = x + Δt/2 ẋ, p = 2/Δt ẋ + ẍ, and each step solves A y = F + M p − K s with
A = K + c2 M + c1 C, after which x = s + y, ẋ = c1 y, ẍ = c2 y − p, s ← s + 2 y,
p ← 2 c2 y − p. The structure coordinates are s = [z; q] (residual coordinates and modes,
:mod:`vbipem.coupling.residual_coordinates`) with contact rows W_s = [I, W] ([I, 0, W] with the
second residual vector). Their own blocks M_s, K_s
are block-diagonal but for the residual shapes' motion in K_s (M_r, I; K_r, Ω² and K_qz
below the diagonal) and the damping never enters the load, so

    F + M p − K s = b − [0; W_sᵀ Z],
    b = [M_v p_v − K_vv s_v − H_s s_s − C_vw ṙ − K_vw r;  M_s p_s − K_s s_s + f],
    Z = G_s s_s − M_w W_s p_s + K_wv s_v + e,   e = M_w r̈ + C_ww ṙ + K_ww r (+ loads),

with G_s = M_w Ẅ_s + C_ww Ẇ_s + K_ww W_s and H_s = K_vw W_s + C_vw Ẇ_s: Z is the predicted
contact force and F_c = Z + B_s y_s + B_v y_v the total one (B_s = G_s + c1 (2 M_w Ẇ_s
+ C_ww W_s) + c2 M_w W_s, B_v = K_wv + c1 C_wv). A is small here (the bridge's modes and
3 N_w residual coordinates), so it is formed and inverted whole at every step, and one
product T [b; Z] gives y, F_c and the bridge rows O y_q, with

    T = [A⁻¹, −A⁻¹_{:,s} W_sᵀ;  B̂ A⁻¹, I − B̂ A⁻¹_{:,s} W_sᵀ;  O A⁻¹_{q,:}, −O A⁻¹_{q,s} W_sᵀ].

The bridge rows add the residual shapes' girder motion P z, P z̈ + 2 Ṗ ż + P̈ z
(:func:`vbipem.coupling.residual_coordinates.output_rows`, D-49) from z = s + y, ż = c1 y,
z̈ = c2 y − p. T and the blocks the load needs (:class:`ResidualOperator`) depend on the time only:
forked workers that split the columns of one run compute each step's once between them
(:mod:`vbipem.solvers.integration.shared_operator`,
:class:`vbipem.solvers.integration.stepper.SharedSteps`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from numpy.typing import NDArray

from vbipem.coupling.residual_coordinates import OperatorMatrix, structure_blocks_at
from vbipem.linalg import complex_view, real_columns, real_view
from vbipem.response.relative import relative_row_count
from vbipem.solvers.integration import factored as fac
from vbipem.solvers.integration.step_inputs import Block, Excitation
from vbipem.solvers.integration.stepper import StepGrid

if TYPE_CHECKING:
    from collections.abc import Mapping

    from vbipem.coupling.system import CoupledSystem
    from vbipem.solvers.integration.modal_trapezoid import SteppedEngine
    from vbipem.vehicle import TrainModel

__all__ = [
    "ResidualOperator",
    "ResidualTrapezoid",
    "factored_route",
    "operator_layout",
    "uses_trapezoid_residual",
]

Array = NDArray[np.float64]


def uses_trapezoid_residual(system: CoupledSystem) -> bool:
    """Whether runs of ``system`` take this step: the residual rail, perfect contact and a
    train on the structure."""
    return bool(system.n_z) and system.contact == "perfect" and system.n_wheelsets > 0


@dataclass(frozen=True)
class ResidualOperator:
    """One step's operator: T (module docstring), [G_s; H_s] (H_s on the vehicle rows the
    wheelsets reach), M_w W_s, the residual coordinates' mass M_r, the structure's stiffness
    columns of z [K_r; K_qz], and the output rows of the residual coordinates P, 2 Ṗ, P̈
    (D-49). Its arrays are what forked workers share (:func:`operator_layout`). On the
    factored route T has no rows and U_c … W_s hold its pieces
    (:class:`vbipem.solvers.integration.factored.ResidualPieces`); on the dense route those
    are empty."""

    T: Array
    GH: Array
    MWs: Array
    Mr: Array
    Kz: Array
    P: Array
    Pd2: Array
    Pdd: Array
    Uc: Array
    BP: Array
    Aeq: Array
    Y: Array
    Sinv: Array
    Bhat: Array
    Ws: Array

    def arrays(self) -> Mapping[str, Array]:
        """The arrays by field name (the shared ring's layout)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def of(cls, arrays: Mapping[str, Array]) -> ResidualOperator:
        """The operator of a shared slot's arrays (views, not copies)."""
        return cls(**{f.name: arrays[f.name] for f in fields(cls)})


def operator_layout(system: CoupledSystem, factored: bool = False) -> dict[str, tuple[int, ...]]:
    """The arrays of one step's operator (:class:`ResidualOperator`) and their shapes, for
    ``system``, on the factored route or the dense one."""
    tr = system.train
    n, r, nz, nq = system.n, 3 * system.n_wheelsets, system.n_z, system.n_q
    st = system.structure
    # the engine's output rows Oyz: deck rows y, z, then the relative displacements' rows
    no = st.deck_rows("y").shape[0] + st.deck_rows("z").shape[0]
    no += relative_row_count(st.n_spans)
    nh = _vehicle_rows(tr).size
    ns = nz + nq
    ne, f = n - nq, int(factored)
    return {
        "T": ((1 - f) * (n + r + no), n + r),
        "GH": (r + nh, ns),  # [G_s; H_s]
        "MWs": (r, ns),  # M_w W_s
        "Mr": (nz, nz),
        "Kz": (ns, nz),  # [K_r; K_qz], the structure's stiffness columns of z
        # the output rows of the residual coordinates and their rates (D-49)
        **{k: (no, nz) for k in ("P", "Pd2", "Pdd")},
        # the factored route's pieces (empty on the dense route)
        "Uc": (f * nq, r),
        "BP": (f * r, nq),
        "Aeq": (f * ne, nq),
        "Y": (f * nq, ne),
        "Sinv": (f * ne, ne),
        "Bhat": (f * r, n),
        "Ws": (f * r, ns),
    }


def factored_route(system: CoupledSystem, columns: int) -> bool:
    """Whether a run of ``system`` with ``columns`` real columns takes the factored route
    (:func:`vbipem.solvers.integration.factored.residual_flops`;
    :data:`vbipem.solvers.integration.factored.FACTORED` forces it); P's dense block counted
    on the modes that C_q, K_q couple."""
    nq, r, nz = system.n_q, 3 * system.n_wheelsets, system.n_z
    no = operator_layout(system)["P"][0]
    dense = fac.coupled_modes(system.Kq + system.Cq).size
    return fac.choose(fac.residual_flops(nq, system.n - nq, nz, r, no, columns, dense))


def _vehicle_rows(tr: TrainModel) -> NDArray[np.intp]:
    """The vehicle rows that the wheelsets' contact rows reach."""
    return np.flatnonzero(np.abs(tr.K_vw).sum(axis=1) + np.abs(tr.C_vw).sum(axis=1))


class ResidualTrapezoid:
    """The residual rail's damping-free trapezoidal step (module docstring): a formulation
    of :func:`vbipem.solvers.integration.stepper.run_steps`."""

    def __init__(self, engine: SteppedEngine, grid: StepGrid) -> None:
        sys_ = engine.sys
        if not uses_trapezoid_residual(sys_):
            raise NotImplementedError("the residual trapezoidal step needs the residual rail")
        tr = sys_.train
        self.engine, self.sys, self.grid = engine, sys_, grid
        self.cplx = engine.complex
        # r contact rows (3 N_w), nz residual coordinates (r per residual order)
        self.nv, self.r, self.nz, self.nq = sys_.n_v, 3 * sys_.n_wheelsets, sys_.n_z, sys_.n_q
        self.n = sys_.n
        dt = grid.dt
        self.c1, self.c2 = 2.0 / dt, 4.0 / (dt * dt)
        self.om2 = (sys_.modes.omega**2)[:, None]
        self.exc = sp.csr_matrix(
            np.block([[tr.K_ww, tr.C_ww, tr.M_w], [-tr.K_vw, -tr.C_vw, np.zeros_like(tr.K_vw)]])
        )
        self.Mv, self.Kvv, self.Kwv = (sp.csr_matrix(a) for a in (tr.M_v, tr.K_vv, tr.K_wv))
        self.Bv = np.asarray(tr.K_wv + self.c1 * tr.C_wv)
        self.hv = _vehicle_rows(tr)  # H_s is formed on these rows only
        self.Kvw_h, self.Cvw_h = tr.K_vw[self.hv], tr.C_vw[self.hv]
        self.gcols = real_columns(engine.seismic_idx, self.cplx, engine.m)
        #: the residual shapes move (K_qz ≠ 0, D-47) unless the train stands still
        self.moving = sys_.speed != 0.0
        self.operator_matrix = OperatorMatrix(sys_, self.c1, self.c2)
        self._ex: Excitation | None = None
        #: the factored route (:mod:`vbipem.solvers.integration.factored`); None: chosen at
        #: the start
        self.factored: bool | None = None
        pieces = ("Uc", "BP", "Aeq", "Y", "Sinv", "Bhat", "Ws")
        empty = operator_layout(sys_, factored=False)
        self._no_pieces = {k: np.empty(empty[k]) for k in pieces}  # the dense route's

    def real(self, z: Any) -> Any:
        return real_view(z, self.cplx)

    def back(self, z: Any) -> Any:
        return complex_view(z, self.cplx)

    def start(self) -> None:
        """At rest at t_0 (s = 0, p = ẍ from M ẍ = F), or in static equilibrium for the
        engine's static_start columns (s = K⁻¹ F, p = 0)."""
        c = self.engine.inputs(0, self.grid.time(0))
        F0 = self.real(c.F)
        self.s = np.zeros_like(F0)
        self.p = np.linalg.solve(c.M, F0) if np.any(F0) else np.zeros_like(F0)
        st = self.engine.static_start()
        if np.any(st):  # static equilibrium: s = x = K⁻¹ F, p = 0
            self.s[:, st] = np.linalg.solve(c.K, F0[:, st])
            self.p[:, st] = 0.0
        self.w = F0.shape[1]
        sys_, nq = self.sys, self.nq
        A0 = sys_.Kq + self.c1 * sys_.Cq
        A0[np.diag_indices(nq)] += self.c2
        P = np.linalg.inv(A0)
        self.psolve = fac.ModeSolve.of(A0, 0.5 * (P + P.T))
        if self.factored is None:
            self.factored = factored_route(sys_, self.w)

    def initial_outputs(self) -> Block:
        s, p = self.back(self.s), self.back(self.p)
        return self.engine.outputs(0, self.engine.t0, s, np.zeros_like(s), p)

    def operator(self, k: int, t: float) -> ResidualOperator:
        """T at time t (from A and its inverse) and the contact blocks the load needs."""
        if self.factored:
            return self._factored_operator(t)
        tr = self.sys.train
        nv, r, n = self.nv, self.r, self.n
        A, blk, Bs = self.operator_matrix.assemble(t)
        Ws, Wsd, Wsdd = blk.W, blk.Wd, blk.Wdd
        Ainv = sla.inv(A, overwrite_a=True, check_finite=False)
        Gs = tr.M_w @ Wsdd + tr.C_ww @ Wsd + tr.K_ww @ Ws
        Bhat = np.hstack([self.Bv, Bs])  # (r, n)
        O = self.engine.Oyz
        no = O.shape[0]
        AW = Ainv[:, nv:] @ Ws.T  # A⁻¹_{:,s} W_sᵀ, (n, r)
        T = np.empty((n + r + no, n + r))
        T[:n, :n] = Ainv
        T[:n, n:] = -AW
        T[n : n + r, :n] = Bhat @ Ainv
        T[n : n + r, n:] = -(Bhat @ AW)
        T[n : n + r, n:][np.diag_indices(r)] += 1.0
        qo = nv + self.nz
        T[n + r :, :n] = O @ Ainv[qo:]
        T[n + r :, n:] = -(O @ AW[qo:])
        nz = self.nz
        P, Pd, Pdd = self.engine.residual_output_rows(t, blk)  # the rows of Oyz, relative too
        return ResidualOperator(
            T=T,
            GH=np.vstack([Gs, self.Kvw_h @ Ws + self.Cvw_h @ Wsd]),
            MWs=tr.M_w @ Ws,
            Mr=blk.M[:nz, :nz],
            # K_r over K_qz, the residual shapes' motion in the modal rows
            Kz=blk.K[:, :nz],
            P=P,
            Pd2=2.0 * Pd,
            Pdd=Pdd,
            **self._no_pieces,
        )

    def _factored_operator(self, t: float) -> ResidualOperator:
        """The step's operator on the factored route: the blocks of A (e = [v; z], q) formed
        without A, A_qq⁻¹ by Woodbury on P and S⁻¹ on the e block
        (:func:`vbipem.solvers.integration.factored.residual_pieces`)."""
        om, tr = self.operator_matrix, self.sys.train
        nv, nz, c1, c2 = self.nv, self.nz, self.c1, self.c2
        ne = nv + nz
        blk = structure_blocks_at(self.sys, t)
        Ws, Wsd, Wsdd = blk.W, blk.Wd, blk.Wdd
        Bs = om.w0 @ Ws + om.w1 @ Wsd + om.w2 @ Wsdd
        Avs = om.K_vw @ Ws + om.C_vw @ (Wsd + c1 * Ws)
        # the structure's own blocks K_s + c1 C_s + c2 M_s on z (its qq block is A₀)
        Sz = blk.K[:, :nz] + c1 * blk.C[:, :nz] + c2 * blk.M[:, :nz]
        Szq = blk.K[:nz, nz:] + c1 * blk.C[:nz, nz:] + c2 * blk.M[:nz, nz:]
        Wz, Wq = Ws[:, :nz], Ws[:, nz:]
        A_ee = np.empty((ne, ne))
        A_ee[:nv, :nv] = om.A_vv
        A_ee[:nv, nv:] = Avs[:, :nz]
        A_ee[nv:, :nv] = Wz.T @ om.A_wv
        A_ee[nv:, nv:] = Sz[:nz] + Wz.T @ Bs[:, :nz]
        A_eq = np.vstack([Avs[:, nz:], Szq + Wz.T @ Bs[:, nz:]])
        A_qe = np.hstack([Wq.T @ om.A_wv, Sz[nz:] + Wq.T @ Bs[:, :nz]])
        pieces = fac.residual_pieces(self.psolve, (A_ee, A_eq, A_qe), Wq, Bs[:, nz:], om.A_wv)
        P, Pd, Pdd = self.engine.residual_output_rows(t, blk)
        return ResidualOperator(
            T=np.empty((0, self.n + self.r)),
            GH=np.vstack(
                [tr.M_w @ Wsdd + tr.C_ww @ Wsd + tr.K_ww @ Ws, self.Kvw_h @ Ws + self.Cvw_h @ Wsd]
            ),
            MWs=tr.M_w @ Ws,
            Mr=blk.M[:nz, :nz],
            Kz=blk.K[:, :nz],
            P=P,
            Pd2=2.0 * Pd,
            Pdd=Pdd,
            Aeq=A_eq,
            Bhat=np.hstack([self.Bv, Bs]),
            Ws=Ws,
            **pieces,
        )

    def load(self, op: ResidualOperator, k: int, t: float) -> None:
        """R = [b; Z] for the current state and excitation (module docstring)."""
        self._ex = ex = self.engine.excitation(t, reuse=True)
        nv, r, nz, n = self.nv, self.r, self.nz, self.n
        s, p = self.s, self.p
        ev = np.asarray(self.exc @ self.real(ex.r3).reshape(3 * r, self.w))
        e, top = ev[:r], ev[r:]
        if ex.loads is not None:
            e = e + self.real(ex.loads)
        sv, ss, pv, ps = s[:nv], s[nv:], p[:nv], p[nv:]
        sz, sq, pz, pq = ss[:nz], ss[nz:], ps[:nz], ps[nz:]
        R = np.empty((n + r, self.w))
        # without motion the residual shapes leave the modal rows alone (K_qz unused)
        Kz = op.Kz if self.moving else op.Kz[:nz]
        # the dense products as few and as tall as they can be: [G_s; H_s] s_s, M_w W_s p_s
        # and [K_r; K_qz] s_z
        gh = op.GH @ ss
        kz = Kz @ sz
        bv = self.Mv @ pv - self.Kvv @ sv + top
        bv[self.hv] -= gh[r:]
        R[:nv] = bv
        R[nv : nv + nz] = op.Mr @ pz - kz[:nz]
        bq = pq - self.om2 * sq
        if self.moving:
            bq -= kz[nz:]
        if ex.fg is not None:
            bq[:, self.gcols] += self.real(ex.fg)
        R[nv + nz : n] = bq
        Z = gh[:r]
        Z -= op.MWs @ ps
        Z += self.Kwv @ sv
        Z += e
        R[n:] = Z
        self.R = R

    def solve(self, op: ResidualOperator, outputs: bool) -> Block | None:
        """y alone (the run-in), or [y; F_c; O y_q] and the step's stacked outputs from them
        and the state."""
        if self.factored:
            out = fac.apply_residual(op, self.psolve, self.engine.Oyz, self.R, self.nz, outputs)
        else:
            out = op.T[: None if outputs else self.n] @ self.R
        if not outputs:
            self.y = out
            return None
        self.y = out[: self.n]
        assert self._ex is not None
        eng, n, r, c1, c2 = self.engine, self.n, self.r, self.c1, self.c2
        y, Fc, oy = out[:n], out[n : n + r], out[n + r :]
        O = eng.Oyz
        sq = self.s[self.nv + self.nz :]
        pq = self.p[self.nv + self.nz :]
        d_yz = O @ sq + oy
        a_yz = c2 * oy - O @ pq
        # the residual shapes' girder motion (D-49): z = s + y, ż = c1 y, z̈ = c2 y − p
        zs = slice(self.nv, self.nv + self.nz)
        yz = y[zs]
        z = self.s[zs] + yz
        d_yz += op.P @ z
        a_yz += op.P @ (c2 * yz - self.p[zs]) + op.Pd2 @ (c1 * yz) + op.Pdd @ z
        car_y = c2 * y[eng.body_y] - self.p[eng.body_y]
        car_z = c2 * y[eng.body_z] - self.p[eng.body_z]
        b = self.back
        Fc_ = b(np.ascontiguousarray(Fc))
        return eng.stack(self._ex, b(d_yz), b(a_yz), b(car_y), b(car_z), Fc_)

    def advance(self) -> None:
        """s ← s + 2 y, p ← 2 c2 y − p."""
        self.s += 2.0 * self.y
        self.p *= -1.0
        self.p += 2.0 * self.c2 * self.y

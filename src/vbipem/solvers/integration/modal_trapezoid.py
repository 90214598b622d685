"""The time step of the coupled system: operator constants, state and update.

Two formulations of the one stepping loop (:func:`vbipem.solvers.integration.stepper.run_steps`)
advance Eq. 32 by the average-acceleration Newmark rule (γ = 1/2, β = 1/4) on the modal
rail:

- perfect contact with a train on the structure: the damping-free trapezoidal step
  (decisions.md D-30). The constants of its operator are built once per Δt
  (:func:`trapezoid_constants`), the per-step operator from them and the wheel-local rows
  (:func:`trapezoid_operator`), and :class:`ModalTrapezoid` carries the state s, p and
  updates it;
- otherwise the general rule (:class:`vbipem.solvers.integration.newmark.GeneralNewmark`, which the
  engine sets up), with the structured product M u + C w of :func:`mc_apply` where the
  operator changes with the train.

The coupled system (:mod:`vbipem.coupling.system`) provides Eq. 32's matrices and the
wheel-local contact rows; everything that depends on Δt is here.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.linalg import blas

from vbipem.config import Case
from vbipem.coupling.residual_coordinates import StructureBlocks
from vbipem.coupling.system import CoupledSystem
from vbipem.coupling.system import build_system as build_coupled_system
from vbipem.linalg import complex_view, real_columns, real_view
from vbipem.solvers.integration import factored as fac
from vbipem.solvers.integration.factored import ModeSolve
from vbipem.solvers.integration.step_inputs import Block, Excitation, StepInputs
from vbipem.solvers.integration.stepper import StepGrid

Array = NDArray[np.float64]

__all__ = [
    "ModalTrapezoid",
    "SteppedEngine",
    "TrapezoidConstants",
    "TrapezoidOperator",
    "mc_apply",
    "prepare",
    "prepared_system",
    "trapezoid_constants",
    "trapezoid_operator",
    "uses_trapezoid",
]


# ---- the damping-free trapezoidal step: constants and operator ------------------------------
@dataclass(frozen=True)
class TrapezoidOperator:
    """One trapezoidal step's operator (:func:`trapezoid_operator`), r = 3 N_w: W (r × n_q);
    s_rows = [G; H] (H on the vehicle DOFs ``hv`` only) and p_rows = M_w W, the wheel-local
    rows that act on s_q and p_q; B, B_v, the contact force per unit y_q, y_v; T, the
    ((n + r + n_o) × (n + r)) map from [b; Z] to [y; F_c; O y_q], or no rows where the
    step takes the factored route and ``factors`` holds T's pieces (:mod:`.factored`)."""

    W: Array
    s_rows: Array
    hv: NDArray[np.intp]
    p_rows: Array
    B: Array
    Bv: Array
    T: Array
    factors: _BlockInverse | None = None

    @property
    def inv(self) -> Array:
        """A⁻¹ (n × n), a view into T (the dense route)."""
        n = self.T.shape[1] - self.W.shape[0]
        return self.T[:n, :n]


@dataclass(frozen=True)
class TrapezoidConstants:
    """What the trapezoidal step keeps from one Δt to the next: B_v = K_wv + c1 C_wv,
    A_vv = K_vv + c2 M_v + c1 C_vv, P = (c2 I + c1 C_q + K_q)⁻¹, the basis [Φ, Φ P] whose
    contact rows give W and W P together, and the coefficients of the wheel-local rows."""

    dt: float
    #: weak references to the modes, train, C_q and K_q they were built from (compared by
    #: identity: constants of parts no longer alive are dropped)
    parts: tuple[weakref.ref[Any], ...]

    def built_from(self, parts: tuple[Any, ...], dt: float) -> bool:
        """Whether these are the constants of ``parts`` and Δt."""
        return self.dt == dt and all(r() is p for r, p in zip(self.parts, parts, strict=True))

    @property
    def alive(self) -> bool:
        return all(r() is not None for r in self.parts)

    #: the vehicle DOFs with suspension terms to the wheelsets (rows of H)
    hv: NDArray[np.intp]
    Bv: Array
    Avv: Array
    P: Array
    basis: Array
    row_coef: Any
    prow_coef: Any
    #: P applied to columns, diagonal on the modes A₀ leaves uncoupled
    psolve: ModeSolve
    #: O P for the output rows O passed to the operator (the last O, kept with it)
    out_rows_p: list[tuple[Array, Array]] = field(default_factory=list)

    def rows_p(self, O: Array) -> Array:
        """O P, computed once per output-row matrix O."""
        for o, op in self.out_rows_p:
            if o is O:
                return op
        op = np.asarray(O @ self.P)
        self.out_rows_p[:] = [(O, op)]
        return op


def _require_perfect_contact(system: CoupledSystem, what: str) -> None:
    if system.n_z:  # the residual rail model
        raise NotImplementedError(f"{what} is for the modal rail; run the general path")
    if system.contact != "perfect":
        raise NotImplementedError(
            f"{what} is the perfect-contact operator; analysis.contact = {system.contact!r} "
            "runs on the general Newmark path"
        )


#: the trapezoidal step's constants last built (at most :data:`CONSTANTS_KEPT`), the solver's
#: own memo: built with the system (:func:`prepare`), reused by every run of its model and
#: inherited by forked workers
_CONSTANTS: list[TrapezoidConstants] = []
CONSTANTS_KEPT = 2


def trapezoid_constants(system: CoupledSystem, dt: float) -> TrapezoidConstants:
    """The step's constant parts for Δt: they do not change along the run and are rebuilt
    only when Δt or the modes, train, C_q or K_q they come from (compared by identity)
    differ from those of the constants kept."""
    _require_perfect_contact(system, "the trapezoidal step")
    parts = (system.modes, system.train, system.Cq, system.Kq)
    _CONSTANTS[:] = [k for k in _CONSTANTS if k.alive]
    for kept in _CONSTANTS:
        if kept.built_from(parts, dt):
            return kept
    tr = system.train
    c1, c2 = 2.0 / dt, 4.0 / (dt * dt)
    A0 = system.Kq + c1 * system.Cq
    A0[np.diag_indices(system.n_q)] += c2
    P = np.linalg.inv(A0)
    P = 0.5 * (P + P.T)
    Mw, Cw, Kw, Cvw, Kvw = tr.M_w, tr.C_ww, tr.K_ww, tr.C_vw, tr.K_vw
    zw, zv = np.zeros_like(Mw), np.zeros_like(Kvw)
    # rows acting on [W; Ẇ; Ẅ]: M_w W, G, H, B, A_vq; and on the Φ P rows: B P, A_vq P
    b_coef = [Kw + c1 * Cw + c2 * Mw, Cw + 2.0 * c1 * Mw, Mw]
    a_coef = [Kvw + c1 * Cvw, Cvw, zv]
    # H only on the vehicle DOFs the wheelsets act on (the bogies; car bodies: 0 rows)
    hv = np.flatnonzero(np.abs(Kvw).sum(axis=1) + np.abs(Cvw).sum(axis=1))
    row_coef = np.block([[Mw, zw, zw], [Kw, Cw, Mw], [Kvw[hv], Cvw[hv], zv[hv]], b_coef, a_coef])
    prow_coef = np.block([b_coef, a_coef])
    out = TrapezoidConstants(
        dt=dt,
        parts=tuple(weakref.ref(p) for p in parts),
        hv=hv,
        Bv=np.asarray(tr.K_wv + c1 * tr.C_wv),
        Avv=np.asarray(tr.K_vv + c2 * tr.M_v + c1 * tr.C_vv),
        P=np.asarray(P),
        basis=np.hstack([system.modes.phi, system.modes.phi @ P]),
        # sparse: M_w is diagonal and the suspension couples only neighbours
        row_coef=sp.csr_matrix(row_coef),
        prow_coef=sp.csr_matrix(prow_coef),
        psolve=ModeSolve.of(A0, np.asarray(P)),
    )
    _CONSTANTS.insert(0, out)
    del _CONSTANTS[CONSTANTS_KEPT:]
    return out


def trapezoid_operator(
    system: CoupledSystem,
    t: float,
    dt: float,
    out_rows: Array | None = None,
    out: Array | None = None,
    factored: bool = False,
) -> TrapezoidOperator:
    """The per-step operator of the damping-free trapezoidal step (perfect contact).

    With γ = 1/2, β = 1/4, c1 = 2/Δt, c2 = 4/Δt² and the state carried as s = x + Δt/2 ẋ,
    p = c1 ẋ + ẍ, the Newmark step at t is x = s + y with

        A y = F + M p − K s,      A = K + c2 M + c1 C,

    exactly (C w = (A w − K w − c2 M w)/c1 removes the damping product, D-30). Wheel-local:
    A = A₀ + [0, A_vq; Wᵀ B_v, Wᵀ B] with A₀ = diag(A_vv, c2 I + c1 C_q + K_q),
    B = G + c1 (2 M_w Ẇ + C_ww W) + c2 M_w W, G = M_w Ẅ + C_ww Ẇ + K_ww W,
    B_v = K_wv + c1 C_wv, A_vq = H + c1 C_vw W, H = K_vw W + C_vw Ẇ. The inverse is formed
    by Woodbury on the constant A₀⁻¹ (rank 3 N_w) and a Schur complement on the vehicle
    block (half the n³ flops of a general inverse, in matrix products).

    The load is F + M p − K s = b − [0; Wᵀ Z] with b = [M_v p_v − K_vv s_v − H s_q − C_vw ṙ
    − K_vw r; p_q − ω² s_q + f_q] and Z = G s_q − M_w W p_q + K_wv s_v + e (e = M_w r̈ +
    C_ww ṙ + K_ww r plus carried loads): Z is the predicted contact force, and the total
    one is F_c = Z + B y_q + B_v y_v. One product T [b; Z] gives y, F_c and the output
    rows O y_q: T = [A⁻¹, −A⁻¹ [0; Wᵀ]; B̂ A⁻¹, I − B̂ A⁻¹ [0; Wᵀ]; O A⁻¹_q, ...], B̂ = [B_v, B];
    ``out``: an optional buffer of T's shape; ``factored``: T is not formed (its pieces are
    applied to the columns, :func:`vbipem.solvers.integration.factored.apply_modal`).
    """
    _require_perfect_contact(system, "the trapezoidal operator")
    k = trapezoid_constants(system, dt)
    O = np.zeros((0, system.n_q)) if out_rows is None else out_rows
    rows = _wheel_rows(system, k, t)
    inv = _block_inverse(rows, k, system.n_v, system.n)
    if factored:
        T = np.empty((0, system.n + rows.B.shape[0]))
    else:
        T = _assemble_operator(rows, inv, k, O, system.n_v, system.n, out)
    return TrapezoidOperator(
        W=rows.W,
        s_rows=np.vstack([rows.G, rows.H]),
        hv=k.hv,
        p_rows=rows.MwW,
        B=rows.B,
        Bv=k.Bv,
        T=T,
        factors=inv if factored else None,
    )


@dataclass(frozen=True)
class _WheelRows:
    """The wheel-local rows of one step at t (r = 3 N_w): W (r × n_q); M_w W, G (r × n_q),
    H (on the vehicle DOFs ``hv``), B, A_vq acting on q; B P, A_vq P; U = P Wᵀ."""

    W: Array
    MwW: Array
    G: Array
    H: Array
    B: Array
    Avq: Array
    BP: Array
    AvqP: Array
    U: Array


def _wheel_rows(system: CoupledSystem, k: TrapezoidConstants, t: float) -> _WheelRows:
    """[W; Ẇ; Ẅ] of Φ and of Φ P in one gather (P symmetric: W P = (P Wᵀ)ᵀ) and the rows
    built from them by the constant coefficients."""
    nq = system.n_q
    w3 = system.contact_rows_stacked(t, k.basis)  # (3 r, 2 n_q)
    r = w3.shape[0] // 3
    rows = np.asarray(k.row_coef @ w3[:, :nq])  # [M_w W; G; H; B; A_vq]
    prow = np.asarray(k.prow_coef @ w3[:, nq:])  # [B P; A_vq P]
    nh = k.hv.size
    return _WheelRows(
        W=w3[:r][:, :nq],
        MwW=rows[:r],
        G=rows[r : 2 * r],
        H=rows[2 * r : 2 * r + nh],
        B=rows[2 * r + nh : 3 * r + nh],
        Avq=rows[3 * r + nh :],
        BP=prow[:r],
        AvqP=prow[r:],
        U=w3[:r, nq:].T,
    )


@dataclass(frozen=True)
class _BlockInverse:
    """The pieces of A⁻¹ and of the contact-force rows (:func:`_block_inverse`): cap⁻¹,
    Uc = U cap⁻¹, S⁻¹, SY = S⁻¹ A_vq A_qq⁻¹, V = S⁻¹ A_vq A_qq⁻¹ Wᵀ and Q."""

    ci: NDArray[np.floating[Any]]
    Uc: Array
    S_inv: NDArray[np.floating[Any]]
    SY: Array
    V: Array
    Q: Array


def _block_inverse(rows: _WheelRows, k: TrapezoidConstants, nv: int, n: int) -> _BlockInverse:
    """Woodbury on A_qq = A0 + Wᵀ B and the Schur complement on the vehicle block."""
    Bv, Avv = k.Bv, k.Avv
    B, U, BP = rows.B, rows.U, rows.BP
    r = B.shape[0]
    # Woodbury on A_qq = A0 + Wᵀ B: A_qq⁻¹ = P − U cap⁻¹ B P with U = P Wᵀ and
    # cap = I + B U; A_qq⁻¹ Wᵀ = U cap⁻¹ =: Uc and B A_qq⁻¹ = cap⁻¹ B P
    cap = B @ U
    cap[np.diag_indices(r)] += 1.0
    ci = np.linalg.inv(cap)
    Uc = U @ ci
    # the vehicle block by its Schur complement S = A_vv − A_vq A_qq⁻¹ A_qv, A_qv = Wᵀ B_v,
    # with A_qq⁻¹ A_qv = Uc B_v
    AvqUc = rows.Avq @ Uc
    S_inv = np.linalg.inv(Avv - AvqUc @ Bv)
    SY = S_inv @ (rows.AvqP - AvqUc @ BP)  # S⁻¹ A_vq A_qq⁻¹
    V = S_inv @ AvqUc  # S⁻¹ A_vq A_qq⁻¹ Wᵀ
    # block inverse: A⁻¹ = [S⁻¹, −SY; −Uc B_v S⁻¹, A_qq⁻¹ + Uc B_v SY], and the columns
    # −A⁻¹ [0; Wᵀ] = [V; −Uc (I + B_v V)]. Every q row is [0, P, 0] − Uc Q and every
    # contact-force row B̂ (·) + [0, 0, I] is cap⁻¹ Q, with
    # Q = [B_v S⁻¹, B P − B_v SY, I + B_v V] (B U cap⁻¹ = I − cap⁻¹)
    Q = np.empty((r, n + r))
    np.matmul(Bv, S_inv, out=Q[:, :nv])
    np.subtract(BP, Bv @ SY, out=Q[:, nv:n])
    np.matmul(Bv, V, out=Q[:, n:])
    Q[:, n:][np.diag_indices(r)] += 1.0
    return _BlockInverse(ci=ci, Uc=Uc, S_inv=S_inv, SY=SY, V=V, Q=Q)


def _assemble_operator(
    rows: _WheelRows,
    inv: _BlockInverse,
    k: TrapezoidConstants,
    O: Array,
    nv: int,
    n: int,
    out: Array | None,
) -> Array:
    """T = [A⁻¹, −A⁻¹ [0; Wᵀ]; cap⁻¹ Q; O A⁻¹_q, ...], written into ``out`` where it has
    T's shape."""
    r, no = rows.B.shape[0], O.shape[0]
    Q, Uc = inv.Q, inv.Uc
    shape = (n + r + no, n + r)
    T = out if out is not None and out.shape == shape else np.empty(shape)
    T[:nv, :nv] = inv.S_inv
    np.negative(inv.SY, out=T[:nv, nv:n])
    T[:nv, n:] = inv.V
    np.matmul(-Uc, Q, out=T[nv:n])
    T[nv:n, nv:n] += k.P
    np.matmul(inv.ci, Q, out=T[n : n + r])
    if no:  # O y_q: O [0, P, 0] − (O Uc) Q
        oq = T[n + r :]
        np.matmul(-(O @ Uc), Q, out=oq)
        oq[:, nv:n] += k.rows_p(O)
    return T


def uses_trapezoid(system: CoupledSystem) -> bool:
    """Whether runs of ``system`` take the trapezoidal step (modal rail, perfect contact)."""
    return system.contact == "perfect" and system.n_wheelsets > 0 and system.n_z == 0


def prepare(system: CoupledSystem, dt: float | None = None) -> CoupledSystem:
    """Build the time step's constants for Δt (default the case's ``analysis.dt_s``) where
    the system's runs take the trapezoidal step, so that they are part of the build (and of
    what forked workers inherit), not of the steps. Returns ``system``."""
    if uses_trapezoid(system):
        trapezoid_constants(system, system.case.analysis.dt_s if dt is None else dt)
    return system


def prepared_system(case: Case, with_seismic: bool | None = None) -> CoupledSystem:
    """The coupled system of ``case`` (:func:`vbipem.coupling.system.build_system`) with the
    time step's constants built (:func:`prepare`): what the solvers' drivers run."""
    return prepare(build_coupled_system(case, with_seismic=with_seismic))


# ---- the general path: structured M u + C w ------------------------------------------------
def mc_apply(system: CoupledSystem, W: Array, Wd: Array, u: Array, w: Array) -> Array:
    """M u + C w of Eq. 32 for real blocks u, w (n × m) without forming M, C (perfect
    contact), the effective load of the general Newmark step.

    With u = [u_v; u_q], w = [w_v; w_q] and the blocks of
    :meth:`~vbipem.coupling.system.CoupledSystem.matrices_at`:
    top = M_v u_v + C_vv w_v + C_vw W w_q, bottom = u_q + C_q w_q
    + Wᵀ(M_w W u_q + C_wv w_v + C_ww W w_q + 2 M_w Ẇ w_q): products with the wheel-local
    rows W, Ẇ (3 N_w × n_q) instead of n × n ones.
    """
    _require_perfect_contact(system, "mc_apply")
    tr = system.train
    nv = system.n_v
    uv, uq = u[:nv], u[nv:]
    wv, wq = w[:nv], w[nv:]
    Wu = W @ uq
    Ww = W @ wq
    Wdw = Wd @ wq
    out = np.empty_like(u)
    out[:nv] = tr.M_v @ uv + tr.C_vv @ wv + tr.C_vw @ Ww
    g = tr.M_w @ (Wu + 2.0 * Wdw) + tr.C_wv @ wv + tr.C_ww @ Ww
    bottom = system.Cq @ wq
    bottom += uq
    bottom += W.T @ g
    out[nv:] = bottom
    return out


# ---- the run ------------------------------------------------------------------------------
class SteppedEngine(Protocol):
    """What the formulations need from the engine (:class:`vbipem.solvers.columns.engine.Engine`):
    the system, the blocks' inputs and the output rows."""

    sys: CoupledSystem
    complex: bool
    m: int
    seismic_idx: slice | NDArray[np.intp]
    #: start of the output window, s (≤ 0; step k of the window is at t0 + k Δt)
    t0: float
    Oyz: Array
    body_y: NDArray[np.intp]
    body_z: NDArray[np.intp]

    def inputs(self, k: int, t: float) -> StepInputs: ...

    def excitation(self, t: float, reuse: bool = False) -> Excitation: ...

    def static_start(self) -> NDArray[np.bool_]: ...

    def residual_output_rows(
        self, t: float, blocks: StructureBlocks | None = None
    ) -> tuple[Array, Array, Array]: ...

    def outputs(self, k: int, t: float, x: Block, v: Block, a: Block) -> Block: ...

    def stack(
        self,
        ex: Excitation,
        d_yz: Block,
        a_yz: Block,
        car_y: Block,
        car_z: Block,
        Fc: Block | None,
    ) -> Block: ...


class ModalTrapezoid:
    """The average-acceleration Newmark step in the damping-free form (perfect contact, a
    train on the modal rail; :func:`trapezoid_operator`, decisions.md D-30): a formulation
    of :func:`vbipem.solvers.integration.stepper.run_steps`.

    The state is carried as s = x + Δt/2 ẋ and p = 2/Δt ẋ + ẍ. Each step solves
    A y = F + M p − K s (M p and K s are diagonal plus wheel-local products: no dense
    damping product), after which x = s + y, ẋ = 2/Δt y, ẍ = 4/Δt² y − p, and
    s ← s + 2 y, p ← 8/Δt² y − p. The contact forces reuse the load's wheel-local rows:
    F_c = Z + B y_q + B_v y_v with Z = G s_q − M_w W p_q + K_wv s_v + excitation, which
    is also what the rails feel (−Wᵀ Z). Exactly the textbook step, in fewer flops.

    p is kept as g p with a sign g that flips every step: then p ← 2 c2 y − p is one pass
    (g p ← g p − 2 c2 (g y)), and the load is formed as g [b; Z] so that the one product
    gives g y, g F_c, g O y_q (only small arrays take the sign). The bridge output rows
    follow the state's recursion: O s_q, O p_q (O constant), from the state itself where
    the run-in's steps (which form no outputs) did not carry them."""

    def __init__(self, engine: SteppedEngine, grid: StepGrid) -> None:
        sys_ = engine.sys
        if not uses_trapezoid(sys_):
            raise NotImplementedError(
                "the trapezoidal run needs perfect contact and a train on the modal rail "
                f"(contact {sys_.contact!r}, {sys_.n_wheelsets} wheelsets, n_z {sys_.n_z})"
            )
        tr = sys_.train
        self.engine, self.grid = engine, grid
        self.dt = grid.dt
        self.cplx = engine.complex
        self.nv, self.n, self.nr = sys_.n_v, sys_.n, 3 * sys_.n_wheelsets
        self.c2 = 4.0 / (grid.dt * grid.dt)
        omega2 = (sys_.modes.omega**2)[:, None]
        self.om2 = {1.0: omega2, -1.0: -omega2}
        # [e; −C_vw ṙ − K_vw r] from the stacked [r; ṙ; r̈] (sparse: suspension neighbours)
        self.exc = sp.csr_matrix(
            np.block([[tr.K_ww, tr.C_ww, tr.M_w], [-tr.K_vw, -tr.C_vw, np.zeros_like(tr.K_vw)]])
        )
        self.Mv, self.Kvv, self.Kwv = (sp.csr_matrix(a) for a in (tr.M_v, tr.K_vv, tr.K_wv))
        self.gcols = real_columns(engine.seismic_idx, self.cplx, engine.m)
        self.g = 1.0
        self._T: Array | None = None  # the step operator's buffer, rewritten every step
        self._ex: Excitation | None = None
        self._rows_current = True

    def real(self, z: Any) -> Any:
        return real_view(z, self.cplx)

    def back(self, z: Any) -> Any:
        return complex_view(z, self.cplx)

    def start(self) -> None:
        """The state at rest at t_0 (ẍ from M ẍ = F), or in static equilibrium for the
        engine's static_start columns (s = x = K⁻¹ F, p = 0), and the step's buffers."""
        c = self.engine.inputs(0, self.grid.time(0))
        F0 = self.real(c.F)
        self.s = s = np.zeros_like(F0)
        self.p = p = np.linalg.solve(c.M, F0) if np.any(F0) else np.zeros_like(F0)
        st = self.engine.static_start()
        if np.any(st):  # static equilibrium: s = x = K⁻¹ F, p = 0
            s[:, st] = np.linalg.solve(c.K, F0[:, st])
            p[:, st] = 0.0
        n, nv, nr = self.n, self.nv, self.nr
        Oyz = self.engine.Oyz
        no, w = Oyz.shape[0], s.shape[1]
        self.w = w
        self.R = R = np.empty((n + nr, w))  # [b; Z]
        self.out = out = np.empty((n + nr + no, w))  # [y; F_c; O y_q]
        self.rt, self.rb, self.Z = R[:nv], R[nv:n], R[n:]
        self.y, self.Fc, self.oy = out[:n], out[n : n + nr], out[n + nr :]
        self.o_s, self.o_p = Oyz @ s[nv:], Oyz @ p[nv:]
        self.ps = ps = trapezoid_constants(self.engine.sys, self.dt).psolve
        self.factored = fac.choose(fac.modal_flops(n - nv, nv, nr, no, w, ps.dense))
        self.s1, self.p1, self.y1 = s.ravel(), p.ravel(), self.y.ravel()  # for BLAS updates

    def initial_outputs(self) -> Block:
        """The outputs of the starting state."""
        s, p = self.back(self.s), self.back(self.p)
        return self.engine.outputs(0, self.engine.t0, s, np.zeros_like(s), p)

    def operator(self, k: int, t: float) -> TrapezoidOperator:
        """Step k's operator (:func:`trapezoid_operator`, into the run's buffer)."""
        sys_, O = self.engine.sys, self.engine.Oyz
        op = trapezoid_operator(sys_, t, self.dt, O, out=self._T, factored=self.factored)
        self._T = op.T
        return op

    def load(self, op: TrapezoidOperator, k: int, t: float) -> None:
        """g [b; Z] into R: the predicted contact force Z and the right-hand side b."""
        self._ex = ex = self.engine.excitation(t, reuse=True)
        nv, nr, g = self.nv, self.nr, self.g
        s, p, Z, rt, rb = self.s, self.p, self.Z, self.rt, self.rb
        ev = np.asarray(self.exc @ self.real(ex.r3).reshape(3 * nr, self.w))
        e, top = ev[:nr], ev[nr:]
        if ex.loads is not None:
            e += self.real(ex.loads)
        sv, sq, pv, pq = s[:nv], s[nv:], p[:nv], p[nv:]  # pv, pq hold g p
        so = op.s_rows @ sq  # [G s_q; H s_q]
        # g Z = g (G s_q + K_wv s_v + e) − M_w W (g p_q)
        np.matmul(op.p_rows, pq, out=Z)
        zs = so[:nr] + self.Kwv @ sv
        zs += e
        if g < 0:
            zs *= -1.0
        np.subtract(zs, Z, out=Z)
        # g b_v = M_v (g p_v) − g (K_vv s_v + H s_q − top)
        bv = self.Kvv @ sv
        bv[op.hv] += so[nr:]
        bv -= top
        rt[...] = self.Mv @ pv
        if g < 0:
            rt += bv
        else:
            rt -= bv
        # g b_q = g p_q − g ω² s_q + g f_g
        np.multiply(self.om2[g], sq, out=rb)
        np.subtract(pq, rb, out=rb)
        if ex.fg is not None:
            rb[:, self.gcols] += g * self.real(ex.fg)

    def solve(self, op: TrapezoidOperator, outputs: bool) -> Block | None:
        """g y alone (the run-in), or g [y; F_c; O y_q] in one product and the step's
        stacked outputs from them, with the output rows' recursion
        O s_q ← O s_q + 2 O y_q, O p_q ← 2 c2 O y_q − O p_q."""
        if op.factors is not None:  # the factored route: T's pieces applied to R
            fac.apply_modal(
                op.factors, self.ps, self.engine.Oyz, self.R, self.out, self.nv, outputs
            )
        if not outputs:
            if op.factors is None:
                np.matmul(op.T[: self.n], self.R, out=self.y)
            self._rows_current = False
            return None
        if not self._rows_current:  # O s_q, O p_q of the state at the end of the run-in
            Oyz, nv = self.engine.Oyz, self.nv
            self.o_s, self.o_p = Oyz @ self.s[nv:], self.g * (Oyz @ self.p[nv:])
            self._rows_current = True
        assert self._ex is not None
        eng, g, c2, p, y, back = self.engine, self.g, self.c2, self.p, self.y, self.back
        if op.factors is None:
            np.matmul(op.T, self.R, out=self.out)  # g [y; F_c; O y_q]
        oy_ = g * self.oy
        d_yz = self.o_s + oy_
        a_yz = c2 * oy_
        a_yz -= self.o_p
        car_y = g * (c2 * y[eng.body_y] - p[eng.body_y])
        car_z = g * (c2 * y[eng.body_z] - p[eng.body_z])
        Y = eng.stack(self._ex, back(d_yz), back(a_yz), back(car_y), back(car_z), back(g * self.Fc))
        self.o_s += 2.0 * oy_
        self.o_p *= -1.0
        self.o_p += 2.0 * c2 * oy_
        return Y

    def advance(self) -> None:
        """s ← s + 2 y = s + 2 g (g y); g p ← −g (2 c2 y − p) = g p − 2 c2 (g y), g ← −g."""
        blas.daxpy(self.y1, self.s1, a=2.0 * self.g)
        blas.daxpy(self.y1, self.p1, a=-2.0 * self.c2)
        self.g = -self.g

"""The trapezoidal step's operator applied in factored form (decisions.md D-243 – D-247).

Both damping-free trapezoidal steps (:mod:`vbipem.solvers.integration.modal_trapezoid`,
:mod:`vbipem.solvers.integration.residual_trapezoid`) solve A y = b − [0; W_sᵀ Z] at every step, and
then F_c = Z + B̂ y and the bridge rows O y_q. The modal block of A is the constant
A₀ = c2 I + c1 C_q + K_q plus the contact term Wᵀ B_q of rank r = 3 N_w, and every other
block is small (the vehicle's DOFs and the residual coordinates, n_e of them), so

    A_qq⁻¹ x = P x − U_c (B_q P x),   P = A₀⁻¹,  U_c = P Wᵀ (I + B_q P Wᵀ)⁻¹,

and a Schur complement on the small block gives y. The dense route forms the
((n + r + n_o) × (n + r)) operator T of these pieces every step and multiplies it into the
columns; the factored route applies the pieces to the columns and never forms T: per step
O(n_q r (r + n_e)) and one product of P with the columns, per column O(n_q (r + n_e + n_o))
besides. P is applied as a diagonal on the modes that A₀ does not couple and one dense
block on those it does (:class:`ModeSolve`): with the fastener dashpots and Rayleigh damping
on the bridge alone Φᵀ C Φ couples every mode, and that block is all of P.

:data:`FACTORED` forces either route (tests: both give one answer to round-off); by default
each run takes the one with fewer flops (:func:`modal_flops`, :func:`residual_flops`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import blas

__all__ = [
    "FACTORED",
    "ModeSolve",
    "apply_modal",
    "apply_residual",
    "choose",
    "coupled_modes",
    "modal_flops",
    "residual_flops",
    "residual_pieces",
]

Array = NDArray[np.float64]


class ModalPieces(Protocol):
    """The pieces of the modal trapezoid's operator that its factored route applies."""

    @property
    def Q(self) -> Array: ...
    @property
    def S_inv(self) -> NDArray[np.floating[Any]]: ...
    @property
    def SY(self) -> Array: ...
    @property
    def V(self) -> Array: ...
    @property
    def Uc(self) -> Array: ...
    @property
    def ci(self) -> NDArray[np.floating[Any]]: ...


#: None: each run takes the route with fewer flops; True or False: that route always
FACTORED: bool | None = None


@dataclass(frozen=True)
class ModeSolve:
    """P = A₀⁻¹ applied to columns: the diagonal of P on the modes A₀ does not couple to any
    other (``free``) and P's dense block on the rest (``coupled``), taken from P itself, so
    that both routes use the same numbers."""

    P: Array
    coupled: NDArray[np.intp]
    free: NDArray[np.intp]
    p_free: Array
    P_cc: Array

    @classmethod
    def of(cls, A0: Array, P: Array) -> ModeSolve:
        coupled = coupled_modes(A0)
        free = np.setdiff1d(np.arange(A0.shape[0]), coupled)
        return cls(P, coupled, free, np.diag(P)[free][:, None], P[np.ix_(coupled, coupled)])

    @property
    def dense(self) -> int:
        """The dense block's size."""
        return int(self.coupled.size)

    def apply(self, x: Array, out: Array) -> Array:
        """P x into ``out``."""
        nc, n = self.coupled.size, self.P.shape[0]
        if nc == n:
            return np.matmul(self.P, x, out=out)
        if nc == 0:
            return np.multiply(self.p_free, x, out=out)
        out[self.free] = self.p_free * x[self.free]
        out[self.coupled] = self.P_cc @ x[self.coupled]
        return out


def coupled_modes(A: Array) -> NDArray[np.intp]:
    """The rows of A with an off-diagonal term (the modes that A couples)."""
    off = A != 0.0
    off[np.diag_indices(A.shape[0])] = False
    return np.flatnonzero(off.any(axis=1))


def modal_flops(nq: int, nv: int, r: int, no: int, m: int, dense: int) -> tuple[float, float]:
    """Flops of one step of the modal trapezoid beyond the pieces both routes form (the
    Woodbury capacitance, the Schur complement, Q): (dense route, factored route), for n_q
    modes, n_v vehicle DOFs, r contact rows, n_o output rows, m real columns and a dense
    block of P of size ``dense``. Dense: T's q rows −U_c Q + P (2 n_q r (n + r) + n_q²), its
    output rows (2 n_o (n_q r + r (n + r))) and T [b; Z] (2 (n + r + n_o)(n + r) m).
    Factored: Q R, the vehicle rows, U_c (Q R), cap⁻¹ (Q R) and O y_q (2 m (r (n + r)
    + n_v (n + r) + n_q r + r² + n_o n_q)) and P b_q (m (2 dense² + n_q))."""
    n = nq + nv
    d = 2.0 * nq * r * (n + r) + nq * nq + 2.0 * no * (nq * r + r * (n + r))
    d += 2.0 * (n + r + no) * (n + r) * m
    f = 2.0 * m * (r * (n + r) + nv * (n + r) + nq * r + r * r + no * nq)
    f += m * (2.0 * dense * dense + nq)
    return d, f


def residual_flops(
    nq: int, ne: int, nz: int, r: int, no: int, m: int, dense: int
) -> tuple[float, float]:
    """Flops of one step of the residual trapezoid: (dense route, factored route), for n_q
    modes, n_e = n_v + n_z vehicle DOFs and residual coordinates, r contact rows, n_o output
    rows, m real columns and a dense block of P of size ``dense``. Dense: A's contact term
    (2 n_s² r), its inverse (2 n³), B̂ A⁻¹ and O A⁻¹ (2 (r + n_o) n²), T [b; Z]
    (2 (n + r + n_o)(n + r) m). Factored: the Woodbury capacitance (4 n_q r²), P on the
    columns W_qᵀ, B_qᵀ and the residual ones (2 dense² (2 r + n_z)), A_qq⁻¹ A_qe
    (4 n_q r n_e), the Schur complement (2 n_e² n_q + 2 n_e³), and per column Wᵀ Z, B_q P,
    U_c, A_eq, the Schur solve, Y y_e, B̂ y and O y_q (2 m (3 n_q r + 2 n_q n_e + n_e² + r n
    + n_o n_q)) and P (m (2 dense² + n_q))."""
    n = nq + ne
    ns = nq + nz
    d = 2.0 * ns * ns * r + 2.0 * n**3 + 2.0 * (r + no) * n * n
    d += 2.0 * (n + r + no) * (n + r) * m
    f = 4.0 * nq * r * r + 2.0 * dense * dense * (2 * r + nz) + 4.0 * nq * r * ne
    f += 2.0 * ne * ne * nq + 2.0 * ne**3
    f += 2.0 * m * (3 * nq * r + 2 * nq * ne + ne * ne + r * n + no * nq)
    f += m * (2.0 * dense * dense + nq)
    return d, f


def choose(flops: tuple[float, float]) -> bool:
    """Whether to take the factored route: :data:`FACTORED` where set, else the route with
    fewer flops."""
    if FACTORED is not None:
        return FACTORED
    return flops[1] < flops[0]


def apply_modal(
    f: ModalPieces, ps: ModeSolve, O: Array, R: Array, out: Array, nv: int, outputs: bool
) -> None:
    """[y; F_c; O y_q] = T R of the modal trapezoid (``out``: its rows; y alone without
    ``outputs``) from the pieces of
    :func:`vbipem.solvers.integration.modal_trapezoid.trapezoid_operator`
    (``f``: S⁻¹, SY, V, U_c, cap⁻¹ and Q) without forming T: with R = [b_v; b_q; Z],
    [y_v; q] = [S⁻¹, −SY, V; Q] R in one product, y_q = P b_q − U_c q (accumulated in
    place), F_c = cap⁻¹ q."""
    n = nv + ps.P.shape[0]
    r = R.shape[0] - n
    vq = np.empty((nv + r, n + r))
    vq[:nv, :nv], vq[:nv, n:], vq[nv:] = f.S_inv, f.V, f.Q
    np.negative(f.SY, out=vq[:nv, nv:n])
    yvq = vq @ R
    yq = out[nv:n]
    out[:nv] = yvq[:nv]
    q = yvq[nv:]
    ps.apply(R[nv:n], out=yq)
    # y_q −= U_c q in place: yᵀ = −qᵀ U_cᵀ + yᵀ on the C-ordered arrays' F-ordered transposes
    yt = blas.dgemm(-1.0, q.T, f.Uc.T, beta=1.0, c=yq.T, overwrite_c=True)
    if not np.shares_memory(yt, yq):  # a copy where the arrays were not as expected
        yq[...] = yt.T
    if outputs:
        np.matmul(f.ci, q, out=out[n : n + r])
        np.matmul(O, yq, out=out[n + r :])


class ResidualPieces(Protocol):
    """The pieces of the residual trapezoid's operator that its factored route applies:
    U_c, B_q P, A_eq, Y = A_qq⁻¹ A_qe, S⁻¹, B̂ = [B_v, B_s] and W_s."""

    @property
    def Uc(self) -> Array: ...
    @property
    def BP(self) -> Array: ...
    @property
    def Aeq(self) -> Array: ...
    @property
    def Y(self) -> Array: ...
    @property
    def Sinv(self) -> Array: ...
    @property
    def Bhat(self) -> Array: ...
    @property
    def Ws(self) -> Array: ...


def residual_pieces(
    ps: ModeSolve, A: tuple[Array, Array, Array], Wq: Array, Bq: Array, Awv: Array
) -> dict[str, Array]:
    """U_c, B_q P, Y and S⁻¹ of the operator [A_ee, A_eq; A_qe, A₀ + W_qᵀ B_q] with
    A = (A_ee, A_eq, A_qe) and P = A₀⁻¹ applied by ``ps``: A_qq⁻¹ = P − U_c B_q P by
    Woodbury, Y = A_qq⁻¹ A_qe = P A_qe − U_c (B_q P A_qe), S = A_ee − A_eq Y. P is applied
    once, to [W_qᵀ, B_qᵀ, A_qe's residual columns]: A_qe's vehicle columns are W_qᵀ A_wv,
    whose product with P is U A_wv (U = P W_qᵀ)."""
    A_ee, A_eq, A_qe = A
    r, nv = Wq.shape[0], Awv.shape[1]
    cols = np.hstack([Wq.T, Bq.T, A_qe[:, nv:]])
    PX = ps.apply(cols, out=np.empty_like(cols))
    U, BP = PX[:, :r], np.ascontiguousarray(PX[:, r : 2 * r].T)
    cap = Bq @ U
    cap[np.diag_indices(r)] += 1.0
    Uc = U @ np.linalg.inv(cap)
    Y = np.empty_like(A_qe)
    np.matmul(U, Awv, out=Y[:, :nv])
    Y[:, nv:] = PX[:, 2 * r :]
    Y -= Uc @ (BP @ A_qe)
    return {"Uc": Uc, "BP": BP, "Y": Y, "Sinv": np.linalg.inv(A_ee - A_eq @ Y)}


def apply_residual(
    f: ResidualPieces, ps: ModeSolve, O: Array, R: Array, nz: int, outputs: bool
) -> Array:
    """[y; F_c; O y_q] = T R of the residual trapezoid (y alone without ``outputs``) from
    its pieces, T not formed: with R = [b_e; b_q; Z] (e = [v; z]), the load's contact part
    taken off (r_e = b_e − [0; W_zᵀ Z], r_q = b_q − W_qᵀ Z), z_q = P r_q − U_c (B_q P r_q),
    y_e = S⁻¹ (r_e − A_eq z_q), y_q = z_q − Y y_e, F_c = Z + B̂ y."""
    ne, nq = f.Y.shape[1], f.Y.shape[0]
    n = ne + nq
    r = R.shape[0] - n
    nv = ne - nz
    Ws, Z = f.Ws, R[n:]
    rq = R[ne:n] - Ws[:, nz:].T @ Z
    re = R[:ne].copy()
    re[nv:] -= Ws[:, :nz].T @ Z
    no = O.shape[0] if outputs else 0
    out = np.empty((n + (r + no if outputs else 0), R.shape[1]))
    ye, yq = out[:ne], out[ne:n]
    ps.apply(rq, out=yq)
    yq -= f.Uc @ (f.BP @ rq)
    re -= f.Aeq @ yq
    np.matmul(f.Sinv, re, out=ye)
    yq -= f.Y @ ye
    if outputs:
        Fc = out[n : n + r]
        np.matmul(f.Bhat, out[:n], out=Fc)
        Fc += Z
        np.matmul(O, yq, out=out[n + r :])
    return out

"""The rail's deflection under the wheels that the bridge modes miss, as moving residual
coordinates (decisions.md D-39).

The modal basis of the ``"residual"`` rail model keeps the bridge's modes and leaves out the
rail's own modes (those carrying most of their kinetic energy in the rails,
:func:`bridge_modes`). What they miss under a wheel is added by one residual coordinate z per
wheelset DOF (y, z, φ): the static residual shapes ψ = R_s Nᵀ Γᵀ K_r, R_s = K⁻¹ − Φ Ω⁻² Φᵀ,
of the contact points, a Rayleigh–Ritz enrichment of the basis that moves with the wheels.
Exact eigenvectors make ψ M- and K-orthogonal to Φ, so that

    K_r = F⁻¹,  M_r = K_r G K_r,  C_r = K_r D K_r,  C_zq = K_r (Γ N K⁻¹ C Φ − W Ω⁻² C_q),

with the residual flexibility F = Γ N R_s Nᵀ Γᵀ, its mass term G = Γ N R_s M R_s Nᵀ Γᵀ and
damping term D = Γ N R_s C R_s Nᵀ Γᵀ between every pair of wheelsets. The receptance
(K_r − ω² M_r)⁻¹ is the [0/1] Padé approximant of the omitted modes' receptance: exact in
statics and in the ω² term, and exact for one omitted mode.

The full-structure parts N K⁻¹ Nᵀ, N K⁻¹ M K⁻¹ Nᵀ and N K⁻¹ C K⁻¹ Nᵀ are kept as a band of
rail-node blocks (:class:`ResidualBand`, one sparse solve per rail DOF); the modal parts come
from the wheel-local rows W of each step.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vbipem.structure.eigen import one_blas_thread
from vbipem.structure.modal import Modes, modal_basis
from vbipem.structure.model import PART_RAIL, Structure

__all__ = ["ResidualBand", "bridge_modes", "rail_energy_fraction", "residual_band"]

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: a mode with more than this share of its kinetic energy in the rails is a rail mode
RAIL_MODE_FRACTION = 0.5
#: structures up to this many DOFs are searched for bridge modes among all their modes
DENSE_SEARCH_DOFS = 3000
#: larger ones among at most this many times the bridge modes asked for
MAX_SEARCH_FACTOR = 6


def rail_energy_fraction(structure: Structure, modes: Modes) -> FloatArray:
    """φᵀ M_rail φ of every mass-normalised mode: the share of its kinetic energy in the
    rail DOFs (bridge modes ≈ 0.005, the rail's own modes on their fasteners ≈ 1)."""
    rail = structure.dof_part == PART_RAIL
    mphi = np.asarray(structure.M @ modes.phi)
    return np.asarray(np.einsum("ij,ij->j", modes.phi[rail], mphi[rail]))


def bridge_modes(
    structure: Structure, n_modes: int, *, max_frequency_hz: float | None = None
) -> Modes:
    """The lowest ``n_modes`` modes of the structure that are not rail modes (rail energy
    share ≤ :data:`RAIL_MODE_FRACTION`), or every such mode below ``max_frequency_hz``
    (then ``n_modes`` bounds how many modes of all kinds are solved for).

    The rail's own modes cluster above the rails' cut-on frequencies √(k_f/(s m))/2π; the
    eigenproblem is solved for more modes until enough bridge modes are found."""
    n_free = structure.n_free
    if max_frequency_hz is not None:
        modes = modal_basis(structure, n_free, max_frequency_hz=max_frequency_hz)
        return _subset(modes, rail_energy_fraction(structure, modes) <= RAIL_MODE_FRACTION)
    # there are about as many bridge modes as non-rail DOFs: never look for more, and look
    # among at most MAX_SEARCH_FACTOR × n_modes modes on a large structure
    target = min(n_modes, int(np.count_nonzero(structure.dof_part != PART_RAIL)))
    k_max = n_free if n_free <= DENSE_SEARCH_DOFS else min(n_free, MAX_SEARCH_FACTOR * n_modes)
    k = min(n_modes, n_free)
    while True:
        modes = modal_basis(structure, k)
        keep = np.flatnonzero(rail_energy_fraction(structure, modes) <= RAIL_MODE_FRACTION)
        if keep.size >= target or k >= k_max:
            break
        # the rails' modes crowd above their cut-on: solve for many more
        k = k_max if 3 * k >= k_max else 3 * k
    if keep.size < n_modes:
        log.warning(
            "analysis.n_modes = %d bridge modes asked for, %d found among the lowest %d "
            "modes of the structure",
            n_modes,
            keep.size,
            modes.n_modes,
        )
    sel = np.zeros(modes.n_modes, dtype=bool)
    sel[keep[:n_modes]] = True
    return _subset(modes, sel)


def _subset(modes: Modes, keep: NDArray[np.bool_]) -> Modes:
    out = Modes(modes.omega[keep], modes.phi[:, keep])
    log.info(
        "%d bridge modes kept, %d rail modes left to the residual coordinates (%.4g-%.4g Hz)",
        out.n_modes,
        int((~keep).sum()),
        out.frequency_hz[0] if out.n_modes else 0.0,
        out.frequency_hz[-1] if out.n_modes else 0.0,
    )
    return out


@dataclass(frozen=True)
class ResidualBand:
    """Blocks of K⁻¹, K⁻¹ M K⁻¹ and K⁻¹ C K⁻¹ between the DOFs of rail nodes i and
    i + o, |o| ≤ ``width`` (8 DOFs per node position: rail × direction × (disp, rot)).

    Attributes
    ----------
    flex, mass, damp : ndarray, shape (n_nodes, 2 width + 1, 8, 8)
        [i, o + width, a, b] couples local DOF a of node i with local DOF b of node i + o;
        m/N, m s²/N, m s/N (zero where a DOF is not free or i + o is outside).
    local : ndarray of int, shape (n_free,)
        Local index (0–7) of each free rail DOF, −1 elsewhere.
    node : ndarray of int, shape (n_free,)
        Rail node of each free rail DOF, −1 elsewhere.
    kinv_c_phi : ndarray, shape (n_free, n_modes)
        K⁻¹ C Φ, whose contact rows give the damping coupling of z to the modes.
    """

    width: int
    flex: FloatArray
    mass: FloatArray
    damp: FloatArray
    local: IntArray
    node: IntArray
    kinv_c_phi: FloatArray

    def pair_blocks(
        self, dofs: IntArray, coef: FloatArray, pairs: IntArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Σ c_a c_b X[d_a, d_b] for X = K⁻¹, K⁻¹MK⁻¹, K⁻¹CK⁻¹ between groups of rows.

        Group g has the free DOFs ``dofs[g]`` (k,) shared by its rows and the coefficients
        ``coef[g]`` (rows, k) (e.g. a wheelset's three Γ N rows over its 16 rail DOFs);
        ``pairs`` (P, 2) lists the group pairs (i, j) wanted. Returns three (P, rows, rows)
        arrays; DOFs more than ``width`` nodes apart count as 0."""
        valid = dofs >= 0
        d = np.where(valid, dofs, 0)
        loc = np.where(valid, self.local[d], -1)
        nod = self.node[d]
        c = coef * (valid & (loc >= 0))[:, None, :]
        loc = np.maximum(loc, 0)
        i, j = pairs[:, 0], pairs[:, 1]
        off = nod[j][:, None, :] - nod[i][:, :, None]  # (P, k, k): node_b − node_a
        inside = np.abs(off) <= self.width
        oi = np.where(inside, off + self.width, 0)
        ni = np.broadcast_to(nod[i][:, :, None], oi.shape)
        la = np.broadcast_to(loc[i][:, :, None], oi.shape)
        lb = np.broadcast_to(loc[j][:, None, :], oi.shape)
        out = []
        for band in (self.flex, self.mass, self.damp):
            vals = band[ni, oi, la, lb] * inside  # (P, k, k)
            out.append(np.einsum("pra,pab,psb->prs", c[i], vals, c[j]))
        return out[0], out[1], out[2]

    def full_parts(
        self, dofs: IntArray, coef: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Σ c_a c_b X[d_a, d_b] for X = K⁻¹, K⁻¹MK⁻¹, K⁻¹CK⁻¹ between all pairs of rows,
        each row its own group (:meth:`pair_blocks`): three (p, p) arrays for ``dofs``,
        ``coef`` of shape (p, k)."""
        p = dofs.shape[0]
        ii, jj = np.meshgrid(np.arange(p), np.arange(p), indexing="ij")
        pairs = np.stack([ii.ravel(), jj.ravel()], axis=1)
        f, g, dmp = self.pair_blocks(dofs, coef[:, None, :], pairs)
        return f.reshape(p, p), g.reshape(p, p), dmp.reshape(p, p)


def residual_band(structure: Structure, modes: Modes, width: int, chunk: int = 64) -> ResidualBand:
    """The :class:`ResidualBand` of ``structure``: one sparse solve K⁻¹ e per free rail DOF
    (in chunks of ``chunk`` nodes with a halo of ``width`` nodes), the products with M and C
    for node pairs within ``width``, and K⁻¹ C Φ."""
    tab = structure.rail_dof_table  # (2, n_nodes, 2, 2): rail, node, direction, (disp, rot)
    n_nodes = tab.shape[1]
    per_node = tab.transpose(1, 0, 2, 3).reshape(n_nodes, 8)  # local = 4 rail + 2 dir + k
    local = -np.ones(structure.n_free, dtype=np.int64)
    node = -np.ones(structure.n_free, dtype=np.int64)
    ok = per_node >= 0
    local[per_node[ok]] = np.broadcast_to(np.arange(8), per_node.shape)[ok]
    node[per_node[ok]] = np.broadcast_to(np.arange(n_nodes)[:, None], per_node.shape)[ok]
    nb = 2 * width + 1
    flex = np.zeros((n_nodes, nb, 8, 8))
    mass = np.zeros_like(flex)
    damp = np.zeros_like(flex)
    lu = structure.k_factor()
    M, C = structure.M, structure.C
    with one_blas_thread():
        for a in range(0, n_nodes, chunk):
            b = min(a + chunk, n_nodes)
            lo, hi = max(0, a - width), min(n_nodes, b + width)
            cols = per_node[lo:hi].reshape(-1)
            E = np.zeros((structure.n_free, cols.size))
            good = cols >= 0
            E[cols[good], np.flatnonzero(good)] = 1.0
            Y = np.asarray(lu.solve(E)).reshape(structure.n_free, hi - lo, 8)
            for i in range(a, b):
                j0, j1 = max(lo, i - width), min(hi, i + width + 1)
                yw = Y[:, j0 - lo : j1 - lo].reshape(structure.n_free, -1)
                band = slice(j0 - i + width, j1 - i + width)
                # K⁻¹[d_a(i), d_b(j)] is row d_a(i) of the column K⁻¹ e_{d_b(j)}
                di = per_node[i]
                sel = di >= 0
                blk = yw[np.where(sel, di, 0)] * sel[:, None]
                flex[i, band] = blk.reshape(8, j1 - j0, 8).transpose(1, 0, 2)
                yi = Y[:, i - lo]  # (n_free, 8)
                mi = np.asarray(M @ yi).T @ yw
                ci = np.asarray(C @ yi).T @ yw
                mass[i, band] = mi.reshape(8, j1 - j0, 8).transpose(1, 0, 2)
                damp[i, band] = ci.reshape(8, j1 - j0, 8).transpose(1, 0, 2)
        kcp = np.asarray(lu.solve(np.asarray(C @ modes.phi)))
    log.info("residual band: %d rail nodes x %d neighbours", n_nodes, nb)
    return ResidualBand(width, flex, mass, damp, local, node, kcp)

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
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from vbipem.forked import fork_available, map_forked, resolve_workers, shared_counter
from vbipem.structure.assembled import PART_RAIL, Structure
from vbipem.structure.eigen import one_blas_thread
from vbipem.structure.modal import Modes, modal_basis

__all__ = [
    "KrylovBand",
    "ResidualBand",
    "bridge_modes",
    "output_shapes",
    "rail_energy_fraction",
    "residual_band",
]

log = logging.getLogger(__name__)
#: the stages of the model build, for the progress display (:mod:`vbipem.progress`)
stage = logging.getLogger("vbipem.stages")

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
    (then ``n_modes`` bounds how many modes of all kinds are solved for); in both cases only
    modes below the structure's lowest rail mode (decisions.md D-49).

    The rail's own modes cluster above the rails' cut-on frequencies √(k_f/(s m))/2π, and
    there the girder's modes mix with them: a basis that took the girder-like modes of such
    a cluster would leave their partners, whose girder motion reaches along the whole span,
    to the residual coordinates, whose coupling between wheelsets is short-range
    (:data:`vbipem.coupling.residual_coordinates.RESIDUAL_COUPLING_M`). The eigenproblem is solved
    for more modes until enough bridge modes or the first rail mode are found."""
    n_free = structure.n_free
    if max_frequency_hz is not None:
        modes = modal_basis(structure, n_free, max_frequency_hz=max_frequency_hz)
        keep = _below_rail_modes(structure, modes)
        if not keep.all():
            # the basis is meant to stop there (D-49, D-62): information, not a warning
            log.info(
                "analysis.max_mode_frequency_hz = %g: the bridge modes stop at the "
                "structure's lowest rail mode (%.4g Hz), as the residual rail model "
                "intends; the residual coordinates carry the modes above it",
                max_frequency_hz,
                modes.frequency_hz[int(keep.sum())],
            )
        return _subset(modes, keep, int(keep.sum()))
    # there are about as many bridge modes as non-rail DOFs: never look for more, and look
    # among at most MAX_SEARCH_FACTOR × n_modes modes on a large structure
    target = min(n_modes, int(np.count_nonzero(structure.dof_part != PART_RAIL)))
    k_max = n_free if n_free <= DENSE_SEARCH_DOFS else min(n_free, MAX_SEARCH_FACTOR * n_modes)
    k = min(n_modes, n_free)
    while True:
        modes = modal_basis(structure, k)
        keep = _below_rail_modes(structure, modes)
        # a rail mode among the k lowest: every mode below it is solved for
        if keep.sum() >= target or not keep[-1] or k >= k_max:
            break
        k = k_max if 3 * k >= k_max else 3 * k
    return _subset(modes, keep, n_modes)


def _below_rail_modes(structure: Structure, modes: Modes) -> NDArray[np.bool_]:
    """Which of ``modes`` (ascending) are bridge modes below the lowest rail mode among them."""
    rail = rail_energy_fraction(structure, modes) > RAIL_MODE_FRACTION
    first = int(np.argmax(rail)) if rail.any() else modes.n_modes
    keep = np.zeros(modes.n_modes, dtype=bool)
    keep[:first] = True
    return keep


def _subset(modes: Modes, keep: NDArray[np.bool_], n_modes: int) -> Modes:
    """The first ``n_modes`` of the modes ``keep`` selects, with a warning if fewer."""
    idx = np.flatnonzero(keep)
    if idx.size < n_modes and idx.size < modes.n_modes:  # stopped at a rail mode
        # n_modes is an upper bound and the basis is meant to stop at the lowest rail mode
        # (D-49): every reduced case of the paper's 250 stops there, with nothing to change
        # (D-62); the count kept is the result's n_modes attribute
        log.info(
            "analysis.n_modes = %d: %d bridge modes lie below the structure's lowest rail "
            "mode (%.4g Hz), where the residual rail model's bridge basis stops; the "
            "residual coordinates carry the modes above it",
            n_modes,
            idx.size,
            modes.frequency_hz[idx.size],
        )
    elif idx.size < n_modes:
        log.warning(
            "analysis.n_modes = %d bridge modes asked for, %d found among the lowest %d "
            "modes of the structure",
            n_modes,
            idx.size,
            modes.n_modes,
        )
    idx = idx[:n_modes]
    out = Modes(modes.omega[idx], modes.phi[:, idx])
    log.info(
        "%d bridge modes kept, the rest left to the residual coordinates (%.4g-%.4g Hz)",
        out.n_modes,
        out.frequency_hz[0] if out.n_modes else 0.0,
        out.frequency_hz[-1] if out.n_modes else 0.0,
    )
    return out


@dataclass(frozen=True)
class KrylovBand:
    """What the second residual vector per wheelset DOF (``analysis.residual_order = 2``,
    D-45) adds to :class:`ResidualBand`: with y = K⁻¹ e and y₂ = K⁻¹ C y for every rail DOF e,
    the bands (same layout as ``ResidualBand.flex``)

    damp12 = y_aᵀ C y₂_b (K⁻¹CK⁻¹CK⁻¹), mass12 = y_aᵀ M y₂_b (K⁻¹MK⁻¹CK⁻¹, not symmetric),
    mass22 = y₂_aᵀ M y₂_b, damp22 = y₂_aᵀ C y₂_b,

    the bases X₂ = K⁻¹ C X₁, X_m = K⁻¹ M X₁, Y₃ = K⁻¹ C X_m, X₃ = K⁻¹ C X₂ (X₁ = K⁻¹ C Φ) side
    by side in ``rows`` (n_free, 4 n_q), whose contact rows give the modal parts, and the
    modal matrices e1 = (CΦ)ᵀ X₁, xmx = X₁ᵀ M X₁, xcx = X₁ᵀ C X₁ (n_q × n_q)."""

    damp12: FloatArray
    mass12: FloatArray
    mass22: FloatArray
    damp22: FloatArray
    rows: FloatArray
    e1: FloatArray
    xmx: FloatArray
    xcx: FloatArray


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
    krylov : KrylovBand or None
        The second residual vector's parts (order 2), or None (order 1).
    outputs : ndarray, shape (n_free, order × n_out) or None
        R Oᵀ (and R C R Oᵀ with the second vector) for the bridge's output rows O
        (midspan lateral, then vertical, of every span), R = K⁻¹ − Φ Ω⁻² Φᵀ: their contact
        rows give the output rows of the residual shapes (decisions.md D-49).
    """

    width: int
    flex: FloatArray
    mass: FloatArray
    damp: FloatArray
    local: IntArray
    node: IntArray
    kinv_c_phi: FloatArray
    krylov: KrylovBand | None = None
    outputs: FloatArray | None = None

    @property
    def order(self) -> int:
        """Residual vectors per wheelset DOF: 1, or 2 with the damping's Krylov direction."""
        return 1 if self.krylov is None else 2

    def pair_blocks(
        self,
        dofs: IntArray,
        coef: FloatArray,
        pairs: IntArray,
        bands: tuple[FloatArray, ...] | None = None,
        coef_right: FloatArray | None = None,
    ) -> list[FloatArray]:
        """Σ c_a c'_b X[d_a, d_b] for the bands X (default K⁻¹, K⁻¹MK⁻¹, K⁻¹CK⁻¹) between
        groups of rows.

        Group g has the free DOFs ``dofs[g]`` (k,) shared by its rows and the coefficients
        ``coef[g]`` (rows, k) (e.g. a wheelset's three Γ N rows over its 16 rail DOFs);
        ``pairs`` (P, 2) lists the group pairs (i, j) wanted. The right-hand rows c' are
        ``coef_right`` (e.g. the Γ N_x rows of the same DOFs), by default ``coef``. Returns one
        (P, rows, rows) array per band; DOFs more than ``width`` nodes apart count as 0."""
        left, right, values = self.pair_values(dofs, coef, pairs, bands, coef_right)
        right_t = right.transpose(0, 2, 1)
        return [left @ vals @ right_t for vals in values]  # batched over the P pairs

    def pair_values(
        self,
        dofs: IntArray,
        coef: FloatArray,
        pairs: IntArray,
        bands: tuple[FloatArray, ...] | None = None,
        coef_right: FloatArray | None = None,
    ) -> tuple[FloatArray, FloatArray, list[FloatArray]]:
        """The factors of :meth:`pair_blocks`: the pairs' left and right coefficients
        (P, rows, k) and, per band, its values between their DOFs (P, k, k)."""
        valid = dofs >= 0
        d = np.where(valid, dofs, 0)
        loc = np.where(valid, self.local[d], -1)
        nod = self.node[d]
        keep = (valid & (loc >= 0))[:, None, :]
        c = coef * keep
        cr = c if coef_right is None else coef_right * keep
        loc = np.maximum(loc, 0)
        i, j = pairs[:, 0], pairs[:, 1]
        off = nod[j][:, None, :] - nod[i][:, :, None]  # (P, k, k): node_b − node_a
        inside = np.abs(off) <= self.width
        oi = np.where(inside, off + self.width, 0)
        ni = np.broadcast_to(nod[i][:, :, None], oi.shape)
        la = np.broadcast_to(loc[i][:, :, None], oi.shape)
        lb = np.broadcast_to(loc[j][:, None, :], oi.shape)
        chosen = (self.flex, self.mass, self.damp) if bands is None else bands
        return c[i], cr[j], [band[ni, oi, la, lb] * inside for band in chosen]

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


def _rail_dof_index(structure: Structure) -> tuple[IntArray, IntArray, IntArray]:
    """The free DOF of each rail node's 8 local DOFs (n_nodes, 8; −1 where fixed), and the
    local index and node of every free DOF (−1 off the rails)."""
    tab = structure.rail_dof_table  # (2, n_nodes, 2, 2): rail, node, direction, (disp, rot)
    n_nodes = tab.shape[1]
    per_node = tab.transpose(1, 0, 2, 3).reshape(n_nodes, 8)  # local = 4 rail + 2 dir + k
    local = -np.ones(structure.n_free, dtype=np.int64)
    node = -np.ones(structure.n_free, dtype=np.int64)
    ok = per_node >= 0
    local[per_node[ok]] = np.broadcast_to(np.arange(8), per_node.shape)[ok]
    node[per_node[ok]] = np.broadcast_to(np.arange(n_nodes)[:, None], per_node.shape)[ok]
    return per_node, local, node


def residual_band(
    structure: Structure,
    modes: Modes,
    width: int,
    chunk: int = 64,
    order: int = 1,
    workers: int | str = 1,
) -> ResidualBand:
    """The :class:`ResidualBand` of ``structure``: one sparse solve K⁻¹ e per free rail DOF
    (in chunks of ``chunk`` nodes with a halo of ``width`` nodes), the products with M and C
    for node pairs within ``width``, and K⁻¹ C Φ; with ``order = 2`` also y₂ = K⁻¹ C K⁻¹ e
    (a second solve per rail DOF) and the :class:`KrylovBand` products. The chunks are
    shared among ``workers`` forked processes (where the platform forks; ``"auto"``:
    :func:`vbipem.forked.resolve_workers`)."""
    if order not in (1, 2):
        raise ValueError(f"residual order {order!r}: 1 or 2")
    per_node, local, node = _rail_dof_index(structure)
    n_nodes = per_node.shape[0]
    nb = 2 * width + 1
    names: tuple[str, ...] = ("flex", "mass", "damp")
    names += ("mass12", "mass22", "damp12", "damp22") if order == 2 else ()
    t0 = time.perf_counter()
    lu = structure.k_factor()
    starts = np.arange(0, n_nodes, chunk)
    workers = max(1, min(resolve_workers(workers), starts.size)) if fork_available() else 1
    shares = np.array_split(starts, workers)
    report = _band_stage(n_nodes, nb, order, workers, t0)
    counter = shared_counter() if workers > 1 else None

    def job(j: int) -> tuple[int, dict[str, FloatArray]]:
        own = shares[j]
        a0, top = int(own[0]), min(n_nodes, int(own[-1]) + chunk + width)
        part = {k: np.zeros((top - a0, nb, 8, 8)) for k in names}
        with one_blas_thread():
            for i, a in enumerate(own):
                _chunk_blocks(
                    part,
                    a0,
                    int(a),
                    min(int(a) + chunk, n_nodes),
                    width,
                    order,
                    structure,
                    per_node,
                )
                _count(counter, report, i + 1, starts.size)
        return a0, part

    if workers > 1:
        parts = map_forked(job, workers, counter, starts.size, report)
    else:
        parts = [job(0)]
    bands = {k: np.zeros((n_nodes, nb, 8, 8)) for k in names}
    for a0, part in parts:  # every block is written by one node, hence by one worker
        for k in names:
            bands[k][a0 : a0 + part[k].shape[0]] += part[k]
    del parts
    _mirror(bands, width)
    M, C = structure.M, structure.C
    with one_blas_thread():
        X1 = np.asarray(lu.solve(np.asarray(C @ modes.phi)))
        krylov = _krylov_parts(bands, lu, M, C, modes.phi, X1) if order == 2 else None
        outputs = output_shapes(structure, modes, order)
    log.info(
        "residual band: %d rail nodes x %d neighbours, order %d, %d worker(s)",
        *(n_nodes, nb, order, workers),
    )
    stage.info("residual band: done in %.1f s", time.perf_counter() - t0)
    return ResidualBand(
        width, bands["flex"], bands["mass"], bands["damp"], local, node, X1, krylov, outputs
    )


#: seconds a long stage goes on before the next tenth of it is reported
STAGE_REPORT_S = 5.0


def _band_stage(
    n_nodes: int, nb: int, order: int, workers: int, t0: float
) -> Callable[[int, int], None]:
    """Log the start of the residual band's stage (begun at ``t0``, perf_counter); the
    ``report(done, total)`` of its node chunks (:func:`_tenths`)."""
    stage.info(
        "residual band: %d rail nodes x %d neighbours, order %d, %d worker(s)",
        *(n_nodes, nb, order, workers),
    )
    return _tenths(
        lambda done, total: stage.info(
            "residual band: %d %% of the rail nodes, %.0f s so far",
            100 * done // total,
            time.perf_counter() - t0,
        )
    )


def _count(counter: Any, report: Callable[[int, int], None], done: int, total: int) -> None:
    """One more chunk done: on the shared ``counter`` of forked workers (their parent
    reports it), else ``report(done, total)`` at once."""
    if counter is None:
        report(done, total)
        return
    with counter.get_lock():
        counter.value += 1


def _tenths(report: Callable[[int, int], None]) -> Callable[[int, int], None]:
    """``report(done, total)`` passed on at a tenth of the total reached, once the stage has
    gone on for :data:`STAGE_REPORT_S` since the last report (not at 100 %: the stage's end
    says that)."""
    last = [0, time.perf_counter()]

    def tick(done: int, total: int) -> None:
        tenth, now = (10 * done) // max(total, 1), time.perf_counter()
        if last[0] < tenth < 10 and now - last[1] >= STAGE_REPORT_S:
            last[:] = [tenth, now]
            report(done, total)

    return tick


def output_shapes(structure: Structure, modes: Modes, order: int = 1) -> FloatArray:
    """R Oᵀ, R = K⁻¹ − Φ Ω⁻² Φᵀ, for the bridge's output rows O (the lateral deck rows:
    span midpoints, pier tops, deck output points; then the vertical ones), and with
    ``order = 2`` also R C R Oᵀ beside it: by the symmetry of R their contact rows B R Oᵀ,
    B R C R Oᵀ are the outputs' rows of the residual shapes R Bᵀ, R C R Bᵀ (decisions.md
    D-49). Two sparse solves per output row."""
    rows = sp.vstack([structure.deck_rows("y"), structure.deck_rows("z")]).tocsr()
    lu = structure.k_factor()
    phi, lam = modes.phi, modes.omega**-2.0

    def residual(x: FloatArray) -> FloatArray:
        return np.asarray(lu.solve(x)) - phi @ (lam[:, None] * (phi.T @ x))

    X = residual(np.asarray(rows.T.toarray()))
    if order == 2:
        X = np.hstack([X, residual(np.asarray(structure.C @ X))])
    return X


def _chunk_blocks(
    bands: dict[str, FloatArray],
    origin: int,
    a: int,
    b: int,
    width: int,
    order: int,
    structure: Structure,
    per_node: IntArray,
) -> None:
    """The blocks of nodes a … b − 1 into ``bands`` (whose row 0 is node ``origin``): y = K⁻¹ e
    (and y₂ = K⁻¹ C y) for the nodes within ``width`` of them, then :func:`_node_blocks`."""
    n_nodes = per_node.shape[0]
    lu, M, C = structure.k_factor(), structure.M, structure.C
    lo, hi = max(0, a - width), min(n_nodes, b + width)
    cols = per_node[lo:hi].reshape(-1)
    E = np.zeros((structure.n_free, cols.size))
    good = cols >= 0
    E[cols[good], np.flatnonzero(good)] = 1.0
    Y = np.empty((structure.n_free, order, cols.size))
    Y[:, 0] = lu.solve(E)
    del E
    if order == 2:
        Y[:, 1] = lu.solve(np.asarray(C @ Y[:, 0]))
    Yn = Y.reshape(structure.n_free, order, hi - lo, 8)
    for i in range(a, b):
        _node_blocks(bands, origin, Yn, i, (lo, hi), width, per_node[i], (M, C))


def _node_blocks(
    bands: dict[str, FloatArray],
    origin: int,
    Y: FloatArray,
    i: int,
    span: tuple[int, int],
    width: int,
    di: IntArray,
    mc: tuple[Any, Any],
) -> None:
    """Node i's blocks with nodes i + o (row i − ``origin`` of ``bands``): flex for
    |o| ≤ width, the M and C products for 0 ≤ o ≤ width (the others follow by symmetry,
    :func:`_mirror`); Y (n_free, order, hi − lo, 8) holds y (and y₂) of the nodes
    lo … hi − 1 (``span``)."""
    lo, hi = span
    M, C = mc
    n_free, order = Y.shape[0], Y.shape[1]
    y = Y[:, 0]
    j0, j1 = max(lo, i - width), min(hi, i + width + 1)
    sel = di >= 0
    # K⁻¹[d_a(i), d_b(j)] is row d_a(i) of the column K⁻¹ e_{d_b(j)}
    blk = y[np.where(sel, di, 0), j0 - lo : j1 - lo] * sel[:, None, None]  # (8, nj, 8)
    k = i - origin
    bands["flex"][k, j0 - i + width : j1 - i + width] = blk.transpose(1, 0, 2)
    h1 = min(hi, i + width + 1)
    zi = Y[:, :, i - lo].reshape(n_free, 8 * order)  # [y_i, (y₂_i)]
    zw = Y[:, :, i - lo : h1 - lo].reshape(n_free, -1)  # [y_j; (y₂_j)], j = i … h1 − 1
    nh = h1 - i
    band = slice(width, width + nh)
    for X, pre in ((M, "mass"), (C, "damp")):
        prod = (np.asarray(X @ zi).T @ zw).reshape(order, 8, order, nh, 8)
        bands[pre][k, band] = prod[0, :, 0].transpose(1, 0, 2)
        if order == 2:
            bands[pre + "22"][k, band] = prod[1, :, 1].transpose(1, 0, 2)
            bands[pre + "12"][k, band] = prod[0, :, 1].transpose(1, 0, 2)
            # y_{i+o}ᵀ X y₂_i = (y₂_iᵀ X y_{i+o})ᵀ: the mass12/damp12 block of node i + o at −o
            back = prod[1, :, 0].transpose(1, 2, 0)  # (nh, 8_b, 8_a) = [o, b, a]
            rows = np.arange(k, k + nh)
            bands[pre + "12"][rows, width - np.arange(nh)] = back


def _mirror(bands: dict[str, FloatArray], width: int) -> None:
    """Fill the symmetric bands' o < 0 blocks from o > 0: X[i, −o] = X[i − o, o]ᵀ."""
    n_nodes = bands["flex"].shape[0]
    for name in ("mass", "damp", "mass22", "damp22"):
        if name not in bands:
            continue
        X = bands[name]
        for o in range(1, width + 1):
            X[o:, width - o] = X[: n_nodes - o, width + o].transpose(0, 2, 1)


def _krylov_parts(
    bands: dict[str, FloatArray], lu: Any, M: Any, C: Any, phi: FloatArray, X1: FloatArray
) -> KrylovBand:
    """The modal bases and matrices of :class:`KrylovBand` from X₁ = K⁻¹ C Φ."""
    X2 = np.asarray(lu.solve(np.asarray(C @ X1)))
    Xm = np.asarray(lu.solve(np.asarray(M @ X1)))
    Y3 = np.asarray(lu.solve(np.asarray(C @ Xm)))
    X3 = np.asarray(lu.solve(np.asarray(C @ X2)))
    e1 = np.asarray(C @ phi).T @ X1
    xmx = X1.T @ np.asarray(M @ X1)
    xcx = X1.T @ np.asarray(C @ X1)
    sym = [0.5 * (a + a.T) for a in (e1, xmx, xcx)]
    return KrylovBand(
        damp12=bands["damp12"],
        mass12=bands["mass12"],
        mass22=bands["mass22"],
        damp22=bands["damp22"],
        rows=np.hstack([X2, Xm, Y3, X3]),
        e1=sym[0],
        xmx=sym[1],
        xcx=sym[2],
    )

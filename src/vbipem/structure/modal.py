"""Modal reduction of the track–bridge structure (Eqs. 27–29), quasi-static influence (Eq. 36).

* :func:`modal_basis`: the lowest natural modes, mass-normalised (Φᵀ M Φ = I, Φᵀ K Φ = Ω²),
  from the generalized eigenproblem K φ = ω² M φ on the free DOFs (ground fixed).
* :func:`modal_matrices`: Φᵀ K Φ (diagonal) and Φᵀ C Φ (full: fastener dashpots are not
  proportional damping).
* :func:`quasi_static_influence`: R = −K_ff⁻¹ K_fg (Eq. 36) of the structure alone.
* :func:`residual_flexibility`: the static flexibility of the rail contact DOFs that the
  retained modes miss, N (K⁻¹ − Φ Ω⁻² Φᵀ) Nᵀ (static correction of the modal truncation).
* :func:`modes_table`: frequencies and a one-word character per mode (``vbipem modes``).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray

from vbipem.structure.assembly import PART_GIRDER, PART_PIER, PART_RAIL, Structure

if TYPE_CHECKING:
    from vbipem.config import Case

__all__ = [
    "CHARACTERS",
    "ModalMatrices",
    "Modes",
    "energy_shares",
    "lowest_eigenpairs",
    "modal_basis",
    "modal_matrices",
    "modes_table",
    "quasi_static_influence",
    "residual_flexibility",
]

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

DENSE_MAX_DOFS = 1200
"""Up to this many DOFs the dense LAPACK solver is used (faster than ARPACK there)."""

DENSE_FRACTION = 0.3
"""Dense solver when more than this fraction of all modes is asked for."""

CHARACTERS = ("rail", "pier", "longitudinal", "lateral", "vertical", "torsional")
"""Mode characters reported by :func:`modes_table`, in the order of :func:`energy_shares`."""

Method = Literal["auto", "sparse", "arpack", "dense"]


@dataclass(frozen=True)
class Modes:
    """Natural modes of a structure (Eqs. 27–28).

    Attributes
    ----------
    omega : ndarray, shape (n_modes,)
        Circular natural frequencies, rad/s, ascending.
    phi : ndarray, shape (n_free, n_modes)
        Mode shapes, mass-normalised: Φᵀ M Φ = I (units m/√kg, rad/√(kg m²)).
    """

    omega: FloatArray
    phi: FloatArray

    @property
    def n_modes(self) -> int:
        """Number of modes."""
        return int(self.omega.size)

    @property
    def frequency_hz(self) -> FloatArray:
        """Natural frequencies, Hz."""
        return np.asarray(self.omega / (2.0 * np.pi))

    def truncate(self, n_modes: int) -> Modes:
        """The first ``n_modes`` modes."""
        return Modes(self.omega[:n_modes], self.phi[:, :n_modes])


@dataclass(frozen=True)
class ModalMatrices:
    """Structure matrices in modal coordinates (Eq. 29).

    Attributes
    ----------
    m : ndarray, shape (n_modes,)
        diag(Φᵀ M Φ) (= 1 for mass-normalised modes), 1.
    k : ndarray, shape (n_modes,)
        diag(Φᵀ K Φ) (= ω²), 1/s².
    c : ndarray, shape (n_modes, n_modes)
        Φᵀ C Φ (symmetrised), 1/s; full because of the fastener dashpots.
    """

    m: FloatArray
    k: FloatArray
    c: FloatArray


def lowest_eigenpairs(
    K: sp.spmatrix | sp.sparray,
    M: sp.spmatrix | sp.sparray,
    n: int,
    method: Method = "auto",
) -> tuple[FloatArray, FloatArray]:
    """Lowest ``n`` eigenpairs of K φ = λ M φ, M-normalised.

    ``"dense"``: LAPACK ``eigh`` (``subset_by_index``) on the full matrices, O(n_free³);
    ``"arpack"``: one ARPACK ``eigsh`` call in shift-invert mode about σ = 0;
    ``"sparse"``: spectrum slicing, :func:`_sliced_eigsh` (ARPACK shift-invert about a
    sequence of shifts, each slice checked complete by a Sylvester inertia count);
    ``"auto"``: dense when n_free ≤ :data:`DENSE_MAX_DOFS`, or ``n`` > :data:`DENSE_FRACTION`
    ·n_free, or ``n`` ≥ n_free − 1 (ARPACK needs k < n_free), else sparse.

    Why slicing: with rails on discrete fasteners the spectrum has a dense cluster just above
    the rail-on-fastener cut-on frequency √(k_f/(s m_r))/2π (≈ 145 Hz in the paper case, some
    300 modes within 1 %); a single shift at 0 sees them as nearly equal eigenvalues of
    (K − σM)⁻¹M and converges very slowly (paper structure, 500 modes: 180 s single shift,
    104 s dense, ≈ 6 s sliced on 2 cores; see docs/validation.md).

    Parameters
    ----------
    K, M : sparse matrix, shape (n_free, n_free)
        Symmetric stiffness (positive definite) and mass (positive definite).
    n : int
        Number of eigenpairs, 1 ≤ n ≤ n_free.
    method : {"auto", "sparse", "arpack", "dense"}
        Solver choice.

    Returns
    -------
    lam : ndarray, shape (n,)
        Eigenvalues ω², (rad/s)², ascending.
    phi : ndarray, shape (n_free, n)
        Eigenvectors with Φᵀ M Φ = I.

    Raises
    ------
    ValueError
        If ``n`` is out of range.
    """
    nf = K.shape[0]
    if not 1 <= n <= nf:
        raise ValueError(f"n_modes = {n} must be between 1 and the {nf} free DOFs")
    if method == "auto":
        dense = nf <= DENSE_MAX_DOFS or n > DENSE_FRACTION * nf or n >= nf - 1
        method = "dense" if dense else "sparse"
    if method == "dense" or n >= nf - 1:
        lam, phi = sla.eigh(
            np.asarray(K.toarray()), np.asarray(M.toarray()), subset_by_index=[0, n - 1]
        )
    elif method == "sparse":
        lam, phi = _sliced_eigsh(sp.csc_matrix(K), sp.csc_matrix(M), n)
    elif method == "arpack":
        lam, phi = spla.eigsh(sp.csc_matrix(K), k=n, M=sp.csc_matrix(M), sigma=0.0, which="LM")
    else:
        raise ValueError(f"method {method!r}: must be 'auto', 'sparse', 'arpack' or 'dense'")
    order = np.argsort(lam)
    lam = np.asarray(lam[order], dtype=float)
    phi = np.asarray(phi[:, order], dtype=float)
    # re-normalise (ARPACK returns M-orthogonal vectors; make the norm exact)
    mn = np.einsum("ij,ij->j", phi, np.asarray(M @ phi))
    phi = phi / np.sqrt(mn)
    # a deterministic sign: the largest-magnitude component of each mode is positive
    big = np.argmax(np.abs(phi), axis=0)
    phi = phi * np.sign(phi[big, np.arange(n)])
    return lam, phi


SLICE_MODES = 160
"""Eigenpairs asked of ARPACK per slice in :func:`_sliced_eigsh`."""


class _Inertia:
    """Sylvester inertia counts ν(σ) = #{λ < σ} of K φ = λ M φ.

    ν(σ) is the number of negative pivots of an LDLᵀ factorisation of K − σM without
    pivoting (the Sturm sequence check of Bathe, *Finite Element Procedures*, 2nd ed.,
    §11.4.3). It is computed with SuperLU in symmetric mode, natural order, after a reverse
    Cuthill–McKee permutation (K, M are banded along the track, so fill stays small); the
    factorisation is accepted only if SuperLU kept the diagonal pivots.
    """

    def __init__(self, K: sp.csc_matrix, M: sp.csc_matrix) -> None:
        from scipy.sparse.csgraph import reverse_cuthill_mckee

        pattern = (abs(K) + abs(M)).tocsr()
        p = reverse_cuthill_mckee(pattern, symmetric_mode=True)
        self.K = K[p][:, p].tocsc()
        self.M = M[p][:, p].tocsc()
        self.n = K.shape[0]

    def __call__(self, sigma: float) -> int:
        lu = spla.splu(
            (self.K - sigma * self.M).tocsc(),
            permc_spec="NATURAL",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )
        ident = np.arange(self.n)
        if not (np.array_equal(lu.perm_r, ident) and np.array_equal(lu.perm_c, ident)):
            raise np.linalg.LinAlgError("inertia count: SuperLU pivoted off the diagonal")
        return int(np.count_nonzero(lu.U.diagonal() < 0))


def _sliced_eigsh(
    K: sp.csc_matrix, M: sp.csc_matrix, n: int, per_slice: int = SLICE_MODES
) -> tuple[FloatArray, FloatArray]:
    """Lowest ``n`` eigenpairs by spectrum slicing with shift-invert ARPACK.

    Slice i puts the shift at the previous slice's upper bound, σ_i = lo (σ_0 = 0). ARPACK
    returns the k eigenpairs nearest σ_i, i.e. every eigenvalue in (σ_i − r, σ_i + r) with r
    their largest distance, so those in (lo, lo + r) are complete. They are accepted up to a
    bound b in the widest relative gap of their upper third (so that a cluster is never cut
    at its edge), and the inertia count ν(b) − ν(lo) must equal the number accepted (no
    eigenvalue missed or duplicated); if not, the slice is repeated with twice k.
    """
    nf = K.shape[0]
    count = _Inertia(K, M)
    lo, n_lo = 0.0, 0
    vals: list[FloatArray] = []
    vecs: list[FloatArray] = []
    k = min(per_slice, nf - 2)
    while n_lo < n:
        lam, phi = spla.eigsh(K, k=k, M=M, sigma=lo, which="LM")
        order = np.argsort(lam)
        lam, phi = lam[order], phi[:, order]
        keep = lam > lo
        cand, cvec = lam[keep], phi[:, keep]
        if cand.size >= 2:
            top = cand[-max(2, cand.size // 3) :]
            j = int(np.argmax(np.diff(top) / top[1:]))
            b = 0.5 * (top[j] + top[j + 1])
            m = int(np.count_nonzero(cand < b))
            n_b = count(b)
            if n_b - n_lo == m:
                vals.append(cand[:m])
                vecs.append(cvec[:, :m])
                log.debug("slice sigma=%.6g: %d eigenvalues in (%.6g, %.6g]", lo, m, lo, b)
                lo, n_lo = b, n_b
                k = min(per_slice, nf - 2)
                continue
        if k >= nf - 2:
            raise np.linalg.LinAlgError(f"spectrum slicing failed at sigma = {lo:.6g}")
        log.debug("slice at sigma=%.6g incomplete; k %d -> %d", lo, k, 2 * k)
        k = min(2 * k, nf - 2)
    lam_all = np.concatenate(vals)[:n]
    phi_all = np.concatenate(vecs, axis=1)[:, :n]
    return lam_all, phi_all

def modal_basis(structure: Structure, n_modes: int, *, method: Method = "auto") -> Modes:
    """The lowest ``n_modes`` natural modes of the structure (Eqs. 27–28).

    Parameters
    ----------
    structure : Structure
        The assembled structure (free DOFs; ground fixed).
    n_modes : int
        Number of modes (the paper keeps 500).
    method : {"auto", "sparse", "arpack", "dense"}
        Eigensolver, see :func:`lowest_eigenpairs`.

    Returns
    -------
    Modes
        ω (rad/s, ascending) and mass-normalised Φ (n_free × n_modes).
    """
    lam, phi = lowest_eigenpairs(structure.K, structure.M, n_modes, method)
    if np.any(lam <= 0):
        raise ValueError("non-positive eigenvalue: the structure is not restrained")
    om = np.sqrt(lam)
    log.info(
        "%d modes of %d DOFs: %.4g ... %.4g Hz",
        n_modes,
        structure.n_free,
        om[0] / (2 * np.pi),
        om[-1] / (2 * np.pi),
    )
    return Modes(om, phi)


def modal_matrices(structure: Structure, modes: Modes) -> ModalMatrices:
    """Mass, stiffness and damping in modal coordinates (Eq. 29).

    Returns
    -------
    ModalMatrices
        diag(ΦᵀMΦ), diag(ΦᵀKΦ) = ω² (1/s²) and the full ΦᵀCΦ (1/s, symmetrised).
    """
    phi = modes.phi
    m = np.einsum("ij,ij->j", phi, np.asarray(structure.M @ phi))
    k = np.einsum("ij,ij->j", phi, np.asarray(structure.K @ phi))
    c = np.asarray(phi.T @ np.asarray(structure.C @ phi))
    return ModalMatrices(m=m, k=k, c=0.5 * (c + c.T))


def quasi_static_influence(structure: Structure) -> FloatArray:
    """Quasi-static influence matrix R = −K_ff⁻¹ K_fg (Eq. 36).

    Column 3(j − 1) + d is the static displacement of all free DOFs for a unit displacement
    of support j in direction d (x, y, z) with the other supports fixed.

    Returns
    -------
    ndarray, shape (n_free, n_ground)
        R, m/m (translations) and rad/m (rotations).
    """
    lu = structure.k_factor()
    rhs = np.asarray(structure.K_fg.toarray())
    return np.asarray(-lu.solve(rhs))


def residual_flexibility(
    structure: Structure,
    modes: Modes,
    x: ArrayLike,
    *,
    coupled: bool = False,
    chunk: int = 256,
) -> FloatArray:
    """Static flexibility of the rail contact DOFs not captured by the retained modes.

    For contact points on both rails at each position x, the contact displacements
    c = (y_L, z_L, y_R, z_R) = N(x) u_f. Their static flexibility is N K⁻¹ Nᵀ; the retained
    modes represent N Φ Ω⁻² Φᵀ Nᵀ of it. The residual (static correction) is

    .. math:: \\mathbf F_\\mathrm{res}(x) = \\mathbf N(x)\\,(\\mathbf K^{-1}
              - \\boldsymbol\\Phi\\boldsymbol\\Omega^{-2}\\boldsymbol\\Phi^T)\\,\\mathbf N(x)^T .

    K⁻¹ Nᵀ is computed with the cached sparse LU of K, in chunks of positions.

    Parameters
    ----------
    structure : Structure
        The structure (must have rails).
    modes : Modes
        The retained modes.
    x : array_like, shape (n_x,)
        Contact positions along the track, m.
    coupled : bool
        If False return the 4×4 block of each position; if True the full matrix between
        all positions (needed when several wheels share a rail element's neighbourhood).
    chunk : int
        Positions per LU solve batch (memory: 8·n_free·4·chunk bytes).

    Returns
    -------
    ndarray, shape (n_x, 4, 4), or (n_x, 4, n_x, 4) if ``coupled``
        Residual flexibility, m/N; component order (y_L, z_L, y_R, z_R).
    """
    xa = np.atleast_1d(np.asarray(x, dtype=float))
    it = structure.rail_interpolation(xa)
    nx = xa.size
    Nm = it.matrix(structure.n_free)  # (4 n_x, n_free)
    lu = structure.k_factor()
    phi = modes.phi
    nphi = np.asarray(Nm @ phi)  # (4 n_x, n_modes)
    inv_w2 = 1.0 / modes.omega**2
    if coupled:
        full = np.zeros((4 * nx, 4 * nx))
        for a in range(0, nx, chunk):
            rows = slice(4 * a, 4 * min(a + chunk, nx))
            y = lu.solve(np.asarray(Nm[rows].T.toarray()))  # (n_free, 4 chunk)
            full[:, rows] = np.asarray(Nm @ y)
        full -= (nphi * inv_w2) @ nphi.T
        full = 0.5 * (full + full.T)
        return full.reshape(nx, 4, nx, 4)
    out = np.zeros((nx, 4, 4))
    for a in range(0, nx, chunk):
        b = min(a + chunk, nx)
        y = lu.solve(np.asarray(Nm[4 * a : 4 * b].T.toarray()))  # (n_free, 4 m)
        blk = np.asarray(Nm[4 * a : 4 * b] @ y).reshape(b - a, 4, b - a, 4)
        idx = np.arange(b - a)
        out[a:b] = blk[idx, :, idx, :]
    p = nphi.reshape(nx, 4, -1)
    out -= np.einsum("iam,m,ibm->iab", p, inv_w2, p)
    return 0.5 * (out + out.transpose(0, 2, 1))


def energy_shares(structure: Structure, modes: Modes) -> FloatArray:
    """Kinetic-energy distribution of each mode over :data:`CHARACTERS`.

    The kinetic energy of a mass-normalised mode, ½ φᵀ M φ ω² ∝ Σ_i φ_i (M φ)_i, is split
    by DOF: rail (all rail DOFs), pier (all pier DOFs), and the girder DOFs by direction:
    longitudinal (x), lateral (y, θz), vertical (z, θy), torsional (θx).

    Returns
    -------
    ndarray, shape (n_modes, 6)
        Shares (sum 1 per mode), columns in the order of :data:`CHARACTERS`.
    """
    phi = modes.phi
    e = phi * np.asarray(structure.M @ phi)  # (n_free, n_modes)
    part = structure.dof_part
    d = structure.dof_direction
    girder = part == PART_GIRDER
    groups = [
        part == PART_RAIL,
        part == PART_PIER,
        girder & (d == 0),
        girder & ((d == 1) | (d == 5)),
        girder & ((d == 2) | (d == 4)),
        girder & (d == 3),
    ]
    g = np.stack([m.astype(float) for m in groups], axis=1)  # (n_free, 6)
    shares = np.asarray(e.T @ g)
    tot = shares.sum(axis=1, keepdims=True)
    return np.asarray(shares / np.where(tot == 0, 1.0, tot))


def modes_table(case: Case, part: str = "bridge", n: int = 20) -> list[dict[str, Any]]:
    """Natural frequencies and character of the lowest modes (``vbipem modes``).

    Parameters
    ----------
    case : vbipem.config.Case
        The case.
    part : {"bridge", "track", "structure"}
        What to analyse (see :func:`vbipem.structure.build_structure`).
    n : int
        Number of modes (capped at the number of free DOFs).

    Returns
    -------
    list of dict
        One per mode, ascending: ``mode`` (1-based), ``frequency_hz`` (Hz), ``omega_rad_s``
        (rad/s), ``character`` (one of :data:`CHARACTERS`: the largest kinetic-energy
        share) and ``energy`` (dict of all six shares, 1).
    """
    from vbipem.structure.assembly import build_structure

    if part not in ("bridge", "track", "structure"):
        raise ValueError(f"part {part!r}: must be 'bridge', 'track' or 'structure'")
    st = build_structure(case, part)  # type: ignore[arg-type]
    modes = modal_basis(st, min(n, st.n_free))
    shares = energy_shares(st, modes)
    out: list[dict[str, Any]] = []
    for i in range(modes.n_modes):
        out.append(
            {
                "mode": i + 1,
                "frequency_hz": float(modes.frequency_hz[i]),
                "omega_rad_s": float(modes.omega[i]),
                "character": CHARACTERS[int(np.argmax(shares[i]))],
                "energy": {c: round(float(v), 4) for c, v in zip(CHARACTERS, shares[i], strict=True)},
            }
        )
    return out

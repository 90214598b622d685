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
import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray

from vbipem.errors import CaseError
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
    "residual_mass_flexibility",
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
    if method not in ("dense", "sparse", "arpack"):
        raise ValueError(f"method {method!r}: must be 'auto', 'sparse', 'arpack' or 'dense'")
    with _one_blas_thread():
        if method == "dense" or n >= nf - 1:
            lam, phi = sla.eigh(
                np.asarray(K.toarray()), np.asarray(M.toarray()), subset_by_index=[0, n - 1]
            )
        elif method == "sparse":
            try:
                lam, phi = _sliced_eigsh(sp.csc_matrix(K), sp.csc_matrix(M), n)
            except np.linalg.LinAlgError as exc:
                log.warning("spectrum slicing failed (%s); falling back to dense eigh", exc)
                lam, phi = sla.eigh(
                    np.asarray(K.toarray()), np.asarray(M.toarray()), subset_by_index=[0, n - 1]
                )
        else:
            lam, phi = spla.eigsh(
                sp.csc_matrix(K),
                k=n,
                M=sp.csc_matrix(M),
                sigma=0.0,
                which="LM",
                v0=_start_vector(nf),
            )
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
        self._memo: dict[float, int] = {}

    def __call__(self, sigma: float) -> int:
        if sigma in self._memo:
            return self._memo[sigma]
        lu = spla.splu(
            (self.K - sigma * self.M).tocsc(),
            permc_spec="NATURAL",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )
        ident = np.arange(self.n)
        if not (np.array_equal(lu.perm_r, ident) and np.array_equal(lu.perm_c, ident)):
            raise np.linalg.LinAlgError("inertia count: SuperLU pivoted off the diagonal")
        self._memo[sigma] = int(np.count_nonzero(lu.U.diagonal() < 0))
        return self._memo[sigma]


def _bisect_count(
    count: _Inertia, a: float, hi: float, lo_target: int, hi_target: int
) -> tuple[float, int]:
    """A bound b in (a, hi] with lo_target ≤ ν(b) ≤ hi_target (ν(hi) ≥ lo_target)."""
    left, right = a, hi
    n_right = count(hi)
    if n_right <= hi_target:
        return hi, n_right
    for _ in range(80):
        b = math.sqrt(left * right) if left > 0 else 0.5 * right
        n_b = count(b)
        if lo_target <= n_b <= hi_target:
            return b, n_b
        if n_b < lo_target:
            left = b
        else:
            right, n_right = b, n_b
    return right, n_right  # too clustered to split finer: take the larger slice


def _slice_bound(
    count: _Inertia, a: float, n_a: int, hi: float, lo_target: int, hi_target: int
) -> tuple[float, int]:
    """An upper slice bound b > a with ν(b) ≤ hi_target, placed in a spectral gap.

    ARPACK converges slowly when an end of its slice cuts a dense cluster (here: the rail
    cut-on). b_max (ν(b_max) ≤ hi_target, by bisection) is found first; then 32 candidates
    in (a, b_max] are tried from the top, and the first whose window b ± w·(b − a) holds no
    eigenvalue is taken (w = 2 %, then 0.5 %, 0.1 %), if it holds at least one new
    eigenvalue and, where possible, ``lo_target``; b_max itself is the fallback.
    """
    b_max, n_max = _bisect_count(count, a, hi, lo_target, hi_target)
    cands = a + (b_max - a) * np.linspace(1.0, 1.0 / 32, 32)
    for need in (lo_target, n_a + 1):
        for w in (0.02, 0.005, 0.001):
            for b in cands:
                n_b = count(float(b))
                if n_b < need:
                    break  # lower candidates have fewer
                d = w * (b - a)
                if count(float(b + d)) == count(float(b - d)):
                    return float(b), n_b
    return b_max, n_max


def _start_vector(n: int) -> FloatArray:
    """ARPACK's starting vector, fixed: without it ARPACK draws one from its own internal
    generator, whose state depends on every earlier call in the process, so a sweep point run
    after others (in-process) got eigenvectors different in the last digits from the same
    point in a fresh worker. A seeded Gaussian vector has a component along every mode."""
    return np.random.default_rng(20261213).standard_normal(n)


def _sliced_eigsh(
    K: sp.csc_matrix, M: sp.csc_matrix, n: int, per_slice: int = SLICE_MODES
) -> tuple[FloatArray, FloatArray]:
    """Lowest ``n`` eigenpairs by spectrum slicing with shift-invert ARPACK.

    1. Sylvester inertia counts ν(σ) (:class:`_Inertia`, a banded LDLᵀ each, ~10 ms here)
       bracket the n-th eigenvalue and cut (0, λ_n] into slices (a, b] holding
       m = ν(b) − ν(a) ≈ ``per_slice`` eigenvalues each (bisection on σ).
    2. Per slice, ARPACK in shift-invert mode about the slice centre σ = (a + b)/2 with
       k = m: the m eigenvalues nearest σ are exactly those in (a, b), and the boundary
       never sits on the edge of a cluster the way a fixed-k request from σ = 0 does.
    3. The slice is accepted only if ARPACK returned m eigenvalues inside (a, b]; otherwise
       it is repeated with a few more (k = m + 8) and filtered.
    """
    nf = K.shape[0]
    count = _Inertia(K, M)
    hi = float(np.min(K.diagonal() / M.diagonal()))
    while count(hi) < n:
        hi *= 4.0
    a, n_a = 0.0, 0
    vals: list[FloatArray] = []
    vecs: list[FloatArray] = []
    while n_a < n:
        need = n - n_a
        if need <= per_slice:
            b, n_b = _slice_bound(count, a, n_a, hi, n, n + max(8, per_slice // 2))
        else:
            b, n_b = _slice_bound(count, a, n_a, hi, n_a + per_slice // 2, n_a + per_slice)
        m = n_b - n_a
        # first slice: nothing below 0, so shift at 0; later ones: the slice centre
        sigma = 0.0 if n_a == 0 else 0.5 * (a + b)
        for extra in (0, 8, 32):
            k = min(m + extra, nf - 2)
            lam, phi = spla.eigsh(K, k=k, M=M, sigma=sigma, which="LM", v0=_start_vector(nf))
            inside = (lam > a) & (lam <= b)
            if np.count_nonzero(inside) == m:
                break
            log.debug("slice (%.6g, %.6g]: %d of %d found, retrying", a, b, inside.sum(), m)
        else:
            raise np.linalg.LinAlgError(f"spectrum slicing failed in ({a:.6g}, {b:.6g}]")
        order = np.argsort(lam[inside])
        vals.append(lam[inside][order])
        vecs.append(phi[:, inside][:, order])
        log.debug("slice sigma=%.6g: %d eigenvalues in (%.6g, %.6g]", sigma, m, a, b)
        a, n_a = b, n_b
    return np.concatenate(vals)[:n], np.concatenate(vecs, axis=1)[:, :n]


@contextmanager
def _one_blas_thread() -> Iterator[None]:
    """Limit BLAS to one thread inside the eigensolvers, a no-op without ``threadpoolctl``.

    ARPACK's level-2 BLAS gains nothing from threads, and OpenBLAS threads that compete
    with other processes for the cores slow LAPACK ``eigh`` down by up to 50× (measured on
    the 2-core project machine: n = 1000, 8.6 s with 2 threads under load, 0.16 s with 1).
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover
        yield
        return
    with threadpool_limits(limits=1, user_api="blas"):
        yield


def count_modes_below(structure: Structure, frequency_hz: float) -> int:
    """Number of natural modes with f < ``frequency_hz`` (Sylvester's law of inertia: the
    negative pivots of K − ω²M, without solving for any mode)."""
    if not frequency_hz > 0:
        raise ValueError(f"frequency_hz = {frequency_hz}: must be > 0")
    count = _Inertia(sp.csc_matrix(structure.K), sp.csc_matrix(structure.M))
    return count((2.0 * np.pi * frequency_hz) ** 2)


def modal_basis(
    structure: Structure,
    n_modes: int,
    *,
    method: Method = "auto",
    max_frequency_hz: float | None = None,
) -> Modes:
    """The lowest ``n_modes`` natural modes of the structure (Eqs. 27–28).

    Parameters
    ----------
    structure : Structure
        The assembled structure (free DOFs; ground fixed).
    n_modes : int
        Number of modes (the paper keeps 500); with ``max_frequency_hz``, the most modes
        allowed.
    method : {"auto", "sparse", "arpack", "dense"}
        Eigensolver, see :func:`lowest_eigenpairs`.
    max_frequency_hz : float, optional
        Keep every mode below this frequency instead of a fixed count (decisions.md D-28):
        the basis then does not depend on how much approach rail is modelled.

    Returns
    -------
    Modes
        ω (rad/s, ascending) and mass-normalised Φ (n_free × n_modes).

    Raises
    ------
    CaseError
        If the cut-off keeps no mode or more than ``n_modes`` (a ValueError).
    """
    if max_frequency_hz is not None:
        n_below = count_modes_below(structure, max_frequency_hz)
        if n_below < 1:
            raise CaseError(
                f"analysis.max_mode_frequency_hz = {max_frequency_hz:g}: no mode below it "
                f"(the lowest is above {max_frequency_hz:g} Hz)",
                key="analysis.max_mode_frequency_hz",
            )
        if n_below > n_modes:
            raise CaseError(
                f"analysis.max_mode_frequency_hz = {max_frequency_hz:g} keeps {n_below} "
                f"modes, more than analysis.n_modes = {n_modes}: raise n_modes or lower the "
                "cut-off",
                key="analysis.max_mode_frequency_hz",
            )
        n_modes = n_below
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
    with _one_blas_thread():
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
    return _residual(structure, modes, x, coupled=coupled, chunk=chunk, order=0)


def residual_mass_flexibility(
    structure: Structure,
    modes: Modes,
    x: ArrayLike,
    *,
    coupled: bool = False,
    chunk: int = 256,
) -> FloatArray:
    """Second term of the residual receptance of the rail contact DOFs.

    The receptance of the contact DOFs is, with the retained modes Φ and the omitted ones,

    .. math:: \\mathbf H(\\omega) = \\mathbf N\\boldsymbol\\Phi(\\boldsymbol\\Omega^2
              - \\omega^2)^{-1}\\boldsymbol\\Phi^T\\mathbf N^T + \\mathbf F_\\mathrm{res}
              + \\omega^2\\mathbf G_\\mathrm{res} + O(\\omega^4),\\qquad
              \\mathbf G_\\mathrm{res} = \\mathbf N(\\mathbf K^{-1}\\mathbf M\\mathbf K^{-1}
              - \\boldsymbol\\Phi\\boldsymbol\\Omega^{-4}\\boldsymbol\\Phi^T)\\mathbf N^T

    (the expansion of Σ_omitted φφᵀ/(ω_j² − ω²) in ω²/ω_j²; F_res from
    :func:`residual_flexibility`). G_res corrects the inertia of the omitted rail modes
    below their frequencies.

    Parameters and shapes as :func:`residual_flexibility`.

    Returns
    -------
    ndarray, shape (n_x, 4, 4), or (n_x, 4, n_x, 4) if ``coupled``
        G_res, m/N·s² (= m s²/N).
    """
    return _residual(structure, modes, x, coupled=coupled, chunk=chunk, order=1)


def _residual(
    structure: Structure,
    modes: Modes,
    x: ArrayLike,
    *,
    coupled: bool,
    chunk: int,
    order: int,
) -> FloatArray:
    """N (K⁻¹ (M K⁻¹)^order − Φ Ω^{−2(order+1)} Φᵀ) Nᵀ, per position or coupled."""
    xa = np.atleast_1d(np.asarray(x, dtype=float))
    it = structure.rail_interpolation(xa)
    nx = xa.size
    Nm = it.matrix(structure.n_free)  # (4 n_x, n_free)
    lu = structure.k_factor()
    nphi = np.asarray(Nm @ modes.phi)  # (4 n_x, n_modes)
    inv_w = modes.omega ** (-2.0 * (order + 1))

    def full_part(rows: slice) -> FloatArray:
        """N_rows (K⁻¹ or K⁻¹MK⁻¹) N_rowsᵀ."""
        with _one_blas_thread():
            y = lu.solve(np.asarray(Nm[rows].T.toarray()))  # K⁻¹ Nᵀ, (n_free, 4 m)
            if order == 0:
                return np.asarray(Nm[rows] @ y)
            return np.asarray(y.T @ np.asarray(structure.M @ y))

    if coupled:
        full = full_part(slice(0, 4 * nx))
        full -= (nphi * inv_w) @ nphi.T
        return np.asarray(0.5 * (full + full.T)).reshape(nx, 4, nx, 4)
    out = np.zeros((nx, 4, 4))
    for a in range(0, nx, chunk):
        b = min(a + chunk, nx)
        rows = slice(4 * a, 4 * b)
        blk = full_part(rows).reshape(b - a, 4, b - a, 4)
        idx = np.arange(b - a)
        out[a:b] = blk[idx, :, idx, :]
    p = nphi.reshape(nx, 4, -1)
    out -= np.einsum("iam,m,ibm->iab", p, inv_w, p)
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
    return [
        {
            "mode": i + 1,
            "frequency_hz": float(modes.frequency_hz[i]),
            "omega_rad_s": float(modes.omega[i]),
            "character": CHARACTERS[int(np.argmax(shares[i]))],
            "energy": {c: round(float(v), 4) for c, v in zip(CHARACTERS, shares[i], strict=True)},
        }
        for i in range(modes.n_modes)
    ]

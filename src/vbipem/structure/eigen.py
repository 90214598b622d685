"""Lowest eigenpairs of the generalized eigenproblem K φ = λ M φ (Eqs. 27–28).

:func:`lowest_eigenpairs` takes the sparse K and M only (symmetric, positive definite, e.g.
the free DOFs of a structure with its ground fixed) and returns the lowest eigenvalues
λ = ω² with M-normalised eigenvectors. Solvers: dense LAPACK, one ARPACK shift-invert
call, or spectrum slicing checked by Sylvester inertia counts (:func:`count_below`).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Literal

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

__all__ = [
    "DENSE_FRACTION",
    "DENSE_MAX_DOFS",
    "SLICE_MODES",
    "Method",
    "count_below",
    "lowest_eigenpairs",
    "one_blas_thread",
    "start_vector",
]

log = logging.getLogger(__name__)
#: the stages of the model build, for the progress display (:mod:`vbipem.progress`)
stage = logging.getLogger("vbipem.stages")

FloatArray = NDArray[np.float64]

DENSE_MAX_DOFS = 1200
"""Up to this many DOFs the dense LAPACK solver is used (faster than ARPACK there)."""

DENSE_FRACTION = 0.3
"""Dense solver when more than this fraction of all modes is asked for."""

RITZ_MAX_ERROR = 1e-10
"""The largest relative eigenvalue error ε λ_max / λ_1 that the Rayleigh–Ritz step of the
dense solver may add (:func:`_dense_eigh`): a tenth of the errors near 10⁻⁹ it corrects."""

NUDGE = 1e-9
"""Relative shift of an inertia count's σ that met an exact zero pivot (:class:`_Inertia`)."""

SLICE_MODES = 160
"""Eigenpairs asked of ARPACK per slice in :func:`_sliced_eigsh`."""

Method = Literal["auto", "sparse", "arpack", "dense"]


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
    if K.shape != (nf, nf) or M.shape != (nf, nf):
        raise ValueError(f"K {K.shape} and M {M.shape} must be square and of the same size")
    if method == "auto":
        dense = nf <= DENSE_MAX_DOFS or n > DENSE_FRACTION * nf or n >= nf - 1
        method = "dense" if dense else "sparse"
    if method not in ("dense", "sparse", "arpack"):
        raise ValueError(f"method {method!r}: must be 'auto', 'sparse', 'arpack' or 'dense'")
    with one_blas_thread():
        if method == "dense" or n >= nf - 1:
            lam, phi = _dense_eigh(K, M, n)
        elif method == "sparse":
            try:
                lam, phi = _sliced_eigsh(sp.csc_matrix(K), sp.csc_matrix(M), n)
            except np.linalg.LinAlgError as exc:
                log.warning("spectrum slicing failed (%s); falling back to dense eigh", exc)
                lam, phi = _dense_eigh(K, M, n)
        else:
            lam, phi = spla.eigsh(
                sp.csc_matrix(K),
                k=n,
                M=sp.csc_matrix(M),
                sigma=0.0,
                which="LM",
                v0=start_vector(nf),
            )
    return _normalised(lam, phi, M)


def _dense_eigh(
    K: sp.spmatrix | sp.sparray, M: sp.spmatrix | sp.sparray, n: int
) -> tuple[FloatArray, FloatArray]:
    """Lowest ``n`` eigenpairs by LAPACK ``eigh`` on the full matrices, refined by one
    Rayleigh–Ritz step on the vectors it returns.

    Why the step: the subset driver (``?sygvx``, bisection and inverse iteration) leaves
    residuals ‖Kφ − λMφ‖/‖Kφ‖ near 3·10⁻⁹ in some LAPACK builds (scipy 1.17's OpenBLAS), and
    eigenvalues 1.4·10⁻⁹ off their own Rayleigh quotients, where shift-invert ARPACK is at
    10⁻¹³. The Ritz values of the returned subspace are accurate to the square of its
    error; the step costs two sparse products and an n × n ``eigh``.

    Why not always: the projected matrices are formed to round-off of their largest entry,
    so the step moves every eigenvalue λ of the subspace by about ε λ_max, a relative error
    ε λ_max / λ. Where that exceeds :data:`RITZ_MAX_ERROR` (the subspace spans stiff modes:
    all 911 modes of one span with rails reach λ_max / λ_1 = 8·10⁹, and the step put the
    lowest frequencies 4·10⁻⁷ off) LAPACK's own eigenpairs are kept."""
    k_d, m_d = np.asarray(K.toarray()), np.asarray(M.toarray())
    try:
        lam0, phi = sla.eigh(k_d, m_d, subset_by_index=[0, n - 1])
    except np.linalg.LinAlgError:
        # M singular (massless DOFs, as imported models have: docs/decisions.md D-219):
        # K φ = λ M φ as M φ = μ K φ, μ = 1/λ, K positive definite; the largest μ
        nf = k_d.shape[0]
        mu, phi = sla.eigh(m_d, k_d, subset_by_index=[nf - n, nf - 1])
        lam0, phi = 1.0 / mu[::-1], phi[:, ::-1]
    if np.finfo(float).eps * abs(lam0[-1]) > RITZ_MAX_ERROR * abs(lam0[0]):
        return lam0, phi
    k_s = phi.T @ np.asarray(K @ phi)
    m_s = phi.T @ np.asarray(M @ phi)
    lam, q = sla.eigh(0.5 * (k_s + k_s.T), 0.5 * (m_s + m_s.T))
    return lam, phi @ q


def _normalised(
    lam: FloatArray, phi: FloatArray, M: sp.spmatrix | sp.sparray
) -> tuple[FloatArray, FloatArray]:
    """Eigenpairs sorted ascending, Φᵀ M Φ = I exactly on the diagonal, and a deterministic
    sign: the largest-magnitude component of each vector is positive."""
    order = np.argsort(lam)
    lam = np.asarray(lam[order], dtype=float)
    phi = np.asarray(phi[:, order], dtype=float)
    # re-normalise (ARPACK returns M-orthogonal vectors; make the norm exact)
    mn = np.einsum("ij,ij->j", phi, np.asarray(M @ phi))
    phi = phi / np.sqrt(mn)
    big = np.argmax(np.abs(phi), axis=0)
    phi = phi * np.sign(phi[big, np.arange(phi.shape[1])])
    return lam, phi


def count_below(K: sp.spmatrix | sp.sparray, M: sp.spmatrix | sp.sparray, sigma: float) -> int:
    """Number of eigenvalues λ < ``sigma`` of K φ = λ M φ (Sylvester's law of inertia: the
    negative pivots of K − σM, without solving for any eigenpair).

    Raises
    ------
    numpy.linalg.LinAlgError
        If the factorisation pivoted off the diagonal (the count would be unreliable).
    """
    return _Inertia(sp.csc_matrix(K), sp.csc_matrix(M))(sigma)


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
        count = self._negative_pivots(sigma)
        if count is None:
            # an exact zero pivot, as where σ is the ratio K_ii/M_ii of the first row (a
            # uniform mesh has many equal ratios, and the first bounds are formed from
            # them). The count is taken a hair above, which changes it only if an eigenvalue
            # lies in between; the slices' eigenvalue counts would catch that.
            count = self._negative_pivots(sigma * (1.0 + NUDGE))
        if count is None:
            raise np.linalg.LinAlgError("inertia count: SuperLU pivoted off the diagonal")
        self._memo[sigma] = count
        return count

    def _negative_pivots(self, sigma: float) -> int | None:
        """The negative pivots of K − σM in natural order, or None where SuperLU had to
        leave the diagonal (a zero pivot)."""
        lu = spla.splu(
            (self.K - sigma * self.M).tocsc(),
            permc_spec="NATURAL",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )
        ident = np.arange(self.n)
        if not (np.array_equal(lu.perm_r, ident) and np.array_equal(lu.perm_c, ident)):
            return None
        return int(np.count_nonzero(lu.U.diagonal() < 0))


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


def start_vector(n: int) -> FloatArray:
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
    t0 = time.perf_counter()
    count = _Inertia(K, M)
    kd, md = K.diagonal(), M.diagonal()
    massive = md > 0  # massless DOFs (imported models) bound nothing
    hi = float(np.min(kd[massive] / md[massive]))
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
            lam, phi = spla.eigsh(K, k=k, M=M, sigma=sigma, which="LM", v0=start_vector(nf))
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
        if n_a < n:
            stage.info(
                "eigen solution: %d of %d modes, %.0f s so far", n_a, n, time.perf_counter() - t0
            )
    return np.concatenate(vals)[:n], np.concatenate(vecs, axis=1)[:, :n]


@contextmanager
def one_blas_thread() -> Iterator[None]:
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

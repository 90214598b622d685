r"""The PSD matrix of the support ground motions and its pseudo-excitation vectors.

Paper Eqs. 7, 10, 15. For supports :math:`j, k` with auto-PSDs :math:`S_{jj}, S_{kk}` the cross-PSD
is :math:`S_{jk}(\omega) = \gamma_{jk}(\omega)\sqrt{S_{jj}S_{kk}}` (Eqs. 7, 10).

Conventions (used by every function here and by the rest of vbipem)
--------------------------------------------------------------------
* **Cross-PSD**: :math:`S_{jk}(\omega)=\frac{1}{2\pi}\int R_{jk}(s)e^{-i\omega s}ds` with
  :math:`R_{jk}(s)=E[\ddot u_j(t)\,\ddot u_k(t+s)]`, i.e. :math:`S_{jk}\propto E[X_j^*X_k]`
  (the definition of :func:`scipy.signal.csd`). Two-sided in ω; Hermitian,
  :math:`S_{kj}=S_{jk}^*`.
* **Wave passage** (Eq. 9): support k lags support j by :math:`\tau_k-\tau_j`, i.e.
  :math:`\ddot u_k(t)=\ddot u_j(t-(\tau_k-\tau_j))` for pure wave passage, which gives
  :math:`S_{jk}=S\,e^{\mathrm i\omega(\tau_j-\tau_k)}` and
  :math:`\gamma_{jk}=e^{\mathrm i\theta_{jk}}`, :math:`\theta_{jk}=\omega(\tau_j-\tau_k)`.
* **Pseudo-excitation vectors** (Eqs. 15–16): :meth:`CoherencyModel.pseudo_vectors` returns
  :math:`\mathbf P(\omega)` with columns :math:`\mathbf p_k` such that

  .. math:: \mathbf S(\omega)=\sum_k \mathbf p_k^*\,\mathbf p_k^{T} = \mathbf P^*\mathbf P^T
     \quad(\text{equivalently } \mathbf P\mathbf P^H = \mathbf S^* = \mathbf S^T).

  The pseudo ground acceleration of support j for vector k is :math:`P_{jk}e^{\mathrm i\omega t}`
  and the PSD of any linear response is :math:`\tilde y^*\tilde y` summed over k. For pure
  wave passage :math:`P_j=\sqrt{S_{jj}}\,e^{-\mathrm i\omega\tau_j}` (Eq. 12 with the last
  entry :math:`e^{-\mathrm i\omega\tau_{bN}}`), i.e. the pseudo excitation of support j is
  :math:`\sqrt{S}e^{\mathrm i\omega(t-\tau_j)}`: the harmonic of support 1 delayed by τ_j.
* **Eigen truncation** (models with incoherence, :meth:`CoherencyModel.pseudo_vectors`): at
  every ω the fewest eigenpairs of S(ω) whose eigenvalues add up to at least (1 − ε) of
  tr S(ω) are kept, so the dropped variance is at most ε · tr S(ω) and
  ‖S − P* Pᵀ‖_F <= ε · tr S(ω). ε is the case key ``seismic.eigen_tolerance``
  (default :data:`DEFAULT_EIGEN_TOLERANCE`).

This module holds the abstract :class:`CoherencyModel` (γ_jk(ω) → S(ω) → P(ω) by
eigendecomposition), :func:`psd_matrix` and the truncation rule :func:`retained_eigenpairs`;
the models themselves are in :mod:`vbipem.excitation.coherency`.
"""

from __future__ import annotations

import logging
from abc import ABC, abstractmethod
from typing import ClassVar, Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

import vbipem.excitation._checks as _checks

__all__ = [
    "DEFAULT_EIGEN_TOLERANCE",
    "CoherencyModel",
    "psd_matrix",
    "retained_eigenpairs",
]

logger = logging.getLogger(__name__)

DEFAULT_EIGEN_TOLERANCE: Final[float] = 1e-6
"""Default ε of the eigen truncation, –: the dropped variance is at most ε · tr S(ω).

Any ε in [1e-12, 1) keeps exactly one vector for pure wave passage (rank one; the other
eigenvalues are round-off, ~1e-16 · tr S); 1e-6 keeps every pair that carries more than a
millionth of the variance (decisions.md D-316)."""


def retained_eigenpairs(eigenvalues: ArrayLike, tol: float) -> NDArray[np.int64]:
    """Number of eigenpairs kept by the variance criterion, per frequency.

    The smallest n such that the n largest eigenvalues add up to at least (1 − ε) of their
    total, i.e. the dropped variance is at most ε times the total. Negative eigenvalues
    (round-off of a semi-definite matrix) count as zero.

    Parameters
    ----------
    eigenvalues : array_like
        Eigenvalues λ of S(ω), sorted in decreasing order along the last axis, shape
        (..., n_b), units of S.
    tol : float
        ε, –, in [0, 1).

    Returns
    -------
    numpy.ndarray
        n, int, shape (...); 0 where all eigenvalues are <= 0.

    Raises
    ------
    ValueError
        If ``tol`` is outside [0, 1).
    """
    if not 0.0 <= float(tol) < 1.0:
        raise ValueError(f"tol must be in [0, 1), got {tol!r}")
    lam = np.clip(np.asarray(eigenvalues, dtype=np.float64), 0.0, None)
    cum = np.cumsum(lam, axis=-1)
    total = cum[..., -1:]
    short = cum < (1.0 - float(tol)) * total  # the first n - 1 partial sums fall short
    n = short.sum(axis=-1) + 1
    return np.where(total[..., 0] > 0.0, n, 0).astype(np.int64)


def _psd_columns(psd_values: ArrayLike, n_omega: int, n_b: int) -> NDArray[np.float64]:
    """Auto-PSDs as an (n_omega, n_b) array from shape (n_omega,) or (n_omega, n_b)."""
    s = np.asarray(psd_values, dtype=np.float64)
    if s.ndim == 1 and s.shape == (n_omega,):
        s = np.broadcast_to(s[:, None], (n_omega, n_b))
    elif s.shape != (n_omega, n_b):
        raise ValueError(
            f"psd_values must have shape ({n_omega},) or ({n_omega}, {n_b}), got {s.shape}"
        )
    if not np.all(np.isfinite(s)) or np.any(s < 0.0):
        raise ValueError("psd_values must be finite and >= 0")
    return s


class CoherencyModel(ABC):
    """Abstract coherency model γ_jk(ω) of the support ground motions (Eq. 7).

    Subclasses implement :meth:`matrix` (and :meth:`lags` when the model has a
    wave-passage delay); :meth:`pseudo_vectors` then works by eigendecomposition.
    """

    name: ClassVar[str]
    """Registry name (key of :data:`COHERENCY_MODELS`)."""

    @abstractmethod
    def matrix(self, omega: ArrayLike, x_supports: ArrayLike) -> NDArray[np.complex128]:
        """Coherency matrix γ_jk(ω) (Eq. 7).

        Parameters
        ----------
        omega : array_like
            Circular frequencies ω, rad/s, shape (n_omega,) (any sign; γ(−ω) = γ(ω)*).
        x_supports : array_like
            Support coordinates x_j, m, shape (n_b,), support 1 first.

        Returns
        -------
        numpy.ndarray
            γ_jk(ω), –, complex, shape (n_omega, n_b, n_b), Hermitian in (j, k), unit
            diagonal.
        """

    def lags(self, x_supports: ArrayLike) -> NDArray[np.float64]:
        """Wave-passage arrival delays τ_j of the supports, s (zeros without wave passage).

        These are the delays of the modulation g(t − τ_j) in Eq. 4.

        Parameters
        ----------
        x_supports : array_like
            Support coordinates x_j, m, shape (n_b,).

        Returns
        -------
        numpy.ndarray
            τ_j, s, shape (n_b,).
        """
        return np.zeros_like(_checks.finite_1d("x_supports", x_supports))

    def psd_matrix(
        self, omega: ArrayLike, x_supports: ArrayLike, psd_values: ArrayLike
    ) -> NDArray[np.complex128]:
        """PSD matrix S_jk(ω) = γ_jk(ω) √(S_jj S_kk) (Eq. 10); see :func:`psd_matrix`."""
        return psd_matrix(omega, x_supports, psd_values, self)

    def pseudo_vectors(
        self,
        omega: ArrayLike,
        x_supports: ArrayLike,
        psd_values: ArrayLike,
        tol: float = DEFAULT_EIGEN_TOLERANCE,
    ) -> NDArray[np.complex128]:
        r"""Pseudo-excitation vectors P(ω) with S(ω) ≈ P* Pᵀ (Eq. 15).

        Generic route: the eigendecomposition S = Σ λ_k ψ_k ψ_kᴴ (``numpy.linalg.eigh``,
        vectorised over ω) and p_k = √λ_k ψ_k*, so that Σ_k p_k* p_kᵀ = S. Truncation by a
        variance criterion (:func:`retained_eigenpairs`): at every ω the fewest eigenpairs
        whose eigenvalues add up to at least (1 − ``tol``) · tr S(ω) are kept, so the dropped
        variance tr(S − P* Pᵀ) and the error ‖S − P* Pᵀ‖_F are at most ``tol`` · tr S(ω).
        Columns are sorted by decreasing λ_k and zero-padded to the largest count kept over
        ω (a zero column adds nothing to any PSD). With ``tol = 0`` every positive
        eigenvalue is kept (exact up to round-off).

        Parameters
        ----------
        omega : array_like
            Circular frequencies ω, rad/s, shape (n_omega,).
        x_supports : array_like
            Support coordinates x_j, m, shape (n_b,).
        psd_values : array_like
            Auto-PSD S_jj(ω) of the support accelerations, m² s⁻³ (two-sided for the
            seismic input), shape (n_omega,) (same at every support) or (n_omega, n_b).
        tol : float
            ε, the largest fraction of tr S(ω) that may be dropped, –, in [0, 1)
            (case key ``seismic.eigen_tolerance``).

        Returns
        -------
        numpy.ndarray
            P, complex, shape (n_omega, n_b, n_vec), units √(m² s⁻³). The pseudo ground
            acceleration of support j for vector k is P[ω, j, k] · e^{iωt}.

        Raises
        ------
        ValueError
            If ``tol`` is outside [0, 1) or the shapes do not agree.
        """
        if not 0.0 <= float(tol) < 1.0:
            raise ValueError(f"tol must be in [0, 1), got {tol!r}")
        s = self.psd_matrix(omega, x_supports, psd_values)
        lam, psi = np.linalg.eigh(s)  # ascending eigenvalues
        lam = lam[..., ::-1]
        psi = psi[..., ::-1]
        n_keep = retained_eigenpairs(lam, tol)
        n_vec = max(1, int(n_keep.max(initial=0)))
        keep = np.arange(lam.shape[-1])[None, :] < n_keep[:, None]
        lam_kept = np.where(keep, np.clip(lam, 0.0, None), 0.0)[:, :n_vec]
        p = np.sqrt(lam_kept)[:, None, :] * np.conj(psi[:, :, :n_vec])
        logger.debug(
            "%s: %d pseudo vectors (n_b = %d, tol = %g, kept per omega %d..%d)",
            self.name,
            n_vec,
            s.shape[-1],
            tol,
            int(n_keep.min(initial=0)),
            int(n_keep.max(initial=0)),
        )
        return np.ascontiguousarray(p)


def psd_matrix(
    omega: ArrayLike,
    x_supports: ArrayLike,
    psd_values: ArrayLike,
    model: CoherencyModel,
) -> NDArray[np.complex128]:
    """PSD matrix of the support ground accelerations (Eq. 10).

    S_jk(ω) = γ_jk(ω) √(S_jj(ω) S_kk(ω)), with the cross-PSD convention of this module
    (S_jk ∝ E[X_j* X_k]; for wave passage S_jk = S e^{iω(τ_j − τ_k)}).

    Parameters
    ----------
    omega : array_like
        Circular frequencies ω, rad/s, shape (n_omega,).
    x_supports : array_like
        Support coordinates x_j, m, shape (n_b,).
    psd_values : array_like
        Auto-PSDs S_jj(ω), m² s⁻³ (two-sided for seismic input), shape (n_omega,) or
        (n_omega, n_b).
    model : CoherencyModel
        The coherency model.

    Returns
    -------
    numpy.ndarray
        S(ω), m² s⁻³, complex, shape (n_omega, n_b, n_b), Hermitian positive semi-definite.
    """
    w = _checks.finite_1d("omega", omega)
    x = _checks.finite_1d("x_supports", x_supports)
    d = np.sqrt(_psd_columns(psd_values, w.size, x.size))
    return model.matrix(w, x) * (d[:, :, None] * d[:, None, :])

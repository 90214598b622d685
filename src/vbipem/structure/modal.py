"""Modal reduction of the track–bridge structure (Eqs. 27–29), quasi-static influence (Eq. 36).

* :func:`modal_basis`: the lowest natural modes, mass-normalised (Φᵀ M Φ = I, Φᵀ K Φ = Ω²),
  from the generalized eigenproblem K φ = ω² M φ on the free DOFs (ground fixed), solved
  by :func:`vbipem.structure.eigen.lowest_eigenpairs`.
* :func:`modal_matrices`: Φᵀ K Φ (diagonal) and Φᵀ C Φ (full: fastener dashpots are not
  proportional damping).
* :func:`quasi_static_influence`: R = −K_ff⁻¹ K_fg (Eq. 36) of the structure alone.
* :func:`residual_flexibility`: the static flexibility of the rail contact DOFs that the
  retained modes miss, N (K⁻¹ − Φ Ω⁻² Φᵀ) Nᵀ (static correction of the modal truncation).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vbipem.errors import CaseError
from vbipem.structure.assembled import Structure
from vbipem.structure.eigen import Method, count_below, lowest_eigenpairs, one_blas_thread

__all__ = [
    "ModalMatrices",
    "Modes",
    "count_modes_below",
    "modal_basis",
    "modal_matrices",
    "quasi_static_influence",
    "residual_flexibility",
    "residual_mass_flexibility",
]

log = logging.getLogger(__name__)
#: the stages of the model build, for the progress display (:mod:`vbipem.progress`)
stage = logging.getLogger("vbipem.stages")

FloatArray = NDArray[np.float64]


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


def count_modes_below(structure: Structure, frequency_hz: float) -> int:
    """Number of natural modes with f < ``frequency_hz`` (Sylvester's law of inertia: the
    negative pivots of K − ω²M, without solving for any mode)."""
    if not frequency_hz > 0:
        raise ValueError(f"frequency_hz = {frequency_hz}: must be > 0")
    return count_below(structure.K, structure.M, (2.0 * np.pi * frequency_hz) ** 2)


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
        Keep every mode below this frequency instead of a fixed count (docs/decisions.md D-28):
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
    t0 = time.perf_counter()
    stage.info("eigen solution: the lowest %d modes of %d DOFs", n_modes, structure.n_free)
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
    stage.info(
        "eigen solution: %d modes, %.4g-%.4g Hz, in %.1f s",
        *(n_modes, om[0] / (2 * np.pi), om[-1] / (2 * np.pi), time.perf_counter() - t0),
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
    t0 = time.perf_counter()
    lu = structure.k_factor()
    rhs = np.asarray(structure.K_fg.toarray())
    with one_blas_thread():
        R = np.asarray(-lu.solve(rhs))
    stage.info(
        "seismic influence: %d ground DOFs, in %.1f s", rhs.shape[1], time.perf_counter() - t0
    )
    return R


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
        with one_blas_thread():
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

"""Damping of the track–bridge structure: Rayleigh on the bridge, fastener dashpots.

C = a₀ M_b + a₁ K_b + C_f: Rayleigh damping on the bridge elements only (girders and
piers), calibrated to the ratio ζ = ``bridge.damping_ratio`` at the first two natural
frequencies of the bridge alone on fixed supports (:func:`calibrate_rayleigh`), plus the
fastener dashpots as discrete dampers.
"""

from __future__ import annotations

import logging
import math

import scipy.sparse as sp

from vbipem.structure.eigen import lowest_eigenpairs

__all__ = ["calibrate_rayleigh", "damping_matrix", "rayleigh_coefficients"]

log = logging.getLogger(__name__)


def rayleigh_coefficients(omega1: float, omega2: float, zeta: float) -> tuple[float, float]:
    """Rayleigh coefficients (a₀ 1/s, a₁ s) giving ζ at ω₁ and ω₂ (Clough & Penzien Eq. 12-38).

    ζ(ω) = a₀/(2ω) + a₁ω/2 equals ζ at both frequencies.
    """
    a0 = 2.0 * zeta * omega1 * omega2 / (omega1 + omega2)
    a1 = 2.0 * zeta / (omega1 + omega2)
    return a0, a1


def calibrate_rayleigh(
    K: sp.spmatrix | sp.sparray, M: sp.spmatrix | sp.sparray, zeta: float
) -> tuple[float, float]:
    """Rayleigh coefficients with ratio ζ at the first two modes of K φ = ω² M φ.

    Parameters
    ----------
    K, M : sparse matrix, shape (n, n)
        Stiffness and mass of the bridge alone on its free DOFs (supports fixed), n ≥ 2.
    zeta : float
        Damping ratio at both frequencies, ≥ 0 (0 gives no damping, without a solve).

    Returns
    -------
    (a0, a1) : tuple of float
        a₀ in 1/s, a₁ in s.

    Raises
    ------
    ValueError
        If ζ < 0 or the matrices have fewer than two DOFs.
    """
    if not zeta >= 0.0:
        raise ValueError(f"damping ratio {zeta}: must be >= 0")
    if zeta == 0.0:
        return 0.0, 0.0
    if K.shape[0] < 2:
        raise ValueError(f"Rayleigh calibration needs two modes; the bridge has {K.shape[0]} DOFs")
    lam, _ = lowest_eigenpairs(K, M, 2)
    w1, w2 = math.sqrt(lam[0]), math.sqrt(lam[1])
    a0, a1 = rayleigh_coefficients(w1, w2, zeta)
    log.info(
        "Rayleigh damping %.3g at %.4g and %.4g Hz: a0 = %.4g 1/s, a1 = %.4g s",
        zeta,
        w1 / (2 * math.pi),
        w2 / (2 * math.pi),
        a0,
        a1,
    )
    return a0, a1


def damping_matrix(
    a0: float,
    a1: float,
    m_bridge: sp.csr_matrix,
    k_bridge: sp.csr_matrix,
    c_discrete: sp.csr_matrix,
) -> sp.csr_matrix:
    """C = a₀ M_b + a₁ K_b + C_d (Rayleigh on the bridge elements plus discrete dampers)."""
    return (a0 * m_bridge + a1 * k_bridge + c_discrete).tocsr()

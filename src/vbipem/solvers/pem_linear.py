"""PEM on small time-invariant systems, through the same integrator (verification tool)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np


def pem_time_invariant(
    M: np.ndarray,
    C: np.ndarray,
    K: np.ndarray,
    influence: np.ndarray,
    omega: np.ndarray,
    pseudo: np.ndarray,
    times: np.ndarray,
    modulation: Callable[[float], np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """PEM on a small time-invariant system M ẍ + C ẋ + K x = L ü̃(t) (for verification).

    The pseudo-excitation of input j is ü̃_j = g_j(t) pseudo[j, col] e^{iω_col t} with the
    quadrature weight folded into ``pseudo``; the same integrator as the coupled system.

    Parameters
    ----------
    M, C, K
        (n, n) matrices, SI.
    influence
        L, (n, n_in): load per unit input.
    omega
        (m,) circular frequency of every column, rad/s.
    pseudo
        (n_in, m) complex amplitudes √(G Δω) (G one-sided PSD).
    times
        Uniform time grid from 0, s.
    modulation
        ``g(t) -> (n_in,)`` modulation of every input (default 1).

    Returns
    -------
    var_x, var_a
        (n_t, n) variance of the displacement and acceleration of every DOF.
    """
    from vbipem.solvers.newmark import integrate

    dt = float(times[1] - times[0])
    n = M.shape[0]
    var_x = np.zeros((times.size, n))
    var_a = np.zeros((times.size, n))

    class _S:
        def matrices(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            return M, C, K

        def forcing(self, k: int) -> np.ndarray:
            t = k * dt
            g = np.ones(influence.shape[1]) if modulation is None else modulation(t)
            return np.asarray(influence @ (g[:, None] * pseudo * np.exp(1j * omega * t)))

    def obs(k: int, x: Any, v: Any, a: Any) -> None:
        var_x[k] = np.sum(np.abs(x) ** 2, axis=1)
        var_a[k] = np.sum(np.abs(a) ** 2, axis=1)

    integrate(_S(), times.size - 1, dt, obs, constant_operator=True)
    return var_x, var_a

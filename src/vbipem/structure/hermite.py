"""Cubic Hermite shape functions of a two-node Euler–Bernoulli beam element.

The transverse displacement of an element of length :math:`L` with local coordinate
:math:`\\xi = (x - x_1)/L \\in [0, 1]` is

.. math::

    w(\\xi) = N_1 w_1 + N_2 w'_1 + N_3 w_2 + N_4 w'_2,\\qquad
    N_1 = 1 - 3\\xi^2 + 2\\xi^3,\\; N_2 = L(\\xi - 2\\xi^2 + \\xi^3),\\;
    N_3 = 3\\xi^2 - 2\\xi^3,\\; N_4 = L(\\xi^3 - \\xi^2),

with :math:`w' = \\mathrm{d}w/\\mathrm{d}x` the nodal slope. These are the
interpolation functions :math:`\\mathbf N, \\mathbf N_{,x}, \\mathbf N_{,xx}` of the
paper's Eqs. 26 and 30 (the rail under a wheel). Whether the nodal rotation DOF equals
:math:`+w'` or :math:`-w'` depends on the plane: for right-handed axes with x along the
beam, :math:`\\theta_z = +\\mathrm{d}v/\\mathrm{d}x` and
:math:`\\theta_y = -\\mathrm{d}w/\\mathrm{d}x`; callers flip the sign of
:math:`N_2, N_4` for the :math:`(w, \\theta_y)` plane.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["hermite_shape", "locate"]


def hermite_shape(
    xi: ArrayLike, length: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Cubic Hermite shape functions and their x-derivatives.

    Parameters
    ----------
    xi : array_like
        Local coordinate(s) in [0, 1] (not checked, so extrapolation is possible), 1.
    length : array_like
        Element length(s), m; broadcast against ``xi``.

    Returns
    -------
    N : ndarray, shape ``broadcast(xi, length).shape + (4,)``
        Shape functions for (w1, w'1, w2, w'2): N1, N3 dimensionless, N2, N4 in m.
    N_x : ndarray, same shape
        dN/dx, 1/m (N1, N3) and 1 (N2, N4).
    N_xx : ndarray, same shape
        d²N/dx², 1/m² (N1, N3) and 1/m (N2, N4).
    """
    s = np.asarray(xi, dtype=float)
    h = np.asarray(length, dtype=float)
    s, h = np.broadcast_arrays(s, h)
    s2 = s * s
    s3 = s2 * s
    n = np.stack([1 - 3 * s2 + 2 * s3, h * (s - 2 * s2 + s3), 3 * s2 - 2 * s3, h * (s3 - s2)], -1)
    nx = np.stack(
        [(-6 * s + 6 * s2) / h, 1 - 4 * s + 3 * s2, (6 * s - 6 * s2) / h, 3 * s2 - 2 * s], -1
    )
    nxx = np.stack(
        [(-6 + 12 * s) / h**2, (-4 + 6 * s) / h, (6 - 12 * s) / h**2, (6 * s - 2) / h], -1
    )
    return n, nx, nxx


def locate(
    nodes_x: NDArray[np.float64], x: ArrayLike, *, what: str = "position"
) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.float64]]:
    """Element index and local coordinate of positions on a line of nodes.

    Parameters
    ----------
    nodes_x : ndarray, shape (n_nodes,)
        Strictly increasing node coordinates, m.
    x : array_like
        Positions, m. Every position must lie in ``[nodes_x[0], nodes_x[-1]]``.
    what : str
        Name used in the error message.

    Returns
    -------
    element : ndarray of int, shape ``x.shape``
        Index e of the element [nodes_x[e], nodes_x[e+1]] holding each position (a
        position on an interior node belongs to the element on its right).
    xi : ndarray, shape ``x.shape``
        Local coordinate (x − x_e)/L_e in [0, 1], 1.
    length : ndarray, shape ``x.shape``
        Element length L_e, m.

    Raises
    ------
    ValueError
        If a position is outside the node range or not finite; the message names it.
    """
    xa = np.asarray(x, dtype=float)
    lo, hi = nodes_x[0], nodes_x[-1]
    bad = ~((xa >= lo) & (xa <= hi))
    if np.any(bad):
        first = float(xa[bad].flat[0])
        raise ValueError(f"{what} x = {first!r} m is outside [{lo:.6g}, {hi:.6g}] m")
    e = np.searchsorted(nodes_x, xa, side="right") - 1
    e = np.clip(e, 0, nodes_x.size - 2)
    x0 = nodes_x[e]
    le = nodes_x[e + 1] - x0
    return e, (xa - x0) / le, le

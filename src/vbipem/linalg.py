"""Small linear-algebra helpers for real operators acting on real or complex blocks."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["complex_view", "real_columns", "real_view", "rmatmul"]


def rmatmul(a: Any, z: Any) -> Any:
    """``a @ z`` for a real matrix ``a`` and a real or complex block ``z``.

    A complex block is multiplied as a real block of twice the width (a real GEMM on the
    interleaved real/imaginary parts) instead of promoting ``a`` to complex (4× the flops).
    """
    if np.iscomplexobj(z):
        zr = np.ascontiguousarray(z).view(np.float64)
        return (a @ zr).view(np.complex128)
    return a @ z


def real_view(z: Any, cplx: bool) -> Any:
    """A complex (n, m) block as the real (n, 2m) block of its interleaved real and
    imaginary parts (no copy where ``z`` is C-contiguous), or ``z`` itself where not
    ``cplx``: how the integrators carry complex columns under a real operator."""
    return np.ascontiguousarray(z).view(np.float64) if cplx else z


def complex_view(z: Any, cplx: bool) -> Any:
    """The inverse of :func:`real_view`: a real (n, 2m) block as complex (n, m)."""
    return z.view(np.complex128) if cplx else z


def real_columns(cols: Any, cplx: bool, m: int) -> Any:
    """The real columns of the complex block's columns ``cols`` (a slice or indices of the
    m): complex column j is real columns 2j, 2j + 1 of :func:`real_view`."""
    if isinstance(cols, slice) and cplx:
        start, stop, _ = cols.indices(m)
        return slice(2 * start, 2 * stop)
    if cplx:
        return np.stack([2 * cols, 2 * cols + 1], axis=1).ravel()
    return cols

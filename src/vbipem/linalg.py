"""Small linear-algebra helpers for real operators acting on real or complex blocks."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["rmatmul"]


def rmatmul(a: Any, z: Any) -> Any:
    """``a @ z`` for a real matrix ``a`` and a real or complex block ``z``.

    A complex block is multiplied as a real block of twice the width (a real GEMM on the
    interleaved real/imaginary parts) instead of promoting ``a`` to complex (4× the flops).
    """
    if np.iscomplexobj(z):
        zr = np.ascontiguousarray(z).view(np.float64)
        return (a @ zr).view(np.complex128)
    return a @ z

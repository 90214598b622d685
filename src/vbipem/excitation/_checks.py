"""Argument checks shared by the excitation modules (private).

Every failed check raises :class:`ValueError` with a message that names the offending
argument and its value, so that the configuration layer can report it verbatim.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__: list[str] = []


def positive(name: str, value: float, *, allow_inf: bool = False) -> float:
    """Return ``value`` as a float after checking that it is > 0 (and finite unless allowed)."""
    v = float(value)
    if math.isnan(v) or v <= 0.0 or (math.isinf(v) and not allow_inf):
        raise ValueError(
            f"{name} must be a positive{'' if allow_inf else ' finite'} number, got {value!r}"
        )
    return v


def non_negative(name: str, value: float) -> float:
    """Return ``value`` as a float after checking that it is finite and >= 0."""
    v = float(value)
    if not math.isfinite(v) or v < 0.0:
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return v


def positive_int(name: str, value: int) -> int:
    """Return ``value`` after checking that it is an integer >= 1 (bools rejected)."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


def band(name: str, value: tuple[float, float], *, allow_inf: bool = False) -> tuple[float, float]:
    """Check a frequency band ``(low, high)`` with ``0 <= low < high``.

    Parameters
    ----------
    name : str
        Argument name used in the error message.
    value : tuple of float
        ``(low, high)`` in rad/s or rad/m.
    allow_inf : bool
        Whether ``high`` may be ``inf``.

    Returns
    -------
    tuple of float
        ``(low, high)`` as floats.
    """
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (low, high), got {value!r}") from None
    hi_ok = math.isfinite(hi) or (allow_inf and hi == math.inf)
    if not (math.isfinite(lo) and hi_ok and 0.0 <= lo < hi):
        raise ValueError(f"{name} must satisfy 0 <= low < high (finite), got {value!r}")
    return lo, hi


def finite_1d(name: str, value: ArrayLike) -> NDArray[np.float64]:
    """Return ``value`` as a non-empty finite 1-D float64 array (scalars become length 1)."""
    arr = np.atleast_1d(np.asarray(value, dtype=np.float64))
    if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a non-empty finite 1-D array, got {value!r}")
    return arr


def finite_array(name: str, value: ArrayLike) -> NDArray[np.float64]:
    """Return ``value`` as a finite float64 array of any shape."""
    arr = np.asarray(value, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return arr


def one_of(name: str, value: str, allowed: tuple[str, ...]) -> str:
    """``value`` if it is one of ``allowed``; ValueError naming ``name`` otherwise."""
    if value not in allowed:
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")
    return value

"""Rates of out-crossing of a Gaussian process from its spectral moments, and the
first-passage probability (the formulas behind :mod:`vbipem.response.first_passage`;
docs/conventions.md "Running safety by first passage"; decisions.md D-320 … D-331).

- the bandwidth q = √(1 − λ1²/(λ0 λ2)) (Vanmarcke 1972);
- the (Rice) rate of up-crossings of a level b above the mean,
  ν⁺(b) = ν0 exp(−b²/(2λ0)) with ν0 = √(λ2/λ0)/(2π) (Rice 1944; Lin 1967, §4.4), and its
  non-stationary form;
- Vanmarcke's (1975) clump-corrected out-crossing rate for one- and two-sided barriers;
- P_f = 1 − exp(−∫ α dt) over the analysis window.

References
----------
Rice, S. O. (1944). Mathematical analysis of random noise. Bell Syst. Tech. J. 23, 282-332.
Lin, Y. K. (1967). Probabilistic Theory of Structural Dynamics. McGraw-Hill.
Vanmarcke, E. H. (1975). On the distribution of the first-passage time for normal stationary
random processes. J. Appl. Mech. 42, 215-220.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import erfc

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]
Method = Literal["vanmarcke", "poisson"]

#: Vanmarcke's empirical exponent: the equivalent bandwidth is q_e = q**(1 + b), b = 0.2
VANMARCKE_EXPONENT = 1.2

_SQRT_2PI = math.sqrt(2.0 * math.pi)

#: standardised levels beyond which φ(r) is 0 in double precision
R_MAX = 40.0


def _phi(x: Array) -> Array:
    """Standard normal density."""
    return np.asarray(np.exp(-0.5 * x * x) / _SQRT_2PI)


def _Phi(x: Array) -> Array:
    """Standard normal distribution function."""
    return np.asarray(0.5 * erfc(-x / math.sqrt(2.0)))


# ---- spectral-moment quantities -------------------------------------------------------------
def bandwidth(lam0: ArrayLike, lam1: ArrayLike, lam2: ArrayLike) -> Array:
    """Vanmarcke's bandwidth parameter q = √(1 − λ1²/(λ0 λ2)), clipped to [0, 1].

    Parameters
    ----------
    lam0, lam1, lam2
        Spectral moments of orders 0, 1, 2 (units u², u² rad/s, u² (rad/s)² for an output in
        units u), broadcastable.

    Returns
    -------
    ndarray
        q (–); 1 where λ0 λ2 = 0 (no information: the Poisson-like, broad-band value).
        Round-off can make λ1² exceed λ0 λ2 slightly; q is then 0, never NaN.
    """
    l0, l1, l2 = np.broadcast_arrays(
        np.asarray(lam0, float), np.asarray(lam1, float), np.asarray(lam2, float)
    )
    den = l0 * l2
    ok = den > 0
    ratio = np.divide(l1 * l1, den, out=np.zeros_like(den), where=ok)
    q2 = np.where(ok, 1.0 - ratio, 1.0)
    return np.asarray(np.sqrt(np.clip(q2, 0.0, 1.0)))


def zero_upcrossing_rate(lam0: ArrayLike, lam2: ArrayLike) -> Array:
    """Mean rate of up-crossings of the mean, ν0 = √(λ2/λ0)/(2π), 1/s (0 where λ0 = 0)."""
    l0, l2 = np.broadcast_arrays(np.asarray(lam0, float), np.asarray(lam2, float))
    ok = l0 > 0
    r = np.divide(np.maximum(l2, 0.0), l0, out=np.zeros_like(l0), where=ok)
    return np.asarray(np.sqrt(r) / (2.0 * math.pi))


def upcrossing_rate(
    level: ArrayLike,
    lam0: ArrayLike,
    lam2: ArrayLike,
    sigma_dot: ArrayLike = 0.0,
    level_dot: ArrayLike = 0.0,
) -> Array:
    """Rice's rate of up-crossings of ``level`` by a zero-mean Gaussian process x(t), 1/s.

    Stationary (``sigma_dot = level_dot = 0``): ν⁺(b) = (1/2π) √(λ2/λ0) exp(−b²/(2 λ0))
    (Rice 1944, §3.3; Lin 1967, Eq. 4-64). In general Rice's integral
    ν⁺ = ∫ (ẋ − ḃ)⁺ p(b, ẋ) dẋ for a process with growing or decaying variance and a moving
    level b(t) (Madsen, Krenk & Lind 1986, §10): with σ = √λ0, r = b/σ and the conditional
    velocity ẋ | x = b ~ N(σ̇ r, λ2) — the "common envelope" reading of PEM's moments, in
    which E ẋ² = λ2 + σ̇² and E[x ẋ] = σ σ̇ = ½ dλ0/dt —

        ν⁺ = φ(r)/σ · [√λ2 φ(c) + μ Φ(c)],  μ = σ̇ r − ḃ,  c = μ/√λ2,

    which is the stationary formula for μ = 0.

    Parameters
    ----------
    level
        b(t) (output units u), distance of the level above the mean.
    lam0, lam2
        Spectral moments λ0 (u²) and λ2 (u² (rad/s)²) of x.
    sigma_dot
        dσ/dt (u/s), 0 for a stationary process.
    level_dot
        db/dt (u/s), 0 for a fixed level.

    Returns
    -------
    ndarray
        ν⁺ (1/s); 0 where λ0 = 0.
    """
    b, l0, l2, sd, bd = np.broadcast_arrays(
        np.asarray(level, float),
        np.asarray(lam0, float),
        np.asarray(lam2, float),
        np.asarray(sigma_dot, float),
        np.asarray(level_dot, float),
    )
    ok = l0 > 0
    sig = np.sqrt(np.where(ok, l0, 1.0))
    # φ(r) underflows to 0 for r > 38.6: clip so that nothing below overflows
    r = np.clip(b / sig, -R_MAX, R_MAX)
    s = np.sqrt(np.maximum(l2, 0.0))
    mu = sd * r - bd
    pos = s > 0
    c = np.divide(mu, s, out=np.zeros_like(mu), where=pos)
    mean_pos = np.where(pos, s * _phi(c) + mu * _Phi(c), np.maximum(mu, 0.0))
    return np.asarray(np.where(ok, _phi(r) / sig * mean_pos, 0.0))


def crossing_rate(
    lam0: ArrayLike,
    lam1: ArrayLike,
    lam2: ArrayLike,
    upper: ArrayLike,
    lower: ArrayLike | None = None,
    method: Method = "vanmarcke",
    times: ArrayLike | None = None,
) -> Array:
    """Rate of first out-crossings of the safe domain −lower < x < upper, 1/s.

    Parameters
    ----------
    lam0, lam1, lam2
        Spectral moments of the zero-mean random part x(t) (output units u², u² rad/s,
        u² (rad/s)²), broadcastable, e.g. (n_t, n).
    upper
        Distance from the mean up to the upper barrier, b_u(t) = limit − m(t) (units u).
    lower
        Distance from the mean down to the lower barrier, b_l(t) = limit + m(t) for a
        two-sided limit |y| ≤ limit; ``None`` for a one-sided barrier.
    method
        ``"poisson"``: independent crossings, α = ν⁺(b_u) + ν⁺(b_l) (Rice's rate of each
        barrier, :func:`upcrossing_rate`).
        ``"vanmarcke"``: Vanmarcke's (1975) clump correction
        α = ν_b · [1 − exp(−ν_A/ν_b)] / [1 − exp(−r²/2)], with ν_b the Poisson rate above,
        r = min(b_u, b_l)/√λ0 and ν_A = √(2π) q_e r ν⁺(r√λ0) the rate of up-crossings of the
        level r√λ0 by the envelope, q_e = q^1.2. For a symmetric two-sided barrier this is
        his double-barrier formula α_P [1 − exp(−√(π/2) q_e r)]/[1 − exp(−r²/2)], for a
        one-sided barrier his single-barrier formula ν⁺ [1 − exp(−√(2π) q_e r)]/[1 − exp(−r²/2)]
        (not half the double-barrier rate: a narrow-band clump that reaches +b also reaches
        −b). Unequal distances (non-zero mean) interpolate between the two.
    times
        (n_t,) time grid of axis 0, s. Given, the barrier crossing rates ν⁺ are Rice's
        non-stationary ones with σ̇ = (dλ0/dt)/(2σ) and the barriers' own motion db/dt
        (central differences; :func:`upcrossing_rate`); Vanmarcke's clump factor stays the
        stationary one (D-321). ``None``: the stationary formulas.

    Returns
    -------
    ndarray
        α(t) (1/s); 0 where λ0 = 0 and the mean is inside the safe domain; ``inf`` where the
        mean is on or beyond a barrier (b ≤ 0: the limit is exceeded with probability ≥ 1/2,
        P_f is taken as 1).
    """
    l0, l1, l2, bu = np.broadcast_arrays(
        np.asarray(lam0, float),
        np.asarray(lam1, float),
        np.asarray(lam2, float),
        np.asarray(upper, float),
    )
    bl = None if lower is None else np.broadcast_to(np.asarray(lower, float), bu.shape)
    certain = (bu <= 0) if bl is None else (bu <= 0) | (bl <= 0)
    ok = (l0 > 0) & ~certain
    nu_b = _barrier_rates(l0, l2, bu, bl, ok, times)
    if method == "poisson":
        alpha = nu_b
    elif method == "vanmarcke":
        alpha = _clump_corrected(nu_b, l0, l1, l2, bu, bl, ok)
    else:
        raise ValueError(f"unknown first-passage method {method!r}; expected vanmarcke|poisson")
    return np.asarray(np.where(certain, np.inf, np.where(ok, alpha, 0.0)))


def _barrier_rates(
    l0: Array, l2: Array, bu: Array, bl: Array | None, ok: Mask, times: ArrayLike | None
) -> Array:
    """Rice's rate ν_b of up-crossings of the upper barrier plus, where ``bl`` is given, of
    the lower one (:func:`crossing_rate`'s ``"poisson"`` rate); non-stationary with σ̇ and
    db/dt by central differences where ``times`` is given. Barriers of the points not ``ok``
    are replaced by 1 and their λ0 by 1 (their rate is discarded)."""
    l0s = np.where(ok, l0, 1.0)
    sdot: Array | float = 0.0
    bu_dot: Array | float = 0.0
    bl_dot: Array | float = 0.0
    if times is not None and bu.shape[0] > 2:
        t = np.asarray(times, float)
        sdot = np.gradient(l0, t, axis=0) / (2.0 * np.sqrt(l0s))
        bu_dot = np.gradient(bu, t, axis=0)
        if bl is not None:
            bl_dot = np.gradient(bl, t, axis=0)
    nu_b = upcrossing_rate(np.where(ok, bu, 1.0), l0s, l2, sdot, bu_dot)
    if bl is not None:
        nu_b = nu_b + upcrossing_rate(np.where(ok, bl, 1.0), l0s, l2, sdot, bl_dot)
    return nu_b


def _clump_corrected(
    nu_b: Array, l0: Array, l1: Array, l2: Array, bu: Array, bl: Array | None, ok: Mask
) -> Array:
    """Vanmarcke's clump correction of the barrier rate ``nu_b`` (:func:`crossing_rate`):
    ν_b [1 − exp(−ν_A/ν_b)] / [1 − exp(−r²/2)], r from the nearer barrier (``bl`` ``None``:
    one-sided)."""
    sig = np.sqrt(np.where(ok, l0, 1.0))
    ru = np.where(ok, bu, 1.0) / sig
    rl = np.full_like(ru, np.inf) if bl is None else np.where(ok, bl, np.inf) / sig
    qe = bandwidth(l0, l1, l2) ** VANMARCKE_EXPONENT
    rmin = np.minimum(ru, rl)
    rmax = np.maximum(ru, rl)
    # ν_A/ν_b (stationary) without under/overflow: the exponentials of r_min cancel
    share = 1.0 + np.exp(-0.5 * (rmax - rmin) * (rmax + rmin))  # 1 one-sided, 2 symmetric
    x = _SQRT_2PI * qe * rmin / share
    return np.asarray(nu_b * (-np.expm1(-x)) / (-np.expm1(-0.5 * rmin * rmin)))


def exceedance_probability(times: ArrayLike, rate: ArrayLike) -> Array:
    """First-passage probability P_f = 1 − exp(−∫ α dt) over ``times`` (trapezoidal rule).

    Parameters
    ----------
    times
        (n_t,) time grid, s.
    rate
        (n_t, ...) out-crossing rate α(t), 1/s (``inf`` allowed: P_f = 1).

    Returns
    -------
    ndarray
        P_f (–), shape ``rate.shape[1:]``. The response starts at rest (PEM's zero initial
        state), so the probability of starting outside the safe domain is 0.
    """
    t = np.asarray(times, float)
    a = np.asarray(rate, float)
    if t.size < 2:
        return np.asarray(np.where(np.isinf(a).any(axis=0), 1.0, 0.0)) if a.size else a[0]
    dt = np.diff(t).reshape((-1,) + (1,) * (a.ndim - 1))
    integral = np.sum(0.5 * (a[1:] + a[:-1]) * dt, axis=0)
    return np.asarray(-np.expm1(-integral))

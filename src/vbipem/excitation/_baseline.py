r"""The baseline-corrected modulated harmonic of the consistent ground motion (D-37).

One harmonic of the ground acceleration, a(s) = g(s) e^{iωs} with g the modulation of Eq. 3
(s the time since the wave arrived), corrected to a_c = a − β g − γ s g so that its velocity
v = ∫_0^s a_c and displacement d = ∫_0^s v return to zero after the motion, with d, v in
closed form: piecewise integrals of s^k e^{ps} over the rise (g = s²/t_b²), the plateau
(g = 1) and the decay (g = e^{−c(s − t_c)}), written as L^{k+1} E_k(pL) with
E_k(z) = ∫_0^1 t^k e^{zt} dt (a series at small |z|, free of the cancellation of the
closed forms), and as tails ∫_s^∞ in the decay. Used by
:func:`vbipem.excitation.seismic.modulated_motion`.
"""

from __future__ import annotations

import math
from typing import Any, Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

import vbipem.excitation._checks as _checks

__all__ = ["baseline_coefficients", "check_consistent", "consistent_motion"]


#: the modulation's t_b, t_c (s) and c (1/s) of Eq. 3
Knots = tuple[float, float, float]

#: |z| below which E_k(z) is summed as its Taylor series (the recurrence loses digits there)
_SERIES_RADIUS: Final[float] = 1.0
#: terms of that series: |z|^n / n! < 1e-21 for |z| < 1
_SERIES_TERMS: Final[int] = 22


def _unit_moments(
    z: NDArray[np.complex128], kmax: int, ez: NDArray[np.complex128] | None = None
) -> list[NDArray[np.complex128]]:
    r"""E_k(z) = ∫_0^1 t^k e^{zt} dt for k = 0 … kmax, elementwise, any complex z (``ez``:
    e^z where the caller has it).

    |z| >= 1: the recurrence E_0 = (e^z − 1)/z, E_k = (e^z − k E_{k−1})/z (errors grow by at
    most k/|z| <= kmax per step). |z| < 1: the series Σ_n z^n / (n! (n + k + 1)), free of the
    cancellation of the closed forms at small z (E_k(0) = 1/(k + 1)).
    """
    shape = np.shape(z)
    z = np.asarray(z, dtype=np.complex128).reshape(-1)
    small = np.abs(z) < _SERIES_RADIUS
    zr = np.where(small, _SERIES_RADIUS, z)
    if ez is None:
        ez = np.exp(zr)
    else:  # the series replaces the small-|z| entries, whatever e^z they hold
        ez = np.asarray(ez, dtype=np.complex128).reshape(-1)
    out = [(ez - 1.0) / zr]
    for k in range(1, kmax + 1):
        out.append((ez - k * out[-1]) / zr)
    if np.any(small):
        zs = z[small]
        term = np.ones_like(zs)
        sums = [np.zeros_like(zs) for _ in range(kmax + 1)]
        for n in range(_SERIES_TERMS):
            for k in range(kmax + 1):
                sums[k] += term / (n + k + 1)
            term = term * zs / (n + 1)
        for k in range(kmax + 1):
            out[k][small] = sums[k]
    return [np.asarray(e.reshape(shape), dtype=np.complex128) for e in out]


def _forward_moments(
    p: NDArray[np.complex128], s: NDArray[np.float64], tb: float, tc: float
) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    r"""∫_0^{s'} g(u) e^{pu} du and ∫_0^{s'} u g(u) e^{pu} du with s' = min(s, t_c).

    Rise (u <= t_b, g = u²/t_b²) and plateau (t_b <= u <= t_c, g = 1) pieces, each as
    L^{k+1} E_k(pL) over its own length L (:func:`_rise_moments`, :func:`_plateau_moments`);
    0 for s <= 0.
    """
    m0, m1 = _rise_moments(p, np.clip(s, 0.0, tb), tb)
    f0, f1 = _plateau_moments(p, np.clip(s, tb, tc) - tb, tb, np.exp(p * tb))
    return m0 + f0, m1 + f1


def _rise_moments(
    p: Any, s1: Any, tb: float, ez: Any = None
) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """The rise's share of :func:`_forward_moments` up to s1 <= t_b (``ez``: e^{p s1})."""
    e = _unit_moments(p * s1, 3, ez)
    return s1**3 * e[2] / tb**2, s1**4 * e[3] / tb**2


def _plateau_moments(
    p: Any, span: Any, tb: float, shift: Any, ez: Any = None
) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """The plateau's share of :func:`_forward_moments` over ``span`` = s − t_b >= 0
    (``shift``: e^{p t_b}; ``ez``: e^{p span})."""
    e = _unit_moments(p * span, 1, ez)
    return shift * span * e[0], shift * (tb * span * e[0] + span**2 * e[1])


def _total_moments(
    p: NDArray[np.complex128], tb: float, tc: float, c: float
) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    r"""∫_0^∞ g(u) e^{pu} du and ∫_0^∞ u g(u) e^{pu} du (Re p = 0, c > 0).

    The decay piece is e^{p t_c} ∫_0^∞ (t_c + w)^k e^{qw} dw with q = p − c:
    e^{p t_c}(−1/q) for k = 0 and e^{p t_c}(−t_c/q + 1/q²) for k = 1.
    """
    m0, m1 = _forward_moments(p, np.full(p.shape, tc), tb, tc)
    q = p - c
    shift = np.exp(p * tc)
    return m0 - shift / q, m1 + shift * (1.0 / q**2 - tc / q)


def _g_moments(tb: float, tc: float, c: float) -> tuple[float, float, float]:
    """I_k[g] = ∫_0^∞ s^k g(s) ds for k = 0, 1, 2 (rise, plateau and decay pieces)."""
    g0 = tb / 3.0 + (tc - tb) + 1.0 / c
    g1 = tb**2 / 4.0 + (tc**2 - tb**2) / 2.0 + tc / c + 1.0 / c**2
    g2 = tb**3 / 5.0 + (tc**3 - tb**3) / 3.0 + tc**2 / c + 2.0 * tc / c**2 + 2.0 / c**3
    return g0, g1, g2


def baseline_coefficients(
    omega: ArrayLike, tb: float = 0.5, tc: float = 5.5, c: float = 0.45
) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    r"""β(ω), γ(ω) of the baseline-corrected modulated harmonic (decisions.md D-37).

    a_c(s) = g(s) e^{iωs} − β g(s) − γ s g(s) with, writing I_k[f] = ∫_0^∞ s^k f(s) ds,

    .. math:: \begin{pmatrix} I_0[g] & I_1[g] \\ I_1[g] & I_2[g] \end{pmatrix}
              \begin{pmatrix}\beta\\ \gamma\end{pmatrix}
              = \begin{pmatrix} I_0[g e^{i\omega s}] \\ I_1[g e^{i\omega s}]\end{pmatrix}:

    ∫ a_c = 0 (the velocity returns to zero) and, with it, d(∞) = −∫ s a_c = 0 (the
    displacement returns to zero). Both correction shapes are continuous, as g is, so a_c has
    no step.

    Parameters
    ----------
    omega : array_like
        ω, rad/s (any shape).
    tb, tc, c : float
        Modulation parameters of Eq. 3 (s, s, 1/s), t_b > 0, c > 0.

    Returns
    -------
    tuple of numpy.ndarray
        (β, γ), complex, the shape of ``omega``; β dimensionless, γ in 1/s.
    """
    tb_, tc_, c_ = check_consistent(tb, tc, c)
    p = np.asarray(1j * np.asarray(omega, dtype=np.float64), dtype=np.complex128)
    a0, a1 = _total_moments(p, tb_, tc_, c_)
    g0, g1, g2 = _g_moments(tb_, tc_, c_)
    det = g0 * g2 - g1 * g1
    return (a0 * g2 - a1 * g1) / det, (g0 * a1 - g1 * a0) / det


def _g_forward(s: NDArray[np.float64], tb: float, tc: float) -> list[NDArray[np.float64]]:
    """G_k(s) = ∫_0^{s'} u^k g(u) du, k = 0, 1, 2, with s' = min(s, t_c) (0 for s <= 0)."""
    s1 = np.clip(s, 0.0, tb)
    s2 = np.clip(s, tb, tc)
    return [
        s1 ** (k + 3) / ((k + 3) * tb**2) + (s2 ** (k + 1) - tb ** (k + 1)) / (k + 1)
        for k in range(3)
    ]


def check_consistent(tb: float, tc: float, c: float) -> tuple[float, float, float]:
    """t_b, t_c, c as floats; ValueError unless 0 < t_b <= t_c and 0 < c < ∞ (c = 0: the
    integrals over the whole motion diverge; t_b = 0: no rise)."""
    tb_ = _checks.positive("tb", tb)
    tc_ = _checks.non_negative("tc", tc)
    if tc_ < tb_:
        raise ValueError(f"tc must be >= tb, got tb={tb!r}, tc={tc!r}")
    if not (math.isfinite(c) and c > 0.0):
        raise ValueError(
            f"c must be > 0 and finite for the consistent ground motion (its baseline "
            f"correction integrates g over the whole record), got c={c!r}"
        )
    return tb_, tc_, float(c)


def consistent_motion(
    s: NDArray[np.float64],
    omega: NDArray[np.float64],
    g: NDArray[np.float64],
    tb: float,
    tc: float,
    c: float,
) -> tuple[NDArray[np.complex128], NDArray[np.complex128], NDArray[np.complex128]]:
    r"""(d, v, a_c) of the baseline-corrected harmonic (:func:`baseline_coefficients`) at
    local times s (any shape, broadcast against ω), g = g(s) of Eq. 3 given.

    Before t_c: v = A_0 − β G_0 − γ G_1 and d = s A_0 − A_1 − β (s G_0 − G_1)
    − γ (s G_1 − G_2), with A_k = ∫_0^s u^k g e^{iωu} du (:func:`_forward_moments`) and
    G_k = ∫_0^s u^k g du (:func:`_g_forward`). From t_c on, as tails (v = −∫_s^∞ a_c,
    d = ∫_s^∞ (u − s) a_c, exact and → 0 without cancellation):
    v = g (e^{iωs}/q + β/c + γ (s/c + 1/c²)), d = g (e^{iωs}/q² − β/c² − γ (s/c² + 2/c³)),
    q = iω − c.
    """
    tb, tc, c = check_consistent(tb, tc, c)
    if s.ndim == 2 and s.shape[1] == 1 and omega.ndim == 2 and omega.shape[0] == 1:
        return _consistent_rows(s[:, 0], omega[0], np.broadcast_to(g, s.shape)[:, 0], (tb, tc, c))
    beta, gamma = baseline_coefficients(omega, tb, tc, c)
    p = np.asarray(1j * omega, dtype=np.complex128)
    ss = np.maximum(s, 0.0)
    wave = np.exp(p * s)
    acc = g * wave - (beta + gamma * ss) * g
    a0, a1 = _forward_moments(p, s, tb, tc)
    vel, disp = _before_decay(s, a0, a1, beta, gamma, tb, tc)
    vel_t, disp_t = _tails(s, g, wave, beta, gamma, p - c, c)
    decay = s >= tc
    vel, disp = np.where(decay, vel_t, vel), np.where(decay, disp_t, disp)
    shape = np.broadcast_shapes(s.shape, omega.shape)
    return (
        np.broadcast_to(disp, shape).astype(np.complex128),
        np.broadcast_to(vel, shape).astype(np.complex128),
        np.broadcast_to(acc, shape).astype(np.complex128),
    )


def _consistent_rows(
    s: NDArray[np.float64], omega: NDArray[np.float64], g: NDArray[np.float64], knots: Knots
) -> tuple[NDArray[np.complex128], NDArray[np.complex128], NDArray[np.complex128]]:
    """:func:`consistent_motion` for one local time per row (s, g: (n,)) and one ω per column
    (m,): the layout of the pseudo ground motion, every support at its own local time
    (``knots``: t_b, t_c, c).

    The same formulas, each row by the piece of g it is in, with one exponential e^{iωs} per
    entry: rows before the arrival are zero; in the rise e^{pL} with L = s is that
    exponential; on the plateau the rise's moments are those at t_b (a function of ω alone)
    and e^{p(s − t_b)} = e^{ps} e^{−p t_b}; in the decay only the tails are formed.
    """
    tb, tc, c = knots
    n, m = s.size, omega.size
    disp = np.zeros((n, m), dtype=np.complex128)
    vel = np.zeros((n, m), dtype=np.complex128)
    acc = np.zeros((n, m), dtype=np.complex128)
    live = np.flatnonzero(s > 0.0)
    if live.size == 0:
        return disp, vel, acc
    beta, gamma = baseline_coefficients(omega, tb, tc, c)
    p = np.asarray(1j * omega, dtype=np.complex128)
    sl, gl = s[live][:, None], g[live][:, None]
    wave = np.asarray(np.exp(sl * p), dtype=np.complex128)
    acc[live] = gl * wave - (beta + gamma * sl) * gl
    rise, flat, decay = sl[:, 0] < tb, (sl[:, 0] >= tb) & (sl[:, 0] < tc), sl[:, 0] >= tc
    if rise.any():
        sr = sl[rise]
        a0, a1 = _rise_moments(p, sr, tb, wave[rise])
        vel[live[rise]], disp[live[rise]] = _before_decay(sr, a0, a1, beta, gamma, tb, tc)
    if flat.any():
        sf = sl[flat]
        shift = np.exp(p * tb)
        r0, r1 = _rise_moments(p, tb, tb, shift)  # the whole rise: a function of ω alone
        f0, f1 = _plateau_moments(p, sf - tb, tb, shift, wave[flat] / shift)
        vel[live[flat]], disp[live[flat]] = _before_decay(sf, r0 + f0, r1 + f1, beta, gamma, tb, tc)
    if decay.any():
        rows = live[decay]
        vel[rows], disp[rows] = _tails(sl[decay], gl[decay], wave[decay], beta, gamma, p - c, c)
    return disp, vel, acc


def _before_decay(
    s: Any, a0: Any, a1: Any, beta: Any, gamma: Any, tb: float, tc: float
) -> tuple[Any, Any]:
    """v and d before t_c from the forward moments A_0, A_1 (:func:`consistent_motion`)."""
    g0, g1, g2 = _g_forward(s, tb, tc)
    vel = a0 - beta * g0 - gamma * g1
    disp = s * a0 - a1 - beta * (s * g0 - g1) - gamma * (s * g1 - g2)
    return vel, disp


def _tails(s: Any, g: Any, wave: Any, beta: Any, gamma: Any, q: Any, c: float) -> tuple[Any, Any]:
    """v and d from t_c on, as tails (:func:`consistent_motion`; q = iω − c)."""
    vel = g * (wave / q + beta / c + gamma * (s / c + 1.0 / c**2))
    disp = g * (wave / q**2 - beta / c**2 - gamma * (s / c**2 + 2.0 / c**3))
    return vel, disp

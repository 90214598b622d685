r"""Seismic ground motion: Clough–Penzien spectrum, modulation, wave-passage lags, and the
pseudo ground motion of PEM.

Paper §2.1, Eqs. 1–9, and §3, Eqs. 42–44. The ground acceleration at support :math:`j` is
the uniformly modulated evolutionary process (Eq. 4)

.. math:: \ddot u_{sj}(t) = g(t-\tau_{bj})\,\ddot u_e(t-\tau_{bj}),

with :math:`\ddot u_e` stationary with the Clough–Penzien auto-PSD (Eq. 1), :math:`g` the
Jennings modulation (Eq. 3) and :math:`\tau_{bj}` the wave-passage lag (Eq. 9).

Sidedness: the Clough–Penzien PSD here is **two-sided** (decisions.md D-2): the
variance of the stationary process is :math:`\int_{-\infty}^{\infty} S(\omega)\,d\omega`, and
Eq. 2 is the variance identity of its Kanai–Tajimi part over :math:`(-\infty, \infty)`.

:func:`pseudo_ground_motion` is the one implementation of Eqs. 42–44 (the pseudo ground
acceleration, velocity and displacement of every support); the PEM seismic block
(:class:`vbipem.solvers.blocks.source_blocks.SeismicPseudoBlock`) evaluates it every step.
The displacement and velocity of one modulated harmonic come from :func:`modulated_motion`:
the paper's Eqs. 43–44, or (default) the exact integrals of the baseline-corrected
acceleration g e^{iωs} − β g − γ s g that return to rest after the motion
(:func:`baseline_coefficients`, decisions.md D-37).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import integrate

import vbipem.excitation._checks as _checks
from vbipem.excitation._baseline import baseline_coefficients, check_consistent, consistent_motion

__all__ = [
    "INTENSITY_PGA_G",
    "SEISMIC_BAND_PAPER",
    "STANDARD_GRAVITY",
    "TABLE1_S0_M2_S3",
    "CloughPenzien",
    "arrival_phase",
    "baseline_coefficients",
    "modulated_motion",
    "modulation",
    "pseudo_ground_motion",
    "support_lags",
]

logger = logging.getLogger(__name__)

STANDARD_GRAVITY: Final[float] = 9.80665
"""Standard acceleration of gravity g, m/s²."""

INTENSITY_PGA_G: Final[dict[str, float]] = {
    "0": 0.0,
    "VI": 0.05,
    "VII": 0.10,
    "VIII": 0.20,
    "IX": 0.40,
}
"""Design peak ground acceleration of each seismic intensity, in units of g (Table 1)."""

TABLE1_S0_M2_S3: Final[dict[str, float]] = {
    "VI": 1.2410e-4,
    "VII": 4.9639e-4,
    "VIII": 19.8557e-4,
    "IX": 79.4228e-4,
}
"""Spectral scale factor S0 printed in Table 1 (cm² s⁻³), converted to m² s⁻³ (×1e-4)."""

SEISMIC_BAND_PAPER: Final[tuple[float, float]] = (0.2 * math.pi, 100.0 * math.pi)
"""Frequency band of the paper case, rad/s (paper §4)."""


@dataclass(frozen=True)
class CloughPenzien:
    r"""Clough–Penzien ground-acceleration spectrum, two-sided (Eq. 1).

    .. math::

        S(\omega) = S_0\,
        \frac{1+4\zeta_g^2 r_g^2}{(1-r_g^2)^2+4\zeta_g^2 r_g^2}\cdot
        \frac{r_f^4}{(1-r_f^2)^2+4\zeta_f^2 r_f^2},
        \qquad r_g=\omega/\omega_g,\ r_f=\omega/\omega_f.

    The first factor is the Kanai–Tajimi filter, the second the high-pass filter that keeps
    the ground velocity and displacement variances finite.

    Parameters
    ----------
    s0 : float
        Spectral scale factor S0, m² s⁻³ (two-sided white-noise intensity of the bedrock
        acceleration), >= 0.
    omega_g : float
        Dominant (Kanai–Tajimi) circular frequency ω_g, rad/s. Table 1: 25.13.
    zeta_g : float
        Soil damping ratio ζ_g, –. Table 1: 0.64.
    omega_f : float
        High-pass filter circular frequency ω_f, rad/s. Table 1: 2.513.
    zeta_f : float
        High-pass filter damping ratio ζ_f, –. Table 1: 0.64.

    Raises
    ------
    ValueError
        If ``s0 < 0`` or a frequency or damping ratio is not positive and finite.

    Examples
    --------
    >>> cp = CloughPenzien.from_intensity("VI")
    >>> round(cp.s0 * 1e4, 3)  # cm^2 s^-3
    1.241
    """

    s0: float
    omega_g: float = 25.13
    zeta_g: float = 0.64
    omega_f: float = 2.513
    zeta_f: float = 0.64

    def __post_init__(self) -> None:
        _checks.non_negative("s0", self.s0)
        for name in ("omega_g", "zeta_g", "omega_f", "zeta_f"):
            _checks.positive(name, getattr(self, name))

    # -- construction ------------------------------------------------------------------

    @classmethod
    def from_pga(cls, pga_m_s2: float, gamma: float = 3.45, **params: float) -> CloughPenzien:
        r"""Spectrum whose Kanai–Tajimi variance matches a peak ground acceleration (Eq. 2).

        .. math:: S_0 = \frac{\bar a_{\max}^2}{\gamma^2\,\pi\,\omega_g\,(2\zeta_g + 1/(2\zeta_g))}

        Parameters
        ----------
        pga_m_s2 : float
            Peak ground acceleration ā_max, m/s², >= 0.
        gamma : float
            Peak factor γ, –. Table 1: 3.45.
        **params : float
            Other fields of :class:`CloughPenzien` (``omega_g`` rad/s, ``zeta_g`` –,
            ``omega_f`` rad/s, ``zeta_f`` –); Table 1 values by default.

        Returns
        -------
        CloughPenzien
            The spectrum, with ``s0`` in m² s⁻³.

        Raises
        ------
        ValueError
            If ``pga_m_s2 < 0`` or ``gamma <= 0``.
        """
        pga = _checks.non_negative("pga_m_s2", pga_m_s2)
        gam = _checks.positive("gamma", gamma)
        omega_g = float(params.get("omega_g", cls.omega_g))
        zeta_g = float(params.get("zeta_g", cls.zeta_g))
        _checks.positive("omega_g", omega_g)
        _checks.positive("zeta_g", zeta_g)
        s0 = pga**2 / (gam**2 * math.pi * omega_g * (2.0 * zeta_g + 1.0 / (2.0 * zeta_g)))
        return cls(s0=s0, **params)

    @classmethod
    def from_intensity(cls, name: str, gamma: float = 3.45, **params: float) -> CloughPenzien:
        """Spectrum of a seismic intensity of Table 1, with S0 from Eq. 2.

        Parameters
        ----------
        name : str
            ``"0"`` (no earthquake, S0 = 0), ``"VI"`` (PGA 0.05 g), ``"VII"`` (0.10 g),
            ``"VIII"`` (0.20 g) or ``"IX"`` (0.40 g); case-insensitive. g = 9.80665 m/s².
        gamma : float
            Peak factor γ, –. Table 1: 3.45.
        **params : float
            Other fields of :class:`CloughPenzien` (rad/s and –).

        Returns
        -------
        CloughPenzien
            The spectrum; S0 agrees with Table 1's printed values within 0.03 %
            (see :data:`TABLE1_S0_M2_S3`).

        Raises
        ------
        ValueError
            If ``name`` is not one of the intensities above.
        """
        key = str(name).strip().upper()
        if key not in INTENSITY_PGA_G:
            raise ValueError(
                f"unknown seismic intensity {name!r}; expected one of {sorted(INTENSITY_PGA_G)}"
            )
        return cls.from_pga(INTENSITY_PGA_G[key] * STANDARD_GRAVITY, gamma=gamma, **params)

    # -- spectrum ------------------------------------------------------------------------

    def kanai_tajimi_psd(self, omega: ArrayLike) -> NDArray[np.float64]:
        """Two-sided Kanai–Tajimi part of Eq. 1 (no high-pass filter), times S0.

        Parameters
        ----------
        omega : array_like
            Circular frequency ω, rad/s (any shape, any sign).

        Returns
        -------
        numpy.ndarray
            S0 · |H_KT(ω)|², m² s⁻³, same shape as ``omega``. Its integral over
            (−∞, ∞) is π ω_g (2ζ_g + 1/(2ζ_g)) S0 (the identity behind Eq. 2).
        """
        r2 = (np.asarray(omega, dtype=np.float64) / self.omega_g) ** 2
        four_z2 = 4.0 * self.zeta_g**2
        return self.s0 * (1.0 + four_z2 * r2) / ((1.0 - r2) ** 2 + four_z2 * r2)

    def high_pass(self, omega: ArrayLike) -> NDArray[np.float64]:
        """High-pass factor of Eq. 1 (dimensionless, 0 at ω = 0, → 1 as |ω| → ∞).

        Parameters
        ----------
        omega : array_like
            Circular frequency ω, rad/s.

        Returns
        -------
        numpy.ndarray
            r_f⁴ / ((1 − r_f²)² + 4ζ_f² r_f²), –, same shape as ``omega``.
        """
        r2 = (np.asarray(omega, dtype=np.float64) / self.omega_f) ** 2
        four_z2 = 4.0 * self.zeta_f**2
        return r2**2 / ((1.0 - r2) ** 2 + four_z2 * r2)

    def psd(self, omega: ArrayLike) -> NDArray[np.float64]:
        """Two-sided Clough–Penzien auto-PSD of the stationary acceleration (Eq. 1).

        Parameters
        ----------
        omega : array_like
            Circular frequency ω, rad/s (any shape, any sign; the PSD is even in ω).

        Returns
        -------
        numpy.ndarray
            S(ω), m² s⁻³, same shape as ``omega``; variance = ∫_{−∞}^{∞} S dω.
        """
        return self.kanai_tajimi_psd(omega) * self.high_pass(omega)

    def spectral_moment(self, order: int = 0, band: tuple[float, float] | None = None) -> float:
        """Two-sided spectral moment ∫ |ω|^order S(ω) dω over −band ∪ band.

        Parameters
        ----------
        order : int
            Power of |ω|: 0 acceleration variance, −2 velocity variance, −4 displacement
            variance (of the stationary process, term-by-term integrals), 2 for the
            velocity-weighted moment (finite bands only: S ~ ω⁻² as ω → ∞).
        band : tuple of float, optional
            ``(low, high)``, rad/s, 0 <= low < high (high may be ``inf``). Default
            ``(0, inf)``. The integral runs over both ``[low, high]`` and ``[−high, −low]``.

        Returns
        -------
        float
            2 ∫_low^high ω^order S(ω) dω, in m² s^(−4−order).

        Raises
        ------
        ValueError
            If the band is invalid or the moment is infinite (order < −4, or order >= 1
            with an infinite band).
        """
        lo, hi = _checks.band("band", band or (0.0, math.inf), allow_inf=True)
        if isinstance(order, bool) or not isinstance(order, int) or order < -4:
            raise ValueError(f"order must be an integer >= -4 (finite moment), got {order!r}")
        if order >= 1 and math.isinf(hi):
            raise ValueError(
                f"order {order!r} >= 1 needs a finite band (S ~ ω⁻²), got {(lo, hi)!r}"
            )
        wf4 = self.omega_f**4
        four_zf2 = 4.0 * self.zeta_f**2

        def integrand(w: float) -> float:
            # ω^order · S(ω) written as KT(ω) · ω^(order+4) / (ω_f⁴ D_f(ω)), finite at ω = 0
            rf2 = (w / self.omega_f) ** 2
            d_f = (1.0 - rf2) ** 2 + four_zf2 * rf2
            return float(self.kanai_tajimi_psd(w)) * w ** (order + 4) / (wf4 * d_f)

        split = max(lo, 10.0 * self.omega_g) if math.isinf(hi) else hi
        points = [p for p in (self.omega_f, self.omega_g) if lo < p < split] or None
        value = 0.0
        if split > lo:
            value += integrate.quad(integrand, lo, split, points=points, limit=200)[0]
        if math.isinf(hi):
            value += integrate.quad(integrand, split, math.inf, limit=200)[0]
        return 2.0 * float(value)

    def variance(self, band: tuple[float, float] | None = None) -> float:
        """Variance of the stationary acceleration over a band, two-sided.

        Parameters
        ----------
        band : tuple of float, optional
            ``(low, high)``, rad/s; integrates over ``[low, high]`` and ``[−high, −low]``.
            Default ``(0, inf)``.

        Returns
        -------
        float
            2 ∫_low^high S(ω) dω, m² s⁻⁴.
        """
        return self.spectral_moment(0, band)


def modulation(
    t: ArrayLike, tb: float = 0.5, tc: float = 5.5, c: float = 0.45
) -> NDArray[np.float64]:
    """Uniform modulation function of Jennings et al. (Eq. 3), vectorised.

    g(t) = 0 for t < 0; (t/t_b)² for 0 <= t <= t_b; 1 for t_b <= t <= t_c;
    exp[−c(t − t_c)] for t >= t_c. Continuous at t_b and t_c.

    Parameters
    ----------
    t : array_like
        Time since the wave reached the point, s (any shape; use ``t − τ_j`` for support j).
    tb : float
        End of the build-up phase t_b, s, >= 0. Table 1: 0.5.
    tc : float
        End of the strong phase t_c, s, >= t_b. Table 1: 5.5.
    c : float
        Decay rate c, 1/s, >= 0. Table 1: 0.45.

    Returns
    -------
    numpy.ndarray
        g(t), –, same shape as ``t``, values in [0, 1].

    Raises
    ------
    ValueError
        If ``tb < 0``, ``tc < tb`` or ``c < 0``.
    """
    tb_ = _checks.non_negative("tb", tb)
    tc_ = _checks.non_negative("tc", tc)
    c_ = _checks.non_negative("c", c)
    if tc_ < tb_:
        raise ValueError(f"tc must be >= tb, got tb={tb!r}, tc={tc!r}")
    tt = np.asarray(t, dtype=np.float64)
    ramp = (np.clip(tt, 0.0, tb_) / tb_) ** 2 if tb_ > 0.0 else np.ones_like(tt)
    decay = np.exp(-c_ * np.maximum(tt - tc_, 0.0))
    return np.where(tt < 0.0, 0.0, ramp * decay)


def support_lags(x_supports: ArrayLike, v_app: float) -> NDArray[np.float64]:
    """Wave-passage time lags of the supports (Eq. 9; x along the travel and wave direction,
    decisions.md D-1).

    τ_j = (x_j − x_1) / V_app, support 1 being the first entry (the left end, where the
    wave arrives first).

    Parameters
    ----------
    x_supports : array_like
        Support coordinates along the track x_j, m, shape (n_b,).
    v_app : float
        Apparent wave velocity V_app, m/s, > 0; ``inf`` means uniform excitation.

    Returns
    -------
    numpy.ndarray
        τ_j, s, shape (n_b,); all zeros for ``v_app = inf``.

    Raises
    ------
    ValueError
        If ``v_app <= 0`` or NaN, or ``x_supports`` is empty or not finite.
    """
    x = _checks.finite_1d("x_supports", x_supports)
    v = _checks.positive("v_app", v_app, allow_inf=True)
    if math.isinf(v):
        return np.zeros_like(x)
    return (x - x[0]) / v


GROUND_MOTIONS = ("consistent", "paper")
"""Constructions of the ground displacement and velocity from the modulated acceleration
(:func:`modulated_motion`)."""


def modulated_motion(
    s: NDArray[np.float64],
    omega: NDArray[np.float64],
    tb: float = 0.5,
    tc: float = 5.5,
    c: float = 0.45,
    kind: str = "consistent",
) -> tuple[NDArray[np.complex128], NDArray[np.complex128], NDArray[np.complex128]]:
    r"""Displacement, velocity and acceleration of one modulated harmonic, at local times s.

    The acceleration is a(s) = g(s) e^{iωs} (Eq. 3 times one harmonic; s is the time since
    the wave arrived). ``kind = "paper"``: v = a/(iω), d = −a/ω² (Eqs. 43–44, slowly
    varying g; not derivatives of one another while g rises). ``kind = "consistent"``: d and
    v are the exact integrals from the arrival of the baseline-corrected acceleration, so
    that ḋ = v and v̇ = a (decisions.md D-37).

    Parameters
    ----------
    s : numpy.ndarray
        Local times, s; broadcast against ``omega``.
    omega : numpy.ndarray
        ω, rad/s, > 0.
    tb, tc, c : float
        Modulation parameters of Eq. 3 (s, s, 1/s).
    kind : {"consistent", "paper"}
        The construction.

    Returns
    -------
    tuple of numpy.ndarray
        (d, v, a), complex, the broadcast shape of ``s`` and ``omega``; units s², s and 1
        per unit acceleration amplitude; zeros for s < 0. ``"consistent"``: a is the
        corrected acceleration g e^{iωs} − β g − γ s g (:func:`baseline_coefficients`).

    Raises
    ------
    ValueError
        On an unknown ``kind``; for ``"consistent"``, if ``c <= 0`` (the integrals over the
        whole motion diverge) or ``tb <= 0``.
    """
    if kind not in GROUND_MOTIONS:
        raise ValueError(f"kind must be one of {GROUND_MOTIONS}, got {kind!r}")
    if kind == "paper":
        acc = np.asarray(modulation(s, tb, tc, c) * np.exp(1j * omega * s), dtype=np.complex128)
        disp = np.asarray(-acc / omega**2, dtype=np.complex128)
        return disp, np.asarray(acc / (1j * omega), dtype=np.complex128), acc
    ss = np.asarray(s, dtype=np.float64)
    check_consistent(tb, tc, c)
    return consistent_motion(ss, np.asarray(omega), modulation(ss, tb, tc, c), tb, tc, c)


def pseudo_ground_motion(
    p: NDArray[np.complex128],
    omega: NDArray[np.float64],
    t: float | NDArray[np.float64],
    lags: NDArray[np.float64],
    start: float = 0.0,
    tb: float = 0.5,
    tc: float = 5.5,
    c: float = 0.45,
    kind: str = "paper",
    phase: NDArray[np.complex128] | None = None,
) -> tuple[NDArray[np.complex128], NDArray[np.complex128], NDArray[np.complex128]]:
    r"""Pseudo ground displacement, velocity and acceleration of the supports at t (Eqs. 42–44).

    Row j is a ground input (a support, or a support and seismic component), column l one
    pseudo-excitation (a frequency ω_l with a pseudo vector, quadrature weight folded in):

    .. math:: \tilde{\ddot u}_{jl}(t) = g(t - t_0 - \tau_j)\,P_{jl}\,e^{\mathrm i\omega_l t}
              = P_{jl}\,e^{\mathrm i\omega_l (t_0 + \tau_j)}\,a_l(t - t_0 - \tau_j)

    (Eq. 42 with G = diag g(t − t_0 − τ_j), Eq. 5), with a_l and the matching displacement
    and velocity from :func:`modulated_motion` (``kind``: ``"paper"``, Eqs. 43–44, or
    ``"consistent"``). With P from :meth:`CoherencyModel.pseudo_vectors` (S = P* Pᵀ, D-4) and
    the one-sided weight 2 S Δω folded in (D-2), the variance of any linear response is
    Σ_l |ỹ_l|² (Eqs. 47, 54).

    Parameters
    ----------
    p : numpy.ndarray
        P with the quadrature weight folded in (√(2 S Δω) scale), complex, shape (n_g, m),
        m/s².
    omega : numpy.ndarray
        ω_l of every column, rad/s, > 0, shape (m,).
    t : float or numpy.ndarray
        Time, s: one for all rows, or one per row, shape (n_g,).
    lags : numpy.ndarray
        Arrival delay τ_j of every row, s, shape (n_g,).
    start : float
        Arrival time t_0 of the wave at the first support it meets, s.
    tb, tc, c : float
        Modulation parameters of Eq. 3 (s, s, 1/s).
    kind : {"paper", "consistent"}
        The displacement–velocity construction (:func:`modulated_motion`).
    phase : numpy.ndarray, optional
        P_jl e^{iω_l(t_0 + τ_j)} (:func:`arrival_phase`), shape (n_g, m): constant in time, so
        a caller stepping through time passes it once computed.

    Returns
    -------
    tuple of numpy.ndarray
        (ũ, u̇̃, ü̃) in m, m/s and m/s², complex, each (n_g, m).

    Raises
    ------
    ValueError
        If the shapes of ``p``, ``omega`` and ``lags`` do not agree.
    """
    if p.ndim != 2 or p.shape != (lags.size, omega.size):
        raise ValueError(
            f"p must have shape (lags.size, omega.size) = ({lags.size}, {omega.size}), "
            f"got {p.shape}"
        )
    local = (t - start - lags)[:, None]
    d, v, a = modulated_motion(local, omega[None, :], tb, tc, c, kind)
    if phase is None:
        phase = arrival_phase(p, omega, lags, start)
    return phase * d, phase * v, phase * a


def arrival_phase(
    p: NDArray[np.complex128], omega: NDArray[np.float64], lags: NDArray[np.float64], start: float
) -> NDArray[np.complex128]:
    """P_jl e^{iω_l (t_0 + τ_j)}, (n_g, m): the time-independent factor of
    :func:`pseudo_ground_motion`."""
    return np.asarray(p * np.exp(1j * omega[None, :] * (start + lags)[:, None]))

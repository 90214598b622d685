r"""Monte-Carlo sample generators: trigonometric series (Eq. 62), vectorised over samples.

All generators share one private engine, :func:`_synthesise`, which evaluates

.. math:: y_{s,r}^{(m)}(t)=\sum_{j=1}^{N}\operatorname{Re}\!\left[c_{s,r,j}\,
          (\mathrm i\omega_j)^{m}\,e^{\mathrm i\omega_j t}\right]

for sample s, row r (support, …) and derivative order m (m = −1, −2 are the term-by-term
integrals). The frequencies are :math:`\omega_j=\omega_l+(j+U_j)\Delta\omega`,
:math:`j=0..N-1`, :math:`\Delta\omega=(\omega_u-\omega_l)/N`, with :math:`U_j` uniform on
[0, 1) drawn once per call (shared by the samples of the call, so the synthesis is a matrix
product), so a sample does not repeat with the period 2π/Δω. Phases are independent
uniform on [0, 2π) per sample, term and pseudo vector.

Amplitudes (conventions.md "Spectra"): a one-sided PSD G gives :math:`\sqrt{2G\Delta\omega}`
(Eq. 62 as printed); a two-sided PSD S gives :math:`2\sqrt{S\Delta\omega}`. Either way the
ensemble variance is :math:`\sum_j 2S(\omega_j)\Delta\omega \approx \int_{\pm\mathrm{band}}S`,
which is the PEM variance over the same band.

Random numbers come only from the :class:`numpy.random.Generator` passed in: the same
generator state gives identical samples.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vbipem.excitation import _checks
from vbipem.excitation.coherency import CoherencyModel, WavePassage
from vbipem.excitation.seismic import SEISMIC_BAND_PAPER, CloughPenzien, modulation
from vbipem.excitation.track import TrackSpectrum

__all__ = [
    "DEFAULT_N_TERMS",
    "SeismicSamples",
    "TrackSamples",
    "seismic_support_samples",
    "stationary_samples",
    "track_samples",
    "track_samples_all",
]

logger = logging.getLogger(__name__)

DEFAULT_N_TERMS: Final[int] = 2000
"""Default number of terms N of the trigonometric series."""

_MAX_TEMP_BYTES: Final[int] = 64 * 2**20
"""Size target of each temporary array of the synthesis, bytes (outputs excluded)."""

CoefficientFn = Callable[[slice, slice], NDArray[np.complex128]]


def _check_rng(rng: np.random.Generator) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    return rng


def _phasors(phase: NDArray[np.float64]) -> NDArray[np.complex128]:
    """e^{iφ} computed as cos φ + i sin φ (several times faster than complex exp)."""
    out = np.empty(phase.shape, dtype=np.complex128)
    out.real = np.cos(phase)
    out.imag = np.sin(phase)
    return out


def _frequency_grid(
    band: tuple[float, float], n_terms: int, rng: np.random.Generator
) -> tuple[NDArray[np.float64], float]:
    """Randomised frequencies ω_j = ω_l + (j + U_j)Δω (one U_j per bin) and Δω."""
    lo, hi = band
    delta = (hi - lo) / n_terms
    omega = lo + (np.arange(n_terms) + rng.random(n_terms)) * delta
    return omega, delta


def _grid_basis(
    w: NDArray[np.float64], starts: NDArray[np.float64], dt: float, n: int
) -> NDArray[np.float64]:
    """[cos; sin] of ω(s_r + mΔt), m = 0..n−1, for grid starts s_r: shape (2 n_w, n_r·n).

    Blocks of M ≈ √n points: e^{iω(s_r + (bM + m)Δt)} = e^{iω(s_r + bMΔt)} · e^{iωmΔt},
    i.e. (n_r + 1)·√n instead of n_r·n trigonometric evaluations per frequency, at the price
    of one complex product per entry (rounding ~ε).
    """
    m = math.isqrt(max(n - 1, 0)) + 1
    n_blocks = -(-n // m)
    coarse = _phasors(w[:, None, None] * (starts[None, :, None] + dt * m * np.arange(n_blocks)))
    fine = _phasors(np.multiply.outer(w, dt * np.arange(m)))
    z = (coarse[:, :, :, None] * fine[:, None, None, :]).reshape(w.size, starts.size, -1)
    out = np.empty((2, w.size, starts.size, n))
    out[0] = z.real[:, :, :n]
    out[1] = z.imag[:, :, :n]
    return out.reshape(2 * w.size, starts.size * n)


class _Points:
    """Evaluation points, cut into column ranges, with the harmonic basis of each range.

    When every row of ``t`` along its last axis is a uniform grid with one common step
    (times t_0 + nΔt, or wheel positions x_w0 + VnΔt of several wheelsets), the phasors are
    e^{iω(t_r0 + mΔt)} = e^{iω(t_r0 + m_0Δt)} · e^{iω(m − m_0)Δt} with the second factor
    from :func:`_grid_basis`; otherwise cos and sin are evaluated directly. The grid
    test allows deviations of 64 ε max|t|, the order of the rounding of ωt in the direct
    evaluation. Column ranges either hold whole rows or lie inside one row.
    """

    def __init__(self, t: NDArray[np.float64], max_cols: int) -> None:
        self.flat = t.ravel()
        size = self.flat.size
        self.row_len = 0  # 0: no uniform structure
        self.row_t0 = np.empty(0)
        self.dt = 0.0
        if t.ndim >= 1 and t.shape[-1] >= 64:
            rows = t.reshape(-1, t.shape[-1])
            n = rows.shape[1]
            dt = float(rows[0, -1] - rows[0, 0]) / (n - 1)
            tol = 64.0 * np.finfo(np.float64).eps * float(np.max(np.abs(rows)))
            if dt > 0.0 and np.max(np.abs(rows - (rows[:, :1] + dt * np.arange(n)))) <= tol:
                self.row_len, self.row_t0, self.dt = n, rows[:, 0].copy(), dt
        n = self.row_len
        if n == 0:
            self.ranges = [(c, min(c + max_cols, size)) for c in range(0, size, max_cols)]
        elif n <= max_cols:
            per = max_cols // n
            n_r = self.row_t0.size
            self.ranges = [(r * n, min(r + per, n_r) * n) for r in range(0, n_r, per)]
        else:
            self.ranges = [
                (r * n + m, r * n + min(m + max_cols, n))
                for r in range(self.row_t0.size)
                for m in range(0, n, max_cols)
            ]

    def basis(self, w: NDArray[np.float64], c0: int, c1: int) -> NDArray[np.float64]:
        """[cos(ω t); sin(ω t)] for the flat points c0..c1−1, shape (2 n_w, c1 − c0)."""
        n = self.row_len
        if n == 0:
            arg = np.multiply.outer(w, self.flat[c0:c1])
            return np.concatenate([np.cos(arg), np.sin(arg)], axis=0)
        r0, m0 = divmod(c0, n)
        if m0 == 0 and c1 - c0 >= n:  # whole rows r0 .. c1/n − 1
            return _grid_basis(w, self.row_t0[r0 : c1 // n], self.dt, n)
        # inside row r0
        return _grid_basis(w, self.row_t0[r0 : r0 + 1] + m0 * self.dt, self.dt, c1 - c0)


def _synthesise(
    omega: NDArray[np.float64],
    coefficients: CoefficientFn,
    n_samples: int,
    n_rows: int,
    t: NDArray[np.float64],
    orders: Sequence[int],
) -> NDArray[np.float64]:
    """Evaluate Σ_j Re[c_srj (iω_j)^m e^{iω_j t}] for every order m, in chunks.

    Loops (over chunks only): samples (outer; the real coefficient matrices of a chunk are
    built once), terms (normally one chunk), evaluation points (inner; one matrix product
    per chunk and order). Each temporary stays near :data:`_MAX_TEMP_BYTES`.

    Parameters
    ----------
    omega : numpy.ndarray
        Term frequencies ω_j, rad/s or rad/m, shape (N,), > 0 if an order is negative.
    coefficients : callable
        ``coefficients(samples, terms)`` → complex array (n_s_chunk, n_rows, n_terms_chunk)
        of the c_srj for the given slices.
    n_samples, n_rows : int
        Sizes of the sample and row axes.
    t : numpy.ndarray
        Evaluation points, s or m, any shape; n_t = t.size, in ``t.ravel()`` order.
    orders : sequence of int
        Derivative orders m (negative = term-by-term integrals).

    Returns
    -------
    numpy.ndarray
        Shape (len(orders), n_samples, n_rows, n_t).
    """
    n_terms, n_t, n_k = omega.size, t.size, len(orders)
    if min(orders) < 0 and np.any(omega <= 0.0):
        raise ValueError("integrals (negative orders) need a frequency band with low > 0")
    out = np.zeros((n_k, n_samples, n_rows, n_t))
    per_sample = 48 * n_rows * n_k * n_terms  # coefficient bytes of one sample, all terms
    if per_sample <= _MAX_TEMP_BYTES:
        jc, sc = n_terms, min(n_samples, _MAX_TEMP_BYTES // per_sample)
    else:
        jc, sc = max(1, _MAX_TEMP_BYTES // (48 * n_rows * n_k)), 1
    max_cols = max(1, min(_MAX_TEMP_BYTES // (32 * jc), _MAX_TEMP_BYTES // (8 * sc * n_rows)))
    points = _Points(t, max_cols)
    logger.debug(
        "synthesis: %d samples x %d rows x %d terms x %d points, orders %s; "
        "chunks of %d samples, %d terms, %d points (%s grid)",
        n_samples,
        n_rows,
        n_terms,
        n_t,
        list(orders),
        sc,
        jc,
        max_cols,
        "uniform" if points.row_len else "general",
    )
    for s0 in range(0, n_samples, sc):
        ss = slice(s0, min(s0 + sc, n_samples))
        for j0 in range(0, n_terms, jc):
            js = slice(j0, min(j0 + jc, n_terms))
            w = omega[js]
            c = coefficients(ss, js)
            ns = c.shape[0]
            mats = []
            for m in orders:
                cw = (c if m == 0 else c * (1j * w) ** m).reshape(ns * n_rows, -1)
                # Re[c e^{iωt}] = Re(c) cos(ωt) − Im(c) sin(ωt)
                mats.append(np.concatenate([cw.real, -cw.imag], axis=1))
            del c
            for c0, c1 in points.ranges:
                basis = points.basis(w, c0, c1)  # (2 jc, c1 − c0)
                for k, a in enumerate(mats):
                    out[k, ss, :, c0:c1] += (a @ basis).reshape(ns, n_rows, c1 - c0)
    return out


# -- stationary scalar processes ----------------------------------------------------------


def stationary_samples(
    psd_two_sided: Callable[[NDArray[np.float64]], ArrayLike],
    band: tuple[float, float],
    t: ArrayLike,
    n_samples: int,
    rng: np.random.Generator,
    n_terms: int = DEFAULT_N_TERMS,
) -> NDArray[np.float64]:
    """Samples of a zero-mean stationary Gaussian process from a two-sided PSD (Eq. 62).

    x(t) = Σ_j 2√(S(ω_j)Δω) cos(ω_j t + φ_j), ω_j randomised inside each bin of the band;
    E[x²] ≈ 2∫_band S dω (two-sided variance over ±band).

    Parameters
    ----------
    psd_two_sided : callable
        Vectorised two-sided PSD S(ω) (e.g. :meth:`CloughPenzien.psd`), units u² s with u
        the unit of the process, ω in rad/s.
    band : tuple of float
        ``(ω_l, ω_u)``, rad/s, 0 <= ω_l < ω_u < inf.
    t : array_like
        Times, s (any shape).
    n_samples : int
        Number of samples, >= 1.
    rng : numpy.random.Generator
        Source of the random frequencies and phases.
    n_terms : int
        Number of terms N, >= 1.

    Returns
    -------
    numpy.ndarray
        Samples, units u, shape (n_samples, *t.shape).

    Raises
    ------
    ValueError
        On an invalid band, size or non-finite ``t``; TypeError if ``rng`` is not a
        Generator.
    """
    _check_rng(rng)
    lo_hi = _checks.band("band", band)
    n_s = _checks.positive_int("n_samples", n_samples)
    n_j = _checks.positive_int("n_terms", n_terms)
    tt = _checks.finite_array("t", t)
    omega, delta = _frequency_grid(lo_hi, n_j, rng)
    s = np.asarray(psd_two_sided(omega), dtype=np.float64)
    if s.shape != omega.shape or np.any(s < 0.0) or not np.all(np.isfinite(s)):
        raise ValueError("psd_two_sided must return finite values >= 0 of the shape of omega")
    amp = 2.0 * np.sqrt(s * delta)
    phase = rng.uniform(0.0, 2.0 * math.pi, size=(n_s, n_j))

    def coefficients(ss: slice, js: slice) -> NDArray[np.complex128]:
        return (amp[js] * _phasors(phase[ss, js]))[:, None, :]

    out = _synthesise(omega, coefficients, n_s, 1, tt, [0])
    return out[0, :, 0, :].reshape((n_s, *tt.shape))


# -- seismic support motions --------------------------------------------------------------


@dataclass(frozen=True)
class SeismicSamples:
    """Ground-motion samples at the bridge supports.

    Attributes
    ----------
    t : numpy.ndarray
        Times, s, shape (n_t,).
    lags : numpy.ndarray
        Wave arrival delays τ_j of the supports, s, shape (n_b,).
    acc : numpy.ndarray
        Ground acceleration ü_sj(t) = g(t − τ_j) ü_e(t − τ_j) (Eq. 4), m/s²,
        shape (n_samples, n_b, n_t).
    vel : numpy.ndarray
        Ground velocity, m/s, same shape: g(t − τ_j) × the term-by-term integral of the
        stationary series (each harmonic / iω), the slowly-varying-modulation approximation
        of Eq. 43.
    disp : numpy.ndarray
        Ground displacement, m, same shape: g(t − τ_j) × (each harmonic / (−ω²)) (Eq. 44).
    """

    t: NDArray[np.float64]
    lags: NDArray[np.float64]
    acc: NDArray[np.float64]
    vel: NDArray[np.float64]
    disp: NDArray[np.float64]


def seismic_support_samples(
    cp: CloughPenzien,
    x_supports: ArrayLike,
    v_app: float | None,
    t: ArrayLike,
    n_samples: int,
    rng: np.random.Generator,
    band: tuple[float, float] = SEISMIC_BAND_PAPER,
    n_terms: int = DEFAULT_N_TERMS,
    tb: float = 0.5,
    tc: float = 5.5,
    c: float = 0.45,
    *,
    coherency: CoherencyModel | None = None,
    modulated: bool = True,
) -> SeismicSamples:
    r"""Artificial ground motions at the supports (Eqs. 1–4, 62; Deodatis 1996).

    The stationary part is synthesised from the pseudo-excitation vectors of the coherency
    model (:meth:`CoherencyModel.pseudo_vectors`, S = P* Pᵀ):

    .. math:: \ddot u_{e,j}(t)=\sum_{l}\sum_k 2\sqrt{\Delta\omega}\,
              \operatorname{Re}\!\left[P_{jk}(\omega_l)\,e^{\mathrm i(\omega_l t+\phi_{kl})}\right],

    which for pure wave passage (P_j = √S e^{−iωτ_j}) is exactly
    Σ_l 2√(S(ω_l)Δω) cos(ω_l(t − τ_j) + φ_l): the series of support 1 delayed by τ_j. Then
    acc_j = g(t − τ_j) ü_e,j(t) (Eq. 4). ``vel`` and ``disp`` are the term-by-term integrals
    of the series (harmonics divided by iω and −ω²) multiplied by the same g(t − τ_j): the
    slowly-varying-modulation approximation that PEM uses (Eqs. 43–44), so that MCM and PEM
    see the same input. (They are not the exact integrals of ``acc``, which would add terms
    in g′ and g″.)

    Parameters
    ----------
    cp : CloughPenzien
        Two-sided auto-PSD of the stationary acceleration, m² s⁻³.
    x_supports : array_like
        Support coordinates x_j, m, shape (n_b,), support 1 (first reached) first.
    v_app : float or None
        Apparent wave velocity V_app, m/s (> 0, ``inf`` = uniform); builds
        :class:`WavePassage`. Must be ``None`` when ``coherency`` is given.
    t : array_like
        Times since the wave reached support 1, s, shape (n_t,).
    n_samples : int
        Number of samples, >= 1.
    rng : numpy.random.Generator
        Source of the random frequencies and phases.
    band : tuple of float
        ``(ω_l, ω_u)``, rad/s, ω_l > 0. Default (0.2π, 100π) (paper case).
    n_terms : int
        Number of series terms N.
    tb, tc, c : float
        Modulation parameters of Eq. 3 (s, s, 1/s).
    coherency : CoherencyModel, optional
        Coherency model (e.g. :class:`LucoWong1986`); its :meth:`~CoherencyModel.lags`
        also delay the modulation.
    modulated : bool
        If False, g ≡ 1 (stationary motions), for tests and stationary studies.

    Returns
    -------
    SeismicSamples
        ``acc`` (m/s²), ``vel`` (m/s), ``disp`` (m), each (n_samples, n_b, n_t).

    Raises
    ------
    ValueError
        On invalid arguments, or when both or neither of ``v_app`` and ``coherency`` are
        given.
    """
    _check_rng(rng)
    model: CoherencyModel
    if coherency is not None and v_app is None:
        model = coherency
    elif coherency is None and v_app is not None:
        model = WavePassage(v_app)
    else:
        raise ValueError(
            f"give exactly one of v_app and coherency, got v_app={v_app!r}, coherency={coherency!r}"
        )
    lo, hi = _checks.band("band", band)
    if lo <= 0.0:
        raise ValueError(f"band must have low > 0 for velocities and displacements, got {band!r}")
    x = _checks.finite_1d("x_supports", x_supports)
    tt = _checks.finite_1d("t", t)
    n_s = _checks.positive_int("n_samples", n_samples)
    n_j = _checks.positive_int("n_terms", n_terms)
    lags = model.lags(x)
    env = (
        modulation(tt[None, :] - lags[:, None], tb=tb, tc=tc, c=c)
        if modulated
        else np.ones((x.size, tt.size))
    )

    omega, delta = _frequency_grid((lo, hi), n_j, rng)
    p = model.pseudo_vectors(omega, x, cp.psd(omega))  # (N, n_b, n_vec), S = P* P^T
    n_vec = p.shape[-1]
    phase = rng.uniform(0.0, 2.0 * math.pi, size=(n_s, n_vec, n_j))
    scale = 2.0 * math.sqrt(delta)

    def coefficients(ss: slice, js: slice) -> NDArray[np.complex128]:
        e = _phasors(phase[ss, :, js])  # (s, n_vec, j)
        return scale * np.einsum("jbk,skj->sbj", p[js], e)

    out = _synthesise(omega, coefficients, n_s, x.size, tt, [0, -1, -2])
    out *= env[None, None, :, :]
    logger.debug(
        "seismic samples: %d samples, %d supports, %d times, %d terms, %d pseudo vectors",
        n_s,
        x.size,
        tt.size,
        n_j,
        n_vec,
    )
    return SeismicSamples(t=tt, lags=lags, acc=out[0], vel=out[1], disp=out[2])


# -- track irregularities -----------------------------------------------------------------


@dataclass(frozen=True)
class TrackSamples:
    """Samples of one track-irregularity component along the track.

    Attributes
    ----------
    x : numpy.ndarray
        Positions, m (any shape).
    r : numpy.ndarray
        Irregularity r(x), m, shape (n_samples, *x.shape).
    r_x : numpy.ndarray
        dr/dx, –, same shape (term-by-term derivative). At constant speed V, ṙ = V r_x.
    r_xx : numpy.ndarray
        d²r/dx², 1/m, same shape. At constant speed V, r̈ = V² r_xx.
    """

    x: NDArray[np.float64]
    r: NDArray[np.float64]
    r_x: NDArray[np.float64]
    r_xx: NDArray[np.float64]


def track_samples(
    spectrum: TrackSpectrum,
    component: str,
    x: ArrayLike,
    n_samples: int,
    rng: np.random.Generator,
    band_Omega: tuple[float, float],
    n_terms: int = DEFAULT_N_TERMS,
) -> TrackSamples:
    """Samples of a track irregularity from a one-sided spatial spectrum (Eq. 62).

    r(x) = Σ_j √(2 S(Ω_j) ΔΩ) cos(Ω_j x + φ_j), Ω_j randomised inside each bin;
    E[r²] ≈ ∫_band S dΩ, E[r_x²] ≈ ∫ Ω² S dΩ, E[r_xx²] ≈ ∫ Ω⁴ S dΩ.

    Parameters
    ----------
    spectrum : TrackSpectrum
        One-sided spatial spectrum, m²/(rad/m).
    component : str
        One of ``spectrum.components``.
    x : array_like
        Positions along the track, m (any shape, e.g. (n_wheelsets, n_t) of x_w0 + V t).
    n_samples : int
        Number of samples, >= 1.
    rng : numpy.random.Generator
        Source of the random frequencies and phases.
    band_Omega : tuple of float
        ``(Ω_l, Ω_u)``, rad/m, 0 < Ω_l < Ω_u (see :func:`band_from_wavelengths`).
    n_terms : int
        Number of series terms N.

    Returns
    -------
    TrackSamples
        ``r`` (m), ``r_x`` (–), ``r_xx`` (1/m), each (n_samples, *x.shape).
    """
    _check_rng(rng)
    lo, hi = _checks.band("band_Omega", band_Omega)
    if lo <= 0.0:
        raise ValueError(f"band_Omega must have low > 0, got {band_Omega!r}")
    n_s = _checks.positive_int("n_samples", n_samples)
    n_j = _checks.positive_int("n_terms", n_terms)
    xx = _checks.finite_array("x", x)
    spectrum._check_component(component)
    big_omega, delta = _frequency_grid((lo, hi), n_j, rng)
    amp = np.sqrt(2.0 * spectrum.psd(component, big_omega) * delta)
    phase = rng.uniform(0.0, 2.0 * math.pi, size=(n_s, n_j))

    def coefficients(ss: slice, js: slice) -> NDArray[np.complex128]:
        return (amp[js] * _phasors(phase[ss, js]))[:, None, :]

    out = _synthesise(big_omega, coefficients, n_s, 1, xx, [0, 1, 2])
    shape = (n_s, *xx.shape)
    return TrackSamples(
        x=xx,
        r=out[0, :, 0].reshape(shape),
        r_x=out[1, :, 0].reshape(shape),
        r_xx=out[2, :, 0].reshape(shape),
    )


def track_samples_all(
    spectrum: TrackSpectrum,
    x: ArrayLike,
    n_samples: int,
    rng: np.random.Generator,
    band_Omega: tuple[float, float],
    n_terms: int = DEFAULT_N_TERMS,
) -> dict[str, TrackSamples]:
    """Independent samples of every component of a spectrum (see :func:`track_samples`).

    Components are drawn in the order of ``spectrum.components`` from the same generator,
    so they are mutually independent (paper §3: the three types are independent).

    Returns
    -------
    dict of str to TrackSamples
        One entry per component; arrays in m, –, 1/m, each (n_samples, *x.shape).
    """
    return {
        comp: track_samples(spectrum, comp, x, n_samples, rng, band_Omega, n_terms)
        for comp in spectrum.components
    }

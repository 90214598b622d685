r"""Coherency models of the support ground motions (Eqs. 7–9, 11–16) and their registry.

:class:`WavePassage` (the paper: fully coherent, delayed motions, closed-form pseudo vectors
P = B D Q of Eq. 16), :class:`LucoWong1986`, :class:`HarichandranVanmarcke1986` and
:class:`DerKiureghian1996` (incoherence, wave passage and site-response phase). Every model's
modulus is a positive semi-definite kernel of the separation and its phase a diagonal unitary
congruence, so S(ω) is Hermitian positive semi-definite for any support layout. The
conventions of the cross-PSD, of the wave-passage phase and of the pseudo vectors
(S = P* Pᵀ), and the eigen truncation of the incoherent models, are those of
:mod:`vbipem.excitation.spectral_matrix`, whose names this module re-exports.

:data:`COHERENCY_MODELS` is the registry behind the case key ``seismic.coherency``
(:func:`make_coherency_model`, :func:`coherency_parameters`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar, Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

import vbipem.excitation._checks as _checks
from vbipem.excitation.seismic import support_lags
from vbipem.excitation.spectral_matrix import (
    DEFAULT_EIGEN_TOLERANCE,
    CoherencyModel,
    _psd_columns,
    psd_matrix,
    retained_eigenpairs,
)

__all__ = [
    "COHERENCY_MODELS",
    "DEFAULT_EIGEN_TOLERANCE",
    "CoherencyModel",
    "DerKiureghian1996",
    "HarichandranVanmarcke1986",
    "LucoWong1986",
    "WavePassage",
    "coherency_parameters",
    "make_coherency_model",
    "psd_matrix",
    "retained_eigenpairs",
]


@dataclass(frozen=True)
class WavePassage(CoherencyModel):
    r"""Pure wave passage: fully coherent, delayed motions (Eqs. 8–16).

    .. math:: \gamma_{jk}(\omega)=e^{\mathrm i\omega(\tau_j-\tau_k)},\qquad
              \tau_j=(x_j-x_1)/V_{app}.

    Rank one: :meth:`pseudo_vectors` is the closed form P = B D Q (Eq. 16),
    P_j = √S_jj e^{−iωτ_j} (no eigendecomposition).

    Parameters
    ----------
    v_app : float
        Apparent wave velocity V_app, m/s, > 0; ``inf`` = uniform excitation.
    """

    name: ClassVar[str] = "wave_passage"
    v_app: float = math.inf

    def __post_init__(self) -> None:
        _checks.positive("v_app", self.v_app, allow_inf=True)

    def lags(self, x_supports: ArrayLike) -> NDArray[np.float64]:
        """Wave-passage lags τ_j = (x_j − x_1)/V_app, s, shape (n_b,) (Eq. 9)."""
        return support_lags(x_supports, self.v_app)

    def matrix(self, omega: ArrayLike, x_supports: ArrayLike) -> NDArray[np.complex128]:
        """γ_jk(ω) = exp[iω(τ_j − τ_k)], complex, shape (n_omega, n_b, n_b) (Eqs. 8–9)."""
        w = _checks.finite_1d("omega", omega)
        b = np.exp(-1j * w[:, None] * self.lags(x_supports)[None, :])  # Eq. 12 diagonal
        return np.conj(b)[:, :, None] * b[:, None, :]

    def pseudo_vectors(
        self,
        omega: ArrayLike,
        x_supports: ArrayLike,
        psd_values: ArrayLike,
        tol: float = DEFAULT_EIGEN_TOLERANCE,
    ) -> NDArray[np.complex128]:
        """Closed-form P(ω) = B(ω) D(ω) Q (Eq. 16), shape (n_omega, n_b, 1).

        P[ω, j, 0] = √S_jj(ω) e^{−iωτ_j}; S = P* Pᵀ (Eq. 15). ``tol`` is accepted for
        interface compatibility and ignored (rank one). Units √(m² s⁻³).
        """
        if not 0.0 <= float(tol) < 1.0:
            raise ValueError(f"tol must be in [0, 1), got {tol!r}")
        w = _checks.finite_1d("omega", omega)
        x = _checks.finite_1d("x_supports", x_supports)
        d = np.sqrt(_psd_columns(psd_values, w.size, x.size))  # Eq. 13
        b = np.exp(-1j * w[:, None] * self.lags(x)[None, :])  # Eq. 12
        return (b * d)[:, :, None]  # Q = [1 ... 1]^T (Eq. 14)


@dataclass(frozen=True)
class LucoWong1986(CoherencyModel):
    r"""Luco & Wong (1986) incoherence with wave passage.

    .. math:: \gamma_{jk}(\omega)=\exp\!\left[-\left(\frac{\gamma_c\,\omega\,d_{jk}}{V_s}
              \right)^2\right] e^{\mathrm i\omega(\tau_j-\tau_k)},\qquad d_{jk}=|x_j-x_k|.

    The modulus is a Gaussian kernel in x (positive definite), the phase a diagonal unitary
    congruence, so S(ω) is Hermitian positive semi-definite and of full rank for
    γ_c > 0: :meth:`pseudo_vectors` uses the eigendecomposition of the base class.

    Parameters
    ----------
    v_app : float
        Apparent wave velocity V_app, m/s, > 0; ``inf`` = no wave passage delay.
    gamma_c : float
        Incoherence factor γ_c, –, >= 0 (typically 0.1–0.3). 0 = pure wave passage.
    v_s : float
        Shear-wave velocity of the ground V_s, m/s, > 0.
    """

    name: ClassVar[str] = "luco_wong_1986"
    v_app: float = math.inf
    gamma_c: float = 0.2
    v_s: float = 500.0

    def __post_init__(self) -> None:
        _checks.positive("v_app", self.v_app, allow_inf=True)
        _checks.non_negative("gamma_c", self.gamma_c)
        _checks.positive("v_s", self.v_s)

    def lags(self, x_supports: ArrayLike) -> NDArray[np.float64]:
        """Wave-passage lags τ_j = (x_j − x_1)/V_app, s, shape (n_b,) (Eq. 9)."""
        return support_lags(x_supports, self.v_app)

    def matrix(self, omega: ArrayLike, x_supports: ArrayLike) -> NDArray[np.complex128]:
        """γ_jk(ω), complex, shape (n_omega, n_b, n_b)."""
        w = _checks.finite_1d("omega", omega)
        x = _checks.finite_1d("x_supports", x_supports)
        d = np.abs(x[:, None] - x[None, :])
        modulus = np.exp(-((self.gamma_c * w[:, None, None] * d[None] / self.v_s) ** 2))
        return modulus * WavePassage(self.v_app).matrix(w, x)


def _separations(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Support separations d_jk = |x_j − x_k|, m, shape (n_b, n_b)."""
    return np.asarray(np.abs(x[:, None] - x[None, :]))


@dataclass(frozen=True)
class HarichandranVanmarcke1986(CoherencyModel):
    r"""Harichandran & Vanmarcke (1986) incoherence (SMART-1 fit) with wave passage.

    .. math::
        |\gamma(d,f)| = A\exp\!\left[-\frac{2d\,(1-A+\alpha A)}{\alpha\,\theta(f)}\right]
        + (1-A)\exp\!\left[-\frac{2d\,(1-A+\alpha A)}{\theta(f)}\right],\qquad
        \theta(f) = k\left[1+(f/f_0)^b\right]^{-1/2},

    with d = |x_j − x_k| and f = |ω|/2π; the phase is the wave-passage phase
    ω(τ_j − τ_k) of :class:`WavePassage`.

    The factor (1 − A + αA) **multiplies** the distance, as in the original paper
    (J. Eng. Mech. 112(2), 1986; also Zerva 2009, Eq. 3.12). This is what makes θ(f) the
    scale of fluctuation of Vanmarcke's formulation, ∫_{−∞}^{∞} |γ(d, f)| dd = θ(f):
    the two terms integrate to θ[αA + (1 − A)]/(1 − A + αA) = θ. (At least one public code
    divides by (1 − A + αA); that breaks this identity and, for the SMART-1 values,
    shortens the correlation distance by the factor (1 − A + αA)² ≈ 0.14.)
    :meth:`scale_of_fluctuation` returns θ(f).

    The modulus is a positive mixture of exponential kernels e^{−c|d|} (positive definite
    on a line) and the phase a diagonal unitary congruence, so S(ω) is Hermitian positive
    semi-definite and, for finite k, of full rank: :meth:`pseudo_vectors` uses the
    eigendecomposition of the base class.

    Parameters
    ----------
    v_app : float
        Apparent wave velocity V_app, m/s, > 0; ``inf`` = no wave-passage delay.
    a : float
        A, weight of the short-correlation term, –, in [0, 1]. SMART-1 event 20: 0.736.
    alpha : float
        α, ratio of the two correlation distances, –, > 0. SMART-1: 0.147.
    k : float
        k, low-frequency scale of fluctuation, m, > 0; ``inf`` = fully coherent (pure
        wave passage). SMART-1: 5210 m.
    f0 : float
        f₀, corner frequency of θ(f), Hz, > 0. SMART-1: 1.09 Hz.
    b : float
        b, exponent of θ(f), –, > 0. SMART-1: 2.78.
    """

    name: ClassVar[str] = "harichandran_vanmarcke_1986"
    v_app: float = math.inf
    a: float = 0.736
    alpha: float = 0.147
    k: float = 5210.0
    f0: float = 1.09
    b: float = 2.78

    def __post_init__(self) -> None:
        _checks.positive("v_app", self.v_app, allow_inf=True)
        if not 0.0 <= float(self.a) <= 1.0:
            raise ValueError(f"a must be in [0, 1], got {self.a!r}")
        _checks.positive("alpha", self.alpha)
        _checks.positive("k", self.k, allow_inf=True)
        _checks.positive("f0", self.f0)
        _checks.positive("b", self.b)

    def lags(self, x_supports: ArrayLike) -> NDArray[np.float64]:
        """Wave-passage lags τ_j = (x_j − x_1)/V_app, s, shape (n_b,) (Eq. 9)."""
        return support_lags(x_supports, self.v_app)

    def scale_of_fluctuation(self, omega: ArrayLike) -> NDArray[np.float64]:
        """θ(f) = k [1 + (f/f₀)^b]^(−1/2) at f = |ω|/2π, m, shape (n_omega,)."""
        w = _checks.finite_1d("omega", omega)
        f = np.abs(w) / (2.0 * math.pi)
        return np.asarray(self.k / np.sqrt(1.0 + (f / self.f0) ** self.b))

    def modulus(self, omega: ArrayLike, distance: ArrayLike) -> NDArray[np.float64]:
        """|γ(d, f)|, –, shape (n_omega, *distance.shape); d in m (>= 0), ω in rad/s."""
        theta = self.scale_of_fluctuation(omega)
        d = np.asarray(distance, dtype=np.float64)
        if not np.all(np.isfinite(d)) or np.any(d < 0.0):
            raise ValueError("distance must be finite and >= 0")
        th = theta.reshape(theta.shape + (1,) * d.ndim)
        c = 2.0 * d[None] * (1.0 - self.a + self.alpha * self.a)  # θ > 0, inf when k = inf
        return np.asarray(
            self.a * np.exp(-c / (self.alpha * th)) + (1.0 - self.a) * np.exp(-c / th)
        )

    def matrix(self, omega: ArrayLike, x_supports: ArrayLike) -> NDArray[np.complex128]:
        """γ_jk(ω) = |γ(d_jk, f)| e^{iω(τ_j − τ_k)}, complex, shape (n_omega, n_b, n_b)."""
        w = _checks.finite_1d("omega", omega)
        x = _checks.finite_1d("x_supports", x_supports)
        return self.modulus(w, _separations(x)) * WavePassage(self.v_app).matrix(w, x)


SiteValue = float | tuple[float, ...]
"""A site parameter: one value for every support, or one per support (support 1 first)."""


def _site_value(name: str, value: float | Sequence[float]) -> SiteValue:
    """Check a site parameter (> 0, finite) and return it as a float or a tuple."""
    if isinstance(value, int | float | np.floating | np.integer):
        return _checks.positive(name, float(value))
    vals = tuple(float(v) for v in value)
    if not vals:
        raise ValueError(f"{name} must be a number or a non-empty list, got {value!r}")
    for i, v in enumerate(vals):
        _checks.positive(f"{name}[{i}]", v)
    return vals


@dataclass(frozen=True)
class DerKiureghian1996(CoherencyModel):
    r"""Der Kiureghian (1996) coherency: incoherence, wave passage and site response.

    .. math::
        \gamma_{jk}(\omega) = \exp\!\left[-\tfrac12\left(\frac{\alpha\,\omega\,d_{jk}}
        {v_s}\right)^{2}\right]\exp\!\left[\mathrm i\left(\theta^{w}_{jk}
        + \theta^{s}_{jk}\right)\right],

    * incoherence: d_jk = |x_j − x_k|, a constant α (the paper fits α(ω); a constant is
      the usual engineering simplification). The ½ comes from the derivation: a Gaussian
      random phase θ with standard deviation σ = αωd/v_s has E[e^{iθ}] = e^{−σ²/2}. The
      model is therefore Luco–Wong with γ_c = α/√2 (a test checks it); a source that
      writes the term without the ½ (or with (2v_s)) uses an α rescaled by √2 (or 2);
    * wave passage: θ^w_jk = −ω (x_k − x_j)/V_app = ω(τ_j − τ_k), the sign convention of
      :class:`WavePassage` (Eq. 9);
    * site response: θ^s_jk = arg[H_k(ω) H_j*(ω)] with the Kanai–Tajimi transfer function
      of each support's soil column,
      H_j(ω) = (ω_j² + 2iζ_jω_jω)/(ω_j² − ω² + 2iζ_jω_jω) (time factor e^{iωt}); with
      S_jk ∝ E[X_j* X_k] and X_j = H_j X_j^rock this is the phase of H_j* H_k. Identical
      sites give θ^s = 0 exactly. Only the phase is modelled: the auto-PSDs remain the
      case's (Clough–Penzien) spectrum at every support, i.e. |H_j| is not applied.

    The modulus is a Gaussian kernel in x (positive definite) and both phases are
    differences φ_k − φ_j (a diagonal unitary congruence), so S(ω) is Hermitian positive
    semi-definite for any sites.

    Parameters
    ----------
    v_app : float
        Apparent wave velocity V_app, m/s, > 0; ``inf`` = no wave-passage delay.
    alpha : float
        Incoherence factor α, –, >= 0. 0 = no incoherence.
    v_s : float
        Shear-wave velocity of the ground v_s, m/s, > 0.
    site_omega : float or sequence of float
        Kanai–Tajimi frequency ω_j of each support's site, rad/s, > 0; one value (every
        support) or one per support, support 1 first. Default 10 rad/s ("medium soil" of
        Der Kiureghian & Neuenhofer 1992).
    site_zeta : float or sequence of float
        Kanai–Tajimi damping ratio ζ_j, –, > 0; one value or one per support. Default 0.4.
    """

    name: ClassVar[str] = "der_kiureghian_1996"
    v_app: float = math.inf
    alpha: float = 0.2
    v_s: float = 500.0
    site_omega: SiteValue = 10.0
    site_zeta: SiteValue = 0.4

    def __post_init__(self) -> None:
        _checks.positive("v_app", self.v_app, allow_inf=True)
        _checks.non_negative("alpha", self.alpha)
        _checks.positive("v_s", self.v_s)
        object.__setattr__(self, "site_omega", _site_value("site_omega", self.site_omega))
        object.__setattr__(self, "site_zeta", _site_value("site_zeta", self.site_zeta))

    def lags(self, x_supports: ArrayLike) -> NDArray[np.float64]:
        """Wave-passage lags τ_j = (x_j − x_1)/V_app, s, shape (n_b,) (Eq. 9)."""
        return support_lags(x_supports, self.v_app)

    def _per_support(self, name: str, n_b: int) -> NDArray[np.float64]:
        value = getattr(self, name)
        if isinstance(value, tuple):
            if len(value) != n_b:
                raise ValueError(
                    f"{name} has {len(value)} values but there are {n_b} supports "
                    "(give one value, or one per support)"
                )
            return np.asarray(value, dtype=np.float64)
        return np.full(n_b, float(value))

    def site_transfer(self, omega: ArrayLike, n_supports: int) -> NDArray[np.complex128]:
        """Kanai–Tajimi transfer functions H_j(ω), –, complex, shape (n_omega, n_b).

        H_j(ω) = (ω_j² + 2iζ_jω_jω)/(ω_j² − ω² + 2iζ_jω_jω), H_j(−ω) = H_j(ω)*.
        """
        w = _checks.finite_1d("omega", omega)[:, None]
        wg = self._per_support("site_omega", n_supports)[None, :]
        zg = self._per_support("site_zeta", n_supports)[None, :]
        num = wg**2 + 2j * zg * wg * w
        return np.asarray(num / (wg**2 - w**2 + 2j * zg * wg * w))

    def site_phase(self, omega: ArrayLike, x_supports: ArrayLike) -> NDArray[np.float64]:
        """θ^s_jk(ω) = arg H_k − arg H_j, rad, shape (n_omega, n_b, n_b) (0 for same sites)."""
        x = _checks.finite_1d("x_supports", x_supports)
        phi = np.angle(self.site_transfer(omega, x.size))
        return np.asarray(phi[:, None, :] - phi[:, :, None])

    def matrix(self, omega: ArrayLike, x_supports: ArrayLike) -> NDArray[np.complex128]:
        """γ_jk(ω), complex, shape (n_omega, n_b, n_b)."""
        w = _checks.finite_1d("omega", omega)
        x = _checks.finite_1d("x_supports", x_supports)
        d = _separations(x)
        modulus = np.exp(-0.5 * (self.alpha * w[:, None, None] * d[None] / self.v_s) ** 2)
        site = np.exp(1j * self.site_phase(w, x))
        return modulus * site * WavePassage(self.v_app).matrix(w, x)


COHERENCY_MODELS: Final[dict[str, type[CoherencyModel]]] = {
    WavePassage.name: WavePassage,
    LucoWong1986.name: LucoWong1986,
    HarichandranVanmarcke1986.name: HarichandranVanmarcke1986,
    DerKiureghian1996.name: DerKiureghian1996,
}
"""Registry of coherency models by name (the case key ``seismic.coherency``)."""


def _model_class(name: str) -> type[CoherencyModel]:
    try:
        return COHERENCY_MODELS[name]
    except KeyError:
        raise ValueError(
            f"unknown coherency model {name!r}; expected one of {sorted(COHERENCY_MODELS)}"
        ) from None


def coherency_parameters(name: str) -> tuple[str, ...]:
    """Constructor parameter names of a registered model, in order (``v_app`` first).

    These are the keys accepted by :func:`make_coherency_model` and, less ``v_app``, by
    the case table ``seismic.coherency_params``.

    Parameters
    ----------
    name : str
        Key of :data:`COHERENCY_MODELS`.

    Returns
    -------
    tuple of str
        The parameter names.

    Raises
    ------
    ValueError
        If ``name`` is not registered.
    """
    cls = _model_class(name)
    return tuple(f.name for f in dataclasses.fields(cls) if f.init)  # type: ignore[arg-type]


def make_coherency_model(name: str, **params: float | Sequence[float]) -> CoherencyModel:
    """Instantiate a registered coherency model.

    Parameters
    ----------
    name : str
        Key of :data:`COHERENCY_MODELS` (``"wave_passage"``, ``"luco_wong_1986"``,
        ``"harichandran_vanmarcke_1986"``, ``"der_kiureghian_1996"``).
    **params : float or sequence of float
        Constructor arguments of the model (e.g. ``v_app`` in m/s; see
        :func:`coherency_parameters`).

    Returns
    -------
    CoherencyModel
        The model.

    Raises
    ------
    ValueError
        If ``name`` is not registered, a parameter name is not one of the model's (the
        message names it and lists the accepted ones) or a value is invalid.
    """
    cls = _model_class(name)
    accepted = coherency_parameters(name)
    unknown = [k for k in params if k not in accepted]
    if unknown:
        raise ValueError(
            f"unknown parameter(s) {unknown} for coherency model {name!r}; "
            f"accepted: {list(accepted)}"
        )
    return cls(**params)

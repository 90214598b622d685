r"""Spatial coherency of the support ground motions and their pseudo-excitation vectors.

Paper Eqs. 7–16. For supports :math:`j, k` with auto-PSDs :math:`S_{jj}, S_{kk}` the cross-PSD
is :math:`S_{jk}(\omega) = \gamma_{jk}(\omega)\sqrt{S_{jj}S_{kk}}` (Eqs. 7, 10).

Conventions (used by every function here and by the rest of vbipem)
--------------------------------------------------------------------
* **Cross-PSD**: :math:`S_{jk}(\omega)=\frac{1}{2\pi}\int R_{jk}(s)e^{-i\omega s}ds` with
  :math:`R_{jk}(s)=E[\ddot u_j(t)\,\ddot u_k(t+s)]`, i.e. :math:`S_{jk}\propto E[X_j^*X_k]`
  (the definition of :func:`scipy.signal.csd`). Two-sided in ω; Hermitian,
  :math:`S_{kj}=S_{jk}^*`.
* **Wave passage** (Eq. 9): support k lags support j by :math:`\tau_k-\tau_j`, i.e.
  :math:`\ddot u_k(t)=\ddot u_j(t-(\tau_k-\tau_j))` for pure wave passage, which gives
  :math:`S_{jk}=S\,e^{\mathrm i\omega(\tau_j-\tau_k)}` and
  :math:`\gamma_{jk}=e^{\mathrm i\theta_{jk}}`, :math:`\theta_{jk}=\omega(\tau_j-\tau_k)`.
* **Pseudo-excitation vectors** (Eqs. 15–16): :meth:`CoherencyModel.pseudo_vectors` returns
  :math:`\mathbf P(\omega)` with columns :math:`\mathbf p_k` such that

  .. math:: \mathbf S(\omega)=\sum_k \mathbf p_k^*\,\mathbf p_k^{T} = \mathbf P^*\mathbf P^T
     \quad(\text{equivalently } \mathbf P\mathbf P^H = \mathbf S^* = \mathbf S^T).

  The pseudo ground acceleration of support j for vector k is :math:`P_{jk}e^{\mathrm i\omega t}`
  and the PSD of any linear response is :math:`\tilde y^*\tilde y` summed over k. For pure
  wave passage :math:`P_j=\sqrt{S_{jj}}\,e^{-\mathrm i\omega\tau_j}` (Eq. 12 with the last
  entry :math:`e^{-\mathrm i\omega\tau_{bN}}`), i.e. the pseudo excitation of support j is
  :math:`\sqrt{S}e^{\mathrm i\omega(t-\tau_j)}`: the harmonic of support 1 delayed by τ_j.
"""

from __future__ import annotations

import logging
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar, Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from vbipem.excitation import _checks
from vbipem.excitation.seismic import modulation, support_lags

__all__ = [
    "COHERENCY_MODELS",
    "CoherencyModel",
    "LucoWong1986",
    "PseudoGroundMotion",
    "WavePassage",
    "make_coherency_model",
    "psd_matrix",
    "pseudo_ground_motion",
]

logger = logging.getLogger(__name__)


def _psd_columns(psd_values: ArrayLike, n_omega: int, n_b: int) -> NDArray[np.float64]:
    """Auto-PSDs as an (n_omega, n_b) array from shape (n_omega,) or (n_omega, n_b)."""
    s = np.asarray(psd_values, dtype=np.float64)
    if s.ndim == 1 and s.shape == (n_omega,):
        s = np.broadcast_to(s[:, None], (n_omega, n_b))
    elif s.shape != (n_omega, n_b):
        raise ValueError(
            f"psd_values must have shape ({n_omega},) or ({n_omega}, {n_b}), got {s.shape}"
        )
    if not np.all(np.isfinite(s)) or np.any(s < 0.0):
        raise ValueError("psd_values must be finite and >= 0")
    return s


class CoherencyModel(ABC):
    """Abstract coherency model γ_jk(ω) of the support ground motions (Eq. 7).

    Subclasses implement :meth:`matrix` (and :meth:`lags` when the model has a
    wave-passage delay); :meth:`pseudo_vectors` then works by eigendecomposition.
    """

    name: ClassVar[str]
    """Registry name (key of :data:`COHERENCY_MODELS`)."""

    @abstractmethod
    def matrix(self, omega: ArrayLike, x_supports: ArrayLike) -> NDArray[np.complex128]:
        """Coherency matrix γ_jk(ω) (Eq. 7).

        Parameters
        ----------
        omega : array_like
            Circular frequencies ω, rad/s, shape (n_omega,) (any sign; γ(−ω) = γ(ω)*).
        x_supports : array_like
            Support coordinates x_j, m, shape (n_b,), support 1 first.

        Returns
        -------
        numpy.ndarray
            γ_jk(ω), –, complex, shape (n_omega, n_b, n_b), Hermitian in (j, k), unit
            diagonal.
        """

    def lags(self, x_supports: ArrayLike) -> NDArray[np.float64]:
        """Wave-passage arrival delays τ_j of the supports, s (zeros without wave passage).

        These are the delays of the modulation g(t − τ_j) in Eq. 4.

        Parameters
        ----------
        x_supports : array_like
            Support coordinates x_j, m, shape (n_b,).

        Returns
        -------
        numpy.ndarray
            τ_j, s, shape (n_b,).
        """
        return np.zeros_like(_checks.finite_1d("x_supports", x_supports))

    def psd_matrix(
        self, omega: ArrayLike, x_supports: ArrayLike, psd_values: ArrayLike
    ) -> NDArray[np.complex128]:
        """PSD matrix S_jk(ω) = γ_jk(ω) √(S_jj S_kk) (Eq. 10); see :func:`psd_matrix`."""
        return psd_matrix(omega, x_supports, psd_values, self)

    def pseudo_vectors(
        self,
        omega: ArrayLike,
        x_supports: ArrayLike,
        psd_values: ArrayLike,
        tol: float = 1e-10,
    ) -> NDArray[np.complex128]:
        r"""Pseudo-excitation vectors P(ω) with S(ω) = P* Pᵀ (Eq. 15).

        Generic route: the eigendecomposition S = Σ λ_k ψ_k ψ_kᴴ (``numpy.linalg.eigh``,
        vectorised over ω); eigenpairs with λ_k > ``tol`` · trace S(ω) are kept (a variance
        criterion: the dropped variance is below ``n_b · tol`` of the total) and
        p_k = √λ_k ψ_k*, so that Σ_k p_k* p_kᵀ = S. Columns are sorted by decreasing λ_k and
        zero-padded to the largest count kept over ω.

        Parameters
        ----------
        omega : array_like
            Circular frequencies ω, rad/s, shape (n_omega,).
        x_supports : array_like
            Support coordinates x_j, m, shape (n_b,).
        psd_values : array_like
            Auto-PSD S_jj(ω) of the support accelerations, m² s⁻³ (two-sided for the
            seismic input), shape (n_omega,) (same at every support) or (n_omega, n_b).
        tol : float
            Relative eigenvalue threshold, –, in [0, 1).

        Returns
        -------
        numpy.ndarray
            P, complex, shape (n_omega, n_b, n_vec), units √(m² s⁻³). The pseudo ground
            acceleration of support j for vector k is P[ω, j, k] · e^{iωt}.

        Raises
        ------
        ValueError
            If ``tol`` is outside [0, 1) or the shapes do not agree.
        """
        if not 0.0 <= float(tol) < 1.0:
            raise ValueError(f"tol must be in [0, 1), got {tol!r}")
        s = self.psd_matrix(omega, x_supports, psd_values)
        lam, psi = np.linalg.eigh(s)  # ascending eigenvalues
        lam = lam[..., ::-1]
        psi = psi[..., ::-1]
        trace = np.trace(s, axis1=-2, axis2=-1).real
        keep = lam > float(tol) * trace[:, None]
        n_vec = max(1, int(keep.sum(axis=-1).max(initial=0)))
        lam_kept = np.where(keep, lam, 0.0)[:, :n_vec]
        p = np.sqrt(lam_kept)[:, None, :] * np.conj(psi[:, :, :n_vec])
        logger.debug("%s: %d pseudo vectors (n_b = %d)", self.name, n_vec, s.shape[-1])
        return np.ascontiguousarray(p)


def psd_matrix(
    omega: ArrayLike,
    x_supports: ArrayLike,
    psd_values: ArrayLike,
    model: CoherencyModel,
) -> NDArray[np.complex128]:
    """PSD matrix of the support ground accelerations (Eq. 10).

    S_jk(ω) = γ_jk(ω) √(S_jj(ω) S_kk(ω)), with the cross-PSD convention of this module
    (S_jk ∝ E[X_j* X_k]; for wave passage S_jk = S e^{iω(τ_j − τ_k)}).

    Parameters
    ----------
    omega : array_like
        Circular frequencies ω, rad/s, shape (n_omega,).
    x_supports : array_like
        Support coordinates x_j, m, shape (n_b,).
    psd_values : array_like
        Auto-PSDs S_jj(ω), m² s⁻³ (two-sided for seismic input), shape (n_omega,) or
        (n_omega, n_b).
    model : CoherencyModel
        The coherency model.

    Returns
    -------
    numpy.ndarray
        S(ω), m² s⁻³, complex, shape (n_omega, n_b, n_b), Hermitian positive semi-definite.
    """
    w = _checks.finite_1d("omega", omega)
    x = _checks.finite_1d("x_supports", x_supports)
    d = np.sqrt(_psd_columns(psd_values, w.size, x.size))
    return model.matrix(w, x) * (d[:, :, None] * d[:, None, :])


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
        tol: float = 1e-10,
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


COHERENCY_MODELS: Final[dict[str, type[CoherencyModel]]] = {
    WavePassage.name: WavePassage,
    LucoWong1986.name: LucoWong1986,
}
"""Registry of coherency models by name (the case key ``seismic.coherency``)."""


def make_coherency_model(name: str, **params: float) -> CoherencyModel:
    """Instantiate a registered coherency model.

    Parameters
    ----------
    name : str
        Key of :data:`COHERENCY_MODELS` (``"wave_passage"``, ``"luco_wong_1986"``).
    **params : float
        Constructor arguments of the model (e.g. ``v_app`` in m/s).

    Returns
    -------
    CoherencyModel
        The model.

    Raises
    ------
    ValueError
        If ``name`` is not registered.
    """
    try:
        cls = COHERENCY_MODELS[name]
    except KeyError:
        raise ValueError(
            f"unknown coherency model {name!r}; expected one of {sorted(COHERENCY_MODELS)}"
        ) from None
    return cls(**params)


@dataclass(frozen=True)
class PseudoGroundMotion:
    """Pseudo ground motions of the supports at one time (Eqs. 42–44).

    Attributes
    ----------
    acc : numpy.ndarray
        ü̃_j(ω, t) = g(t − τ_j) P_jk(ω) e^{iωt}, complex, (n_omega, n_b, n_vec), √(m² s⁻³).
    vel : numpy.ndarray
        acc / (iω) (Eq. 43), same shape, √(m² s⁻¹).
    disp : numpy.ndarray
        −acc / ω² (Eq. 44), same shape, √(m² s).
    """

    acc: NDArray[np.complex128]
    vel: NDArray[np.complex128]
    disp: NDArray[np.complex128]


def pseudo_ground_motion(
    pseudo: NDArray[np.complex128],
    omega: ArrayLike,
    t: float,
    lags: ArrayLike,
    tb: float = 0.5,
    tc: float = 5.5,
    c: float = 0.45,
    *,
    modulated: bool = True,
) -> PseudoGroundMotion:
    r"""Pseudo support acceleration, velocity and displacement at time t (Eqs. 42–44).

    ü̃ = G(t) P(ω) e^{iωt} with G = diag g(t − τ_j) (Eq. 5), u̇̃ = ü̃/(iω), ũ = −ü̃/ω²
    (slowly varying g). Any linear response ỹ built from them has the evolutionary PSD
    |ỹ|² summed over the pseudo vectors (Eq. 47), and since P carries the **two-sided**
    seismic PSD, σ²_y(t) = ∫_{−∞}^{∞}|ỹ|² dω = 2 ∫_{ω_l}^{ω_u} Σ_k |ỹ_k(ω, t)|² dω (Eq. 54).

    Parameters
    ----------
    pseudo : numpy.ndarray
        P(ω) from :meth:`CoherencyModel.pseudo_vectors`, complex, (n_omega, n_b, n_vec).
    omega : array_like
        Circular frequencies ω, rad/s, > 0, shape (n_omega,).
    t : float
        Time since the wave reached support 1, s.
    lags : array_like
        Arrival delays τ_j of the supports, s, shape (n_b,) (:meth:`CoherencyModel.lags`).
    tb, tc, c : float
        Modulation parameters of Eq. 3 (s, s, 1/s).
    modulated : bool
        If False, g ≡ 1.

    Returns
    -------
    PseudoGroundMotion
        ``acc``, ``vel``, ``disp``, complex, each (n_omega, n_b, n_vec).

    Raises
    ------
    ValueError
        If the shapes do not agree or some ω <= 0.
    """
    w = _checks.finite_1d("omega", omega)
    tau = _checks.finite_1d("lags", lags)
    p = np.asarray(pseudo)
    if p.ndim != 3 or p.shape[:2] != (w.size, tau.size):
        raise ValueError(f"pseudo must have shape ({w.size}, {tau.size}, n_vec), got {p.shape}")
    if np.any(w <= 0.0):
        raise ValueError("omega must be > 0 for pseudo velocities and displacements")
    g = modulation(float(t) - tau, tb=tb, tc=tc, c=c) if modulated else np.ones(tau.size)
    acc = p * (np.exp(1j * w * float(t))[:, None, None] * g[None, :, None])
    iw = (1j * w)[:, None, None]
    return PseudoGroundMotion(acc=acc, vel=acc / iw, disp=acc / iw**2)

r"""Track-irregularity spectra (paper §2.2, Eqs. 17–23).

Every spectrum here is a **one-sided spatial** PSD S(Ω) in m²/(rad/m), Ω in rad/m, with
variance :math:`\sigma^2=\int_0^\infty S(\Omega)\,d\Omega` (conventions.md "Spectra"). The
time-domain PSD seen at speed V is :func:`time_psd`, S(ω) = S(Ω = ω/V)/V (Eq. 19), one-sided
in ω (m² s), with the same variance.

New spectra (German, Chinese, …) are new :class:`TrackSpectrum` subclasses added to
:data:`TRACK_SPECTRA`; callers only use the registry, :meth:`TrackSpectrum.psd` and
:attr:`TrackSpectrum.components`.
"""

from __future__ import annotations

import logging
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar, Final, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import integrate

from vbipem.excitation import _checks

__all__ = [
    "FRA_GRADES",
    "PAPER_WAVELENGTHS_M",
    "TRACK_SPECTRA",
    "FRAGrade",
    "FRASpectrum",
    "TrackSpectrum",
    "band_from_wavelengths",
    "make_track_spectrum",
    "time_psd",
]

logger = logging.getLogger(__name__)

PAPER_WAVELENGTHS_M: Final[tuple[float, float]] = (1.11, 120.0)
"""Irregularity wavelength range of the paper case, m (paper §3)."""


class FRAGrade(NamedTuple):
    """Parameters of one FRA track grade, as tabulated (conventions.md "Spectra")."""

    a_v_cm2: float
    """Vertical roughness constant A_v, cm² rad/m."""
    a_a_cm2: float
    """Alignment roughness constant A_a, cm² rad/m."""
    omega_s: float
    """Cut-off frequency Ω_s, rad/m."""
    omega_c: float
    """Cut-off frequency Ω_c, rad/m."""


FRA_GRADES: Final[dict[int, FRAGrade]] = {
    1: FRAGrade(1.2107, 3.3634, 0.6046, 0.8245),
    2: FRAGrade(1.0181, 1.2107, 0.9308, 0.8245),
    3: FRAGrade(0.6816, 0.4128, 0.8520, 0.8245),
    4: FRAGrade(0.5376, 0.3027, 1.1312, 0.8245),
    5: FRAGrade(0.2095, 0.0762, 0.8209, 0.8245),
    6: FRAGrade(0.0339, 0.0339, 0.4380, 0.8245),
}
"""FRA grades 1–6 (A in cm² rad/m, Ω in rad/m), conventions.md "Spectra"."""

_CM2_TO_M2: Final[float] = 1e-4


class TrackSpectrum(ABC):
    """Abstract one-sided spatial track-irregularity spectrum.

    Subclasses set :attr:`name` and :attr:`components` and implement :meth:`_psd`.
    """

    name: ClassVar[str]
    """Registry name (key of :data:`TRACK_SPECTRA`, case key ``track.irregularity.spectrum``)."""
    components: ClassVar[tuple[str, ...]] = ("vertical", "alignment", "cross_level")
    """Irregularity components the spectrum defines; each is a length (m)."""

    @abstractmethod
    def _psd(self, component: str, omega_sp: NDArray[np.float64]) -> NDArray[np.float64]:
        """One-sided PSD of a validated component at Ω >= 0 (rad/m), m²/(rad/m)."""

    def _check_component(self, component: str) -> str:
        if component not in self.components:
            raise ValueError(
                f"unknown track irregularity component {component!r} for spectrum "
                f"{self.name!r}; expected one of {list(self.components)}"
            )
        return component

    def psd(self, component: str, Omega: ArrayLike) -> NDArray[np.float64]:
        """One-sided spatial PSD S(Ω) of an irregularity component.

        Parameters
        ----------
        component : str
            One of :attr:`components` (``"vertical"``, ``"alignment"``, ``"cross_level"``).
        Omega : array_like
            Spatial circular frequency Ω, rad/m, >= 0 (any shape).

        Returns
        -------
        numpy.ndarray
            S(Ω), m²/(rad/m), same shape as ``Omega``; variance = ∫_0^∞ S dΩ. Spectra with
            an Ω⁻² factor return ``inf`` at Ω = 0.

        Raises
        ------
        ValueError
            If ``component`` is unknown or ``Omega`` has negative or non-finite entries.
        """
        self._check_component(component)
        om = np.asarray(Omega, dtype=np.float64)
        if not np.all(np.isfinite(om)) or np.any(om < 0.0):
            raise ValueError(
                "Omega must be finite and >= 0 (one-sided spectrum); "
                f"got values in [{np.min(om)!r}, {np.max(om)!r}]"
            )
        return self._psd(component, om)

    def spectral_moment(
        self, component: str, Omega_band: tuple[float, float], order: int = 0
    ) -> float:
        """One-sided spectral moment ∫ Ω^order S(Ω) dΩ over a band.

        Parameters
        ----------
        component : str
            Irregularity component.
        Omega_band : tuple of float
            ``(low, high)``, rad/m, 0 <= low < high < inf.
        order : int
            Power of Ω: 0 gives the variance of r, 2 of r_x = dr/dx, 4 of r_xx.

        Returns
        -------
        float
            ∫_low^high Ω^order S(Ω) dΩ, in m² (rad/m)^order.
        """
        self._check_component(component)
        lo, hi = _checks.band("Omega_band", Omega_band)

        def integrand(om: float) -> float:
            return float(om**order * self._psd(component, np.asarray(om)))

        return float(integrate.quad(integrand, lo, hi, limit=200)[0])

    def variance(self, component: str, Omega_band: tuple[float, float]) -> float:
        """Variance of an irregularity over a spatial band, ∫_low^high S(Ω) dΩ, m².

        Parameters
        ----------
        component : str
            Irregularity component.
        Omega_band : tuple of float
            ``(low, high)``, rad/m (see :func:`band_from_wavelengths`).

        Returns
        -------
        float
            σ², m².
        """
        return self.spectral_moment(component, Omega_band, 0)

    def time_psd(self, component: str, omega: ArrayLike, speed: float) -> NDArray[np.float64]:
        """One-sided time-domain PSD at a running speed; see :func:`time_psd` (Eq. 19)."""
        return time_psd(self, component, omega, speed)


@dataclass(frozen=True)
class FRASpectrum(TrackSpectrum):
    r"""US Federal Railroad Administration track spectra, grades 1–6 (Eqs. 20–22).

    One-sided, in space (the paper's :math:`V_t` divisor is the time-domain conversion of
    Eq. 19 and belongs to :func:`time_psd`, not here). With the standard labels
    (conventions.md: the paper swaps A_v and A_a):

    .. math::

        S_v(\Omega)=\frac{kA_v\Omega_c^2}{\Omega^2(\Omega^2+\Omega_c^2)},\quad
        S_a(\Omega)=\frac{kA_a\Omega_c^2}{\Omega^2(\Omega^2+\Omega_c^2)},\quad
        S_c(\Omega)=\frac{4kA_v\Omega_c^2}{(\Omega^2+\Omega_c^2)(\Omega^2+\Omega_s^2)}.

    Cross-level is the elevation difference between the two rails (a length, m).

    Parameters
    ----------
    grade : int
        FRA track grade, 1–6 (6 is the best track). Paper case: 6.
    k : float
        Safety factor k, –, > 0. Usually 0.25.

    Raises
    ------
    ValueError
        If ``grade`` is not 1–6 or ``k <= 0``.
    """

    name: ClassVar[str] = "FRA"
    grade: int = 6
    k: float = 0.25

    def __post_init__(self) -> None:
        if isinstance(self.grade, bool) or self.grade not in FRA_GRADES:
            raise ValueError(
                f"FRA track grade must be one of {sorted(FRA_GRADES)}, got {self.grade!r}"
            )
        _checks.positive("k", self.k)

    @property
    def parameters(self) -> FRAGrade:
        """Tabulated parameters of the grade (A in cm² rad/m, Ω in rad/m)."""
        return FRA_GRADES[int(self.grade)]

    @property
    def a_v(self) -> float:
        """Vertical roughness constant A_v, m² rad/m."""
        return self.parameters.a_v_cm2 * _CM2_TO_M2

    @property
    def a_a(self) -> float:
        """Alignment roughness constant A_a, m² rad/m."""
        return self.parameters.a_a_cm2 * _CM2_TO_M2

    @property
    def omega_s(self) -> float:
        """Cut-off frequency Ω_s, rad/m."""
        return self.parameters.omega_s

    @property
    def omega_c(self) -> float:
        """Cut-off frequency Ω_c, rad/m."""
        return self.parameters.omega_c

    def _psd(self, component: str, omega_sp: NDArray[np.float64]) -> NDArray[np.float64]:
        o2 = omega_sp**2
        oc2 = self.omega_c**2
        if component == "cross_level":
            return 4.0 * self.k * self.a_v * oc2 / ((o2 + oc2) * (o2 + self.omega_s**2))
        a = self.a_v if component == "vertical" else self.a_a
        with np.errstate(divide="ignore"):
            return np.asarray(self.k * a * oc2 / (o2 * (o2 + oc2)), dtype=np.float64)


TRACK_SPECTRA: Final[dict[str, type[TrackSpectrum]]] = {FRASpectrum.name: FRASpectrum}
"""Registry of track spectra by name (the case key ``track.irregularity.spectrum``)."""


def make_track_spectrum(name: str, **params: float) -> TrackSpectrum:
    """Instantiate a registered track spectrum.

    Parameters
    ----------
    name : str
        Key of :data:`TRACK_SPECTRA` (``"FRA"``).
    **params : float
        Constructor arguments (for FRA: ``grade`` 1–6, ``k`` –).

    Returns
    -------
    TrackSpectrum
        The spectrum.

    Raises
    ------
    ValueError
        If ``name`` is not registered.
    """
    try:
        cls = TRACK_SPECTRA[name]
    except KeyError:
        raise ValueError(
            f"unknown track spectrum {name!r}; expected one of {sorted(TRACK_SPECTRA)}"
        ) from None
    return cls(**params)


def time_psd(
    spectrum: TrackSpectrum, component: str, omega: ArrayLike, speed: float
) -> NDArray[np.float64]:
    """Time-domain irregularity PSD met by a wheel at constant speed (Eqs. 17–19).

    S(ω) = S(Ω)/V with Ω = ω/V; one-sided in ω, so ∫_{VΩ₁}^{VΩ₂} S(ω) dω equals the spatial
    variance ∫_{Ω₁}^{Ω₂} S(Ω) dΩ.

    Parameters
    ----------
    spectrum : TrackSpectrum
        Spatial spectrum.
    component : str
        Irregularity component.
    omega : array_like
        Circular frequency ω, rad/s, >= 0.
    speed : float
        Running speed V, m/s, > 0.

    Returns
    -------
    numpy.ndarray
        S(ω), m² s (= m²/(rad/s)), same shape as ``omega``.

    Raises
    ------
    ValueError
        If ``speed <= 0`` or ``omega`` has negative entries.
    """
    v = _checks.positive("speed", speed)
    return spectrum.psd(component, np.asarray(omega, dtype=np.float64) / v) / v


def band_from_wavelengths(lmin: float, lmax: float) -> tuple[float, float]:
    """Spatial frequency band of a wavelength range.

    Parameters
    ----------
    lmin, lmax : float
        Shortest and longest wavelength, m, 0 < lmin < lmax.

    Returns
    -------
    tuple of float
        (2π/lmax, 2π/lmin), rad/m.

    Raises
    ------
    ValueError
        If the wavelengths are not positive and finite or ``lmin >= lmax``.
    """
    lo = _checks.positive("lmin", lmin)
    hi = _checks.positive("lmax", lmax)
    if lo >= hi:
        raise ValueError(f"lmin must be < lmax, got lmin={lmin!r}, lmax={lmax!r}")
    return (2.0 * math.pi / hi, 2.0 * math.pi / lo)

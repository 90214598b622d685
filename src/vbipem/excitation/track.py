r"""Track-irregularity spectra (paper §2.2, Eqs. 17–23, and spectra beyond the paper).

Every spectrum here is a **one-sided spatial** PSD S(Ω) in m²/(rad/m), Ω in rad/m, with
variance :math:`\sigma^2=\int_0^\infty S(\Omega)\,d\Omega` (decisions.md D-2, D-301). The
time-domain PSD seen at speed V is :func:`time_psd`, S(ω) = S(Ω = ω/V)/V (Eq. 19), one-sided
in ω (m² s), with the same variance.

Registered spectra (:data:`TRACK_SPECTRA`, case key ``track.irregularity.spectrum``):

- ``"FRA"``: :class:`FRASpectrum`, US FRA grades 1–6 (the paper's);
- ``"german_low"``, ``"german_high"``: :class:`GermanLowSpectrum`,
  :class:`GermanHighSpectrum`, the German low/high-disturbance spectra;
- ``"china_ballastless"``: :class:`ChineseBallastlessSpectrum`, TB/T 3352-2014.

Every component is a length (m): cross-level is the elevation difference between the rails
(source spectra stated as a cross-level *angle* are converted), gauge the deviation of the
track gauge. New spectra are new :class:`TrackSpectrum` subclasses added to
:data:`TRACK_SPECTRA`; callers only use the registry, :meth:`TrackSpectrum.psd` and
:attr:`TrackSpectrum.components`.
"""

from __future__ import annotations

import logging
import math
from abc import ABC, abstractmethod
from dataclasses import InitVar, dataclass
from typing import ClassVar, Final, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import integrate

import vbipem.excitation._checks as _checks

__all__ = [
    "CHINA_BALLASTLESS_SEGMENTS",
    "FRA_GRADES",
    "GERMAN_HALF_CONTACT_DISTANCE_M",
    "GERMAN_LEVELS",
    "GERMAN_OMEGA_C",
    "GERMAN_OMEGA_R",
    "GERMAN_OMEGA_S",
    "PAPER_WAVELENGTHS_M",
    "TRACK_SPECTRA",
    "ChineseBallastlessSpectrum",
    "FRAGrade",
    "FRASpectrum",
    "GermanHighSpectrum",
    "GermanLevel",
    "GermanLowSpectrum",
    "GermanSpectrum",
    "PowerLawSegments",
    "TrackSpectrum",
    "band_from_wavelengths",
    "make_track_spectrum",
    "time_psd",
]

logger = logging.getLogger(__name__)

PAPER_WAVELENGTHS_M: Final[tuple[float, float]] = (1.11, 120.0)
"""Irregularity wavelength range of the paper case, m (paper §3)."""


class FRAGrade(NamedTuple):
    """Parameters of one FRA track grade of Eqs. 20–22, as tabulated."""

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
"""FRA grades 1–6 of Eqs. 20–22 (A in cm² rad/m, Ω in rad/m)."""

_CM2_TO_M2: Final[float] = 1e-4


class TrackSpectrum(ABC):
    """Abstract one-sided spatial track-irregularity spectrum.

    Subclasses set :attr:`name` and :attr:`components` and implement :meth:`_psd`.
    """

    name: ClassVar[str]
    """Registry name (key of :data:`TRACK_SPECTRA`, case key ``track.irregularity.spectrum``)."""
    components: ClassVar[tuple[str, ...]] = ("vertical", "alignment", "cross_level")
    """Irregularity components the spectrum defines; each is a length (m)."""
    standard_wavelengths_m: ClassVar[tuple[float, float] | None] = None
    """Wavelength band, m, over which the source states the spectrum (``None``: not stated
    here). Informative only: the band of an analysis is the case key
    ``track.irregularity.wavelength_m``."""

    @abstractmethod
    def _psd(self, component: str, omega_sp: NDArray[np.float64]) -> NDArray[np.float64]:
        """One-sided PSD of a validated component at Ω >= 0 (rad/m), m²/(rad/m)."""

    def _breakpoints(self, component: str) -> tuple[float, ...]:
        """Ω (rad/m) where S or its slope is not smooth, for the quadrature; none here."""
        return ()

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

        # epsabs = 0: variances are ~1e-7 m², far below quad's default epsabs (1.5e-8), which
        # let it stop 5e-4 (relative) short on the piecewise spectra; breaks as ``points``.
        kinks = [p for p in self._breakpoints(component) if lo < p < hi]
        res = integrate.quad(
            integrand, lo, hi, points=kinks or None, limit=200, epsabs=0.0, epsrel=1e-10
        )
        return float(res[0])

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
    (the paper's Eqs. 20–21 swap the labels A_v and A_a):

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


@dataclass(frozen=True)
class _TabulatedSpectrum(TrackSpectrum):
    """Base of spectra fixed by a published table (no parameters of their own).

    Parameters
    ----------
    grade : int, optional
        FRA-only case key ``track.irregularity.grade``; accepted so that every registered
        spectrum can be built from the same case keys, and ignored.
    k : float, optional
        FRA-only case key ``track.irregularity.k``; accepted and ignored (it does **not**
        scale these spectra).
    """

    grade: InitVar[int | None] = None
    k: InitVar[float | None] = None

    def __post_init__(self, grade: int | None, k: float | None) -> None:
        if grade is not None or k is not None:
            logger.debug(
                "track spectrum %r ignores the FRA-only keys grade=%r, k=%r",
                self.name,
                grade,
                k,
            )


class GermanLevel(NamedTuple):
    """Roughness constants of one German spectrum level (low or high disturbance)."""

    a_v: float
    """Vertical roughness constant A_v, m² rad/m."""
    a_a: float
    """Alignment roughness constant A_a, m² rad/m."""
    a_g: float
    """Gauge roughness constant A_g, m² rad/m."""


GERMAN_LEVELS: Final[dict[str, GermanLevel]] = {
    "low": GermanLevel(4.032e-7, 2.119e-7, 5.32e-8),
    "high": GermanLevel(1.080e-6, 6.125e-7, 1.032e-7),
}
"""German low- and high-disturbance roughness constants, m² rad/m (decisions.md D-300)."""

GERMAN_OMEGA_C: Final[float] = 0.8246
"""Cut-off frequency Ω_c of the German spectra, rad/m."""
GERMAN_OMEGA_R: Final[float] = 0.0206
"""Cut-off frequency Ω_r of the German spectra, rad/m."""
GERMAN_OMEGA_S: Final[float] = 0.438
"""Cut-off frequency Ω_s of the German spectra, rad/m."""
GERMAN_HALF_CONTACT_DISTANCE_M: Final[float] = 0.75
"""Half distance b between the wheel–rail contact points used by the German spectra, m."""


@dataclass(frozen=True)
class GermanSpectrum(_TabulatedSpectrum):
    r"""German low/high-disturbance track spectra (decisions.md D-300 to D-302).

    One-sided, spatial, Ω in rad/m, A in m² rad/m (:data:`GERMAN_LEVELS`):

    .. math::

        S_v=\frac{A_v\Omega_c^2}{(\Omega^2+\Omega_r^2)(\Omega^2+\Omega_c^2)},\quad
        S_a=\frac{A_a\Omega_c^2}{(\Omega^2+\Omega_r^2)(\Omega^2+\Omega_c^2)},

    .. math::

        S_c=(2b)^2\,\frac{(A_v/b^2)\,\Omega_c^2\Omega^2}
            {(\Omega^2+\Omega_r^2)(\Omega^2+\Omega_c^2)(\Omega^2+\Omega_s^2)},\quad
        S_g=\frac{A_g\Omega_c^2\Omega^2}
            {(\Omega^2+\Omega_r^2)(\Omega^2+\Omega_c^2)(\Omega^2+\Omega_s^2)}.

    The source states cross-level as a roll-**angle** PSD, (A_v/b²)(…) in 1/(rad/m); vbipem's
    ``cross_level`` is the elevation difference between the rails (a length, the engine
    divides it by the gauge), so the angle PSD is multiplied by (2b)², b = 0.75 m
    (:data:`GERMAN_HALF_CONTACT_DISTANCE_M`), i.e. S_c = 4 A_v Ω_c² Ω² / (…), m²/(rad/m).
    ``gauge`` is defined for stand-alone use (samples, statistics); the coupled model has no
    gauge DOF and the case file does not accept it as a component. Usual band: wavelengths
    1–80 m (:attr:`standard_wavelengths_m`).

    Not instantiated itself: use :class:`GermanLowSpectrum` or :class:`GermanHighSpectrum`.
    """

    level: ClassVar[str]
    """Key of :data:`GERMAN_LEVELS` (``"low"`` or ``"high"``)."""
    components: ClassVar[tuple[str, ...]] = ("vertical", "alignment", "cross_level", "gauge")
    standard_wavelengths_m: ClassVar[tuple[float, float] | None] = (1.0, 80.0)

    def __post_init__(self, grade: int | None, k: float | None) -> None:
        if getattr(type(self), "level", None) not in GERMAN_LEVELS:
            raise TypeError(
                "GermanSpectrum is abstract; use GermanLowSpectrum or GermanHighSpectrum"
            )
        super().__post_init__(grade, k)

    @property
    def parameters(self) -> GermanLevel:
        """Roughness constants of the level, m² rad/m."""
        return GERMAN_LEVELS[self.level]

    def _psd(self, component: str, omega_sp: NDArray[np.float64]) -> NDArray[np.float64]:
        p = self.parameters
        o2 = omega_sp**2
        oc2 = GERMAN_OMEGA_C**2
        base = oc2 / ((o2 + GERMAN_OMEGA_R**2) * (o2 + oc2))
        if component == "vertical":
            return np.asarray(p.a_v * base, dtype=np.float64)
        if component == "alignment":
            return np.asarray(p.a_a * base, dtype=np.float64)
        high_pass = base * o2 / (o2 + GERMAN_OMEGA_S**2)
        if component == "cross_level":
            b = GERMAN_HALF_CONTACT_DISTANCE_M
            angle_psd = (p.a_v / b**2) * high_pass  # roll angle, 1/(rad/m)
            return np.asarray((2.0 * b) ** 2 * angle_psd, dtype=np.float64)
        return np.asarray(p.a_g * high_pass, dtype=np.float64)


@dataclass(frozen=True)
class GermanLowSpectrum(GermanSpectrum):
    """German low-disturbance spectrum (high-speed lines); see :class:`GermanSpectrum`."""

    name: ClassVar[str] = "german_low"
    level: ClassVar[str] = "low"


@dataclass(frozen=True)
class GermanHighSpectrum(GermanSpectrum):
    """German high-disturbance spectrum; see :class:`GermanSpectrum`."""

    name: ClassVar[str] = "german_high"
    level: ClassVar[str] = "high"


class PowerLawSegments(NamedTuple):
    """Piecewise power law S(f) = A_i / f^{n_i} between breakpoints (TB/T 3352-2014)."""

    breakpoints: tuple[float, ...]
    """Spatial frequencies f separating the segments, 1/m, increasing."""
    a: tuple[float, ...]
    """Coefficient A_i of each segment (one more than breakpoints), mm²/(1/m) · (1/m)^{n_i}."""
    n: tuple[float, ...]
    """Exponent n_i of each segment, –."""


CHINA_BALLASTLESS_SEGMENTS: Final[dict[str, PowerLawSegments]] = {
    "vertical": PowerLawSegments(
        (0.0187, 0.0474, 0.1533),
        (1.0544e-5, 3.5588e-3, 1.9784e-2, 3.9488e-4),
        (3.3891, 1.9271, 1.3643, 3.4516),
    ),
    "alignment": PowerLawSegments(
        (0.0450, 0.1234), (3.9513e-3, 1.1047e-2, 7.5633e-4), (1.8670, 1.5354, 2.8171)
    ),
    "cross_level": PowerLawSegments(
        (0.0258, 0.1163), (3.6148e-3, 4.3685e-2, 4.5867e-3), (1.7278, 1.0461, 2.0939)
    ),
    "gauge": PowerLawSegments(
        (0.1090, 0.2938), (5.4978e-2, 5.0701e-3, 1.8778e-4), (0.8282, 1.9037, 4.5948)
    ),
}
"""TB/T 3352-2014 ballastless-track spectrum: S(f) = A/fⁿ, f in 1/m, S in mm²/(1/m),
one-sided, as the standard states it (decisions.md D-303, D-304)."""

_MM2_PER_CYCLE_TO_M2_PER_RAD: Final[float] = 1e-6 / (2.0 * math.pi)
"""S(Ω) [m²/(rad/m)] = S(f) [mm²/(1/m)] × 1e-6 / (2π), with f = Ω/(2π)."""


@dataclass(frozen=True)
class ChineseBallastlessSpectrum(_TabulatedSpectrum):
    r"""Chinese ballastless-track spectrum of high-speed lines, TB/T 3352-2014.

    The standard gives a one-sided PSD in cycles per metre, piecewise power law

    .. math:: S(f)=\frac{A_i}{f^{\,n_i}},\qquad f_{i-1}\le f<f_i,

    f in 1/m, S in mm²/(1/m) (:data:`CHINA_BALLASTLESS_SEGMENTS`). vbipem's one-sided
    spatial PSD in Ω = 2πf follows from S(Ω) dΩ = S(f) df:

    .. math:: S(\Omega)=\frac{10^{-6}}{2\pi}\,S\!\left(f=\frac{\Omega}{2\pi}\right)
              \quad\text{m}^2/(\text{rad/m}).

    Cross-level in the standard is already the elevation difference between the rails (mm),
    so no angle conversion is needed. The standard's band is f = 0.005–0.5 1/m
    (wavelengths 2–200 m, :attr:`standard_wavelengths_m`); outside it the end segments are
    extrapolated (S → ∞ as Ω → 0), and the case key ``track.irregularity.wavelength_m``
    sets the band actually used. ``gauge`` is defined for stand-alone use; the coupled model
    has no gauge DOF and the case file does not accept it as a component.
    """

    name: ClassVar[str] = "china_ballastless"
    components: ClassVar[tuple[str, ...]] = ("vertical", "alignment", "cross_level", "gauge")
    standard_wavelengths_m: ClassVar[tuple[float, float] | None] = (2.0, 200.0)

    def _breakpoints(self, component: str) -> tuple[float, ...]:
        """Segment breakpoints Ω = 2πf_i, rad/m."""
        return tuple(2.0 * math.pi * f for f in CHINA_BALLASTLESS_SEGMENTS[component].breakpoints)

    def _psd(self, component: str, omega_sp: NDArray[np.float64]) -> NDArray[np.float64]:
        seg = CHINA_BALLASTLESS_SEGMENTS[component]
        f = omega_sp / (2.0 * math.pi)
        i = np.searchsorted(np.asarray(seg.breakpoints), f, side="right")
        a = np.asarray(seg.a)[i]
        n = np.asarray(seg.n)[i]
        with np.errstate(divide="ignore"):
            s_f = a * f ** (-n)  # mm²/(1/m); inf at f = 0
        return np.asarray(s_f * _MM2_PER_CYCLE_TO_M2_PER_RAD, dtype=np.float64)


TRACK_SPECTRA: Final[dict[str, type[TrackSpectrum]]] = {
    cls.name: cls
    for cls in (FRASpectrum, GermanLowSpectrum, GermanHighSpectrum, ChineseBallastlessSpectrum)
}
"""Registry of track spectra by name (the case key ``track.irregularity.spectrum``)."""


def make_track_spectrum(name: str, **params: float) -> TrackSpectrum:
    """Instantiate a registered track spectrum.

    Parameters
    ----------
    name : str
        Key of :data:`TRACK_SPECTRA` (``"FRA"``, ``"german_low"``, ``"german_high"``,
        ``"china_ballastless"``).
    **params : float
        Constructor arguments (for FRA: ``grade`` 1–6, ``k`` –; the tabulated spectra take
        none and ignore ``grade`` and ``k``).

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

r"""Linear wheel–rail creep: the Hertz contact ellipse, Kalker's linear coefficients, the
creep forces of a wheelset and the lateral stability (hunting) of a wheelset and of a car.

The lateral and yaw motion of a wheelset relative to the rail, y and ψ, at speed V, give the
creepages (Kalker's linear theory; the wheelset model of Wickens and of Garg & Dukkipati,
*Dynamics of Railway Vehicle Systems*, 1984, ch. 5–6), left wheel at y = +b₀:

.. math::

    \xi_{x,L/R} = \mp\Big(\frac{b_0\dot\psi}{V} + \frac{\lambda_e\,y}{r_0}\Big),\qquad
    \xi_y = \frac{\dot y}{V} - \psi,\qquad \varphi = \frac{\dot\psi}{V},

with r₀ the rolling radius and λ_e the equivalent conicity (cone on knife-edge rails: the
rolling radii are r₀ ± λ_e y). Kalker's linear law on each wheel, ``F_x = −f₁₁ ξ_x``,
``F_y = −f₂₂ ξ_y − f₂₃ φ``, ``M_z = f₂₃ ξ_y − f₃₃ φ``, summed over both wheels, gives

.. math::

    F_y &= -2f_{22}\Big(\frac{\dot y}{V}-\psi\Big) - 2f_{23}\frac{\dot\psi}{V} - k_{gy}\,y,\\
    M_z &= -2f_{11}b_0\Big(\frac{b_0\dot\psi}{V}+\frac{\lambda_e y}{r_0}\Big)
          + 2f_{23}\Big(\frac{\dot y}{V}-\psi\Big) - 2f_{33}\frac{\dot\psi}{V} - k_{g\psi}\,\psi,

i.e. ``[F_y, M_z] = −C_c [ẏ, ψ̇] − K_c [y, ψ]`` (:func:`wheelset_creep_matrices`). The
gravitational stiffnesses of a cone on knife-edge rails, to first order: the wheelset rolls
by λ_e y / b₀ and tilts the two normal forces (each W/2, inclined by ±λ_e), so
``k_gy = W λ_e / b₀``; a yaw ψ turns their lateral components ∓λ_e W/2 at y = ±b₀ into a
moment ``−W λ_e b₀ ψ``, so ``k_gψ = −W λ_e b₀`` (docs/decisions.md D-202).

Coefficients: ``f₁₁ = G a b C₁₁``, ``f₂₂ = G a b C₂₂``, ``f₂₃ = G (ab)^{3/2} C₂₃``,
``f₃₃ = G (ab)² C₃₃`` (G the shear modulus of wheel and rail steel, a the semi-axis of the
contact ellipse in the rolling direction, b the lateral one), C_ij from Kalker's table
(J. J. Kalker, *On the rolling contact of two elastic bodies in the presence of dry
friction*, thesis, Delft 1967; reproduced in Kalker, *Three-dimensional elastic bodies in
rolling contact*, Kluwer 1990, and in Garg & Dukkipati 1984) as a function of a/b and
Poisson's ratio; a and b from Hertz's theory (K. L. Johnson, *Contact Mechanics*, 1985,
§4.2, Eqs. 4.39–4.41) with the exact elliptic integrals.

The free wheelset's kinematic (Klingel) oscillation, the limit of infinite creep
coefficients, has the wavelength ``L_k = 2π √(r₀ b₀ / λ_e)`` (Klingel 1883): a closed form the
eigenvalues of :func:`wheelset_state_matrix` are tested against (tests/test_creep.py).

Units: SI (m, N, rad, s).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.special
from numpy.typing import ArrayLike, NDArray

from vbipem.config import Case, VehicleParams
from vbipem.vehicle.car import build_car, yaw_assembly
from vbipem.vehicle.rigid import Assembly

__all__ = [
    "KALKER_TABLE",
    "CarLateralModel",
    "CreepCoefficients",
    "WheelRailProfile",
    "car_lateral_model",
    "case_critical_speeds",
    "coefficients_of_case",
    "creep_coefficients",
    "critical_speed",
    "hertz_ellipse",
    "kalker_coefficients",
    "kinematic_wavelength",
    "poisson_interpolation",
    "profile_of_case",
    "wheelset_creep_matrices",
    "wheelset_state_matrix",
]

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

# Kalker's linear creep coefficients (thesis 1967, Table; Kalker 1990).
# Rows: the ratio of the semi-axes, first a/b = 0.1 … 1.0 (a the semi-axis in the rolling
# direction), then b/a = 0.9 … 0.1 (a/b > 1). Columns: C11, C22, C23, C33, each for
# Poisson's ratio 0, 0.25, 0.5.
_KALKER_ROWS: tuple[tuple[float, ...], ...] = (
    # g    C11(0, .25, .5)     C22(0, .25, .5)     C23(0, .25, .5)       C33(0, .25, .5)
    (0.1, 2.51, 3.31, 4.85, 2.51, 2.52, 2.53, 0.334, 0.473, 0.731, 6.42, 8.28, 11.7),
    (0.2, 2.59, 3.37, 4.81, 2.59, 2.63, 2.66, 0.483, 0.603, 0.809, 3.46, 4.27, 5.66),
    (0.3, 2.68, 3.44, 4.80, 2.68, 2.75, 2.81, 0.607, 0.715, 0.889, 2.49, 2.96, 3.72),
    (0.4, 2.78, 3.53, 4.82, 2.78, 2.88, 2.98, 0.720, 0.823, 0.977, 2.02, 2.32, 2.77),
    (0.5, 2.88, 3.62, 4.83, 2.88, 3.01, 3.14, 0.827, 0.929, 1.07, 1.74, 1.93, 2.22),
    (0.6, 2.98, 3.72, 4.91, 2.98, 3.14, 3.31, 0.930, 1.03, 1.18, 1.56, 1.68, 1.86),
    (0.7, 3.09, 3.81, 4.97, 3.09, 3.28, 3.48, 1.03, 1.14, 1.29, 1.43, 1.50, 1.60),
    (0.8, 3.19, 3.91, 5.05, 3.19, 3.41, 3.65, 1.13, 1.25, 1.40, 1.33, 1.36, 1.42),
    (0.9, 3.29, 4.01, 5.12, 3.29, 3.54, 3.82, 1.23, 1.36, 1.51, 1.26, 1.26, 1.27),
    (1.0, 3.40, 4.12, 5.20, 3.40, 3.67, 3.98, 1.33, 1.47, 1.63, 1.19, 1.17, 1.16),
    (1 / 0.9, 3.51, 4.22, 5.30, 3.51, 3.81, 4.16, 1.44, 1.59, 1.77, 1.12, 1.08, 1.04),
    (1 / 0.8, 3.65, 4.36, 5.42, 3.65, 3.99, 4.39, 1.58, 1.75, 1.94, 1.05, 1.01, 0.954),
    (1 / 0.7, 3.82, 4.54, 5.58, 3.82, 4.21, 4.67, 1.76, 1.95, 2.18, 0.976, 0.942, 0.868),
    (1 / 0.6, 4.06, 4.78, 5.80, 4.06, 4.50, 5.04, 2.01, 2.23, 2.50, 0.910, 0.876, 0.785),
    (1 / 0.5, 4.37, 5.10, 6.11, 4.37, 4.90, 5.56, 2.35, 2.62, 2.96, 0.850, 0.819, 0.712),
    (1 / 0.4, 4.84, 5.57, 6.57, 4.84, 5.48, 6.31, 2.88, 3.24, 3.70, 0.800, 0.773, 0.651),
    (1 / 0.3, 5.57, 6.34, 7.34, 5.57, 6.40, 7.51, 3.79, 4.32, 5.01, 0.762, 0.737, 0.602),
    (1 / 0.2, 6.96, 7.78, 8.82, 6.96, 8.14, 9.79, 5.72, 6.63, 7.89, 0.731, 0.710, 0.570),
    (1 / 0.1, 10.7, 11.7, 12.9, 10.7, 12.8, 16.0, 12.2, 14.6, 18.0, 0.726, 0.705, 0.556),
)
KALKER_TABLE: FloatArray = np.array(_KALKER_ROWS, dtype=np.float64)
"""Kalker's table, shape (19, 13): column 0 the ratio a/b, then C₁₁, C₂₂, C₂₃, C₃₃ each for
Poisson's ratio 0, 0.25, 0.5 (dimensionless)."""
KALKER_TABLE.setflags(write=False)


def kalker_coefficients(a_over_b: float, poisson: float) -> tuple[float, float, float, float]:
    """Kalker's C₁₁, C₂₂, C₂₃, C₃₃ for the ellipse ratio ``a_over_b`` (a in the rolling
    direction) and Poisson's ratio ``poisson``: linear in the table's own argument (a/b up
    to 1, b/a beyond), then :func:`poisson_interpolation` between the table's ν = 0, ¼, ½.

    Raises
    ------
    ValueError
        If a/b is outside the table's 0.1 … 10 or Poisson's ratio outside 0 … 0.5.
    """
    g = float(a_over_b)
    if not 0.1 <= g <= 10.0:
        raise ValueError(f"a/b = {g:.4g} is outside Kalker's table (0.1 to 10)")
    if not 0.0 <= poisson <= 0.5:
        raise ValueError(f"Poisson's ratio {poisson} is outside Kalker's table (0 to 0.5)")
    ratio = KALKER_TABLE[:, 0]
    # the table's argument: a/b on the first half, 2 - b/a on the second (monotone, 1 at 1)
    arg = np.where(ratio <= 1.0, ratio, 2.0 - 1.0 / ratio)
    x = g if g <= 1.0 else 2.0 - 1.0 / g
    out = []
    for j in range(4):
        cols = KALKER_TABLE[:, 1 + 3 * j : 4 + 3 * j]
        at_g = np.array([np.interp(x, arg, cols[:, k]) for k in range(3)])
        out.append(poisson_interpolation(poisson, at_g))
    return out[0], out[1], out[2], out[3]


def poisson_interpolation(poisson: float, at_nodes: ArrayLike) -> float:
    """A Kalker coefficient at Poisson's ratio ``poisson`` from its values at ν = 0, ¼, ½:
    the parabola through the reciprocals 1/C (Lagrange), then inverted.

    The reciprocal is the quantity that varies simply with ν: the narrow-ellipse limits
    C₁₁ → π²/(4(1−ν)) and C₃₃ → π²/(16(1−ν)g) make 1/C linear in ν, which the parabola
    reproduces exactly and linear interpolation in C does not (2.6 % high at ν = 0.3 there);
    Kalker's CONTACT program interpolates the same way (docs/decisions.md D-208).
    """
    c0, c1, c2 = (float(v) for v in np.asarray(at_nodes, dtype=float))
    nu = float(poisson)
    inv = (
        8.0 * (nu - 0.25) * (nu - 0.5) / c0
        - 16.0 * nu * (nu - 0.5) / c1
        + 8.0 * nu * (nu - 0.25) / c2
    )
    return 1.0 / inv


def hertz_ellipse(
    normal_load_n: float,
    curvature_x: float,
    curvature_y: float,
    young_modulus_pa: float,
    poisson: float,
) -> tuple[float, float]:
    r"""Semi-axes of the Hertz contact ellipse of two bodies of one elastic material.

    Parameters
    ----------
    normal_load_n : float
        Normal load P, N (> 0).
    curvature_x, curvature_y : float
        Sums of the principal curvatures of the two surfaces in the rolling (x) and the lateral
        (y) direction, 1/m (> 0; e.g. 1/r₀ and 1/R_rail + 1/R_wheel).
    young_modulus_pa, poisson : float
        Young's modulus E (Pa) and Poisson's ratio ν of both bodies.

    Returns
    -------
    a, b : float
        Semi-axes along x and y, m. With A = curvature/2 the smaller and B the larger
        relative curvature and e² = 1 − (minor/major)² (Johnson 1985, Eqs. 4.39–4.41):
        ``B/A = [(1/(1−e²)) E(e) − K(e)] / [K(e) − E(e)]`` and
        ``major³ = 3 P (K − E) / (2π E* e² A)``, 1/E* = 2(1 − ν²)/E; the circle (A = B)
        gives Hertz's ``a³ = 3 P R / (4 E*)``.
    """
    if not (normal_load_n > 0 and curvature_x > 0 and curvature_y > 0):
        raise ValueError("normal load and curvatures must be > 0")
    e_star = young_modulus_pa / (2.0 * (1.0 - poisson**2))
    A, B = 0.5 * min(curvature_x, curvature_y), 0.5 * max(curvature_x, curvature_y)
    rho = B / A
    if rho - 1.0 < 1e-12:
        major = (3.0 * normal_load_n / (8.0 * e_star * A)) ** (1.0 / 3.0)
        return major, major

    def ratio(m: float) -> float:  # m = e²
        K, E = scipy.special.ellipk(m), scipy.special.ellipe(m)
        return float((E / (1.0 - m) - K) / (K - E) - rho)

    m = scipy.optimize.brentq(ratio, 1e-12, 1.0 - 1e-15, xtol=1e-15, rtol=1e-13)
    K, E = scipy.special.ellipk(m), scipy.special.ellipe(m)
    major = (3.0 * normal_load_n * (K - E) / (2.0 * math.pi * e_star * m * A)) ** (1.0 / 3.0)
    minor = major * math.sqrt(1.0 - m)
    # the major axis lies along the direction of the smaller curvature
    return (major, minor) if curvature_x <= curvature_y else (minor, major)


@dataclass(frozen=True)
class WheelRailProfile:
    """Wheel and rail data of the linear creep model (defaults: docs/decisions.md D-201).

    Attributes
    ----------
    rolling_radius_m : float
        Nominal rolling radius r₀ (new 860 mm wheel of a high-speed EMU), m.
    half_contact_distance_m : float
        Half the lateral distance b₀ between the two contact points, m (the paper's gauge
        1.506 m between contact points / 2).
    conicity : float
        Equivalent conicity λ_e (dimensionless).
    rail_head_radius_m : float
        Transverse radius of the rail head at the contact (60 kg rail crown, 300 mm), m.
    wheel_profile_radius_m : float
        Transverse radius of the wheel tread at the contact, m; ``inf`` for a conical tread,
        negative for a concave (worn) one.
    young_modulus_pa, poisson : float
        Steel of wheel and rail, Pa and dimensionless.
    """

    rolling_radius_m: float = 0.43
    half_contact_distance_m: float = 0.753
    conicity: float = 0.05
    rail_head_radius_m: float = 0.3
    wheel_profile_radius_m: float = math.inf
    young_modulus_pa: float = 2.1e11
    poisson: float = 0.3

    def __post_init__(self) -> None:
        for name in ("rolling_radius_m", "half_contact_distance_m", "conicity"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not (self.young_modulus_pa > 0 and 0 <= self.poisson <= 0.5):
            raise ValueError("young_modulus_pa must be > 0 and poisson in [0, 0.5]")
        if not self.lateral_curvature_m > 0:
            raise ValueError("the rail and wheel transverse radii give no convex contact")

    @property
    def shear_modulus_pa(self) -> float:
        """G = E / (2 (1 + ν)), Pa."""
        return self.young_modulus_pa / (2.0 * (1.0 + self.poisson))

    @property
    def lateral_curvature_m(self) -> float:
        """1/R_rail + 1/R_wheel, the lateral curvature sum, 1/m."""
        return 1.0 / self.rail_head_radius_m + 1.0 / self.wheel_profile_radius_m


@dataclass(frozen=True)
class CreepCoefficients:
    """Kalker's linear creep coefficients of one wheel: f₁₁, f₂₂ (N), f₂₃ (N m), f₃₃ (N m²),
    and the contact ellipse they come from (a along x, b along y, m)."""

    f11: float
    f22: float
    f23: float
    f33: float
    a_m: float = math.nan
    b_m: float = math.nan

    def __post_init__(self) -> None:
        for name in ("f11", "f22", "f23", "f33"):
            if not getattr(self, name) >= 0:
                raise ValueError(
                    f"creep coefficient {name} must be >= 0, got {getattr(self, name)}"
                )

    def scaled(self, factor: float) -> CreepCoefficients:
        """All four coefficients times ``factor`` (the ellipse kept)."""
        return dataclasses.replace(
            self,
            f11=self.f11 * factor,
            f22=self.f22 * factor,
            f23=self.f23 * factor,
            f33=self.f33 * factor,
        )


def creep_coefficients(profile: WheelRailProfile, wheel_load_n: float) -> CreepCoefficients:
    """Kalker's linear coefficients of one wheel under the normal load ``wheel_load_n`` (N):
    the Hertz ellipse of the rolling radius (x) and the transverse radii (y), then
    ``f₁₁ = G ab C₁₁``, ``f₂₂ = G ab C₂₂``, ``f₂₃ = G (ab)^{3/2} C₂₃``, ``f₃₃ = G (ab)² C₃₃``."""
    a, b = hertz_ellipse(
        wheel_load_n,
        1.0 / profile.rolling_radius_m,
        profile.lateral_curvature_m,
        profile.young_modulus_pa,
        profile.poisson,
    )
    c11, c22, c23, c33 = kalker_coefficients(a / b, profile.poisson)
    g, ab = profile.shear_modulus_pa, a * b
    return CreepCoefficients(
        f11=float(g * ab * c11),
        f22=float(g * ab * c22),
        f23=float(g * ab**1.5 * c23),
        f33=float(g * ab**2 * c33),
        a_m=float(a),
        b_m=float(b),
    )


def kinematic_wavelength(profile: WheelRailProfile) -> float:
    """Klingel's wavelength of the free wheelset's kinematic oscillation,
    ``2π √(r₀ b₀ / λ_e)``, m."""
    return (
        2.0
        * math.pi
        * math.sqrt(profile.rolling_radius_m * profile.half_contact_distance_m / profile.conicity)
    )


def wheelset_creep_matrices(
    coeffs: CreepCoefficients,
    profile: WheelRailProfile,
    speed_m_s: float,
    wheelset_load_n: float,
    *,
    gravitational: bool = True,
) -> tuple[FloatArray, FloatArray]:
    """Stiffness and damping of the creep and gravitational forces on one wheelset, DOFs
    (y, ψ) relative to the rail: ``[F_y, M_z] = −C_c q̇ − K_c q`` (module docstring).

    Parameters
    ----------
    coeffs : CreepCoefficients
        Per wheel.
    profile : WheelRailProfile
        r₀, b₀, λ_e.
    speed_m_s : float
        Forward speed V, m/s (> 0).
    wheelset_load_n : float
        W, the vertical load of the whole wheelset, N (gravitational stiffness).
    gravitational : bool
        Include ``k_gy = W λ_e / b₀`` and ``k_gψ = −W λ_e b₀``.

    Returns
    -------
    K_c, C_c : ndarray, shape (2, 2)
        N/m, N, N m/m, N m/rad; C_c the same per (1/s). K_c is not symmetric.
    """
    if not speed_m_s > 0:
        raise ValueError(f"speed must be > 0, got {speed_m_s}")
    f11, f22, f23, f33 = coeffs.f11, coeffs.f22, coeffs.f23, coeffs.f33
    b0, r0, lam = profile.half_contact_distance_m, profile.rolling_radius_m, profile.conicity
    kgy = wheelset_load_n * lam / b0 if gravitational else 0.0
    kgp = -wheelset_load_n * lam * b0 if gravitational else 0.0
    K = np.array([[kgy, -2.0 * f22], [2.0 * f11 * b0 * lam / r0, 2.0 * f23 + kgp]])
    C = np.array([[2.0 * f22, 2.0 * f23], [-2.0 * f23, 2.0 * (f11 * b0**2 + f33)]]) / speed_m_s
    return K, C


def _state(M: FloatArray, C: FloatArray, K: FloatArray) -> FloatArray:
    n = M.shape[0]
    Minv = np.diag(1.0 / np.diag(M)) if np.allclose(M, np.diag(np.diag(M))) else np.linalg.inv(M)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])


def wheelset_state_matrix(
    mass_kg: float,
    yaw_inertia_kg_m2: float,
    coeffs: CreepCoefficients,
    profile: WheelRailProfile,
    speed_m_s: float,
    *,
    lateral_stiffness_n_m: float = 0.0,
    yaw_stiffness_n_m_rad: float = 0.0,
    wheelset_load_n: float = 0.0,
    gravitational: bool = False,
) -> FloatArray:
    """First-order state matrix (4 × 4, state [y, ψ, ẏ, ψ̇]) of one wheelset on a rigid
    track, optionally held by a lateral and a yaw spring to a fixed frame (Wickens' restrained
    wheelset); eigenvalues λ: oscillation frequency Im λ / 2π, decay −Re λ, 1/s."""
    K_c, C_c = wheelset_creep_matrices(
        coeffs, profile, speed_m_s, wheelset_load_n, gravitational=gravitational
    )
    M = np.diag([mass_kg, yaw_inertia_kg_m2])
    K = K_c + np.diag([lateral_stiffness_n_m, yaw_stiffness_n_m_rad])
    return _state(M, C_c, K)


# ---- one car ------------------------------------------------------------------------------


def profile_of_case(case: Case) -> WheelRailProfile:
    """The wheel–rail data of ``case`` (``analysis.creep_*``, b₀ = ``track.gauge_m`` / 2)."""
    an = case.analysis
    return WheelRailProfile(
        rolling_radius_m=an.creep_rolling_radius_m,
        half_contact_distance_m=0.5 * case.track.gauge_m,
        conicity=an.creep_conicity,
        rail_head_radius_m=an.creep_rail_head_radius_m,
    )


def coefficients_of_case(case: Case, wheel_load_n: float) -> CreepCoefficients:
    """The creep coefficients of one wheel of ``case`` under its static load (N):
    ``analysis.creep_coefficients`` as given, or from the Hertz ellipse (``"hertz"``)."""
    given = case.analysis.creep_coefficients
    if given == "hertz":
        return creep_coefficients(profile_of_case(case), wheel_load_n)
    return CreepCoefficients(*(float(v) for v in given))


@dataclass(frozen=True, eq=False)
class CarLateralModel:
    """The lateral model of one car on a rigid, straight track: body and bogies (y, roll,
    yaw), wheelsets (y, yaw; their z and roll held by the track); M, K, C of the suspension
    (:func:`car_lateral_model`) and, per wheelset, the creep coefficients and load."""

    assembly: Assembly
    labels: tuple[str, ...]
    M: FloatArray
    K: FloatArray
    C: FloatArray
    wheelset_dofs: NDArray[np.intp]
    coeffs: tuple[CreepCoefficients, ...]
    wheelset_loads_n: FloatArray
    profile: WheelRailProfile

    def state_matrix(self, speed_m_s: float, *, creep_scale: float = 1.0) -> FloatArray:
        """First-order state matrix at speed V (m/s): the suspension plus the creep and
        gravitational forces of every wheelset (creep coefficients times ``creep_scale``)."""
        K, C = self.K.copy(), self.C.copy()
        for i, dofs in enumerate(self.wheelset_dofs):
            k_c, c_c = wheelset_creep_matrices(
                self.coeffs[i].scaled(creep_scale),
                self.profile,
                speed_m_s,
                float(self.wheelset_loads_n[i]),
            )
            K[np.ix_(dofs, dofs)] += k_c
            C[np.ix_(dofs, dofs)] += c_c
        return _state(self.M, C, K)

    def eigenvalues(self, speed_m_s: float) -> NDArray[np.complex128]:
        """Eigenvalues at speed V (m/s), 1/s."""
        return np.asarray(scipy.linalg.eigvals(self.state_matrix(speed_m_s)))


def car_lateral_model(
    params: VehicleParams,
    profile: WheelRailProfile | None = None,
    coeffs: CreepCoefficients | None = None,
) -> CarLateralModel:
    """The lateral model of one car of type ``params``: the bodies and elements of
    :func:`vbipem.vehicle.car.yaw_assembly` (Table 2 and the longitudinal elements of D-203)
    with only the lateral DOFs kept, the wheelsets' z and roll held.

    The creep coefficients follow from each wheelset's static load (:func:`creep_coefficients`)
    unless ``coeffs`` is given (then the same for every wheel).
    """
    profile = profile or WheelRailProfile()
    full = yaw_assembly(params)
    bodies = [
        dataclasses.replace(
            b, dofs=("y", "yaw") if b.name.startswith("wheelset") else ("y", "roll", "yaw")
        )
        for b in full.bodies
    ]
    asm = Assembly(bodies, full.elements)
    ws = np.array(
        [[asm.dof(f"wheelset{i + 1}", "y"), asm.dof(f"wheelset{i + 1}", "yaw")] for i in range(4)],
        dtype=np.intp,
    )
    loads = build_car(params).F_z  # static vertical load per wheelset, N
    if coeffs is None:
        per = tuple(creep_coefficients(profile, float(w) / 2.0) for w in loads)
    else:
        per = (coeffs,) * 4
    return CarLateralModel(
        asm,
        asm.labels,
        asm.mass_matrix(),
        asm.stiffness_matrix(),
        asm.damping_matrix(),
        ws,
        per,
        np.asarray(loads, dtype=float),
        profile,
    )


def case_critical_speeds(case: Case) -> dict[str, float]:
    """The linear critical speed (m/s, ``inf`` if none up to 1.5 times the case's speed or
    500 km/h, whichever is larger) of every car type of ``case``'s train on its creep data."""
    profile = profile_of_case(case)
    v_top = max(1.5 * case.train.speed_m_s, 500.0 / 3.6)
    out: dict[str, float] = {}
    for name in dict.fromkeys(case.train.cars):
        params = case.vehicles[name]
        loads = build_car(params).F_z
        coeffs = coefficients_of_case(case, float(loads[0]) / 2.0)
        given = case.analysis.creep_coefficients != "hertz"
        model = car_lateral_model(params, profile, coeffs if given else None)
        out[name] = critical_speed(model.state_matrix, 5.0, v_top)
    return out


StateOfSpeed = Callable[[float], FloatArray]
"""A state matrix as a function of the speed (m/s)."""


def _max_growth(state_of_speed: StateOfSpeed, speed: float) -> float:
    """The largest real part of the oscillatory eigenvalues at ``speed``, 1/s."""
    A = state_of_speed(speed)
    lam = scipy.linalg.eigvals(A)
    osc = lam[np.abs(lam.imag) > 1e-6]
    return float(osc.real.max()) if osc.size else -math.inf


def critical_speed(
    state_of_speed: StateOfSpeed,
    v_min_m_s: float = 5.0,
    v_max_m_s: float = 250.0,
    n_scan: int = 100,
) -> float:
    """The lowest speed (m/s) in [v_min, v_max] at which an oscillatory eigenvalue of
    ``state_of_speed(V)`` (a callable returning the state matrix) crosses into the right
    half plane: a scan on a geometric grid, then bisection to 10⁻⁶ relative; ``inf`` if every
    oscillatory mode is damped up to v_max, ``v_min`` if one is not damped there already."""
    speeds = np.geomspace(v_min_m_s, v_max_m_s, n_scan)
    prev = speeds[0]
    if _max_growth(state_of_speed, prev) > 0:
        return float(prev)
    for v in speeds[1:]:
        if _max_growth(state_of_speed, float(v)) > 0:
            lo, hi = float(prev), float(v)
            while hi - lo > 1e-6 * hi:
                mid = 0.5 * (lo + hi)
                if _max_growth(state_of_speed, mid) > 0:
                    hi = mid
                else:
                    lo = mid
            return 0.5 * (lo + hi)
        prev = v
    return math.inf

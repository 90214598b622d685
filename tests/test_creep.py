"""Linear wheel–rail creep (vbipem.vehicle.creep): the Hertz ellipse, Kalker's table, the
free and the restrained wheelset against closed forms, and the lateral stability of a car."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from vbipem.config import VehicleParams
from vbipem.vehicle.creep import (
    KALKER_TABLE,
    CreepCoefficients,
    WheelRailProfile,
    car_lateral_model,
    creep_coefficients,
    critical_speed,
    hertz_ellipse,
    kalker_coefficients,
    kinematic_wavelength,
    poisson_interpolation,
    wheelset_state_matrix,
)

PAPER = Path(__file__).parents[1] / "src" / "vbipem" / "presets" / "paper.toml"
E_STEEL, NU_STEEL = 2.1e11, 0.3
M_WS, I_WS = 2200.0, 1630.0  # motor-car wheelset mass and roll (= yaw) inertia, Table 2


def _vehicle(name: str) -> VehicleParams:
    with PAPER.open("rb") as fh:
        return VehicleParams(**tomllib.load(fh)["vehicles"][name])


def _oscillatory(a: np.ndarray) -> np.ndarray:
    lam = np.linalg.eigvals(a)
    return lam[lam.imag > 1e-6]


@pytest.mark.parametrize(
    ("theta_deg", "m", "n"),
    [(30.0, 2.731, 0.493), (45.0, 1.926, 0.604), (60.0, 1.486, 0.717), (80.0, 1.128, 0.893)],
)
def test_hertz_ellipse_against_timoshenko_table(theta_deg: float, m: float, n: float) -> None:
    """Hertz's semi-axes a = m·[3P/(4E*(A+B))]^{1/3}, b = n·[…]^{1/3} with
    cos θ = (B − A)/(A + B): the coefficients m, n tabulated by Timoshenko & Goodier,
    *Theory of Elasticity* (1951), §140, to the table's three or four digits."""
    c = math.cos(math.radians(theta_deg))
    A, B, P = (1.0 - c) / 2.0, (1.0 + c) / 2.0, 1.0e4
    a, b = hertz_ellipse(P, 2.0 * A, 2.0 * B, E_STEEL, NU_STEEL)
    scale = (3.0 * P / (4.0 * E_STEEL / (2.0 * (1.0 - NU_STEEL**2)) * (A + B))) ** (1.0 / 3.0)
    assert a / scale == pytest.approx(m, abs=6e-4)
    assert b / scale == pytest.approx(n, abs=6e-4)
    # the major axis follows the smaller curvature: swapping the directions swaps a and b
    b2, a2 = hertz_ellipse(P, 2.0 * B, 2.0 * A, E_STEEL, NU_STEEL)
    assert (a2, b2) == pytest.approx((a, b), rel=1e-12)


def test_hertz_ellipse_tends_to_the_circle() -> None:
    """A nearly circular contact (B/A = 1 + 10⁻⁶) by the elliptic integrals matches Hertz's
    sphere on a plane, a³ = 3PR/(4E*) (Johnson 1985, Eq. 4.22)."""
    R, P = 0.5, 5.0e4
    a, b = hertz_ellipse(P, 1.0 / R, (1.0 + 1e-6) / R, E_STEEL, NU_STEEL)
    a0 = (3.0 * P * R / (4.0 * E_STEEL / (2.0 * (1.0 - NU_STEEL**2)))) ** (1.0 / 3.0)
    assert a == pytest.approx(a0, rel=1e-5)
    assert b == pytest.approx(a0, rel=1e-5)


def test_kalker_table_transcription() -> None:
    """Kalker's table against its own structure and asymptotes: for ν = 0 the longitudinal
    and lateral problems coincide (C₁₁ = C₂₂ in every row); the narrow ellipse (a/b → 0) has
    C₁₁ → π²/(4(1−ν)), C₂₂ → π²/4, C₃₃ → π²/(16(1−ν) g), C₂₃ → π√g/3 at ν = 0 (Kalker 1967,
    the asymptotic expansions). At g = 0.1 the neglected O(g) terms are a few per cent, so
    the bounds are 3 % (C₁₁, C₂₂, C₂₃) and 6 % (C₃₃)."""
    assert np.array_equal(KALKER_TABLE[:, 1], KALKER_TABLE[:, 4])
    g = 0.1
    for nu in (0.0, 0.25, 0.5):
        c11, c22, _, c33 = kalker_coefficients(g, nu)
        assert c11 == pytest.approx(math.pi**2 / (4 * (1 - nu)), rel=0.03)
        assert c22 == pytest.approx(math.pi**2 / 4, rel=0.03)
        assert c33 == pytest.approx(math.pi**2 / (16 * (1 - nu) * g), rel=0.06)
    assert kalker_coefficients(g, 0.0)[2] == pytest.approx(math.pi * math.sqrt(g) / 3, rel=0.03)
    # every coefficient grows with a/b except the spin C33, which falls
    cols = np.array([kalker_coefficients(x, 0.3) for x in np.geomspace(0.1, 10, 40)])
    assert np.all(np.diff(cols[:, :3], axis=0) > 0)
    assert np.all(np.diff(cols[:, 3]) < 0)


# Kalker (1990), Three-dimensional elastic bodies in rolling contact, Kluwer, Table E.3, as
# printed there (C11, C22, C23 for nu = 0, 1/4, 1/2): rows g = a/b = 0.1, 0.5, 1.0 and
# b/a = 0.5, 0.1. An independent transcription of the source against the module's table.
_TABLE_E3 = {
    0.1: (2.51, 3.31, 4.85, 2.51, 2.52, 2.53, 0.334, 0.473, 0.731),
    0.5: (2.88, 3.62, 4.83, 2.88, 3.01, 3.14, 0.827, 0.929, 1.07),
    1.0: (3.40, 4.12, 5.20, 3.40, 3.67, 3.98, 1.33, 1.47, 1.63),
    2.0: (4.37, 5.10, 6.11, 4.37, 4.90, 5.56, 2.35, 2.62, 2.96),
    10.0: (10.7, 11.7, 12.9, 10.7, 12.8, 16.0, 12.2, 14.6, 18.0),
}


@pytest.mark.parametrize("a_over_b", sorted(_TABLE_E3))
def test_kalker_table_against_table_e3(a_over_b: float) -> None:
    """The module's C₁₁, C₂₂, C₂₃ at the table's own nodes (a/b and ν = 0, ¼, ½) are
    Kalker's printed values (Kalker 1990, Table E.3) to the three digits printed."""
    got = [kalker_coefficients(a_over_b, nu)[j] for j in range(3) for nu in (0.0, 0.25, 0.5)]
    assert got == pytest.approx(_TABLE_E3[a_over_b], rel=1e-9)


def test_poisson_interpolation_is_exact_where_one_over_c_is_linear() -> None:
    """Kalker's narrow-ellipse limit C₁₁ = π²/(4(1−ν)) (Kalker 1967) has 1/C linear in ν:
    the interpolation between ν = 0, ¼, ½ reproduces it at every ν to round-off (linear
    interpolation in C is 2.6 % high at ν = 0.3), and a constant (C₂₂'s limit π²/4) stays
    constant. On the table itself, at a/b = 0.1 and the steel's ν = 0.3, C₁₁ is within
    0.5 % of that limit (the O(g) terms the limit neglects are 1.7 % at the nodes)."""
    limit = np.array([math.pi**2 / (4 * (1 - nu)) for nu in (0.0, 0.25, 0.5)])
    for nu in np.linspace(0.0, 0.5, 11):
        assert poisson_interpolation(nu, limit) == pytest.approx(
            math.pi**2 / (4 * (1 - nu)), rel=1e-12
        )
        assert poisson_interpolation(nu, [math.pi**2 / 4] * 3) == pytest.approx(math.pi**2 / 4)
    assert kalker_coefficients(0.1, 0.3)[0] == pytest.approx(math.pi**2 / (4 * 0.7), rel=5e-3)


def test_creep_coefficients_of_the_default_profile() -> None:
    """For a 71 kN wheel (the paper's motor car) the coefficients are those of a 6 × 5 mm
    ellipse, G ab C_ij: f₁₁ ≈ f₂₂ ≈ 10⁷ N, the order every linear high-speed model uses."""
    c = creep_coefficients(WheelRailProfile(), 71.1e3)
    g = E_STEEL / (2 * (1 + NU_STEEL))
    c11, c22, c23, c33 = kalker_coefficients(c.a_m / c.b_m, NU_STEEL)
    ab = c.a_m * c.b_m
    assert (c.f11, c.f22, c.f23, c.f33) == pytest.approx(
        (g * ab * c11, g * ab * c22, g * ab**1.5 * c23, g * ab**2 * c33)
    )
    assert 3e-3 < c.b_m < c.a_m < 1e-2  # 1/r0 < 1/R_rail: longer in the rolling direction
    assert 5e6 < c.f22 < c.f11 < 2e7
    with pytest.raises(ValueError, match="f22"):
        CreepCoefficients(1e7, -1.0, 0.0, 0.0)


@pytest.mark.parametrize("speed", [30.0, 80.0])
def test_free_wheelset_kinematic_wavelength(speed: float) -> None:
    """With the creep coefficients ×10⁴ (pure rolling) the free wheelset's oscillation has
    Klingel's wavelength 2π√(r₀b₀/λ_e) (Klingel 1883; Wickens, Int. J. Mech. Sci. 7, 1965):
    its frequency is V/L_k at every speed."""
    pr = WheelRailProfile()
    c = creep_coefficients(pr, 71e3).scaled(1e4)
    (lam,) = _oscillatory(wheelset_state_matrix(M_WS, I_WS, c, pr, speed))
    assert lam.imag / (2 * math.pi) == pytest.approx(speed / kinematic_wavelength(pr), rel=1e-4)
    assert kinematic_wavelength(pr) == pytest.approx(15.99, abs=0.01)


def test_free_wheelset_is_unstable_at_every_speed() -> None:
    """Wickens (1965): a wheelset with inertia and no restraint (no suspension, no
    gravitational stiffness, no spin) has a growing kinematic oscillation at every speed."""
    pr = WheelRailProfile()
    c0 = creep_coefficients(pr, 71e3)
    c = CreepCoefficients(c0.f11, c0.f22, 0.0, 0.0)
    for speed in (5.0, 30.0, 100.0):
        lam = _oscillatory(wheelset_state_matrix(M_WS, I_WS, c, pr, speed))
        assert lam.real.max() > 0


@pytest.mark.parametrize(("k_y", "k_psi"), [(1.0e6, 1.0e6), (2.64e6, 2.0e6), (5.0e5, 3.0e6)])
def test_restrained_wheelset_critical_speed(k_y: float, k_psi: float) -> None:
    """A wheelset held by a lateral (k_y) and a yaw (k_ψ) spring, f₁₁ = f₂₂ = f, no spin or
    gravitational stiffness: the Routh–Hurwitz condition a₁a₂a₃ = a₀a₃² + a₄a₁² of its
    characteristic quartic gives (derived in closed form, J = I + m b₀²)

        V_c² = (r₀b₀/λ)(k_ψ + k_y b₀²) J / [J² − b₀r₀(I k_y − m k_ψ)²/(4f²λ)],

    whose f → ∞ limit is Wickens' V_c² = (r₀b₀/λ)(k_ψ + k_y b₀²)/J. The eigenvalue scan and
    bisection of critical_speed must find it."""
    pr = WheelRailProfile()
    f = creep_coefficients(pr, 71e3).f22
    b0, r0, lam = pr.half_contact_distance_m, pr.rolling_radius_m, pr.conicity
    J = I_WS + M_WS * b0**2

    def vc_found(f_: float) -> float:
        c = CreepCoefficients(f_, f_, 0.0, 0.0)
        return critical_speed(
            lambda v: wheelset_state_matrix(
                M_WS, I_WS, c, pr, v, lateral_stiffness_n_m=k_y, yaw_stiffness_n_m_rad=k_psi
            ),
            1.0,
            2000.0,
        )

    exact = math.sqrt(
        r0
        * b0
        / lam
        * (k_psi + k_y * b0**2)
        * J
        / (J**2 - b0 * r0 * (I_WS * k_y - M_WS * k_psi) ** 2 / (4 * f**2 * lam))
    )
    assert vc_found(f) == pytest.approx(exact, rel=1e-5)
    wickens = math.sqrt(r0 * b0 / lam * (k_psi + k_y * b0**2) / J)
    assert vc_found(100 * f) == pytest.approx(wickens, rel=1e-4)


def test_car_lateral_model_stability() -> None:
    """The paper's motor car on creep: every mode damped at 20 km/h; its linear critical
    speed is finite (Table 2 has no yaw damper), and it rises with longitudinal damping in
    the secondary (yaw dampers) — the energy taken out of the bogie yaw. The mode that
    loses its damping oscillates below the kinematic frequency V_c/L_k (a bogie and body
    mode, held back by the inertia of the masses above the wheelsets)."""
    params = _vehicle("motor")
    pr = WheelRailProfile()
    model = car_lateral_model(params, pr)
    assert len(model.labels) == 17
    assert np.linalg.eigvals(model.state_matrix(20 / 3.6)).real.max() < 0
    vc = critical_speed(model.state_matrix, 5.0, 300.0)
    assert math.isfinite(vc)
    lam = _oscillatory(model.state_matrix(vc * 1.001))
    f_hunt = lam[np.argmax(lam.real)].imag / (2 * math.pi)
    assert 0 < f_hunt < vc / kinematic_wavelength(pr)
    damped = car_lateral_model(
        params.model_copy(update={"secondary_longitudinal_damping_ns_m": 2.5e5}), pr
    )
    assert critical_speed(damped.state_matrix, 5.0, 300.0) > 1.1 * vc

"""Where the residual rail's lateral wheel force falls short of the full finite-element model:
one motor car on rails on discrete fasteners on rigid ground (the left approach,
``track.approach_ground = "fixed"``, the car never reaching the bridge), the alignment alone
by PEM (24 columns), both models driven by the same columns at the same time step, not
prewarped (the same integrator), with the reference's lateral contact spring in both
(:func:`tests.crosscheck.pem_full_fe.same_lateral_contact`). On this case the full model
(:func:`tests.crosscheck.full_fe.simulate_full`) is an exact reference for vbipem's rail
(the same mesh, fasteners and contact rows; no modes), so every difference is the residual
rail's (docs/validation.md, "Why the lateral force is low").

The closed forms of the mechanism — a rail on a continuous viscoelastic foundation under a
load moving at V and oscillating at Ω (Knothe & Grassie 1993, §3; Frýba 1972, §20), against
the Galerkin projection on the static shape that the residual rail makes — are
:func:`moving_load_stiffness`, :func:`static_shape_stiffness` and
:func:`second_order_convective_term`. The table of docs/validation.md is

    python -m tests.crosscheck.lateral_deficit

(about 40 s a row on one core).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

import numpy as np

import vbipem
from vbipem.config import Case

SPEED_KMH = 300.0


def rigid_ground_case(speed_kmh: float = SPEED_KMH, order: int = 2, **more: Any) -> Case:
    """The reduced case (module docstring): the car 40 m left of the bridge at t = 0, a
    0.15 s run-in and window, dt = 0.5 ms, 10 bridge modes (which the car does not reach)."""
    over: dict[str, Any] = {
        "bridge.n_spans": 1,
        "train.cars": ["motor"],
        "train.speed_kmh": speed_kmh,
        "train.front_position_m": -40.0,
        "track.approach_ground": "fixed",
        "analysis.sources": ["track"],
        "analysis.contact": "hertz_linear",
        "analysis.t_end_s": 0.15,
        "analysis.run_in_s": 0.15,
        "analysis.dt_s": 5e-4,
        "analysis.frequency_prewarp": False,
        "analysis.residual_order": order,
        "analysis.n_modes": 10,
    }
    over.update(more)
    return vbipem.load_case("paper").with_overrides(over)


@contextlib.contextmanager
def without_shape_motion() -> Iterator[None]:
    """The residual shapes' motion terms (decisions.md D-47) set to zero."""
    import vbipem.coupling.residual_coordinates as cres

    kept = cres.convective_terms

    def zero(krmc: Any, d_parts: Any, rows: Any, *_: Any) -> tuple[Any, Any, Any]:
        Kr, W = krmc[0], rows[0]
        return np.zeros_like(Kr), np.zeros_like(Kr), np.zeros((W.shape[1], Kr.shape[0]))

    cres.convective_terms = zero  # type: ignore[assignment]
    try:
        yield
    finally:
        cres.convective_terms = kept


def lateral_sds(
    case: Case,
    lateral_n_m: float | None = None,
    shape_motion: bool = True,
    f_hz: tuple[float, ...] | None = None,
) -> tuple[Any, Any]:
    """Largest SD over time and wheelsets of the wheel lateral force (N), vbipem's residual
    rail and the full model, on the alignment's PEM columns; ``lateral_n_m`` the lateral
    contact spring of both (default the reference's 10⁹ N/m). With ``f_hz`` the columns are
    instead unit harmonic alignments at those frequencies (Hz), one each, and the result is
    the RMS over the window of each column's force, mean over the wheelsets (N/m, arrays)."""
    import tests.crosscheck.full_fe as ff
    from tests.crosscheck.pem_full_fe import same_lateral_contact
    from vbipem.solvers.blocks.contract.source_blocks import TrackPseudoBlock, make_track_blocks

    from vbipem.solvers.columns.engine import Engine, time_grid
    from vbipem.solvers.integration.modal_trapezoid import prepared_system

    spring = ff.LATERAL_CONTACT_N_M
    if lateral_n_m is not None:
        ff.LATERAL_CONTACT_N_M = lateral_n_m
    motion = contextlib.nullcontext() if shape_motion else without_shape_motion()
    try:
        with same_lateral_contact(), motion:
            system = prepared_system(case)
            if f_hz is None:
                (block,) = (
                    b
                    for b in make_track_blocks(case, system.kinematics, 24)
                    if b.name == "track_alignment"
                )
            else:
                omega = 2.0 * np.pi * np.asarray(f_hz, dtype=float)
                amp = np.ones_like(omega)
                block = TrackPseudoBlock("track_alignment", omega, amp, 0, system.kinematics)
            full = ff.simulate_full(system, block, lateral_stiffness_n_m=ff.LATERAL_CONTACT_N_M)
            times = time_grid(system)
            eng = Engine(system, [block])
            rows = eng.layout.slices["wheel_lateral_force"]
            sq = np.zeros((times.size, system.n_wheelsets, block.m))

            def keep(k: int, y: Any) -> None:
                sq[k] = np.abs(y[rows]) ** 2

            eng.run(times, keep)
    finally:
        ff.LATERAL_CONTACT_N_M = spring
    ref_sq = np.abs(full.wheel_lateral_force) ** 2
    if f_hz is not None:
        return np.sqrt(sq.mean(axis=0)).mean(axis=0), np.sqrt(ref_sq.mean(axis=0)).mean(axis=0)
    return float(np.sqrt(sq.sum(axis=-1)).max()), float(np.sqrt(ref_sq.sum(axis=-1)).max())


# ---- the mechanism in closed form: a rail on a continuous viscoelastic foundation ----------


def _rail(case: Case) -> tuple[float, float, float, float]:
    """E I_z, k, c (per metre: the lateral fasteners smeared) and m of one rail of ``case``."""
    tk = case.track
    s = tk.fastener_spacing_m
    return (
        tk.rail_elastic_modulus_pa * tk.rail_lateral_inertia_m4,
        tk.fastener_lateral_stiffness_n_m / s,
        tk.fastener_lateral_damping_ns_m / s,
        tk.rail_mass_per_length_kg_m,
    )


def _wavenumbers(ei: float, k: float) -> np.ndarray:
    beta = (k / (4.0 * ei)) ** 0.25
    return np.linspace(-80.0, 80.0, 160001) * beta


def _integral(kappa: np.ndarray, f: np.ndarray) -> complex:
    return complex(np.trapezoid(f, kappa) / (2.0 * np.pi))


def moving_load_stiffness(
    case: Case, omega: float, speed: float, c: float | None = None
) -> complex:
    """1/α(Ω, V) of one rail (N/m): α = (1/2π) ∫ dκ / (E I κ⁴ + k + i c (Ω − Vκ) − m (Ω − Vκ)²),
    the load moving at V (m/s) and oscillating at Ω (rad/s); ``c`` replaces the smeared
    fastener damping (N s/m²)."""
    ei, k, c0, m = _rail(case)
    c = c0 if c is None else c
    kap = _wavenumbers(ei, k)
    w = omega - speed * kap
    return 1.0 / _integral(kap, 1.0 / (ei * kap**4 + k + 1j * c * w - m * w**2))


def _static_shape(case: Case) -> tuple[np.ndarray, np.ndarray]:
    """κ and the Fourier transform ψ̂(κ) of the static deflection with unit displacement under
    the load (the residual rail's shape ψ on a uniform foundation)."""
    ei, k, _, _ = _rail(case)
    kap = _wavenumbers(ei, k)
    g = 1.0 / (ei * kap**4 + k)
    return kap, g / _integral(kap, g).real


def static_shape_stiffness(
    case: Case, omega: float, speed: float, c: float | None = None
) -> complex:
    """The Galerkin stiffness of the static shape ψ with the terms of its motion that the
    residual rail keeps (decisions.md D-47): ψᵀKψ + iΩ c∫ψ² − Ω² m∫ψ² − m V² ∫ψ'², N/m."""
    ei, k, c0, m = _rail(case)
    c = c0 if c is None else c
    kap, psi = _static_shape(case)
    p2 = psi**2
    k_psi = _integral(kap, (ei * kap**4 + k) * p2).real
    i0, i1 = _integral(kap, p2).real, _integral(kap, kap**2 * p2).real
    return k_psi + 1j * omega * c * i0 - omega**2 * m * i0 - m * speed**2 * i1


def second_order_convective_term(
    case: Case, omega: float, speed: float, c: float | None = None
) -> complex:
    """What the static shape's Galerkin leaves out at second order: the moving frame's odd
    operator V (c + 2iΩm) ∂/∂ξ turns ψ into the antisymmetric load V (c + 2iΩm) ψ', whose
    response (K + iΩC − Ω²M)⁻¹ no symmetric shape holds; its work on ψ adds
    V² (c + 2iΩm)² ψ'ᵀ (K + iΩC − Ω²M)⁻¹ ψ' to the stiffness under the load, N/m. The c² part
    stiffens the rail; the (2Ωm)² part softens it."""
    ei, k, c0, m = _rail(case)
    c = c0 if c is None else c
    kap, psi = _static_shape(case)
    a0 = ei * kap**4 + k + 1j * omega * c - m * omega**2
    return speed**2 * (c + 2j * omega * m) ** 2 * _integral(kap, kap**2 * psi**2 / a0)


#: the table of docs/validation.md: (label, case overrides, lateral spring, shape motion)
ROWS: tuple[tuple[str, dict[str, Any], float | None, bool], ...] = (
    ("300 km/h, two residual vectors (the reference row)", {}, None, True),
    ("200 km/h", {"train.speed_kmh": 200.0}, None, True),
    ("150 km/h", {"train.speed_kmh": 150.0}, None, True),
    ("100 km/h", {"train.speed_kmh": 100.0}, None, True),
    ("one residual vector", {"analysis.residual_order": 1}, None, True),
    ("without the shapes' motion (D-47)", {}, None, False),
    ("lateral fastener damping 0", {"track.fastener_lateral_damping_ns_m": 0.0}, None, True),
    (
        "lateral fastener damping 0, one residual vector",
        {"track.fastener_lateral_damping_ns_m": 0.0, "analysis.residual_order": 1},
        None,
        True,
    ),
    (
        "lateral fastener damping 0, without the shapes' motion",
        {"track.fastener_lateral_damping_ns_m": 0.0},
        None,
        False,
    ),
    ("lateral fastener damping × 2", {"track.fastener_lateral_damping_ns_m": 1.2e5}, None, True),
    ("dt = 1 ms (both)", {"analysis.dt_s": 1e-3}, None, True),
    (
        "one rail element per fastener spacing (both)",
        {"track.rail_elements_per_spacing": 1},
        None,
        True,
    ),
    (
        "four rail elements per fastener spacing (both)",
        {"track.rail_elements_per_spacing": 4},
        None,
        True,
    ),
    ("lateral contact spring 10⁸ N/m (both)", {}, 1e8, True),
    ("lateral contact spring 10¹⁰ N/m (both)", {}, 1e10, True),
    (
        "shortest wavelength 2.5 m (band top 33 Hz)",
        {"track.irregularity.wavelength_m": (2.5, 120.0)},
        None,
        True,
    ),
)


#: frequencies of the harmonic columns, Hz: below, at and above the wheelset's lateral
#: resonance on the rails (about 31 Hz)
HARMONIC_HZ = (20.0, 35.0, 50.0, 75.0)

#: the harmonic table: (label, case overrides)
HARMONIC_ROWS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("300 km/h", {}),
    ("200 km/h", {"train.speed_kmh": 200.0}),
    ("100 km/h", {"train.speed_kmh": 100.0}),
    ("300 km/h, lateral fastener damping 0", {"track.fastener_lateral_damping_ns_m": 0.0}),
    ("300 km/h, lateral fastener damping × 2", {"track.fastener_lateral_damping_ns_m": 1.2e5}),
)


def main() -> None:
    """Print the tables of docs/validation.md (``--harmonic``: the second one only)."""
    import sys

    if "--harmonic" not in sys.argv:
        print("| variant (300 km/h, order 2 unless stated) | full model (kN) | vbipem − full |")
        print("|---|---|---|")
        for label, over, spring, motion in ROWS:
            case = rigid_ground_case(**{"train.speed_kmh": SPEED_KMH, **over})
            got, ref = lateral_sds(case, spring, motion)
            print(f"| {label} | {ref / 1e3:.2f} | {100 * (got / ref - 1):+.2f} % |", flush=True)
    print("| harmonic alignment, order 2 | " + " | ".join(f"{f:g} Hz" for f in HARMONIC_HZ) + " |")
    print("|---" * (len(HARMONIC_HZ) + 1) + "|")
    for label, over in HARMONIC_ROWS:
        got, ref = lateral_sds(rigid_ground_case(**over), f_hz=HARMONIC_HZ)
        cells = " | ".join(f"{100 * (g / r - 1):+.2f} %" for g, r in zip(got, ref, strict=True))
        print(f"| {label} | {cells} |", flush=True)


if __name__ == "__main__":
    main()

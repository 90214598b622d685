"""A wheelset rolling over a harmonic irregularity on a rigid-base track, against the
moving-load receptance of a rail on a continuous viscoelastic foundation.

Knothe & Grassie, "Modelling of railway track and vehicle/track interaction at high
frequencies", Vehicle System Dynamics 22 (1993) 209–262, §3: a wheel of mass m_w in perfect
contact with a rail over an irregularity a cos(κ₀ x) sees, at Ω = V κ₀, the contact force

    F = m_w Ω² a / (1 − m_w Ω² α / 2)

(two rails, each carrying F/2), with the receptance of an Euler–Bernoulli rail on a Winkler
foundation under a load moving at V and oscillating at Ω (the moving frame ξ = x − V t,
Fourier transform in ξ; also Frýba, Vibration of Solids and Structures under Moving Loads,
§20):

    α(Ω, V) = (1 / 2π) ∫ dκ / (E I κ⁴ + k + i c (Ω − V κ) − m (Ω − V κ)²)

with k, c the fastener stiffness and damping smeared over the fastener spacing. vbipem's
track has discrete fasteners, whose static receptance differs from the smeared one by
−0.4 % (on a fastener) to +0.7 % (between two): the tolerance below is 2.5 %.

The wheelset is isolated: primary suspension 100 N/m (its force is 10⁻⁴ of the wheelset's
inertia at 20 Hz), wheelsets 8 m apart (the rail's static deflection decays as e^(−βx),
βx ≈ 11), the train on the rigid-base approach all the time. Tested in
tests/test_moving_load.py; the table of docs/validation.md is ``python -m
tests.crosscheck.moving_load [--fastener-damping N_S_M] [--paper-method]
[--residual-order 2]``.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.integrate import quad

import vbipem
from vbipem.config import PAPER_METHOD
from vbipem.coupling.system import build_system
from vbipem.solvers.columns.engine import time_grid
from vbipem.solvers.drivers.deterministic import TrackProfiles, simulate

SPEED_KMH = 210.0
AMPLITUDE_M = 1e-4


def rigid_base_case(fastener_damping_ns_m: float | None = None, **more: object):
    over = {
        "bridge.n_spans": 1,
        "bridge.elements_per_span": 8,
        "analysis.n_modes": 20,
        "train.cars": ["motor"],
        "train.car_spacing_m": 40.0,
        "train.speed_kmh": SPEED_KMH,
        "train.front_position_m": -60.0,
        "track.approach_ground": "fixed",
        "track.left_approach_m": 120.0,
        "track.right_approach_m": 40.0,
        "analysis.sources": ["track"],
        "analysis.run_in_s": 0.3,
        "analysis.t_end_s": 0.6,
        "analysis.dt_s": 5e-4,
        # one residual vector unless asked (the "auto" order follows the speed, D-50)
        "analysis.residual_order": 1,
        "vehicles.motor.primary_vertical_stiffness_n_m": 100.0,
        "vehicles.motor.primary_vertical_damping_ns_m": 0.0,
        "vehicles.motor.half_wheelbase_m": 4.0,
        "vehicles.motor.half_bogie_spacing_m": 12.0,
    }
    if fastener_damping_ns_m is not None:
        over["track.fastener_vertical_damping_ns_m"] = fastener_damping_ns_m
    over.update(more)
    return vbipem.load_case("paper").with_overrides(over)


def moving_load_receptance(case, omega: float) -> complex:
    """α(Ω, V) of one rail (module docstring), m/N."""
    tk = case.track
    ei = tk.rail_elastic_modulus_pa * tk.rail_vertical_inertia_m4
    m = tk.rail_mass_per_length_kg_m
    k = tk.fastener_vertical_stiffness_n_m / tk.fastener_spacing_m
    c = tk.fastener_vertical_damping_ns_m / tk.fastener_spacing_m
    v = case.train.speed_m_s

    def inv(kap: float) -> complex:
        w = omega - v * kap
        return 1.0 / (ei * kap**4 + k + 1j * c * w - m * w**2)

    # the integrand decays as κ⁻⁴: |κ| ≤ 60 rad/m leaves < 10⁻⁶ of it out
    re = quad(lambda q: inv(q).real, -60.0, 60.0, limit=400)[0]
    im = quad(lambda q: inv(q).imag, -60.0, 60.0, limit=400)[0]
    return complex(re, im) / (2.0 * np.pi)


def vbipem_wheel_forces(case, f_hz: list[float]) -> np.ndarray:
    """Amplitude of the steady wheel vertical force at each frequency (mean over the four
    wheelsets), N: one column per frequency, the cos/sin fit over the last 0.3 s."""
    system = build_system(case)
    times = time_grid(system)
    v = case.train.speed_m_s
    x = np.arange(-200.0, 100.0, 0.005)
    cols = []
    for f in f_hz:
        kap = 2 * np.pi * f / v
        cols.append((np.cos(kap * x), -kap * np.sin(kap * x), -(kap**2) * np.cos(kap * x)))
    prof = tuple(AMPLITUDE_M * np.stack([c[i] for c in cols], axis=1) for i in range(3))
    track = TrackProfiles(
        x=x, profiles={"vertical": prof}, kinematics=system.kinematics, gauge=system.gauge
    )
    ds = simulate(case, track, None, system=system, times=times)
    F = ds["wheel_vertical_force"].values  # (time, wheelset, column)
    t = ds["time"].values
    keep = t > 0.3
    out = []
    for j, f in enumerate(f_hz):
        om = 2 * np.pi * f
        A = np.stack([np.cos(om * t[keep]), np.sin(om * t[keep])], axis=1)
        co = np.linalg.lstsq(A, F[keep, :, j], rcond=None)[0]
        out.append(np.hypot(co[0], co[1]).mean())
    return np.array(out)


def closed_form_forces(case, f_hz: list[float]) -> np.ndarray:
    mw = case.vehicles["motor"].wheelset_mass_kg
    out = []
    for f in f_hz:
        om = 2 * np.pi * f
        alpha = moving_load_receptance(case, om)
        out.append(abs(mw * om**2 * AMPLITUDE_M / (1.0 - mw * om**2 * alpha / 2.0)))
    return np.array(out)


def main() -> None:
    """The table of docs/validation.md: ``python -m tests.crosscheck.moving_load``."""
    ap = argparse.ArgumentParser(description="moving-load receptance check")
    ap.add_argument("--fastener-damping", type=float, default=None, help="N s/m")
    ap.add_argument("--paper-method", action="store_true", help="the paper's modal rail")
    ap.add_argument("--residual-order", type=int, default=None, help="1 or 2")
    args = ap.parse_args()
    more: dict[str, object] = dict(PAPER_METHOD) if args.paper_method else {}
    if args.residual_order is not None:
        more["analysis.residual_order"] = args.residual_order
    case = rigid_base_case(args.fastener_damping, **more)
    f_hz = [20.0, 35.0, 45.0, 55.0, 70.0, 90.0]
    got, want = vbipem_wheel_forces(case, f_hz), closed_form_forces(case, f_hz)
    print("| f (Hz) | vbipem (kN) | closed form (kN) | ratio |")
    print("|---|---|---|---|")
    for f, g, w in zip(f_hz, got, want, strict=True):
        print(f"| {f:g} | {g / 1e3:.2f} | {w / 1e3:.2f} | {g / w:.3f} |")


if __name__ == "__main__":
    main()

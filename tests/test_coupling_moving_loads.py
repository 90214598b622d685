"""The coupled system against moving-load closed forms and an independent ODE solution
(docs/validation.md, "Coupled system"): Frýba's moving force, the Biggs / Yang–Yau moving
sprung mass, and the observed order of the time integrator."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from tests._beams import PointTrain, girder_case

from vbipem.coupling.system import CoupledSystem
from vbipem.kinematics import Kinematics
from vbipem.solvers.drivers.deterministic import simulate
from vbipem.structure import build_structure, modal_basis

G = 9.80665


def _system(case, train, n_modes, speed):
    st = build_structure(case, "structure")
    modes = modal_basis(st, n_modes)
    phi = modes.phi
    cq = np.asarray(phi.T @ (st.C @ phi))
    return CoupledSystem(
        case=case,
        structure=st,
        modes=modes,
        train=train,
        kinematics=Kinematics(speed, train.x_w0),
        gauge=case.track.gauge_m,
        Cq=cq,
        Kq=np.diag(modes.omega**2),
    )


def _midspan_z(ds):
    return ds["bridge_vertical_displacement"].isel(span=0, run=0).values


def fryba_midspan(t, v, span, ei, m, p, n_terms=40):
    """Frýba (1972), Vibration of Solids and Structures under Moving Loads, Eq. (1.29):
    undamped simply supported beam under a constant force P moving at speed v,
    w(x,t) = Σ_n (2P/(mL)) / (ω_n² − (nπv/L)²) [sin(nπvt/L) − (nπv/(Lω_n)) sin ω_n t] sin(nπx/L),
    ω_n = (nπ/L)² √(EI/m). Force downward gives negative w (z up)."""
    w = np.zeros_like(t)
    for n in range(1, n_terms + 1):
        wn = (n * np.pi / span) ** 2 * np.sqrt(ei / m)
        om = n * np.pi * v / span
        q = 2 * p / (m * span) / (wn**2 - om**2) * (np.sin(om * t) - om / wn * np.sin(wn * t))
        w += q * np.sin(n * np.pi / 2)
    return -w


@pytest.mark.parametrize("alpha", [0.1, 0.3])
def test_moving_force_fryba(paper_case, alpha):
    span, ei, m, p = 24.0, 2.3e11, 3.0e4, 1.0e5
    case = girder_case(paper_case, span, ei, m)
    f1 = (np.pi / span) ** 2 * np.sqrt(ei / m) / (2 * np.pi)
    v = alpha * 2 * f1 * span  # speed parameter α = v / (2 f1 L) (Frýba 1972)
    sys_ = _system(case, PointTrain(load=p), 30, v)
    t = np.arange(0.0, span / v, 5e-4)
    ds = simulate(case, self_weight=True, system=sys_, times=t)
    ref = fryba_midspan(t, v, span, ei, m + 2e-3, p)
    err = np.max(np.abs(_midspan_z(ds) - ref)) / np.max(np.abs(ref))
    assert err < 0.01


# Biggs (1964) / Yang & Yau (1997) benchmark data
L_B, EI_B, M_B, MV, KV, V_B = 25.0, 2.87e9 * 2.9, 2303.0, 5750.0, 1595e3, 100 / 3.6


def biggs_reference(t, n_modes=12):
    """Independent solution: analytic sine modes of the beam + the sprung mass, integrated by
    scipy's DOP853 at tight tolerance. Mass displacement z from its static position; the
    wheel (massless) follows the beam w(vt); the beam feels k(z − w) − M_v g at x = vt."""
    n = np.arange(1, n_modes + 1)
    wn = (n * np.pi / L_B) ** 2 * np.sqrt(EI_B / M_B)

    def rhs(tt, y):
        q, qd, z, zd = y[:n_modes], y[n_modes : 2 * n_modes], y[-2], y[-1]
        sh = np.sin(n * np.pi * V_B * tt / L_B)
        w = sh @ q
        f = KV * (z - w) - MV * G
        qdd = -(wn**2) * q + 2 / (M_B * L_B) * sh * f
        zdd = -KV / MV * (z - w)
        return np.concatenate([qd, qdd, [zd, zdd]])

    sol = solve_ivp(
        rhs,
        (0, t[-1]),
        np.zeros(2 * n_modes + 2),
        t_eval=t,
        method="DOP853",
        rtol=1e-11,
        atol=1e-14,
    )
    q = sol.y[:n_modes]
    mid = np.sin(n * np.pi / 2) @ q
    zdd = np.gradient(np.gradient(sol.y[-2], t), t)
    return mid, sol.y[-2], zdd


@pytest.fixture(scope="module")
def biggs(paper_case):
    case = girder_case(paper_case, L_B, EI_B, M_B)
    return case, _system(case, PointTrain(mass=MV, k=KV), 30, V_B)


def _biggs_run(biggs, dt):
    case, sys_ = biggs
    t = np.arange(0.0, L_B / V_B, dt)
    ds = simulate(case, self_weight=True, system=sys_, times=t)
    return t, _midspan_z(ds), ds["car_vertical_acceleration"].isel(car=0, run=0).values


def test_moving_sprung_mass_biggs(biggs):
    t, mid, acc = _biggs_run(biggs, 1e-3)
    ref_mid, _, ref_acc = biggs_reference(t)
    assert np.max(np.abs(mid - ref_mid)) / np.max(np.abs(ref_mid)) < 0.01
    sl = slice(5, -5)  # np.gradient's one-sided ends
    assert np.max(np.abs(acc[sl] - ref_acc[sl])) / np.max(np.abs(ref_acc[sl])) < 0.03


def test_newmark_second_order_time_varying():
    """Average-acceleration Newmark is second order (Hughes 1987, The Finite Element Method,
    §9.1.2) also with time-varying M, C, K as in Eq. 32: a 2-DOF Mathieu-type system
    (m(t) ẍ + c ẋ + k(t) x = f(t), smooth coefficients) against DOP853 at tight tolerance;
    the fitted slope of log(error) against log(dt) is ≈ 2."""
    from vbipem.solvers.integration.newmark import integrate

    def mck(t):
        m = np.diag([1.0 + 0.3 * np.sin(1.3 * t), 2.0])
        k = np.array([[40.0 + 10 * np.cos(2.1 * t), -10.0], [-10.0, 30.0]])
        c = 0.05 * k + 0.1 * np.eye(2)
        return m, c, k

    def f(t):
        return np.array([np.sin(3.0 * t), 0.5 * np.cos(1.7 * t)])

    t_end = 4.0

    def ode(t, y):
        m, c, k = mck(t)
        return np.concatenate([y[2:], np.linalg.solve(m, f(t) - c @ y[2:] - k @ y[:2])])

    ref = solve_ivp(
        ode, (0, t_end), np.zeros(4), method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True
    )
    dts = [0.02, 0.01, 0.005, 0.0025]
    errs = []
    for dt in dts:
        n = round(t_end / dt)
        xs = np.zeros((n + 1, 2))

        class S:
            def __init__(self, dt):
                self.dt = dt

            def matrices(self, k):
                return mck(k * self.dt)

            def forcing(self, k):
                return f(k * self.dt)[:, None]

        def obs(k, x, v, a, xs=xs):
            xs[k] = x[:, 0]

        integrate(S(dt), n, dt, obs)
        tt = np.arange(n + 1) * dt
        errs.append(np.max(np.abs(xs - ref.sol(tt)[:2].T)))
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert 1.9 < slope < 2.1

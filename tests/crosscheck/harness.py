"""The vbipem side of the OpenSeesPy cross-checks, and what both sides share.

* :func:`ground_motion`: one ground-motion sample at every support from vbipem's own sampler
  (:func:`vbipem.solvers.drivers.mcm.seismic_histories`, wave-passage lags and modulation), made a
  *Newmark-consistent* triple (u, u̇, ü) so that the absolute formulation (OpenSees) and the
  quasi-static decomposition (vbipem, Eqs. 34–46) solve the same discrete problem
  (docs/decisions.md D-340).
* :func:`vbipem_system` / :func:`run_vbipem`: the train-less coupled system (``part =
  "structure"``: rails + fasteners + bridge, or ``"bridge"``) through
  :func:`vbipem.solvers.drivers.deterministic.simulate`, i.e. the engine and integrator PEM uses.
* :func:`fastener_positions`: the fastener layout rule, written out again from the case data
  for the OpenSees model.
* :func:`truncation_estimate`: what the modes vbipem omits add at a span midpoint.
* :func:`agreement`: max |a − b| / max |b| and the peaks of two histories.

Nothing here needs OpenSeesPy: the tests that compare vbipem with the stored OpenSees
outputs (``tests/data``) run without it. The OpenSees model is
:mod:`tests.crosscheck.opensees_model`.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from vbipem.config import Case
    from vbipem.coupling.system import CoupledSystem

__all__ = [
    "GroundMotion",
    "agreement",
    "fastener_positions",
    "ground_motion",
    "output_span",
    "run_vbipem",
    "trapezoid_integrate",
    "truncation_estimate",
    "vbipem_system",
]

log = logging.getLogger(__name__)

Array = NDArray[np.float64]


# ---------------------------------------------------------------------------------------------
# ground motion
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class GroundMotion:
    """Lateral support motions on the analysis grid, (n_b, n_t) each (m, m/s, m/s²).

    ``disp``, ``vel``, ``acc`` satisfy the trapezoidal (Newmark average-acceleration)
    relations exactly; ``correction`` is max|Δü| / max|ü_sample| of the baseline correction
    per support (how far ``acc`` is from vbipem's raw sample).
    """

    dt: float
    disp: Array
    vel: Array
    acc: Array
    raw_acc: Array
    correction: Array

    @property
    def n_t(self) -> int:
        return int(self.acc.shape[1])


def trapezoid_integrate(a: Array, dt: float) -> tuple[Array, Array]:
    """Velocity and displacement of an acceleration history from rest by the trapezoidal rule.

    v_{k+1} = v_k + dt/2 (a_k + a_{k+1}),  u_{k+1} = u_k + dt/2 (v_k + v_{k+1}): exactly the
    Newmark average-acceleration relations (γ = ½, β = ¼) between the samples.

    Parameters
    ----------
    a : ndarray, shape (..., n_t)
        Acceleration, m/s², at t_k = k dt along the last axis.
    dt : float
        Time step, s.

    Returns
    -------
    v, u : ndarray, shape (..., n_t)
        Velocity (m/s) and displacement (m), zero at k = 0.
    """
    v = np.zeros_like(a)
    v[..., 1:] = np.cumsum(0.5 * dt * (a[..., 1:] + a[..., :-1]), axis=-1)
    u = np.zeros_like(a)
    u[..., 1:] = np.cumsum(0.5 * dt * (v[..., 1:] + v[..., :-1]), axis=-1)
    return v, u


def ground_motion(case: Case, x_supports: Array, times: Array, seed: int) -> GroundMotion:
    """One sample of the case's lateral ground motion at every support, Newmark-consistent.

    The acceleration is vbipem's sample (:func:`vbipem.solvers.drivers.mcm.seismic_histories`: the
    trigonometric series of Eq. 62 with the wave-passage lags and the modulation g(t − τ_j),
    generator ``default_rng(seed)``). Its trapezoidal double integral drifts, so each support
    gets a baseline correction shaped like its own envelope,
    Δü_j(t) = g_j(t) (α_j + β_j (t − t_j)), with α_j, β_j chosen so that u̇_j and u_j are zero
    at the end of the record; velocity and displacement are then the trapezoidal integrals of
    the corrected acceleration. The triple is causal (zero before the wave arrives) and obeys
    the Newmark relations exactly, so the absolute and the decomposed formulations solve the
    same discrete problem (the sampler's own u, u̇ use the slowly-varying approximation of
    Eqs. 43–44, which is not a derivative pair).

    Parameters
    ----------
    case : vbipem.config.Case
        Seismic parameters (``case.seismic``).
    x_supports : ndarray, shape (n_b,)
        Support coordinates, m.
    times : ndarray, shape (n_t,)
        Uniform analysis grid from 0, s.
    seed : int
        Seed of the sample's generator.

    Returns
    -------
    GroundMotion
    """
    from vbipem.excitation import make_coherency_model, modulation
    from vbipem.solvers.drivers.mcm import seismic_histories

    s = case.seismic
    dt = float(times[1] - times[0])
    _, _, acc = seismic_histories(case, x_supports, times, [np.random.default_rng(seed)])
    raw = np.ascontiguousarray(acc[:, :, 0])
    model = make_coherency_model(s.coherency, v_app=s.v_app_m_s, **s.coherency_params)
    lags = model.lags(x_supports)
    t_rel = times[None, :] - s.start_s - lags[:, None]
    env = modulation(t_rel, s.tb_s, s.tc_s, s.c)
    shapes = np.stack([env, env * np.maximum(t_rel, 0.0)])  # (2, n_b, n_t)
    v0, u0 = trapezoid_integrate(raw, dt)
    vs, us = trapezoid_integrate(shapes, dt)
    out = np.empty_like(raw)
    corr = np.zeros(raw.shape[0])
    for j in range(raw.shape[0]):
        # [v_shape(T); u_shape(T)] [α; β] = [v(T); u(T)]
        a_mat = np.array([[vs[0, j, -1], vs[1, j, -1]], [us[0, j, -1], us[1, j, -1]]])
        coef = np.linalg.solve(a_mat, np.array([v0[j, -1], u0[j, -1]]))
        delta = coef[0] * shapes[0, j] + coef[1] * shapes[1, j]
        out[j] = raw[j] - delta
        corr[j] = float(np.max(np.abs(delta)) / max(np.max(np.abs(raw[j])), 1e-300))
    vel, disp = trapezoid_integrate(out, dt)
    log.info(
        "ground motion (seed %d): peak |ü| %.4g m/s², |u| %.4g m; baseline correction %.3g",
        seed,
        float(np.max(np.abs(out))),
        float(np.max(np.abs(disp))),
        float(corr.max()),
    )
    return GroundMotion(dt, disp, vel, out, raw, corr)


# ---------------------------------------------------------------------------------------------
# vbipem side
# ---------------------------------------------------------------------------------------------


def output_span(case: Case, span: int = 6) -> int:
    """0-based span index of the output: span ``span`` (1-based), or the middle one if the
    bridge has fewer spans."""
    ns = case.bridge.n_spans
    return span - 1 if span <= ns else ns // 2


def vbipem_system(case: Case, part: str = "structure") -> CoupledSystem:
    """The train-less coupled system with the seismic influence matrix.

    ``part = "structure"`` is :func:`vbipem.coupling.system.build_system` itself (rails +
    fasteners + bridge, what the coupled analysis uses); ``"bridge"`` builds the same
    system on the bridge alone (girders, piers, bearings).
    """
    from vbipem.coupling.system import DIRECTIONS, CoupledSystem, build_system
    from vbipem.structure import build_structure, modal_basis, quasi_static_influence
    from vbipem.vehicle import build_train

    if case.train.cars:
        raise ValueError("the cross-check is train-less: set train.cars = []")
    if part == "structure":
        return build_system(case, with_seismic=True)
    if part != "bridge":
        raise ValueError(f"part {part!r}: must be 'structure' or 'bridge'")
    st = build_structure(case, "bridge")
    modes = modal_basis(
        st,
        case.analysis.mode_cap(st.n_free),
        max_frequency_hz=case.analysis.mode_band_hz,
    )
    phi = modes.phi
    cq = np.asarray(phi.T @ (st.C @ phi))
    R = None
    if case.analysis.seismic_formulation == "decomposition":
        R = np.asarray(quasi_static_influence(st))
    return CoupledSystem(
        case=case,
        structure=st,
        modes=modes,
        train=(train := build_train(case)),
        kinematics=train.kinematics,
        gauge=case.track.gauge_m,
        Cq=0.5 * (cq + cq.T),
        Kq=np.diag(modes.omega**2),
        R=R,
        seismic_direction=DIRECTIONS["y"],
        contact="perfect",
    )


def run_vbipem(case: Case, system: CoupledSystem, gm: GroundMotion, times: Array) -> dict[str, Any]:
    """Lateral displacement and acceleration of every span midpoint (absolute motion).

    Returns
    -------
    dict
        ``disp``, ``acc`` (n_t, n_spans) in m and m/s², ``wall_s`` (time stepping, s).
    """
    from vbipem.solvers.drivers.deterministic import GroundHistories, simulate

    gh = GroundHistories(gm.dt, gm.disp[:, :, None], gm.vel[:, :, None], gm.acc[:, :, None])
    t0 = time.perf_counter()
    ds = simulate(case, ground=gh, system=system, times=times)
    wall = time.perf_counter() - t0
    return {
        "disp": np.asarray(ds["bridge_lateral_displacement"].values[:, :, 0]),
        "acc": np.asarray(ds["bridge_lateral_acceleration"].values[:, :, 0]),
        "wall_s": wall,
    }


def fastener_positions(case: Case) -> Array:
    """Fastener x positions of the case (docs/conventions.md, docs/decisions.md D-20), m.

    (k + ½)·s over [−L_left, n_spans·span + L_right]; if that puts one on a span joint the
    first offset of ¼, ¾, ⅛, ⅜, ⅝, ⅞ that does not (the rule of vbipem's assembly, written
    out again from the case data).
    """
    tr, br = case.track, case.bridge
    s = tr.fastener_spacing_m
    l_left, l_right = case.approach_lengths_m()
    x0, x1 = -l_left, br.n_spans * br.span_m + l_right
    joints = br.span_m * np.arange(br.n_spans + 1)
    for off in (0.5, 0.25, 0.75, 0.125, 0.375, 0.625, 0.875):
        k0 = math.ceil(x0 / s - off - 1e-9)
        k1 = math.floor(x1 / s - off + 1e-9)
        xs = (np.arange(k0, k1 + 1) + off) * s
        if np.all(np.min(np.abs(xs[:, None] - joints[None, :]), axis=1) > 1e-6 * s):
            return np.asarray(xs, dtype=np.float64)
    raise ValueError("no fastener offset avoids the span joints")


def truncation_estimate(
    system: CoupledSystem, gm: GroundMotion, span: int, damping_term: bool = True
) -> Array:
    """Displacement the omitted modes add at a span midpoint, to leading order (m).

    In the decomposition u = R u_g + Φ q + (omitted modes), the dynamic load is
    F(t) = −(M R + M_fg) ü_g − (C R + C_fg) u̇_g (the second term if ``damping_term``). Modes
    far above the excitation respond quasi-statically, so the omitted part at the output row
    o is oᵀ (K⁻¹ − Φ Ω⁻² Φᵀ) F(t): the residual flexibility of the output (the static
    correction of the truncation, cf. :func:`vbipem.structure.residual_flexibility`).

    Returns
    -------
    ndarray, shape (n_t,)
        The estimated lateral displacement of the omitted modes at the midpoint of ``span``
        (0-based), m.
    """
    st = system.structure
    if system.R is None:
        raise ValueError("the estimate is for the decomposition formulation")
    cols = np.arange(system.n_supports) * 3 + system.seismic_direction
    o = np.asarray(st.midspan_rows("y")[[span]].toarray()).ravel()  # (n_free,)
    z = np.asarray(st.k_factor().solve(o))  # K⁻¹ o
    phi, om = system.modes.phi, system.modes.omega
    w = z - phi @ ((phi.T @ o) / om**2)  # (K⁻¹ − Φ Ω⁻² Φᵀ) o
    Rg = system.R[:, cols]
    lm = -(np.asarray(st.M @ Rg) + st.M_fg[:, cols].toarray())  # (n_free, n_b)
    est = (w @ lm) @ gm.acc
    if damping_term:
        lc = -(np.asarray(st.C @ Rg) + st.C_fg[:, cols].toarray())
        est = est + (w @ lc) @ gm.vel
    return np.asarray(est)


def agreement(a: Array, b: Array) -> dict[str, float]:
    """How far history ``a`` is from the reference ``b``.

    Returns
    -------
    dict
        ``max_rel`` = max|a − b| / max|b|, ``peak_a`` = max|a|, ``peak_b`` = max|b|,
        ``peak_rel`` = (max|a| − max|b|) / max|b|.
    """
    pb = float(np.max(np.abs(b)))
    pa = float(np.max(np.abs(a)))
    return {
        "max_rel": float(np.max(np.abs(a - b)) / pb),
        "peak_a": pa,
        "peak_b": pb,
        "peak_rel": (pa - pb) / pb,
    }

"""Multi-support seismic time history of the track–bridge structure, vbipem against OpenSees.

An independent check of vbipem's seismic route (modal structure, quasi-static decomposition,
Eqs. 34–46) with a full-DOF finite-element model of the same structure in OpenSees (McKenna,
Fenves & Scott, *Open System for Earthquake Engineering Simulation*, PEER / UC Berkeley;
``MultipleSupport`` pattern, imposed support displacements, Newmark average acceleration).

Pieces:

* :func:`ground_motion`: one ground-motion sample at every support from vbipem's own sampler
  (:func:`vbipem.solvers.mcm.seismic_histories`, wave-passage lags and modulation), made a
  *Newmark-consistent* triple (u, u̇, ü) so that the absolute formulation (OpenSees) and the
  quasi-static decomposition (vbipem) solve the same discrete problem
  (docs/_pending/opensees_decisions.md, O-1).
* :func:`vbipem_system` / :func:`run_vbipem`: the train-less coupled system (``part =
  "structure"``: rails + fasteners + bridge, or ``"bridge"``) through
  :func:`vbipem.solvers.deterministic.simulate`, i.e. the engine and integrator PEM uses.
* :func:`build_opensees` / :func:`run_opensees`: the same structure in OpenSeesPy —
  ``elasticBeamColumn`` girders, piers and rails (consistent mass), ``equalDOF`` bearings,
  rails on ``zeroLength`` fasteners (elastic spring + dashpot per direction) whose seats are
  ``rigidLink``-ed to girder nodes, element-level Rayleigh damping on girders and piers only
  (``region … -rayleigh``), ``imposedMotion`` of the lateral DOF at every abutment, pier base
  and approach seat.
* :func:`agreement`: max |a − b| / max |b| and the peaks of two histories.

The OpenSees import is lazy: only these functions need ``openseespy`` (a test dependency).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from vbipem.config import Case
    from vbipem.coupling.system import CoupledSystem

__all__ = [
    "GroundMotion",
    "OpenSeesModel",
    "agreement",
    "build_opensees",
    "fastener_positions",
    "ground_motion",
    "opensees_rayleigh",
    "output_span",
    "run_opensees",
    "run_vbipem",
    "trapezoid_integrate",
    "truncation_estimate",
    "vbipem_system",
]

log = logging.getLogger(__name__)

Array = NDArray[np.float64]

#: rail density used by vbipem's assembly (only ρA = rail mass per length enters)
_STEEL_DENSITY = 7850.0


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

    The acceleration is vbipem's sample (:func:`vbipem.solvers.mcm.seismic_histories`: the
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
    from vbipem.solvers.mcm import seismic_histories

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
        min(case.analysis.n_modes, st.n_free),
        max_frequency_hz=case.analysis.max_mode_frequency_hz,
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
        train=build_train(case),
        speed=case.train.speed_m_s,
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
    from vbipem.solvers.deterministic import GroundHistories, simulate

    gh = GroundHistories(gm.dt, gm.disp[:, :, None], gm.vel[:, :, None], gm.acc[:, :, None])
    t0 = time.perf_counter()
    ds = simulate(case, ground=gh, system=system, times=times)
    wall = time.perf_counter() - t0
    return {
        "disp": np.asarray(ds["bridge_lateral_displacement"].values[:, :, 0]),
        "acc": np.asarray(ds["bridge_lateral_acceleration"].values[:, :, 0]),
        "wall_s": wall,
    }


# ---------------------------------------------------------------------------------------------
# OpenSees side
# ---------------------------------------------------------------------------------------------


def fastener_positions(case: Case) -> Array:
    """Fastener x positions of the case (conventions.md, decisions.md D-20), m.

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


@dataclass
class OpenSeesModel:
    """Bookkeeping of the OpenSees domain built by :func:`build_opensees`.

    ``midspan_node[s]``: girder node at the midpoint of span s; ``n_nodes``,
    ``n_elements``, ``n_equations`` (after constraint handling, known once analysed);
    ``build_s``: wall time of the model definition (nodes, elements, constraints, ground
    motions), s.
    """

    part: str
    midspan_node: list[int]
    n_nodes: int
    n_elements: int
    n_bridge_elements: int
    n_fasteners: int
    n_imposed: int
    rayleigh: tuple[float, float]
    build_s: float = 0.0
    n_equations: int = 0
    info: dict[str, Any] = field(default_factory=dict)


def _sections(case: Case) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(A, E, G', J', Iy, Iz) of girder and pier for ``elasticBeamColumn``.

    OpenSees' consistent mass takes the torsional inertia as (m/A)·J·L/3 with J the torsion
    constant; vbipem's is ρ(I_y + I_z) (conventions.md). J' = I_y + I_z and G' = G J / J' keep
    G'J' = GJ and give the polar-moment inertia (as tests/test_structure_opensees.py).
    """
    br = case.bridge
    g, p = br.girder, br.pier
    nu = br.poisson_ratio

    def section(E: float, A: float, J: float, Iy: float, Iz: float) -> tuple[float, ...]:
        G = E / (2 * (1 + nu))
        ip = Iy + Iz
        return A, E, G * J / ip, ip, Iy, Iz

    gs = section(
        g.elastic_modulus_pa, g.area_m2, g.torsion_m4, g.vertical_inertia_m4, g.lateral_inertia_m4
    )
    ps = section(
        p.elastic_modulus_pa,
        p.area_m2,
        p.torsion_m4,
        p.longitudinal_inertia_m4,
        p.lateral_inertia_m4,
    )
    return gs, ps


def opensees_rayleigh(case: Case) -> tuple[float, float]:
    """Rayleigh (a₀ 1/s, a₁ s) for ``bridge.damping_ratio`` at the first two modes of the
    bridge alone (the bridge of tests/test_structure_opensees.py), from an OpenSees eigen
    analysis; the same rule as vbipem (decisions.md D-19).

    ARPACK (``-genBandArpack``) for the lowest six, of which the lowest two are used: the
    paper bridge's lowest modes are ten torsional ones within 3 % (one per span), six keep
    the Krylov space wide enough for the bottom of that cluster. (``-fullGenLapack`` is
    O(n³) on the dense matrices: minutes for the 5,000-DOF finely meshed bridge.)
    """
    import openseespy.opensees as ops

    zeta = case.bridge.damping_ratio
    if zeta <= 0:
        return 0.0, 0.0
    _define(case, "bridge", None, None)
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("BandGeneral")
    lam = np.sort(np.array(ops.eigen("-genBandArpack", 6)))[:2]
    ops.wipe()
    w1, w2 = np.sqrt(lam)
    return 2.0 * zeta * w1 * w2 / (w1 + w2), 2.0 * zeta / (w1 + w2)


def build_opensees(
    case: Case,
    part: str,
    gm: GroundMotion,
    rayleigh: tuple[float, float] | None = None,
) -> OpenSeesModel:
    """Define the case's structure and its multi-support excitation in OpenSees.

    Parameters
    ----------
    case : vbipem.config.Case
        The (train-less) case: bridge, track, approaches.
    part : {"structure", "bridge"}
        Rails + fasteners + bridge, or the bridge alone.
    gm : GroundMotion
        Lateral support motions (one per support; approach seats follow their abutment
        when ``track.approach_ground = "abutment"``).
    rayleigh : (a₀, a₁), optional
        Rayleigh coefficients for girders and piers; default :func:`opensees_rayleigh`.

    Returns
    -------
    OpenSeesModel
        Node bookkeeping; the domain is left defined for :func:`run_opensees`.
    """
    if part not in ("structure", "bridge"):
        raise ValueError(f"part {part!r}: must be 'structure' or 'bridge'")
    if case.bridge.bearing_offset_m != 0.0:
        raise NotImplementedError("the multi-support cross-check assumes bridge.bearing_offset_m=0")
    ab = rayleigh if rayleigh is not None else opensees_rayleigh(case)
    t0 = time.perf_counter()
    model = _define(case, part, gm, ab)
    model.build_s = time.perf_counter() - t0
    log.info(
        "OpenSees %s model: %d nodes, %d elements, %d imposed motions (%.2f s)",
        part,
        model.n_nodes,
        model.n_elements,
        model.n_imposed,
        model.build_s,
    )
    return model


def _define(
    case: Case,
    part: str,
    gm: GroundMotion | None,
    rayleigh: tuple[float, float] | None,
) -> OpenSeesModel:
    """The OpenSees domain; without ``gm`` the supports are fixed (for the eigen analysis)."""
    import openseespy.opensees as ops

    br, tr = case.bridge, case.track
    ns, span, ne, npe = br.n_spans, br.span_m, br.elements_per_span, br.pier.elements
    with_rails = part == "structure"
    ops.wipe()
    ops.model("basic", "-ndm", 3, "-ndf", 6)
    # along X: vecxz = Z -> local z = Z (Iz = lateral), local y = Y (Iy = vertical)
    ops.geomTransf("Linear", 1, 0.0, 0.0, 1.0)
    # piers along Z: vecxz = X -> local z = X (Iz: sway in y), local y = -Y (Iy: sway in x)
    ops.geomTransf("Linear", 2, 1.0, 0.0, 0.0)
    g_sec, p_sec = _sections(case)

    fx = fastener_positions(case) if with_rails else np.zeros(0)
    total = ns * span
    on_bridge = (fx > 0.0) & (fx < total)

    tag = 0
    ele = 0
    girder_eles: list[int] = []
    girder_ends: list[tuple[int, int]] = []
    midspan: list[int] = []
    node_at_x: dict[int, int] = {}  # fastener index -> girder node
    for s in range(ns):
        x_mesh = s * span + np.arange(ne + 1) * span / ne
        inside = np.flatnonzero(on_bridge & (fx > s * span) & (fx < (s + 1) * span))
        xs = np.concatenate([x_mesh, fx[inside], [s * span + 0.5 * span]])
        order = np.argsort(xs, kind="stable")
        xs = xs[order]
        keep = np.concatenate([[True], np.diff(xs) > 1e-9 * span])
        tags = np.cumsum(keep) + tag  # node tag of every (sorted) position
        src = np.empty(xs.size, dtype=np.int64)
        src[order] = np.arange(xs.size)
        for xv in xs[keep]:
            tag += 1
            ops.node(tag, float(xv), 0.0, 0.0)
        first = int(tags[0])
        last = tag
        for i in range(first, last):
            ele += 1
            ops.element(
                "elasticBeamColumn",
                ele,
                i,
                i + 1,
                *g_sec,
                1,
                "-mass",
                br.girder.density_kg_m3 * br.girder.area_m2,
                "-cMass",
            )
            girder_eles.append(ele)
        pos_tag = tags[src]  # tag of each unsorted position
        for k, fi in enumerate(inside):
            node_at_x[int(fi)] = int(pos_tag[ne + 1 + k])
        midspan.append(int(pos_tag[-1]))
        girder_ends.append((first, last))

    pier_top: dict[int, int] = {}
    pier_base: dict[int, int] = {}
    for j in range(1, ns):
        base = tag + 1
        for i in range(npe + 1):
            tag += 1
            ops.node(tag, j * span, 0.0, -br.pier.height_m + i * br.pier.height_m / npe)
        for i in range(npe):
            ele += 1
            ops.element(
                "elasticBeamColumn",
                ele,
                base + i,
                base + i + 1,
                *p_sec,
                2,
                "-mass",
                br.pier.density_kg_m3 * br.pier.area_m2,
                "-cMass",
            )
            girder_eles.append(ele)
        pier_top[j] = tag
        pier_base[j] = base
    n_bridge_eles = ele

    # supports: y is the excited DOF (imposed); without a ground motion everything is fixed
    free_y = 0 if gm is None else 1
    imposed: list[tuple[int, int]] = []  # (node, support 0-based)
    for j in range(1, ns):
        ops.fix(pier_base[j], 1, 1 - free_y, 1, 1, 1, 1)
        imposed.append((pier_base[j], j))
    for s, (left, right) in enumerate(girder_ends):
        # left bearing: x, y, z, θx tied; right bearing: y, z, θx tied (conventions.md)
        if s == 0:
            ops.fix(left, 1, 1 - free_y, 1, 1, 0, 0)
            imposed.append((left, 0))
        else:
            ops.equalDOF(pier_top[s], left, 1, 2, 3, 4)
        if s == ns - 1:
            ops.fix(right, 0, 1 - free_y, 1, 1, 0, 0)
            imposed.append((right, ns))
        else:
            ops.equalDOF(pier_top[s + 1], right, 2, 3, 4)

    n_fast = 0
    if with_rails:
        m_r = tr.rail_mass_per_length_kg_m
        rail_sec = (
            m_r / _STEEL_DENSITY,
            tr.rail_elastic_modulus_pa,
            tr.rail_elastic_modulus_pa / 2.6,
            1.0,
            tr.rail_vertical_inertia_m4,
            tr.rail_lateral_inertia_m4,
        )
        ops.uniaxialMaterial(
            "Elastic", 1, tr.fastener_lateral_stiffness_n_m, tr.fastener_lateral_damping_ns_m
        )
        ops.uniaxialMaterial(
            "Elastic", 2, tr.fastener_vertical_stiffness_n_m, tr.fastener_vertical_damping_ns_m
        )
        h_r = tr.rail_height_m
        moving = tr.approach_ground == "abutment" and gm is not None
        for y_r in (0.5 * tr.gauge_m, -0.5 * tr.gauge_m):
            first = tag + 1
            for xv in fx:
                tag += 1
                ops.node(tag, float(xv), y_r, h_r)
                ops.fix(tag, 1, 0, 0, 1, 0, 0)  # rail axial and torsion dropped (D-20)
            for i in range(fx.size - 1):
                ele += 1
                ops.element(
                    "elasticBeamColumn",
                    ele,
                    first + i,
                    first + i + 1,
                    *rail_sec,
                    1,
                    "-mass",
                    m_r,
                    "-cMass",
                )
            for i, xv in enumerate(fx):
                rail_node = first + i
                tag += 1
                seat = tag
                ops.node(seat, float(xv), y_r, h_r)
                if on_bridge[i]:
                    ops.rigidLink("beam", node_at_x[i], seat)
                else:
                    ops.fix(seat, 1, 0 if moving else 1, 1, 1, 1, 1)
                    if moving:
                        imposed.append((seat, 0 if xv <= 0.0 else ns))
                ele += 1
                ops.element("zeroLength", ele, seat, rail_node, "-mat", 1, 2, "-dir", 2, 3)
                n_fast += 1

    a0, a1 = rayleigh if rayleigh is not None else (0.0, 0.0)
    if a0 or a1:
        ops.region(1, "-ele", *girder_eles, "-rayleigh", a0, a1, 0.0, 0.0)

    if gm is not None:
        n_t = gm.n_t
        for j in range(ns + 1):
            for k, series in enumerate((gm.disp[j], gm.vel[j], gm.acc[j])):
                # one linearly extrapolated sample more: OpenSees' time after N steps is N·dt
                # up to round-off and may fall just past the last sample (the series is 0 there)
                vals = np.append(series, 2.0 * series[-1] - series[-2])
                ops.timeSeries("Path", 100 + 3 * j + k, "-dt", gm.dt, "-values", *vals.tolist())
        ops.pattern("MultipleSupport", 1)
        for j in range(ns + 1):
            ops.groundMotion(
                j + 1,
                "Plain",
                "-disp",
                100 + 3 * j,
                "-vel",
                100 + 3 * j + 1,
                "-accel",
                100 + 3 * j + 2,
            )
        for node, j in imposed:
            ops.imposedMotion(node, 2, j + 1)
        log.debug("OpenSees: %d time series of %d samples", 3 * (ns + 1), n_t)
    else:
        imposed = []
    return OpenSeesModel(
        part=part,
        midspan_node=midspan,
        n_nodes=tag,
        n_elements=ele,
        n_bridge_elements=n_bridge_eles,
        n_fasteners=n_fast,
        n_imposed=len(imposed),
        rayleigh=(a0, a1),
    )


def run_opensees(
    model: OpenSeesModel, n_steps: int, dt: float, span: int, system: str = "UmfPack"
) -> dict[str, Any]:
    """Transient analysis of the defined domain; lateral motion of one span midpoint.

    Newmark average acceleration (γ = ½, β = ¼), ``Linear -factorOnce`` (the problem is
    linear with a constant effective matrix), ``Transformation`` constraints, RCM numbering,
    the sparse solver ``system``.

    Returns
    -------
    dict
        ``disp``, ``acc`` (n_steps + 1,) absolute lateral displacement (m) and acceleration
        (m/s²) of the girder node at the midpoint of ``span`` (0-based), ``wall_s`` and
        ``n_equations``.
    """
    import openseespy.opensees as ops

    node = model.midspan_node[span]
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system(system)
    ops.algorithm("Linear", "-factorOnce")
    ops.integrator("Newmark", 0.5, 0.25)
    ops.analysis("Transient")
    disp = np.zeros(n_steps + 1)
    acc = np.zeros(n_steps + 1)
    t0 = time.perf_counter()
    for k in range(1, n_steps + 1):
        if ops.analyze(1, dt) != 0:
            raise RuntimeError(f"OpenSees analysis failed at step {k}")
        disp[k] = ops.nodeDisp(node, 2)
        acc[k] = ops.nodeAccel(node, 2)
    wall = time.perf_counter() - t0
    model.n_equations = int(ops.systemSize())
    ops.wipe()
    log.info("OpenSees: %d steps in %.2f s (%d equations)", n_steps, wall, model.n_equations)
    return {"disp": disp, "acc": acc, "wall_s": wall, "n_equations": model.n_equations}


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

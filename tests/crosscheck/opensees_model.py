"""The OpenSeesPy models of the cross-checks: the case's structure rebuilt by hand.

An independent check of vbipem's structure and seismic route with full-DOF finite-element
models of the same structure in OpenSees (McKenna, Fenves & Scott, *Open System for
Earthquake Engineering Simulation*, PEER / UC Berkeley), built from the case data alone:

* :func:`bridge_frequencies_hz`: the bridge (girders, piers, bearings; no track) with
  ``elasticBeamColumn`` consistent mass, ``equalDOF`` bearings, ``fix`` at abutments and pier
  bases, the bearing offset as nearly rigid massless arms; LAPACK eigen analysis.
* :func:`build_opensees` / :func:`run_opensees`: the structure under multi-support seismic
  motion — ``elasticBeamColumn`` girders, piers and rails (consistent mass), ``equalDOF``
  bearings, rails on ``zeroLength`` fasteners (elastic spring + dashpot per direction) whose
  seats are ``rigidLink``-ed to girder nodes, element-level Rayleigh damping on girders and
  piers only (``region … -rayleigh``), ``imposedMotion`` of the lateral DOF at every abutment,
  pier base and approach seat in a ``MultipleSupport`` pattern (absolute formulation), Newmark
  average acceleration.

Importing this module needs ``openseespy`` (a test dependency); the ground motion and the
vbipem side are :mod:`tests.crosscheck.harness`.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import openseespy.opensees as ops
from tests.crosscheck.harness import GroundMotion, fastener_positions

if TYPE_CHECKING:
    from vbipem.config import Case

__all__ = [
    "OpenSeesModel",
    "bridge_frequencies_hz",
    "build_opensees",
    "opensees_rayleigh",
    "opensees_version",
    "run_opensees",
]

log = logging.getLogger(__name__)

#: rail density used by vbipem's assembly (only ρA = rail mass per length enters)
_STEEL_DENSITY = 7850.0


def opensees_version() -> str:
    """The installed OpenSeesPy version (recorded with the stored outputs)."""
    from importlib.metadata import version

    return version("openseespy")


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
    constant; vbipem's is ρ(I_y + I_z) (docs/conventions.md). J' = I_y + I_z and G' = G J / J'
    keep G'J' = GJ and give the polar-moment inertia.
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


def bridge_frequencies_hz(case: Case, n_modes: int) -> np.ndarray:
    """The lowest ``n_modes`` natural frequencies (Hz) of the case's bridge in OpenSees.

    Girders, piers and bearings, no track, the mesh of the case (``bridge.elements_per_span``,
    ``bridge.pier.elements``). With ``bridge.bearing_offset_m`` = e the bearing points lie e
    below the girder centroid, joined to it by massless, practically rigid vertical arms (E
    and G 10⁴ × the girder's); OpenSees' ``-jntOffset`` would not carry the consistent mass
    through the offset. Eigen analysis by the full generalized LAPACK solver: the paper
    bridge has a 9-fold eigenvalue (spans 2–10 swinging longitudinally on identical piers)
    that single-vector ARPACK does not resolve.
    """
    br = case.bridge
    g, p = br.girder, br.pier
    ns, span, ne, npe = br.n_spans, br.span_m, br.elements_per_span, p.elements
    e_off = br.bearing_offset_m
    ops.wipe()
    ops.model("basic", "-ndm", 3, "-ndf", 6)
    # girders along X: vecxz = Z -> local z = Z (Iz = lateral), local y = Y (Iy = vertical)
    ops.geomTransf("Linear", 1, 0.0, 0.0, 1.0)
    # piers along Z: vecxz = X -> local z = X (Iz: sway in y = lateral), local y = -Y
    # (Iy: sway along x = longitudinal)
    ops.geomTransf("Linear", 2, 1.0, 0.0, 0.0)
    g_sec, p_sec = _sections(case)
    tag = 0
    ele = 0
    girder_ends: list[tuple[int, int]] = []
    for s in range(ns):
        first = tag + 1
        for i in range(ne + 1):
            tag += 1
            ops.node(tag, s * span + i * span / ne, 0.0, 0.0)
        for i in range(ne):
            ele += 1
            ops.element(
                "elasticBeamColumn",
                ele,
                first + i,
                first + i + 1,
                *g_sec,
                1,
                "-mass",
                g.density_kg_m3 * g.area_m2,
                "-cMass",
            )
        last = tag
        if e_off:
            ends = []
            for centre in (first, last):
                tag += 1
                x = ops.nodeCoord(centre)[0]
                ops.node(tag, x, 0.0, -e_off)
                ele += 1
                a, E, G, J, Iy, Iz = g_sec
                ops.element(
                    "elasticBeamColumn", ele, tag, centre, a, E * 1e4, G * 1e4, J, Iy, Iz, 2
                )
                ends.append(tag)
            girder_ends.append((ends[0], ends[1]))
        else:
            girder_ends.append((first, last))
    pier_top: dict[int, int] = {}
    for j in range(1, ns):  # supports 2 .. n_spans (0-based j)
        base = tag + 1
        for i in range(npe + 1):
            tag += 1
            ops.node(tag, j * span, 0.0, -e_off - p.height_m + i * p.height_m / npe)
        ops.fix(base, 1, 1, 1, 1, 1, 1)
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
                p.density_kg_m3 * p.area_m2,
                "-cMass",
            )
        pier_top[j] = tag
    for s, (left, right) in enumerate(girder_ends):
        # left bearing: x, y, z, θx tied; right bearing: y, z, θx tied (docs/conventions.md)
        if s == 0:
            ops.fix(left, 1, 1, 1, 1, 0, 0)
        else:
            ops.equalDOF(pier_top[s], left, 1, 2, 3, 4)
        if s == ns - 1:
            ops.fix(right, 0, 1, 1, 1, 0, 0)
        else:
            ops.equalDOF(pier_top[s + 1], right, 2, 3, 4)
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("BandGeneral")
    lam = np.array(ops.eigen("-fullGenLapack", n_modes))
    ops.wipe()
    return np.asarray(np.sort(np.sqrt(lam)) / (2 * np.pi))


def opensees_rayleigh(case: Case) -> tuple[float, float]:
    """Rayleigh (a₀ 1/s, a₁ s) for ``bridge.damping_ratio`` at the first two modes of the
    bridge alone (the model of :func:`bridge_frequencies_hz` without a bearing offset), from
    an OpenSees eigen analysis; the same rule as vbipem (docs/decisions.md D-19).

    ARPACK (``-genBandArpack``) for the lowest six, of which the lowest two are used: the
    paper bridge's lowest modes are ten torsional ones within 3 % (one per span), six keep
    the Krylov space wide enough for the bottom of that cluster. (``-fullGenLapack`` is
    O(n³) on the dense matrices: minutes for the 5,000-DOF finely meshed bridge.)
    """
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
        when ``track.approach_ground`` is "abutment" or "travelling": without a train the two
        are the same structure).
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
        # left bearing: x, y, z, θx tied; right bearing: y, z, θx tied (docs/conventions.md)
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
        moving = tr.approach_ground in ("abutment", "travelling") and gm is not None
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

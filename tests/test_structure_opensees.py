"""The paper bridge (girders, piers, bearings; no track) against an independent OpenSeesPy model.

Two routes to one answer (style.md): vbipem's vectorised assembly with master–slave bearings
versus OpenSees (McKenna et al., OpenSees, PEER/UC Berkeley; ``elasticBeamColumn`` with
consistent mass, ``equalDOF`` bearings, ``fix`` at abutments and pier bases, LAPACK eigen).
Both are Euler–Bernoulli frames with the same mesh, so the frequencies agree far inside the 1 %
the issue asks for; the test holds them to 1 %.
"""

from __future__ import annotations

import numpy as np
import openseespy.opensees as ops

from vbipem.config import load_case
from vbipem.structure import modes_table


def _opensees_bridge_hz(case, n_modes: int) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Natural frequencies (Hz) of the case's bridge built in OpenSees from the case data."""
    br = case.bridge
    g, p = br.girder, br.pier
    nu = br.poisson_ratio
    ns, span, ne, npe = br.n_spans, br.span_m, br.elements_per_span, p.elements
    e_off = br.bearing_offset_m
    ops.wipe()
    ops.model("basic", "-ndm", 3, "-ndf", 6)
    # girders along X: vecxz = Z -> local z = Z (Iz = lateral), local y = Y (Iy = vertical)
    ops.geomTransf("Linear", 1, 0.0, 0.0, 1.0)
    # piers along Z: vecxz = X -> local z = X (Iz: sway in y = lateral), local y = -Y
    # (Iy: sway along x = longitudinal)
    ops.geomTransf("Linear", 2, 1.0, 0.0, 0.0)

    # OpenSees' consistent mass takes the torsional inertia as (m/A)·J·L/3 with J the torsion
    # constant; the model's torsional inertia is ρ(I_y + I_z). Pass J' = I_y + I_z and
    # G' = G J / J' so that G'J' = GJ (stiffness) and the inertia uses the polar moment.
    def section(
        E: float, A: float, J: float, Iy: float, Iz: float
    ) -> tuple[float, float, float, float, float, float]:
        G = E / (2 * (1 + nu))
        ip = Iy + Iz
        return A, E, G * J / ip, ip, Iy, Iz

    g_sec = section(
        g.elastic_modulus_pa, g.area_m2, g.torsion_m4, g.vertical_inertia_m4, g.lateral_inertia_m4
    )
    p_sec = section(
        p.elastic_modulus_pa,
        p.area_m2,
        p.torsion_m4,
        p.longitudinal_inertia_m4,
        p.lateral_inertia_m4,
    )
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
            # bearing points e below the centroid, joined by massless, practically rigid
            # vertical arms (E and G 10⁴ × the girder's)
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
        # left bearing: x, y, z, θx tied; right bearing: y, z, θx tied (conventions.md)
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
    # full generalized LAPACK solver: the paper bridge has a 9-fold eigenvalue (spans 2-10
    # swinging longitudinally on identical piers) that single-vector ARPACK does not resolve
    lam = np.array(ops.eigen("-fullGenLapack", n_modes))
    ops.wipe()
    return np.sort(np.sqrt(lam)) / (2 * np.pi)


def test_paper_bridge_first_20_frequencies_match_opensees() -> None:
    """First 20 natural frequencies of the paper bridge (10 spans, 9 piers; the bridge part
    of ``vbipem modes``) within 1 % of OpenSeesPy."""
    case = load_case("paper")
    ours = np.array([r["frequency_hz"] for r in modes_table(case, "bridge", 20)])
    ref = _opensees_bridge_hz(case, 20)
    np.testing.assert_allclose(ours, ref, rtol=1e-2)
    # in fact the two discretisations are the same, so they agree to solver precision
    np.testing.assert_allclose(ours, ref, rtol=1e-6)


def test_reduced_bridge_with_bearing_offset_matches_opensees() -> None:
    """Three spans with the girder centroid 1.2 m above the bearings: vbipem's master–slave
    rigid arm (u_x = u_x,s + e θy, u_y = u_y,s − e θx) against OpenSees with explicit, nearly
    rigid, massless arms; first 12 frequencies within 1 % (they agree to 2e-7). (OpenSees'
    ``-jntOffset`` does not carry the consistent mass through the offset and differs by 1.6 %.)"""
    case = load_case("paper").with_overrides(
        {
            "bridge.n_spans": 3,
            "bridge.elements_per_span": 6,
            "bridge.pier.elements": 3,
            "bridge.bearing_offset_m": 1.2,
        }
    )
    ours = np.array([r["frequency_hz"] for r in modes_table(case, "bridge", 12)])
    ref = _opensees_bridge_hz(case, 12)
    np.testing.assert_allclose(ours, ref, rtol=1e-2)
    np.testing.assert_allclose(ours, ref, rtol=1e-5)

"""The default girder mesh against the closed forms of one simply supported span."""

from __future__ import annotations

import numpy as np
import pytest

from vbipem.structure.report import modes_table


def _closed_forms(case):
    """f_1 = (π/L)² √(EI/(ρA)) / 2π of an Euler–Bernoulli beam pinned at both ends and
    f_n = n/(2L) √(GJ/(ρ I_p)) of a shaft twisted against both end restraints (Saint-Venant
    torsion with the section's polar inertia I_p = I_y + I_z; Timoshenko, Vibration Problems
    in Engineering, §§ 5.3, 5.7), for the girder of one span."""
    g, L = case.bridge.girder, case.bridge.span_m
    E, rho, A = g.elastic_modulus_pa, g.density_kg_m3, g.area_m2
    G = E / (2 * (1 + case.bridge.poisson_ratio))
    ip = g.vertical_inertia_m4 + g.lateral_inertia_m4
    f_vert = (np.pi / L) ** 2 * np.sqrt(E * g.vertical_inertia_m4 / (rho * A)) / (2 * np.pi)
    f_tors = [n / (2 * L) * np.sqrt(G * g.torsion_m4 / (rho * ip)) for n in (1, 2)]
    return f_vert, f_tors


def _mesh_modes(case):
    rows = modes_table(case, "bridge", 12)
    vert = [r["frequency_hz"] for r in rows if r["character"] == "vertical"]
    tors = [r["frequency_hz"] for r in rows if r["character"] == "torsional"]
    return vert[0], tors[:2]


def test_default_girder_mesh_meets_the_closed_forms(paper_case):
    """At the default mesh the first vertical and the first two torsion modes of one span are
    within 0.5 % of the closed forms; at 8 elements per span the second torsion mode is more
    than 2 % high (linear torsion elements converge as h²)."""
    one = paper_case.with_overrides({"bridge.n_spans": 1})
    f_vert, f_tors = _closed_forms(one)
    vert, tors = _mesh_modes(one)
    assert vert == pytest.approx(f_vert, rel=5e-3)
    for got, ref in zip(tors, f_tors, strict=True):
        assert got == pytest.approx(ref, rel=5e-3)
    _, coarse = _mesh_modes(one.with_overrides({"bridge.elements_per_span": 8}))
    assert coarse[1] / f_tors[1] - 1 > 0.02

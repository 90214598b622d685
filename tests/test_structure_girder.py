"""A simply supported girder (one span on rigid abutments) against Euler–Bernoulli closed forms."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from vbipem.config import load_case
from vbipem.structure import build_structure, energy_shares, modal_basis, modes_table


def _single_span(elements: int):  # type: ignore[no-untyped-def]
    return load_case("paper").with_overrides(
        {"bridge.n_spans": 1, "bridge.elements_per_span": elements}
    )


def _exact_hz(case, n: int, plane: str) -> float:  # type: ignore[no-untyped-def]
    """f_n = (nπ/L)² √(EI/m) / (2π): simply supported Euler–Bernoulli beam (Clough & Penzien,
    Dynamics of Structures, 2nd ed., Eq. 18-22; Blevins, Formulas for Natural Frequency and
    Mode Shape, Table 8-1)."""
    g = case.bridge.girder
    ei = g.elastic_modulus_pa * (
        g.vertical_inertia_m4 if plane == "vertical" else g.lateral_inertia_m4
    )
    m = g.density_kg_m3 * g.area_m2
    L = case.bridge.span_m
    return float((n * np.pi / L) ** 2 * np.sqrt(ei / m) / (2 * np.pi))


def _bending_hz(case, plane: str, count: int = 3) -> np.ndarray:  # type: ignore[no-untyped-def]
    st = build_structure(case, "bridge")
    modes = modal_basis(st, min(40, st.n_free), method="dense")
    shares = energy_shares(st, modes)
    col = 3 if plane == "lateral" else 4  # CHARACTERS order: rail pier long lat vert tors
    sel = np.flatnonzero(shares[:, col] > 0.9)[:count]
    assert sel.size == count, f"only {sel.size} {plane} modes found"
    return np.asarray(modes.frequency_hz[sel])


@pytest.mark.parametrize("plane", ["vertical", "lateral"])
def test_first_three_bending_frequencies_within_half_percent(plane: str) -> None:
    """Default mesh (8 elements per span): first three vertical and lateral frequencies of
    the simply supported girder within 0.5 % of (nπ/L)²√(EI/m)/(2π)."""
    case = _single_span(8)
    f = _bending_hz(case, plane)
    exact = np.array([_exact_hz(case, n, plane) for n in (1, 2, 3)])
    np.testing.assert_allclose(f, exact, rtol=5e-3)
    assert np.all(f >= exact * (1 - 1e-9))  # consistent mass: upper bounds (Rayleigh–Ritz)


@pytest.mark.parametrize("plane", ["vertical", "lateral"])
def test_frequency_error_converges_at_h4(plane: str) -> None:
    """The frequency error of consistent-mass Hermite elements is O(h⁴) (Strang & Fix,
    An Analysis of the FEM, §6.3: eigenvalue error O(h^{2(k+1−m)}) with k = 3, m = 2).
    Fit log(error) against log(h) for modes 1–3 and assert the slope."""
    meshes = np.array([4, 8, 16])
    errs = []
    for ne in meshes:
        case = _single_span(int(ne))
        f = _bending_hz(case, plane)
        exact = np.array([_exact_hz(case, n, plane) for n in (1, 2, 3)])
        errs.append(f / exact - 1.0)
    err = np.array(errs)  # (mesh, mode)
    h = 1.0 / meshes
    for mode in range(3):
        slope = np.polyfit(np.log(h), np.log(err[:, mode]), 1)[0]
        assert 3.7 < slope < 4.3, f"mode {mode + 1}: slope {slope:.2f}"


def test_midspan_static_deflection_and_rows() -> None:
    """A central vertical load P on a single span: midspan_rows('z') reads PL³/(48EI)
    (Timoshenko & Gere, Table G-2), and 'y' reads 0."""
    case = _single_span(8)
    st = build_structure(case, "bridge")
    rows_z = st.midspan_rows("z")
    rows_y = st.midspan_rows("y")
    P = 1.0e6
    f = np.asarray(rows_z.toarray()).ravel() * P  # load at the midspan node via the same row
    u = spla.splu(st.K.tocsc()).solve(f)
    g = case.bridge.girder
    L = case.bridge.span_m
    exact = P * L**3 / (48 * g.elastic_modulus_pa * g.vertical_inertia_m4)
    np.testing.assert_allclose(rows_z @ u, [exact], rtol=1e-10)
    np.testing.assert_allclose(rows_y @ u, [0.0], atol=1e-12)


def test_modes_table_single_span() -> None:
    """modes_table gives ascending frequencies and one of the known characters."""
    rows = modes_table(_single_span(8), "bridge", 6)
    f = [r["frequency_hz"] for r in rows]
    assert f == sorted(f)
    assert [r["mode"] for r in rows] == list(range(1, 7))
    assert {r["character"] for r in rows} <= {
        "rail",
        "pier",
        "longitudinal",
        "lateral",
        "vertical",
        "torsional",
    }
    assert rows[0]["character"] in ("vertical", "torsional")

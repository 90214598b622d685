"""The 3D Euler–Bernoulli beam element and the Hermite interpolation (vbipem.structure.beam,
vbipem.structure.hermite) against closed forms."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as spla
from hypothesis import given, settings
from hypothesis import strategies as st

from vbipem.structure.beam import (
    BeamElements,
    assemble,
    beam_local_mass,
    beam_local_stiffness,
    beam_rotation,
    to_global,
)
from vbipem.structure.hermite import hermite_shape, locate

E, G, A, IY, IZ, J, RHO = 2.1e11, 8.1e10, 0.01, 3.0e-5, 8.0e-6, 1.5e-6, 7850.0


def _random_elements(rng: np.random.Generator, n: int) -> BeamElements:
    pi = rng.normal(size=(n, 3))
    pj = pi + rng.normal(size=(n, 3)) * 3.0
    ref = rng.normal(size=(n, 3))
    return BeamElements.create(
        pi,
        pj,
        ref,
        E=rng.uniform(1e9, 3e11, n),
        G=rng.uniform(1e9, 1e11, n),
        A=rng.uniform(0.001, 10, n),
        Iy=rng.uniform(1e-6, 50, n),
        Iz=rng.uniform(1e-6, 50, n),
        J=rng.uniform(1e-6, 50, n),
        rho=rng.uniform(1000, 8000, n),
    )


def _rigid_modes(xyz_i: np.ndarray, xyz_j: np.ndarray) -> np.ndarray:
    """(12, 6) rigid-body displacements u = t + θ × r of a 2-node element."""
    out = np.zeros((12, 6))
    for node, p in enumerate((xyz_i, xyz_j)):
        for a in range(3):
            out[6 * node + a, a] = 1.0  # translations
            e = np.zeros(3)
            e[a] = 1.0
            out[6 * node : 6 * node + 3, 3 + a] = np.cross(e, p)
            out[6 * node + 3 + a, 3 + a] = 1.0
    return out


def test_element_matrices_symmetric() -> None:
    """K and M of any element, in any orientation, are symmetric (Maxwell–Betti)."""
    el = _random_elements(np.random.default_rng(1), 50)
    for a in (el.stiffness(), el.mass(), el.stiffness_local(), el.mass_local()):
        np.testing.assert_allclose(a, a.transpose(0, 2, 1), rtol=0, atol=1e-9 * np.abs(a).max())


def test_free_element_has_exactly_six_zero_eigenvalues() -> None:
    """A free 3D beam has six rigid-body modes (Cook et al., Concepts and Applications of FEA,
    4th ed., §2.4): exactly six zero eigenvalues of K, and t + θ × r spans the null space."""
    el = _random_elements(np.random.default_rng(2), 40)
    k = el.stiffness()
    for i in range(el.n):
        w = np.linalg.eigvalsh(k[i])
        tol = 1e-10 * w.max()
        assert np.count_nonzero(np.abs(w) < tol) == 6
        assert np.all(w > -tol)
        rb = _rigid_modes(el.xyz_i[i], el.xyz_j[i])
        np.testing.assert_allclose(k[i] @ rb, 0.0, atol=1e-9 * w.max())


def test_total_mass_is_rho_a_l() -> None:
    """A unit rigid translation in each direction gives kinetic mass uᵀ M u = ρAL, and a unit
    rigid rotation about the element axis gives ρ I_p L (consistent mass, Przemieniecki 1968
    Eq. 11.42)."""
    el = _random_elements(np.random.default_rng(3), 30)
    m = el.mass()
    L = el.length
    lam = el.rotation()
    for d in range(3):
        u = np.zeros(12)
        u[[d, 6 + d]] = 1.0
        np.testing.assert_allclose(np.einsum("i,nij,j->n", u, m, u), el.rho * el.A * L, rtol=1e-12)
    ml = el.mass_local()
    u = np.zeros(12)
    u[[3, 9]] = 1.0
    np.testing.assert_allclose(np.einsum("i,nij,j->n", u, ml, u), el.rho * el.Ip * L, rtol=1e-12)
    assert lam.shape == (30, 3, 3)


def _cantilever(n_el: int, direction: np.ndarray, ref: np.ndarray) -> tuple[np.ndarray, float]:
    """Tip flexibility (6×6) of a cantilever of length 4 m along ``direction``."""
    length = 4.0
    nodes = np.outer(np.linspace(0, length, n_el + 1), direction)
    el = BeamElements.create(nodes[:-1], nodes[1:], ref, E=E, G=G, A=A, Iy=IY, Iz=IZ, J=J, rho=RHO)
    dofs = (6 * np.arange(n_el)[:, None] + np.arange(12)[None, :]).astype(np.int64)
    K = assemble(el.stiffness(), dofs, 6 * (n_el + 1))
    Kf = K[6:, 6:].tocsc()
    rhs = np.zeros((Kf.shape[0], 6))
    rhs[-6:, :] = np.eye(6)
    flex = spla.splu(Kf).solve(rhs)[-6:, :]
    return flex, length


@pytest.mark.parametrize(
    ("direction", "ref"),
    [
        (np.array([1.0, 0, 0]), np.array([0.0, 1, 0])),
        (np.array([0, 0, 1.0]), np.array([0.0, 1, 0])),
        (np.array([0.6, 0.0, 0.8]), np.array([0.0, 1, 0])),
    ],
)
def test_cantilever_tip_deflection(direction: np.ndarray, ref: np.ndarray) -> None:
    """Tip deflection of a cantilever: PL³/(3EI) in bending, PL/(EA) axially, TL/(GJ) in
    torsion, ML²/(2EI) tip displacement under a tip moment (Timoshenko & Gere, Mechanics of
    Materials, Table G-1). Exact for Hermite elements, in any orientation."""
    flex, L = _cantilever(3, direction, ref)
    lam = beam_rotation(np.zeros(3), direction, ref)[0]
    T = np.zeros((6, 6))
    T[:3, :3] = lam
    T[3:, 3:] = lam
    fl = T @ flex @ T.T  # local axes
    np.testing.assert_allclose(fl[0, 0], L / (E * A), rtol=1e-10)
    np.testing.assert_allclose(fl[1, 1], L**3 / (3 * E * IZ), rtol=1e-10)
    np.testing.assert_allclose(fl[2, 2], L**3 / (3 * E * IY), rtol=1e-10)
    np.testing.assert_allclose(fl[3, 3], L / (G * J), rtol=1e-10)
    # tip moment about z' turns the tip by +ML/(EI) and moves it +ML²/(2EI) along y'
    np.testing.assert_allclose(fl[1, 5], L**2 / (2 * E * IZ), rtol=1e-10)
    np.testing.assert_allclose(fl[5, 5], L / (E * IZ), rtol=1e-10)
    # θy' = −w': a moment about y' moves the tip along −z'
    np.testing.assert_allclose(fl[2, 4], -(L**2) / (2 * E * IY), rtol=1e-10)


@pytest.mark.parametrize("n_el", [2, 4, 6])
def test_simply_supported_midspan_deflection(n_el: int) -> None:
    """Mid-span deflection of a simply supported beam under a central load,
    PL³/(48EI) (Timoshenko & Gere, Table G-2, case 4); Hermite elements are nodally exact."""
    L = 24.0
    nodes = np.column_stack([np.linspace(0, L, n_el + 1), np.zeros(n_el + 1), np.zeros(n_el + 1)])
    el = BeamElements.create(
        nodes[:-1], nodes[1:], (0, 1, 0), E=E, G=G, A=A, Iy=IY, Iz=IZ, J=J, rho=RHO
    )
    dofs = (6 * np.arange(n_el)[:, None] + np.arange(12)[None, :]).astype(np.int64)
    K = assemble(el.stiffness(), dofs, 6 * (n_el + 1)).tolil()
    fixed = [0, 1, 2, 3, 6 * n_el + 1, 6 * n_el + 2]  # pin + roller, torsion held at one end
    free = np.setdiff1d(np.arange(6 * (n_el + 1)), fixed)
    Kf = K.tocsr()[free][:, free].tocsc()
    mid = 6 * (n_el // 2)
    f = np.zeros(6 * (n_el + 1))
    f[mid + 1] = 1.0  # lateral y
    f[mid + 2] = 2.0  # vertical z
    u = np.zeros_like(f)
    u[free] = spla.splu(Kf).solve(f[free])
    np.testing.assert_allclose(u[mid + 1], 1.0 * L**3 / (48 * E * IZ), rtol=1e-10)
    np.testing.assert_allclose(u[mid + 2], 2.0 * L**3 / (48 * E * IY), rtol=1e-10)


def test_stack_functions_agree_with_dataclass() -> None:
    """The free functions and the BeamElements methods are one implementation."""
    el = _random_elements(np.random.default_rng(4), 5)
    k = to_global(
        beam_local_stiffness(el.length, el.E, el.G, el.A, el.Iy, el.Iz, el.J), el.rotation()
    )
    np.testing.assert_array_equal(k, el.stiffness())
    m = beam_local_mass(el.length, el.rho, el.A, el.Ip)
    np.testing.assert_array_equal(m, el.mass_local())
    both = el + el
    assert both.n == 10


def test_assemble_sums_duplicates_and_drops_negative() -> None:
    stack = np.ones((2, 2, 2))
    dofs = np.array([[0, 1], [1, -1]])
    K = assemble(stack, dofs, 2).toarray()
    np.testing.assert_array_equal(K, [[1, 1], [1, 2]])


# ---- Hermite -----------------------------------------------------------------------------


@settings(max_examples=50, deadline=None)
@given(
    c=st.lists(st.floats(-10, 10), min_size=4, max_size=4),
    L=st.floats(0.1, 5.0),
    xi=st.floats(0.0, 1.0),
)
def test_hermite_reproduces_cubics_exactly(c: list[float], L: float, xi: float) -> None:
    """Cubic Hermite interpolation is exact for any cubic p(x) (its shape functions span
    P3; Zienkiewicz & Taylor, The FEM, Vol. 2, §1.2), and so are its first two derivatives."""
    p = np.polynomial.Polynomial(c)
    dp, ddp = p.deriv(), p.deriv(2)
    nodal = np.array([p(0.0), dp(0.0), p(L), dp(L)])
    n, nx, nxx = hermite_shape(xi, L)
    x = xi * L
    scale = 1 + np.abs(c).sum() * (1 + L) ** 3
    assert abs(n @ nodal - p(x)) < 1e-12 * scale
    assert abs(nx @ nodal - dp(x)) < 1e-11 * scale
    assert abs(nxx @ nodal - ddp(x)) < 1e-10 * scale


def test_hermite_derivatives_match_finite_differences() -> None:
    """N_x and N_xx equal central finite differences of N (error O(h²))."""
    L = 0.6
    xi = np.linspace(0.05, 0.95, 19)
    h = 1e-4
    n_p, nx_p, _ = hermite_shape(xi + h / L, L)
    n_m, nx_m, _ = hermite_shape(xi - h / L, L)
    n0, nx0, nxx0 = hermite_shape(xi, L)
    np.testing.assert_allclose((n_p - n_m) / (2 * h), nx0, atol=1e-7)
    np.testing.assert_allclose((nx_p - nx_m) / (2 * h), nxx0, atol=1e-6)
    np.testing.assert_allclose((n_p - 2 * n0 + n_m) / h**2, nxx0, atol=1e-4)


def test_locate_rejects_positions_outside() -> None:
    nodes = np.array([0.0, 1.0, 2.5])
    e, xi, le = locate(nodes, [0.0, 1.0, 2.0, 2.5])
    np.testing.assert_array_equal(e, [0, 1, 1, 1])
    np.testing.assert_allclose(xi, [0, 0, 2 / 3, 1])
    np.testing.assert_allclose(le, [1, 1.5, 1.5, 1.5])
    with pytest.raises(ValueError, match=r"2\.6"):
        locate(nodes, [1.0, 2.6])
    with pytest.raises(ValueError, match="nan"):
        locate(nodes, [np.nan])

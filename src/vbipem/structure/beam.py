"""3D Euler–Bernoulli beam elements, vectorised over a stack of elements.

Local axes of an element: x' from node i to node j, y' and z' the principal axes of the
section (z' = x' × y'). Local DOF order per node (6 per node, 12 per element)::

    0 u (x')   1 v (y')   2 w (z')   3 θx' (torsion)   4 θy'   5 θz'

with right-handed rotations, so that for bending in the x'–y' plane θz' = +dv/dx' and in
the x'–z' plane θy' = −dw/dx'. ``Iy`` is the second moment about y' (resists w), ``Iz``
the one about z' (resists v).

The stiffness and consistent mass matrices are the standard ones of Przemieniecki,
*Theory of Matrix Structural Analysis* (1968), Eqs. 5.115 and 11.42 (see also Cook et al.,
*Concepts and Applications of FEA*, 4th ed., §2.4 and §11.3); the torsional inertia uses
the polar moment I_p = I_y + I_z (the torsional stiffness uses J). Every function
works on arrays of shape (n_el, ...) and returns (n_el, 12, 12) stacks; :func:`assemble`
turns a stack into one sparse matrix with a single COO → CSR conversion.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "BeamElements",
    "assemble",
    "beam_local_mass",
    "beam_local_stiffness",
    "beam_rotation",
    "to_global",
]

FloatArray = NDArray[np.float64]


def _f(a: ArrayLike, n: int) -> FloatArray:
    out = np.broadcast_to(np.asarray(a, dtype=float), (n,))
    return np.ascontiguousarray(out)


def beam_local_stiffness(
    length: ArrayLike,
    E: ArrayLike,
    G: ArrayLike,
    A: ArrayLike,
    Iy: ArrayLike,
    Iz: ArrayLike,
    J: ArrayLike,
) -> FloatArray:
    """Local 12×12 stiffness matrices of 3D Euler–Bernoulli beams.

    Parameters
    ----------
    length : array_like, shape (n_el,)
        Element lengths, m.
    E, G : array_like
        Young's and shear moduli, Pa (broadcast to n_el).
    A : array_like
        Cross-sectional area, m².
    Iy, Iz : array_like
        Second moments of area about the local y' and z' axes, m⁴.
    J : array_like
        Saint-Venant torsion constant, m⁴.

    Returns
    -------
    ndarray, shape (n_el, 12, 12)
        Local stiffness, N/m, N/rad, N m/rad in the DOF order of the module docstring.
    """
    L = np.atleast_1d(np.asarray(length, dtype=float))
    n = L.size
    E_, G_, A_, Iy_, Iz_, J_ = (_f(v, n) for v in (E, G, A, Iy, Iz, J))
    k = np.zeros((n, 12, 12))
    ea = E_ * A_ / L
    gj = G_ * J_ / L
    for i, j, val in ((0, 0, ea), (6, 6, ea), (0, 6, -ea), (3, 3, gj), (9, 9, gj), (3, 9, -gj)):
        k[:, i, j] = val
    # bending in x'-y' (v, θz = +v'):   DOFs 1, 5, 7, 11
    # bending in x'-z' (w, θy = -w'):   DOFs 2, 4, 8, 10 (rotation signs flipped)
    for (a, b, c, d), EI, s in (((1, 5, 7, 11), E_ * Iz_, 1.0), ((2, 4, 8, 10), E_ * Iy_, -1.0)):
        k12 = 12 * EI / L**3
        k6 = 6 * EI / L**2
        k4 = 4 * EI / L
        k2 = 2 * EI / L
        k[:, a, a] = k12
        k[:, c, c] = k12
        k[:, a, c] = -k12
        k[:, a, b] = s * k6
        k[:, a, d] = s * k6
        k[:, b, c] = -s * k6
        k[:, c, d] = -s * k6
        k[:, b, b] = k4
        k[:, d, d] = k4
        k[:, b, d] = k2
    return _symmetrise_upper(k)


def beam_local_mass(length: ArrayLike, rho: ArrayLike, A: ArrayLike, Ip: ArrayLike) -> FloatArray:
    """Local 12×12 consistent mass matrices of 3D Euler–Bernoulli beams.

    Translational inertia ρA (axial: ρAL/6·[2 1; 1 2]; bending: the cubic-Hermite
    consistent matrix ρAL/420·[156 22L 54 −13L; …]); torsional inertia ρ I_p L/6·[2 1; 1 2].
    Rotary inertia of the section in bending is neglected (Euler–Bernoulli).

    Parameters
    ----------
    length : array_like, shape (n_el,)
        Element lengths, m.
    rho : array_like
        Density, kg/m³.
    A : array_like
        Cross-sectional area, m².
    Ip : array_like
        Polar moment of the section used for torsional inertia (I_y + I_z), m⁴.

    Returns
    -------
    ndarray, shape (n_el, 12, 12)
        Local mass, kg, kg m, kg m² in the DOF order of the module docstring.
    """
    L = np.atleast_1d(np.asarray(length, dtype=float))
    n = L.size
    rho_, A_, Ip_ = (_f(v, n) for v in (rho, A, Ip))
    m = np.zeros((n, 12, 12))
    mt = rho_ * A_ * L
    mr = rho_ * Ip_ * L
    for i, j, val in (
        (0, 0, mt / 3),
        (6, 6, mt / 3),
        (0, 6, mt / 6),
        (3, 3, mr / 3),
        (9, 9, mr / 3),
        (3, 9, mr / 6),
    ):
        m[:, i, j] = val
    c = mt / 420
    for (a, b, cc, d), s in (((1, 5, 7, 11), 1.0), ((2, 4, 8, 10), -1.0)):
        m[:, a, a] = 156 * c
        m[:, cc, cc] = 156 * c
        m[:, a, cc] = 54 * c
        m[:, a, b] = s * 22 * L * c
        m[:, a, d] = -s * 13 * L * c
        m[:, b, cc] = s * 13 * L * c
        m[:, cc, d] = -s * 22 * L * c
        m[:, b, b] = 4 * L**2 * c
        m[:, d, d] = 4 * L**2 * c
        m[:, b, d] = -3 * L**2 * c
    return _symmetrise_upper(m)


def _symmetrise_upper(a: FloatArray) -> FloatArray:
    """Fill the strict lower triangle of each matrix from its upper triangle."""
    iu = np.triu_indices(a.shape[-1], 1)
    a[:, iu[1], iu[0]] = a[:, iu[0], iu[1]]
    return a


def beam_rotation(xyz_i: ArrayLike, xyz_j: ArrayLike, ref_y: ArrayLike) -> FloatArray:
    """Direction cosines of the local element axes.

    Parameters
    ----------
    xyz_i, xyz_j : array_like, shape (n_el, 3)
        Global coordinates of the element end nodes, m.
    ref_y : array_like, shape (n_el, 3) or (3,)
        A vector in the local x'–y' plane giving the direction of y' (it is
        orthogonalised against x'); must not be parallel to the element.

    Returns
    -------
    ndarray, shape (n_el, 3, 3)
        λ with rows x', y', z' in global components (u_local = λ u_global).

    Raises
    ------
    ValueError
        If an element has zero length or ``ref_y`` is parallel to it.
    """
    pi = np.atleast_2d(np.asarray(xyz_i, dtype=float))
    pj = np.atleast_2d(np.asarray(xyz_j, dtype=float))
    d = pj - pi
    L = np.linalg.norm(d, axis=1)
    if np.any(L <= 0):
        raise ValueError(f"zero-length element(s) at index {np.flatnonzero(L <= 0)[:5].tolist()}")
    ex = d / L[:, None]
    r = np.broadcast_to(np.asarray(ref_y, dtype=float), ex.shape)
    ey = r - np.sum(r * ex, axis=1, keepdims=True) * ex
    ny = np.linalg.norm(ey, axis=1)
    if np.any(ny < 1e-9 * np.linalg.norm(r, axis=1)):
        raise ValueError("ref_y is parallel to an element axis")
    ey = ey / ny[:, None]
    ez = np.cross(ex, ey)
    return np.stack([ex, ey, ez], axis=1)


def to_global(k_local: FloatArray, lam: FloatArray) -> FloatArray:
    """Transform element matrices to global axes, K = Tᵀ K' T with T = diag(λ, λ, λ, λ).

    Parameters
    ----------
    k_local : ndarray, shape (n_el, 12, 12)
        Matrices in local axes.
    lam : ndarray, shape (n_el, 3, 3)
        Direction cosines from :func:`beam_rotation`.

    Returns
    -------
    ndarray, shape (n_el, 12, 12)
        Matrices in global axes (same units).
    """
    n = k_local.shape[0]
    k5 = k_local.reshape(n, 4, 3, 4, 3)
    kg = np.einsum("nca,nIcJd,ndb->nIaJb", lam, k5, lam, optimize=True)
    return kg.reshape(n, 12, 12)


def assemble(
    stack: FloatArray, dofs: NDArray[np.integer], n_dofs: int, n_cols: int | None = None
) -> sp.csr_matrix:
    """Assemble a stack of element matrices into one sparse matrix.

    Parameters
    ----------
    stack : ndarray, shape (n_el, p, p)
        Element matrices.
    dofs : ndarray of int, shape (n_el, p)
        Global DOF index of each element DOF; entries < 0 are dropped.
    n_dofs : int
        Number of rows (and columns unless ``n_cols`` is given).
    n_cols : int, optional
        Number of columns.

    Returns
    -------
    scipy.sparse.csr_matrix, shape (n_dofs, n_cols or n_dofs)
        Σ over elements, duplicates summed.
    """
    p = stack.shape[-1]
    rows = np.broadcast_to(dofs[:, :, None], (dofs.shape[0], p, p)).ravel()
    cols = np.broadcast_to(dofs[:, None, :], (dofs.shape[0], p, p)).ravel()
    data = stack.ravel()
    keep = (rows >= 0) & (cols >= 0)
    shape = (n_dofs, n_dofs if n_cols is None else n_cols)
    out = sp.coo_matrix((data[keep], (rows[keep], cols[keep])), shape=shape).tocsr()
    out.sum_duplicates()
    return out


@dataclass(frozen=True)
class BeamElements:
    """A stack of 3D beam elements with their sections.

    Attributes
    ----------
    xyz_i, xyz_j : ndarray, shape (n_el, 3)
        End-node coordinates, m.
    ref_y : ndarray, shape (n_el, 3)
        Direction of the local y' axis (see :func:`beam_rotation`).
    E, G : ndarray, shape (n_el,)
        Moduli, Pa.
    A : ndarray, shape (n_el,)
        Area, m².
    Iy, Iz : ndarray, shape (n_el,)
        Second moments about y', z', m⁴.
    J : ndarray, shape (n_el,)
        Torsion constant, m⁴.
    rho : ndarray, shape (n_el,)
        Density, kg/m³.
    Ip : ndarray, shape (n_el,)
        Polar moment for torsional inertia, m⁴ (I_y + I_z unless given).
    """

    xyz_i: FloatArray
    xyz_j: FloatArray
    ref_y: FloatArray
    E: FloatArray
    G: FloatArray
    A: FloatArray
    Iy: FloatArray
    Iz: FloatArray
    J: FloatArray
    rho: FloatArray
    Ip: FloatArray = field(default_factory=lambda: np.empty(0))

    @classmethod
    def create(
        cls,
        xyz_i: ArrayLike,
        xyz_j: ArrayLike,
        ref_y: ArrayLike,
        *,
        E: ArrayLike,
        G: ArrayLike,
        A: ArrayLike,
        Iy: ArrayLike,
        Iz: ArrayLike,
        J: ArrayLike,
        rho: ArrayLike,
        Ip: ArrayLike | None = None,
    ) -> BeamElements:
        """Build a stack, broadcasting scalar section properties to every element."""
        pi = np.atleast_2d(np.asarray(xyz_i, dtype=float))
        n = pi.shape[0]
        pj = np.atleast_2d(np.asarray(xyz_j, dtype=float))
        ry = np.ascontiguousarray(np.broadcast_to(np.asarray(ref_y, dtype=float), (n, 3)))
        iy, iz = _f(Iy, n), _f(Iz, n)
        return cls(
            xyz_i=pi,
            xyz_j=pj,
            ref_y=ry,
            E=_f(E, n),
            G=_f(G, n),
            A=_f(A, n),
            Iy=iy,
            Iz=iz,
            J=_f(J, n),
            rho=_f(rho, n),
            Ip=iy + iz if Ip is None else _f(Ip, n),
        )

    @property
    def n(self) -> int:
        """Number of elements."""
        return int(self.xyz_i.shape[0])

    @property
    def length(self) -> FloatArray:
        """Element lengths, m, shape (n_el,)."""
        return np.asarray(np.linalg.norm(self.xyz_j - self.xyz_i, axis=1), dtype=float)

    def rotation(self) -> FloatArray:
        """Direction cosines λ, shape (n_el, 3, 3)."""
        return beam_rotation(self.xyz_i, self.xyz_j, self.ref_y)

    def stiffness_local(self) -> FloatArray:
        """Local stiffness stack, shape (n_el, 12, 12)."""
        return beam_local_stiffness(self.length, self.E, self.G, self.A, self.Iy, self.Iz, self.J)

    def mass_local(self) -> FloatArray:
        """Local consistent mass stack, shape (n_el, 12, 12)."""
        return beam_local_mass(self.length, self.rho, self.A, self.Ip)

    def stiffness(self) -> FloatArray:
        """Global-axes stiffness stack, shape (n_el, 12, 12)."""
        return to_global(self.stiffness_local(), self.rotation())

    def mass(self) -> FloatArray:
        """Global-axes consistent mass stack, shape (n_el, 12, 12)."""
        return to_global(self.mass_local(), self.rotation())

    def __add__(self, other: BeamElements) -> BeamElements:
        """Concatenate two stacks (element order: self, then other)."""
        return BeamElements(
            **{
                name: np.concatenate([getattr(self, name), getattr(other, name)])
                for name in self.__dataclass_fields__
            }
        )

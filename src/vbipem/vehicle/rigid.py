r"""Rigid bodies joined by linear spring–dashpot elements (small motions).

A :class:`RigidBody` has a mass, principal moments of inertia about axes parallel to the
global ones, a centre of gravity (CG) position and a subset of the six small-motion degrees of
freedom ``x, y, z, roll, pitch, yaw``. A :class:`SpringDamper` joins a point P of body A to a
point Q of body B (or to the ground) along a unit direction n. Its elongation is linear in the
DOFs,

.. math::

    \delta = \mathbf n\cdot(\mathbf u_A + \boldsymbol\theta_A\times\mathbf r_A)
            - \mathbf n\cdot(\mathbf u_B + \boldsymbol\theta_B\times\mathbf r_B)
          = \mathbf b\,\mathbf q,
    \qquad
    \mathbf n\cdot(\boldsymbol\theta\times\mathbf r)
          = \boldsymbol\theta\cdot(\mathbf r\times\mathbf n),

with :math:`\mathbf r_A = P - c_A`, :math:`\mathbf r_B = Q - c_B` (c the CG). The element adds
:math:`k\,\mathbf b^T\mathbf b` to K and :math:`c\,\mathbf b^T\mathbf b` to C; stacking the rows
:math:`\mathbf b` of all elements in B gives :math:`K = B^T \operatorname{diag}(k) B`.

Conventions (docs/conventions.md "Units and axes", D-1): SI; x forward, y to the left, z up;
rotations right-handed about x (roll), y (pitch), z (yaw). A DOF a body does not have is held
at zero (its column is simply absent), so e.g. a spring with a longitudinal component acts on
no longitudinal DOF unless the body has ``"x"``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "DOF_NAMES",
    "Assembly",
    "RigidBody",
    "SpringDamper",
]

DOF_NAMES: tuple[str, ...] = ("x", "y", "z", "roll", "pitch", "yaw")
"""The six small-motion DOFs of a rigid body, in the order of its generalised coordinates
(translations along x, y, z in m; rotations about x, y, z in rad)."""

_DOF_POS = {name: i for i, name in enumerate(DOF_NAMES)}

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


def _vec3(value: ArrayLike, what: str) -> FloatArray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be 3 finite numbers, got {value!r}")
    return arr


@dataclass(frozen=True)
class RigidBody:
    """A rigid body with principal axes parallel to x, y, z.

    Parameters
    ----------
    name : str
        Unique name; DOF labels are ``"{name}.{dof}"``.
    mass : float
        Mass, kg (> 0).
    inertia : tuple of float
        Moments of inertia about the CG for roll, pitch, yaw (axes x, y, z), kg m².
    cg : array_like, shape (3,)
        Position of the centre of gravity (x, y, z) in the assembly frame, m.
    dofs : sequence of str
        The DOFs the body has, a subset of :data:`DOF_NAMES`, kept in that order.
    """

    name: str
    mass: float
    inertia: tuple[float, float, float]
    cg: FloatArray
    dofs: tuple[str, ...] = ("y", "z", "roll", "pitch", "yaw")

    def __post_init__(self) -> None:
        object.__setattr__(self, "cg", _vec3(self.cg, f"body {self.name!r} cg"))
        if not self.mass > 0:
            raise ValueError(f"body {self.name!r}: mass must be > 0, got {self.mass}")
        if len(self.inertia) != 3 or any(not j >= 0 for j in self.inertia):
            raise ValueError(f"body {self.name!r}: inertia must be 3 values >= 0")
        unknown = set(self.dofs) - set(DOF_NAMES)
        if unknown or len(set(self.dofs)) != len(self.dofs):
            raise ValueError(
                f"body {self.name!r}: dofs {self.dofs!r} must be distinct names from {DOF_NAMES}"
            )
        object.__setattr__(self, "dofs", tuple(d for d in DOF_NAMES if d in self.dofs))

    @property
    def generalised_mass(self) -> FloatArray:
        """Mass per generalised coordinate ``x, y, z, roll, pitch, yaw`` (kg, kg m²), (6,)."""
        return np.array([self.mass, self.mass, self.mass, *self.inertia], dtype=float)


@dataclass(frozen=True)
class SpringDamper:
    """A linear spring and dashpot in parallel, acting along a fixed unit direction.

    Parameters
    ----------
    name : str
        Label of the element (for inspection only).
    body_a : str
        Name of the body carrying end P.
    point_a : array_like, shape (3,)
        Position of P in the assembly frame, m.
    body_b : str or None
        Name of the body carrying end Q; ``None`` ties Q to the (fixed) ground.
    point_b : array_like, shape (3,)
        Position of Q in the assembly frame, m.
    direction : array_like, shape (3,)
        Line of action; normalised to a unit vector here.
    stiffness : float
        Spring stiffness k, N/m (>= 0).
    damping : float
        Dashpot coefficient c, N s/m (>= 0).
    """

    name: str
    body_a: str
    point_a: FloatArray
    body_b: str | None
    point_b: FloatArray
    direction: FloatArray
    stiffness: float
    damping: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "point_a", _vec3(self.point_a, f"{self.name} point_a"))
        object.__setattr__(self, "point_b", _vec3(self.point_b, f"{self.name} point_b"))
        n = _vec3(self.direction, f"{self.name} direction")
        norm = float(np.linalg.norm(n))
        if norm == 0.0:
            raise ValueError(f"element {self.name!r}: direction must be non-zero")
        object.__setattr__(self, "direction", n / norm)
        if not (self.stiffness >= 0 and self.damping >= 0):
            raise ValueError(f"element {self.name!r}: stiffness and damping must be >= 0")
        if self.body_a == self.body_b:
            raise ValueError(f"element {self.name!r} joins body {self.body_a!r} to itself")


class Assembly:
    """Bodies and elements with a global DOF numbering.

    Global DOFs are numbered body by body in the order of ``bodies``, and within a body in the
    order of :data:`DOF_NAMES` restricted to that body's ``dofs``.

    Parameters
    ----------
    bodies : sequence of RigidBody
        The bodies; names must be unique.
    elements : sequence of SpringDamper
        The elements; every named body must be in ``bodies``.
    """

    def __init__(self, bodies: Sequence[RigidBody], elements: Sequence[SpringDamper]) -> None:
        self.bodies: tuple[RigidBody, ...] = tuple(bodies)
        self.elements: tuple[SpringDamper, ...] = tuple(elements)
        names = [b.name for b in self.bodies]
        if len(set(names)) != len(names):
            raise ValueError(f"body names repeat: {names}")
        known = set(names)
        for e in self.elements:
            for nm in (e.body_a, e.body_b):
                if nm is not None and nm not in known:
                    raise ValueError(f"element {e.name!r} names unknown body {nm!r}")
        # index[i, j]: global DOF of generalised coordinate j of body i, -1 if absent;
        # row len(bodies) is the ground (no DOFs).
        index = np.full((len(self.bodies) + 1, 6), -1, dtype=np.intp)
        k = 0
        for i, b in enumerate(self.bodies):
            for d in b.dofs:
                index[i, _DOF_POS[d]] = k
                k += 1
        self._index: IntArray = index

    def __repr__(self) -> str:
        return (
            f"Assembly({len(self.bodies)} bodies, {len(self.elements)} elements, {self.ndof} DOFs)"
        )

    # ---- numbering -------------------------------------------------------------------------
    @property
    def ndof(self) -> int:
        """Number of global DOFs."""
        return int(self._index.max(initial=-1)) + 1

    @property
    def labels(self) -> tuple[str, ...]:
        """``"{body}.{dof}"`` for every global DOF, in global order."""
        return tuple(f"{b.name}.{d}" for b in self.bodies for d in b.dofs)

    def body_position(self, name: str) -> int:
        """Position of body ``name`` in :attr:`bodies`."""
        for i, b in enumerate(self.bodies):
            if b.name == name:
                return i
        raise KeyError(f"no body named {name!r}")

    def dof(self, body: str, dof: str) -> int:
        """Global index of DOF ``dof`` of body ``body``.

        Raises
        ------
        KeyError
            If the body does not exist or does not have that DOF.
        """
        idx = int(self._index[self.body_position(body), _DOF_POS[dof]])
        if idx < 0:
            raise KeyError(f"body {body!r} has no DOF {dof!r}")
        return idx

    def body_dofs(self, body: str) -> IntArray:
        """Global indices of all DOFs of ``body``, in :data:`DOF_NAMES` order."""
        row = self._index[self.body_position(body)]
        return row[row >= 0].copy()

    # ---- matrices --------------------------------------------------------------------------
    def kinematic_matrix(self) -> FloatArray:
        """Elongation rows b of all elements, shape (n_elements, ndof), m per unit DOF.

        Row e gives the elongation of element e (displacement of its end P along n minus that
        of its end Q) for unit global DOF values; terms on DOFs a body lacks are dropped.
        """
        ne, nb, ndof = len(self.elements), len(self.bodies), self.ndof
        if ne == 0:
            return np.zeros((0, ndof))
        pos = {b.name: i for i, b in enumerate(self.bodies)}
        cg = np.vstack([*(b.cg for b in self.bodies), np.zeros(3)])
        ia = np.array([pos[e.body_a] for e in self.elements], dtype=np.intp)
        ib = np.array(
            [nb if e.body_b is None else pos[e.body_b] for e in self.elements], dtype=np.intp
        )
        n = np.array([e.direction for e in self.elements])
        r_a = np.array([e.point_a for e in self.elements]) - cg[ia]
        r_b = np.array([e.point_b for e in self.elements]) - cg[ib]
        # n . (u + theta x r) = n . u + theta . (r x n)
        coef_a = np.hstack([n, np.cross(r_a, n)])
        coef_b = np.hstack([n, np.cross(r_b, n)])
        # extra last column collects the terms of absent DOFs (index -1), then is dropped
        b = np.zeros((ne, ndof + 1))
        rows = np.repeat(np.arange(ne), 6).reshape(ne, 6)
        np.add.at(b, (rows, self._index[ia]), coef_a)
        np.add.at(b, (rows, self._index[ib]), -coef_b)
        return b[:, :ndof]

    def mass_matrix(self) -> FloatArray:
        """Diagonal mass matrix, shape (ndof, ndof), kg (translations) and kg m² (rotations)."""
        diag = np.zeros(self.ndof)
        # _index has one more row (the ground) than there are bodies
        for row, body in zip(self._index, self.bodies, strict=False):
            diag[row[row >= 0]] = body.generalised_mass[row >= 0]
        return np.diag(diag)

    def stiffness_matrix(self) -> FloatArray:
        r"""Stiffness matrix :math:`B^T\operatorname{diag}(k)B`, shape (ndof, ndof), N/m."""
        b = self.kinematic_matrix()
        k = np.array([e.stiffness for e in self.elements], dtype=float)
        return _symmetric(b.T @ (k[:, None] * b))

    def damping_matrix(self) -> FloatArray:
        r"""Damping matrix :math:`B^T\operatorname{diag}(c)B`, shape (ndof, ndof), N s/m."""
        b = self.kinematic_matrix()
        c = np.array([e.damping for e in self.elements], dtype=float)
        return _symmetric(b.T @ (c[:, None] * b))

    def gravity_vector(self, g: float) -> FloatArray:
        """Weights as generalised forces, shape (ndof,), N: −m·g on each z DOF, 0 elsewhere.

        Gravity acts at the CG, so it has no moment about it. A body without a z DOF
        contributes nothing (its weight is taken by whatever holds it).
        """
        f = np.zeros(self.ndof)
        col = _DOF_POS["z"]
        for i, b in enumerate(self.bodies):
            if self._index[i, col] >= 0:
                f[self._index[i, col]] = -b.mass * g
        return f

    def rigid_motion(
        self,
        translation: ArrayLike,
        rotation: ArrayLike,
        origin: ArrayLike = (0.0, 0.0, 0.0),
        bodies: Sequence[str] | None = None,
    ) -> FloatArray:
        """Global DOF vector of one small rigid motion shared by several bodies.

        A point p moves by ``translation + rotation × (p − origin)``; each listed body gets the
        displacement of its CG and the rotation. Components along DOFs a body lacks are
        dropped; unlisted bodies stay at rest.

        Parameters
        ----------
        translation : array_like, shape (3,)
            Displacement of ``origin``, m.
        rotation : array_like, shape (3,)
            Small rotation (roll, pitch, yaw), rad.
        origin : array_like, shape (3,)
            Reference point of the motion, m.
        bodies : sequence of str, optional
            Bodies that take part; all by default.

        Returns
        -------
        ndarray, shape (ndof,)
            Displacements (m) and rotations (rad).
        """
        t = _vec3(translation, "translation")
        w = _vec3(rotation, "rotation")
        o = _vec3(origin, "origin")
        q = np.zeros(self.ndof)
        names = [b.name for b in self.bodies] if bodies is None else list(bodies)
        for name in names:
            i = self.body_position(name)
            gen = np.concatenate([t + np.cross(w, self.bodies[i].cg - o), w])
            row = self._index[i]
            q[row[row >= 0]] = gen[row >= 0]
        return q


def _symmetric(a: FloatArray) -> FloatArray:
    """Remove round-off asymmetry of a matrix that is symmetric in exact arithmetic."""
    return 0.5 * (a + a.T)

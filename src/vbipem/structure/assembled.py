"""The assembled track–bridge structure on its free DOFs (the partition of Eq. 25).

:class:`Structure` holds the sparse M, K, C of the free DOFs u_f, their couplings to the
ground DOFs u_g (3 translations per support) and the DOF bookkeeping, and answers the
questions asked of it afterwards: DOF sets, the rail and girder interpolation at given
positions, the factorisation of K. It is built by :func:`vbipem.structure.build_structure`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from vbipem.structure.interpolation import RailInterpolation, girder_rows, rail_interpolation
from vbipem.structure.mesh import DIRECTIONS, PART_GIRDER, PART_PIER, PART_RAIL, Part

__all__ = ["Structure"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(eq=False)
class Structure:
    """The assembled track–bridge structure on its free DOFs (partition of Eq. 25).

    All free DOFs u_f and ground DOFs u_g obey M_ff ü_f + M_fg ü_g + … = F (the u_r and
    u_b rows of Eq. 25 together form u_f). Support j (1 … N_b) is a rigid ground point; its
    column in the ground partition is 3(j − 1) + {x: 0, y: 1, z: 2}.

    Attributes
    ----------
    part : {"structure", "bridge", "track"}
        What was assembled: rails + fasteners + bridge, the bridge alone (girders, piers,
        bearings) or the rails on fasteners on a rigid, fixed base (approach seats as set by
        ``track.approach_ground``).
    n_free, n_ground : int
        Number of free DOFs and of ground DOFs (3 per support).
    M, K, C : scipy.sparse.csr_matrix, shape (n_free, n_free)
        Mass (kg, kg m, kg m²), stiffness (N/m, N, N m/rad) and damping (N s/m …) on the free
        DOFs. C = Rayleigh on bridge elements + fastener dashpots.
    M_fg, K_fg, C_fg : scipy.sparse.csr_matrix, shape (n_free, n_ground)
        Free–ground couplings (Eq. 25: M_bs, K_bs, C_bs and the approach-seat K_rs, C_rs).
    M_gg, K_gg, C_gg : scipy.sparse.csr_matrix, shape (n_ground, n_ground)
        Ground–ground blocks (for support reactions).
    x_supports : ndarray, shape (N_b,)
        x of supports 1 … N_b, m.
    rail_x : ndarray, shape (n_rail_nodes,)
        x of the rail nodes, m (the fasteners, plus ``rail_subdivisions − 1`` equally spaced
        nodes between neighbours); the rails span [rail_x[0], rail_x[-1]].
    fastener_x : ndarray, shape (n_fasteners,)
        x of the fasteners (per rail), m.
    fastener_node : ndarray of int, shape (n_fasteners,)
        Rail node index of each fastener.
    rail_y : ndarray, shape (2,)
        y of rail 0 (+G/2) and rail 1 (−G/2), m.
    rail_height : float
        Rail height above the girder centroid, m.
    girder_node_x : ndarray, shape (n_spans, elements_per_span + 1)
        x of the girder nodes of each span, m (shared x at joints: two distinct nodes).
    fastener_on_bridge : ndarray of bool, shape (n_fasteners,)
        Whether each fastener sits on the bridge (else on an approach).
    rail_dof_table : ndarray of int, shape (2, n_rail_nodes, 2, 2)
        Free DOF of [rail, node, direction (0 = y, 1 = z), (0 = displacement, 1 = rotation)].
        Rotation is θz for y and θy for z.
    dof_part, dof_direction, dof_member, dof_node : ndarray of int, shape (n_free,)
        Per free DOF: part (:data:`PART_RAIL`, :data:`PART_GIRDER`, :data:`PART_PIER`),
        direction (index into :data:`DIRECTIONS`), member (rail 0/1, span 0 … n_spans − 1,
        or pier 0 … n_spans − 2 under support 2 … n_spans) and node index within it.
    dof_xyz : ndarray, shape (n_free, 3)
        Coordinates of each free DOF's node, m.
    rayleigh : tuple of float
        (a₀ in 1/s, a₁ in s) of the bridge Rayleigh damping.
    span_m : float
        The common span length, m (NaN where the spans differ; see ``span_lengths``).
    pier_xyz : ndarray, shape (n_piers, n_nodes, 3)
        Pier node coordinates, base to top, m (empty without piers).
    continuous_joints : tuple of int
        Supports (1-based) over which a girder unit runs continuously.
    fixed_supports : tuple of int
        Per girder unit, the support (1-based) whose bearing holds it along x.
    output_point_x : ndarray, shape (n_points,)
        x of the deck output points (``outputs.bridge_points_m``), m.
    """

    part: Part
    n_free: int
    n_ground: int
    M: sp.csr_matrix
    K: sp.csr_matrix
    C: sp.csr_matrix
    M_fg: sp.csr_matrix
    K_fg: sp.csr_matrix
    C_fg: sp.csr_matrix
    M_gg: sp.csr_matrix
    K_gg: sp.csr_matrix
    C_gg: sp.csr_matrix
    x_supports: FloatArray
    rail_x: FloatArray
    fastener_x: FloatArray
    fastener_node: IntArray
    rail_y: FloatArray
    rail_height: float
    girder_node_x: FloatArray
    fastener_on_bridge: NDArray[np.bool_]
    rail_dof_table: IntArray
    dof_part: IntArray
    dof_direction: IntArray
    dof_member: IntArray
    dof_node: IntArray
    dof_xyz: FloatArray
    rayleigh: tuple[float, float]
    span_m: float
    pier_xyz: FloatArray
    continuous_joints: tuple[int, ...]
    fixed_supports: tuple[int, ...]
    output_point_x: FloatArray
    _P: sp.csr_matrix = field(repr=False)
    _girder_raw: IntArray = field(repr=False)
    _cache: dict[str, Any] = field(default_factory=dict, repr=False)
    #: an imported bridge (structure.imported): the deck elements' breaks (girder_rows
    #: locates positions on them instead of the supports), the pier tops' raw DOFs
    #: (n_piers, 6; −1 where none) and where the model came from (result-file attributes)
    deck_breaks_x: FloatArray | None = field(default=None, repr=False)
    pier_top_raw: IntArray | None = field(default=None, repr=False)
    source: dict[str, Any] = field(default_factory=lambda: {"structure_source": "native"})

    # ---- geometry ------------------------------------------------------------------------------
    @property
    def span_lengths(self) -> FloatArray:
        """Length of each span, m."""
        return np.asarray(np.diff(self.x_supports), dtype=np.float64)

    @property
    def span_midpoints(self) -> FloatArray:
        """x of each span's midpoint, m ((j + ½)·span for equal spans)."""
        if np.isfinite(self.span_m):
            return np.asarray((np.arange(self.n_spans) + 0.5) * self.span_m, dtype=np.float64)
        return np.asarray(0.5 * (self.x_supports[:-1] + self.x_supports[1:]), dtype=np.float64)

    @property
    def pier_heights(self) -> FloatArray:
        """Height of each pier of the built model (top minus base z), m."""
        if self.pier_xyz.shape[0] == 0:
            return np.zeros(0)
        return np.asarray(self.pier_xyz[:, -1, 2] - self.pier_xyz[:, 0, 2], dtype=np.float64)

    # ---- sizes and DOF sets -----------------------------------------------------------------
    @property
    def n_spans(self) -> int:
        """Number of spans."""
        return int(self.x_supports.size - 1)

    @property
    def rail_dofs(self) -> IntArray:
        """Free-DOF indices of the rails (u_r of Eq. 25)."""
        return np.flatnonzero(self.dof_part == PART_RAIL)

    @property
    def girder_dofs(self) -> IntArray:
        """Free-DOF indices of the girders."""
        return np.flatnonzero(self.dof_part == PART_GIRDER)

    @property
    def pier_dofs(self) -> IntArray:
        """Free-DOF indices of the piers."""
        return np.flatnonzero(self.dof_part == PART_PIER)

    @property
    def bridge_dofs(self) -> IntArray:
        """Free-DOF indices of girders and piers (u_b of Eq. 25)."""
        return np.flatnonzero(self.dof_part != PART_RAIL)

    def ground_col(self, support: int, direction: str) -> int:
        """Ground column of support ``support`` (1-based) in direction "x", "y" or "z"."""
        if not 1 <= support <= self.x_supports.size:
            raise ValueError(f"support {support} outside 1..{self.x_supports.size}")
        if direction not in ("x", "y", "z"):
            raise ValueError(f"direction {direction!r}: must be 'x', 'y' or 'z'")
        return 3 * (support - 1) + "xyz".index(direction)

    # ---- factorisation cache -----------------------------------------------------------------
    def k_factor(self) -> Any:
        """Sparse LU of K (scipy ``SuperLU``), computed once and cached."""
        if "lu" not in self._cache:
            import scipy.sparse.linalg as spla

            self._cache["lu"] = spla.splu(self.K.tocsc())
        return self._cache["lu"]

    def without_factorisation(self) -> Structure:
        """This structure without the factorisation of K that :meth:`k_factor` keeps (a copy
        that pickles without it; a process that needs it forms it again)."""
        return replace(self, _cache={})

    # ---- interpolation -----------------------------------------------------------------------
    def rail_interpolation(self, x: ArrayLike) -> RailInterpolation:
        """Hermite interpolation N, N_x, N_xx of both rails at positions x (Eqs. 26, 30).

        Parameters
        ----------
        x : array_like, shape (n_x,)
            Positions along the track, m, within [rail_x[0], rail_x[-1]].

        Returns
        -------
        RailInterpolation
            ``dofs``, ``N``, ``N_x``, ``N_xx`` of shape (n_x, 2, 2, 4).

        Raises
        ------
        ValueError
            If the structure has no rails or a position lies outside them (the message
            names it).
        """
        if self.rail_x.size == 0:
            raise ValueError(f"this structure (part={self.part!r}) has no rails")
        return rail_interpolation(self.rail_x, self.rail_dof_table, x)

    def girder_rows(self, x: ArrayLike, direction: str) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """Girder-centroid displacement at positions x on the bridge, as rows.

        Parameters
        ----------
        x : array_like, shape (n_x,)
            Positions, m, in [0, n_spans·span]. A position on a joint belongs to the span on
            its right (the last span at the bridge's right end).
        direction : {"x", "y", "z", "rx"}
            Displacement component (m, or rad for torsion "rx"). Bending components use the
            cubic Hermite functions, "x" and "rx" linear ones.

        Returns
        -------
        free : scipy.sparse.csr_matrix, shape (n_x, n_free)
        ground : scipy.sparse.csr_matrix, shape (n_x, n_ground)
            u(x) = free @ u_f + ground @ u_g.
        """
        if self._girder_raw.size == 0:
            raise ValueError(f"this structure (part={self.part!r}) has no girders")
        rows_raw = girder_rows(
            np.atleast_1d(np.asarray(x, dtype=float)),
            direction,
            self.x_supports if self.deck_breaks_x is None else self.deck_breaks_x,
            self.girder_node_x,
            self._girder_raw,
            self._P.shape[0],
        )
        red = (rows_raw @ self._P).tocsr()
        return red[:, : self.n_free].tocsr(), red[:, self.n_free :].tocsr()

    def deck_rows(self, direction: str, ground: bool = False) -> Any:
        """The bridge's absolute output rows in one direction: the girder centroid at each
        span midpoint, then each pier top, then each deck output point.

        Parameters
        ----------
        direction : {"y", "z"}
            Lateral or vertical (also "x").
        ground : bool
            If True return ``(free, ground)`` rows, else only the free part.

        Returns
        -------
        scipy.sparse.csr_matrix, shape (n_spans + n_piers + n_points, n_free)
            Rows such that u = rows @ u_f (+ ground rows @ u_g), m.
        """
        mid_f, mid_g = self.midspan_rows(direction, ground=True)
        top_f, top_g = self.pier_top_rows(direction)
        free, grd = [mid_f, top_f], [mid_g, top_g]
        if self.output_point_x.size:
            pt_f, pt_g = self.girder_rows(self.output_point_x, direction)
            free.append(pt_f)
            grd.append(pt_g)
        f, g = sp.vstack(free).tocsr(), sp.vstack(grd).tocsr()
        return (f, g) if ground else f

    def pier_top_rows(self, direction: str) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """``(free, ground)`` rows (n_piers × n_free, n_piers × n_ground) of each pier
        top's displacement in ``direction`` ("x", "y", "z"), m.

        Raises
        ------
        ValueError
            If a pier has no DOF in that direction.
        """
        d = DIRECTIONS.index(direction)
        n_p = self.pier_xyz.shape[0]
        if self.pier_top_raw is not None:  # an imported bridge: through its constraints
            raw = self.pier_top_raw[:, d]
            if np.any(raw < 0):
                raise ValueError(f"pier {int(np.argmax(raw < 0)) + 1} has no {direction} DOF")
            sel = sp.csr_matrix(
                (np.ones(n_p), (np.arange(n_p), raw)), shape=(n_p, self._P.shape[0])
            )
            red = (sel @ self._P).tocsr()
            return red[:, : self.n_free].tocsr(), red[:, self.n_free :].tocsr()
        cols = np.zeros(n_p, dtype=np.int64)
        for p in range(n_p):
            dofs = np.flatnonzero(
                (self.dof_part == PART_PIER) & (self.dof_member == p) & (self.dof_direction == d)
            )
            if dofs.size == 0:
                raise ValueError(f"pier {p + 1} has no free {direction} DOF")
            cols[p] = dofs[np.argmax(self.dof_node[dofs])]  # the top node: the last
        top_f = sp.csr_matrix((np.ones(n_p), (np.arange(n_p), cols)), shape=(n_p, self.n_free))
        return top_f, sp.csr_matrix((n_p, self.n_ground))

    def midspan_rows(self, direction: str, ground: bool = False) -> Any:
        """Girder-centroid displacement at each span midpoint.

        Parameters
        ----------
        direction : {"y", "z"}
            Lateral or vertical (also "x", "rx").
        ground : bool
            If True return ``(free, ground)`` rows, else only the free part.

        Returns
        -------
        scipy.sparse.csr_matrix, shape (n_spans, n_free)
            Rows such that u_mid = rows @ u_f (+ ground rows @ u_g), m.
        """
        xm = self.span_midpoints
        free, grd = self.girder_rows(xm, direction)
        return (free, grd) if ground else free

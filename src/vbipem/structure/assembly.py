"""Assembly of the track–bridge structure (paper §2.3 "Track and bridge", Eq. 25).

Geometry and idealisation follow ``conventions.md`` "Track and bridge":

* Axes: x along the track (left to right), y lateral to the left, z up; rotations θx, θy,
  θz right-handed. The bridge's left end (support 1) is at x = 0, support j at
  x = (j − 1)·span; the girder centroid is at z = 0.
* Girders: one line of 3D Euler–Bernoulli elements per span at the centroid
  (``bridge.elements_per_span`` each), G = E/(2(1 + ν)), torsional inertia from I_y + I_z.
* Piers: ``bridge.pier.elements`` elements from the base (z = −e − H, fixed to the ground
  point of its support) to the top (z = −e, e = ``bridge.bearing_offset_m``).
* Bearings: the girder's bearing point (centroid + (0, 0, −e)) is tied to the support top,
  left end in x, y, z, θx, right end in y, z, θx; bending rotations free. Tied DOFs are
  eliminated (master–slave), the masters being the pier-top DOFs or, at supports 1 and
  n_spans + 1 (rigid abutments), the support's ground translations.
* Rails: two, rail 0 (left) at y = +G/2 and rail 1 (right) at y = −G/2, height h_r above the
  centroid; 4 DOFs per node (v, θz, w, θy; axial and torsion dropped: they decouple from
  the fasteners' y, z springs); a node at every fastener (and ``rail_subdivisions − 1``
  more between neighbours if asked); fasteners at x_k = (k + ½)·s (a shifted grid is used if
  that puts one on a span joint); the rails end at the outermost fasteners inside
  [−L_left, n_spans·span + L_right].
* Fasteners: per fastener per rail a lateral and a vertical spring + dashpot between the rail
  node and its seat. A seat over the bridge is rigidly linked to the girder:
  u_seat = u_g(x) + θ(x) × r, r = (0, ±G/2, h_r), with u_g(x), θ(x) interpolated on the girder
  element below (cubic Hermite for bending, linear for torsion). Over the approaches the
  seat is the ground: it moves with the adjacent abutment (``track.approach_ground =
  "abutment"``) or is fixed.
* Damping: Rayleigh C = a₀M + a₁K on the bridge elements only, ζ = ``bridge.damping_ratio``
  at the first two modes of the bridge alone; fastener dashpots added as discrete dampers.

Ground: support j (1 … N_b, N_b = n_spans + 1) is a rigid ground point with three
translations; its column in the ground partition is 3(j − 1) + {x: 0, y: 1, z: 2}.
All free DOFs u_f and ground DOFs u_g obey the partition of Eq. 25,
M_ff ü_f + M_fg ü_g + … = F (the u_r and u_b rows of Eq. 25 together form u_f).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from vbipem.structure.beam import BeamElements, assemble
from vbipem.structure.hermite import hermite_shape, locate

if TYPE_CHECKING:
    from vbipem.config import Case

__all__ = [
    "DIRECTIONS",
    "PART_GIRDER",
    "PART_PIER",
    "PART_RAIL",
    "RailInterpolation",
    "Structure",
    "build_structure",
]

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

PART_RAIL = 0
PART_GIRDER = 1
PART_PIER = 2
PART_NAMES = ("rail", "girder", "pier")
DIRECTIONS = ("x", "y", "z", "rx", "ry", "rz")
"""Direction codes of :attr:`Structure.dof_direction`: translations then rotations θx, θy, θz."""

RAIL_DIRECTIONS = (1, 5, 2, 4)
"""Global direction of the 4 rail DOFs of a node, in order: v (y), θz, w (z), θy."""

STEEL_DENSITY = 7850.0
"""Nominal rail density, kg/m³ (only ρA = rail mass per length enters the model)."""

Part = Literal["structure", "bridge", "track"]


@dataclass(frozen=True)
class RailInterpolation:
    """Cubic Hermite interpolation of the two rails at positions x (Eqs. 26 and 30).

    The displacement of rail r (0 = left, y = +G/2; 1 = right) in direction d (0 = y,
    1 = z) at ``x[i]`` is ``Σ_k N[i, r, d, k] · u[dofs[i, r, d, k]]``; its x-derivative uses
    ``N_x`` and its second derivative ``N_xx``. k runs over (disp_1, rot_1, disp_2, rot_2) of
    the rail element under x; the sign of θy = −dw/dx is already in ``N``. Entries with
    ``dofs == -1`` (not a free DOF) have N = 0.

    Attributes
    ----------
    x : ndarray, shape (n_x,)
        Positions, m.
    dofs : ndarray of int, shape (n_x, 2, 2, 4)
        Free-DOF indices (−1 where not free).
    N, N_x, N_xx : ndarray, shape (n_x, 2, 2, 4)
        Shape functions (1 or m), first (1/m or 1) and second (1/m² or 1/m) derivatives.
    """

    x: FloatArray
    dofs: IntArray
    N: FloatArray
    N_x: FloatArray
    N_xx: FloatArray

    def evaluate(self, u: ArrayLike, derivative: int = 0) -> FloatArray:
        """Rail displacement (or its derivative) at the positions.

        Parameters
        ----------
        u : array_like, shape (n_free,) or (n_free, m)
            Free-DOF displacements (m, rad) or any array with the same rows.
        derivative : {0, 1, 2}
            Order of the x-derivative.

        Returns
        -------
        ndarray, shape (n_x, 2, 2) or (n_x, 2, 2, m)
            Values per position, rail and direction (m, 1 or 1/m).
        """
        shp = (self.N, self.N_x, self.N_xx)[derivative]
        ua = np.asarray(u)
        valid = self.dofs >= 0
        vals = ua[np.where(valid, self.dofs, 0)]
        if ua.ndim == 1:
            return np.asarray(np.einsum("...k,...k->...", shp, vals * valid))
        return np.asarray(np.einsum("...k,...km->...m", shp, vals * valid[..., None]))

    def matrix(self, n_free: int, derivative: int = 0) -> sp.csr_matrix:
        """The interpolation as a sparse matrix, shape (4·n_x, n_free).

        Row ``4 i + 2 r + d`` gives rail r, direction d at ``x[i]``, i.e. the contact
        components (y_L, z_L, y_R, z_R) of each position in turn.
        """
        shp = (self.N, self.N_x, self.N_xx)[derivative]
        nx = self.x.shape[0]
        rows = np.broadcast_to(np.arange(4 * nx).reshape(nx, 2, 2, 1), self.dofs.shape)
        keep = self.dofs >= 0
        return sp.csr_matrix((shp[keep], (rows[keep], self.dofs[keep])), shape=(4 * nx, n_free))


@dataclass(eq=False)
class Structure:
    """The assembled track–bridge structure on its free DOFs (partition of Eq. 25).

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
    _P: sp.csr_matrix = field(repr=False)
    _girder_raw: IntArray = field(repr=False)
    _cache: dict[str, Any] = field(default_factory=dict, repr=False)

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
        return 3 * (support - 1) + "xyz".index(direction)

    # ---- factorisation cache -----------------------------------------------------------------
    def k_factor(self) -> Any:
        """Sparse LU of K (scipy ``SuperLU``), computed once and cached."""
        if "lu" not in self._cache:
            import scipy.sparse.linalg as spla

            self._cache["lu"] = spla.splu(self.K.tocsc())
        return self._cache["lu"]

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
            If a position lies outside the rails (the message names it).
        """
        xa = np.atleast_1d(np.asarray(x, dtype=float))
        if self.rail_x.size == 0:
            raise ValueError(f"this structure (part={self.part!r}) has no rails")
        e, xi, le = locate(self.rail_x, xa, what="rail position")
        n, nx, nxx = hermite_shape(xi, le)
        tab = self.rail_dof_table  # (2, nodes, 2, 2)
        # dofs[i, r, d, :] = [disp_e, rot_e, disp_e+1, rot_e+1]
        d_e = tab[:, e]  # (2, n_x, 2, 2)
        d_e1 = tab[:, e + 1]
        dofs = np.concatenate([d_e, d_e1], axis=-1).transpose(1, 0, 2, 3)  # (n_x, 2, 2, 4)
        # θy = −dw/dx: flip the rotation shape functions of the z direction
        sign = np.array([[1.0, 1.0, 1.0, 1.0], [1.0, -1.0, 1.0, -1.0]])  # (dir, k)
        valid = dofs >= 0
        out = []
        for a in (n, nx, nxx):
            full = a[:, None, None, :] * sign[None, None, :, :]
            out.append(np.where(valid, full, 0.0))
        return RailInterpolation(xa, dofs.astype(np.int64), out[0], out[1], out[2])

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
        rows_raw = _girder_interp_rows(
            np.atleast_1d(np.asarray(x, dtype=float)),
            direction,
            self.span_m,
            self.girder_node_x,
            self._girder_raw,
            self._P.shape[0],
        )
        red = (rows_raw @ self._P).tocsr()
        return red[:, : self.n_free].tocsr(), red[:, self.n_free :].tocsr()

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
        xm = (np.arange(self.n_spans) + 0.5) * self.span_m
        free, grd = self.girder_rows(xm, direction)
        return (free, grd) if ground else free


# ---------------------------------------------------------------------------------------------
# building blocks
# ---------------------------------------------------------------------------------------------


def _girder_interp_rows(
    x: FloatArray,
    direction: str,
    span: float,
    node_x: FloatArray,
    raw: IntArray,
    n_raw: int,
) -> sp.csr_matrix:
    """Rows over the raw DOFs giving the girder centroid displacement at x."""
    n_spans = node_x.shape[0]
    total = n_spans * span
    if np.any(~((x >= 0) & (x <= total))):
        bad = float(x[~((x >= 0) & (x <= total))][0])
        raise ValueError(f"girder position x = {bad!r} m is outside [0, {total:.6g}] m")
    s = np.minimum(np.floor(x / span).astype(np.int64), n_spans - 1)
    e, xi, le = locate(node_x[0] - node_x[0, 0], x - s * span, what="girder position")
    cols, coef = _girder_field(direction, s, e, xi, le, raw)
    nx = x.size
    rows = np.repeat(np.arange(nx), cols.shape[1])
    return sp.csr_matrix((coef.ravel(), (rows, cols.ravel())), shape=(nx, n_raw))


def _girder_field(
    direction: str,
    s: IntArray,
    e: IntArray,
    xi: FloatArray,
    le: FloatArray,
    raw: IntArray,
) -> tuple[IntArray, FloatArray]:
    """Raw DOFs and weights of one girder displacement component at (span, element, ξ)."""
    d = DIRECTIONS.index(direction)
    if d in (1, 2):
        n, _, _ = hermite_shape(xi, le)
        rot = 5 if d == 1 else 4
        sgn = 1.0 if d == 1 else -1.0  # θz = +v', θy = −w'
        cols = np.stack(
            [raw[s, e, d], raw[s, e, rot], raw[s, e + 1, d], raw[s, e + 1, rot]], axis=1
        )
        coef = n * np.array([1.0, sgn, 1.0, sgn])
        return cols, coef
    if d in (0, 3):
        cols = np.stack([raw[s, e, d], raw[s, e + 1, d]], axis=1)
        coef = np.stack([1.0 - xi, xi], axis=1)
        return cols, coef
    raise ValueError(f"direction {direction!r}: must be 'x', 'y', 'z' or 'rx'")


def _fastener_grid(x0: float, x1: float, spacing: float, span: float, n_spans: int) -> FloatArray:
    """Fastener positions (k + offset)·s in [x0, x1], no fastener on a span joint.

    The offset is ½ unless that puts a fastener within 10⁻⁶·s of a joint; then the first
    of ¼, ¾, ⅛, ⅜, ⅝, ⅞ that does not.
    """
    joints = span * np.arange(n_spans + 1)
    for off in (0.5, 0.25, 0.75, 0.125, 0.375, 0.625, 0.875):
        k0 = math.ceil(x0 / spacing - off - 1e-9)
        k1 = math.floor(x1 / spacing - off + 1e-9)
        xs = np.asarray((np.arange(k0, k1 + 1) + off) * spacing, dtype=np.float64)
        gap = np.min(np.abs(xs[:, None] - joints[None, :]), axis=1)
        if np.all(gap > 1e-6 * spacing):
            if off != 0.5:
                log.info("fastener grid offset %.3f·s (½·s would hit a span joint)", off)
            return xs
    raise ValueError(
        f"cannot place fasteners at spacing {spacing} m without one on a span joint (span {span} m)"
    )


def _rayleigh(omega1: float, omega2: float, zeta: float) -> tuple[float, float]:
    """Rayleigh coefficients (a₀ 1/s, a₁ s) giving ζ at ω₁ and ω₂ (Clough & Penzien Eq. 12-38)."""
    a0 = 2.0 * zeta * omega1 * omega2 / (omega1 + omega2)
    a1 = 2.0 * zeta / (omega1 + omega2)
    return a0, a1


class _Dofs:
    """Raw DOF bookkeeping before constraints."""

    def __init__(self) -> None:
        self.n = 0
        self.part: list[IntArray] = []
        self.direction: list[IntArray] = []
        self.member: list[IntArray] = []
        self.node: list[IntArray] = []
        self.xyz: list[FloatArray] = []

    def add(
        self,
        part: int,
        directions: tuple[int, ...],
        member: IntArray,
        node: IntArray,
        xyz: FloatArray,
    ) -> IntArray:
        """Add DOFs for nodes (member[i], node[i]) at xyz[i]; returns (n_nodes, n_dir) indices."""
        nn = member.size
        nd = len(directions)
        idx = self.n + np.arange(nn * nd, dtype=np.int64).reshape(nn, nd)
        self.n += nn * nd
        self.part.append(np.full(nn * nd, part, dtype=np.int64))
        self.direction.append(np.tile(np.asarray(directions, dtype=np.int64), nn))
        self.member.append(np.repeat(member.astype(np.int64), nd))
        self.node.append(np.repeat(node.astype(np.int64), nd))
        self.xyz.append(np.repeat(xyz, nd, axis=0))
        return idx

    def arrays(self) -> tuple[IntArray, IntArray, IntArray, IntArray, FloatArray]:
        cat = np.concatenate
        if not self.part:
            e = np.zeros(0, dtype=np.int64)
            return e, e, e, e, np.zeros((0, 3))
        return (
            cat(self.part),
            cat(self.direction),
            cat(self.member),
            cat(self.node),
            cat(self.xyz),
        )


# ---------------------------------------------------------------------------------------------
# the assembly
# ---------------------------------------------------------------------------------------------


def build_structure(
    case: Case, part: Part = "structure", *, rail_subdivisions: int = 1
) -> Structure:
    """Assemble the track–bridge structure of a case (Eq. 25).

    Parameters
    ----------
    case : vbipem.config.Case
        The case; uses ``case.bridge``, ``case.track`` and ``case.approach_lengths_m()``.
    part : {"structure", "bridge", "track"}
        ``"structure"``: rails + fasteners + bridge; ``"bridge"``: girders, piers and bearings
        on fixed supports; ``"track"``: the rails on fasteners on a rigid, fixed base.
    rail_subdivisions : int
        Rail elements per fastener spacing (default 1: rail nodes at the fasteners only, as
        in conventions.md). More resolve the rail's bending between fasteners under a
        wheel (see docs/validation.md).

    Returns
    -------
    Structure
        Sparse M, K, C on the free DOFs, free–ground couplings and DOF bookkeeping.

    Raises
    ------
    ValueError
        If ``part`` is not one of the three.
    """
    if part not in ("structure", "bridge", "track"):
        raise ValueError(f"part {part!r}: must be 'structure', 'bridge' or 'track'")
    if rail_subdivisions < 1:
        raise ValueError(f"rail_subdivisions = {rail_subdivisions} must be at least 1")
    br = case.bridge
    tr = case.track
    ns = br.n_spans
    span = br.span_m
    ne = br.elements_per_span
    nb = ns + 1
    e_off = br.bearing_offset_m
    nu = br.poisson_ratio
    with_bridge = part in ("structure", "bridge")
    with_rails = part in ("structure", "track")
    x_sup = span * np.arange(nb, dtype=float)
    half_g = 0.5 * tr.gauge_m
    rail_y = np.array([half_g, -half_g])
    h_r = tr.rail_height_m

    dofs = _Dofs()
    # ---- rails: nodes at the fasteners -------------------------------------------------------
    if with_rails:
        l_left, l_right = case.approach_lengths_m()
        fast_x = _fastener_grid(-l_left, ns * span + l_right, tr.fastener_spacing_m, span, ns)
        sub = int(rail_subdivisions)
        rail_x = np.append(
            (fast_x[:-1, None] + np.diff(fast_x)[:, None] * (np.arange(sub) / sub)).ravel(),
            fast_x[-1],
        )
        fast_node = np.arange(0, rail_x.size, sub, dtype=np.int64)
        nrn = rail_x.size
        rail_raw = np.stack(
            [
                dofs.add(
                    PART_RAIL,
                    RAIL_DIRECTIONS,
                    np.full(nrn, r),
                    np.arange(nrn),
                    np.column_stack([rail_x, np.full(nrn, rail_y[r]), np.full(nrn, h_r)]),
                )
                for r in (0, 1)
            ]
        )  # (2, nrn, 4): v, θz, w, θy
    else:
        rail_x = np.zeros(0)
        fast_x = np.zeros(0)
        fast_node = np.zeros(0, dtype=np.int64)
        nrn = 0
        rail_raw = np.zeros((2, 0, 4), dtype=np.int64)

    # ---- girders and piers -------------------------------------------------------------------
    node_x = np.zeros((0, ne + 1))
    girder_raw = np.zeros((0, ne + 1, 6), dtype=np.int64)
    pier_raw = np.zeros((0, br.pier.elements + 1, 6), dtype=np.int64)
    npe = br.pier.elements
    if with_bridge:
        xloc = np.linspace(0.0, span, ne + 1)
        node_x = x_sup[:-1, None] + xloc[None, :]
        gx = node_x.ravel()
        girder_raw = dofs.add(
            PART_GIRDER,
            (0, 1, 2, 3, 4, 5),
            np.repeat(np.arange(ns), ne + 1),
            np.tile(np.arange(ne + 1), ns),
            np.column_stack([gx, np.zeros_like(gx), np.zeros_like(gx)]),
        ).reshape(ns, ne + 1, 6)
        if ns > 1:
            zp = -e_off - br.pier.height_m + np.linspace(0.0, br.pier.height_m, npe + 1)
            px = np.repeat(x_sup[1:-1], npe + 1)
            pz = np.tile(zp, ns - 1)
            pier_raw = dofs.add(
                PART_PIER,
                (0, 1, 2, 3, 4, 5),
                np.repeat(np.arange(ns - 1), npe + 1),
                np.tile(np.arange(npe + 1), ns - 1),
                np.column_stack([px, np.zeros_like(px), pz]),
            ).reshape(ns - 1, npe + 1, 6)
    n_struct = dofs.n
    ground_raw = n_struct + np.arange(3 * nb, dtype=np.int64).reshape(nb, 3)
    n_raw = n_struct + 3 * nb

    # ---- element stacks ----------------------------------------------------------------------
    blocks_k: list[sp.csr_matrix] = []
    blocks_m: list[sp.csr_matrix] = []
    k_bridge = sp.csr_matrix((n_raw, n_raw))
    m_bridge = sp.csr_matrix((n_raw, n_raw))
    if with_bridge:
        g = br.girder
        xi_ = node_x[:, :-1].ravel()
        xj_ = node_x[:, 1:].ravel()
        z0 = np.zeros_like(xi_)
        gel = BeamElements.create(
            np.column_stack([xi_, z0, z0]),
            np.column_stack([xj_, z0, z0]),
            (0.0, 1.0, 0.0),
            E=g.elastic_modulus_pa,
            G=g.elastic_modulus_pa / (2 * (1 + nu)),
            A=g.area_m2,
            Iy=g.vertical_inertia_m4,
            Iz=g.lateral_inertia_m4,
            J=g.torsion_m4,
            rho=g.density_kg_m3,
        )
        gdofs = np.concatenate([girder_raw[:, :-1], girder_raw[:, 1:]], axis=2).reshape(-1, 12)
        kb = assemble(gel.stiffness(), gdofs, n_raw)
        mb = assemble(gel.mass(), gdofs, n_raw)
        if ns > 1:
            p = br.pier
            zp = -e_off - p.height_m + np.linspace(0.0, p.height_m, npe + 1)
            pxi = np.repeat(x_sup[1:-1], npe)
            zi = np.tile(zp[:-1], ns - 1)
            zj = np.tile(zp[1:], ns - 1)
            y0 = np.zeros_like(pxi)
            # local x' = +Z, y' = +Y, z' = x' × y' = −X: Iy' resists sway along x
            pel = BeamElements.create(
                np.column_stack([pxi, y0, zi]),
                np.column_stack([pxi, y0, zj]),
                (0.0, 1.0, 0.0),
                E=p.elastic_modulus_pa,
                G=p.elastic_modulus_pa / (2 * (1 + nu)),
                A=p.area_m2,
                Iy=p.longitudinal_inertia_m4,
                Iz=p.lateral_inertia_m4,
                J=p.torsion_m4,
                rho=p.density_kg_m3,
            )
            pdofs = np.concatenate([pier_raw[:, :-1], pier_raw[:, 1:]], axis=2).reshape(-1, 12)
            kb = kb + assemble(pel.stiffness(), pdofs, n_raw)
            mb = mb + assemble(pel.mass(), pdofs, n_raw)
        k_bridge, m_bridge = kb.tocsr(), mb.tocsr()
        blocks_k.append(k_bridge)
        blocks_m.append(m_bridge)

    c_fast = sp.csr_matrix((n_raw, n_raw))
    on_bridge = np.zeros(fast_x.size, dtype=bool)
    if with_rails:
        # rails: 4-DOF bending beams along x (axial and torsion dropped; they decouple)
        rel = BeamElements.create(
            np.column_stack([rail_x[:-1], np.zeros(nrn - 1), np.zeros(nrn - 1)]),
            np.column_stack([rail_x[1:], np.zeros(nrn - 1), np.zeros(nrn - 1)]),
            (0.0, 1.0, 0.0),
            E=tr.rail_elastic_modulus_pa,
            G=tr.rail_elastic_modulus_pa / 2.6,
            A=tr.rail_mass_per_length_kg_m / STEEL_DENSITY,
            Iy=tr.rail_vertical_inertia_m4,
            Iz=tr.rail_lateral_inertia_m4,
            J=1.0,
            rho=STEEL_DENSITY,
        )
        sel = np.array([1, 5, 2, 4, 7, 11, 8, 10])  # v, θz, w, θy at node i then j
        kr = rel.stiffness_local()[:, sel[:, None], sel[None, :]]
        mr = rel.mass_local()[:, sel[:, None], sel[None, :]]
        k_rail = sp.csr_matrix((n_raw, n_raw))
        m_rail = sp.csr_matrix((n_raw, n_raw))
        for r in (0, 1):
            rd = np.concatenate([rail_raw[r, :-1], rail_raw[r, 1:]], axis=1)
            k_rail = k_rail + assemble(kr, rd, n_raw)
            m_rail = m_rail + assemble(mr, rd, n_raw)
        blocks_k.append(k_rail)
        blocks_m.append(m_rail)
        # fasteners
        k_fast, c_fast, on_bridge = _fasteners(
            case,
            part,
            fast_x,
            rail_raw[:, fast_node],
            rail_y,
            node_x,
            girder_raw,
            ground_raw,
            n_raw,
        )
        blocks_k.append(k_fast)

    k_raw = _sum(blocks_k, n_raw)
    m_raw = _sum(blocks_m, n_raw)

    # ---- constraints: raw -> [free, ground] --------------------------------------------------
    P, free_raw = _constraint_map(
        n_raw, n_struct, girder_raw, pier_raw, ground_raw, e_off, with_bridge
    )
    n_free = free_raw.size
    part_a, dir_a, mem_a, node_a, xyz_a = dofs.arrays()
    raw_to_free = -np.ones(n_raw, dtype=np.int64)
    raw_to_free[free_raw] = np.arange(n_free)

    def reduce(a: sp.csr_matrix) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix]:
        red = (P.T @ a @ P).tocsr()
        return (
            red[:n_free, :n_free].tocsr(),
            red[:n_free, n_free:].tocsr(),
            red[n_free:, n_free:].tocsr(),
        )

    K, K_fg, K_gg = reduce(k_raw)
    M, M_fg, M_gg = reduce(m_raw)

    # ---- damping -----------------------------------------------------------------------------
    a0 = a1 = 0.0
    if with_bridge and br.damping_ratio > 0:
        if part == "bridge":
            from vbipem.structure.modal import lowest_eigenpairs

            w2, _ = lowest_eigenpairs(K, M, 2)
            a0, a1 = _rayleigh(math.sqrt(w2[0]), math.sqrt(w2[1]), br.damping_ratio)
            log.info(
                "Rayleigh damping %.3g at %.4g and %.4g Hz: a0 = %.4g 1/s, a1 = %.4g s",
                br.damping_ratio,
                math.sqrt(w2[0]) / (2 * math.pi),
                math.sqrt(w2[1]) / (2 * math.pi),
                a0,
                a1,
            )
        else:
            a0, a1 = build_structure(case, "bridge").rayleigh
    c_raw = (a0 * m_bridge + a1 * k_bridge + c_fast).tocsr()
    C, C_fg, C_gg = reduce(c_raw)

    rail_tab = np.full((2, nrn, 2, 2), -1, dtype=np.int64)
    if with_rails:
        # (disp, rot) per direction: y -> (v, θz) = raw cols 0, 1; z -> (w, θy) = raw cols 2, 3
        rail_tab[:, :, 0, :] = raw_to_free[rail_raw[:, :, 0:2]]
        rail_tab[:, :, 1, :] = raw_to_free[rail_raw[:, :, 2:4]]

    st = Structure(
        part=part,
        n_free=n_free,
        n_ground=3 * nb,
        M=M,
        K=K,
        C=C,
        M_fg=M_fg,
        K_fg=K_fg,
        C_fg=C_fg,
        M_gg=M_gg,
        K_gg=K_gg,
        C_gg=C_gg,
        x_supports=x_sup,
        rail_x=rail_x,
        fastener_x=fast_x,
        fastener_node=fast_node,
        rail_y=rail_y,
        rail_height=h_r,
        girder_node_x=node_x,
        fastener_on_bridge=on_bridge,
        rail_dof_table=rail_tab,
        dof_part=part_a[free_raw],
        dof_direction=dir_a[free_raw],
        dof_member=mem_a[free_raw],
        dof_node=node_a[free_raw],
        dof_xyz=xyz_a[free_raw],
        rayleigh=(a0, a1),
        span_m=span,
        _P=P,
        _girder_raw=girder_raw,
    )
    log.info(
        "structure (%s): %d free DOFs (%d rail, %d girder, %d pier), %d ground DOFs",
        part,
        n_free,
        st.rail_dofs.size,
        st.girder_dofs.size,
        st.pier_dofs.size,
        3 * nb,
    )
    return st


def _sum(blocks: list[sp.csr_matrix], n: int) -> sp.csr_matrix:
    out = sp.csr_matrix((n, n))
    for b in blocks:
        out = out + b
    return out.tocsr()


def _fasteners(
    case: Case,
    part: str,
    fast_x: FloatArray,
    rail_raw: IntArray,
    rail_y: FloatArray,
    node_x: FloatArray,
    girder_raw: IntArray,
    ground_raw: IntArray,
    n_raw: int,
) -> tuple[sp.csr_matrix, sp.csr_matrix, NDArray[np.bool_]]:
    """Fastener springs and dashpots (per fastener per rail, lateral and vertical).

    Each spring acts on the relative displacement d = u_rail − u_seat along y or z, with
    u_seat = u_g(x) + θ(x) × r over the bridge (r = (0, y_r, h_r)):
    seat_y = v_g(x) − h_r θx(x), seat_z = w_g(x) + y_r θx(x); over the approaches the seat is
    the ground of the adjacent abutment (or fixed). Stiffness k·ccᵀ, damping c·ccᵀ, c the
    7-term connection vector (1 rail DOF, 4 Hermite bending DOFs, 2 linear torsion DOFs).
    """
    tr = case.track
    br = case.bridge
    ns, span = br.n_spans, br.span_m
    nrn = fast_x.size
    h_r = tr.rail_height_m
    total = ns * span
    on_bridge = (fast_x > 0.0) & (fast_x < total)
    left = fast_x <= 0.0
    cols = -np.ones((2, 2, nrn, 7), dtype=np.int64)  # [rail, dir(y,z), fastener, term]
    coef = np.zeros((2, 2, nrn, 7))
    for r in (0, 1):
        for d in (0, 1):
            cols[r, d, :, 0] = rail_raw[r, :, 2 * d]  # v (d=0) or w (d=1)
            coef[r, d, :, 0] = 1.0
    if part == "structure" and np.any(on_bridge):
        xb = fast_x[on_bridge]
        s = np.minimum(np.floor(xb / span).astype(np.int64), ns - 1)
        e, xi, le = locate(node_x[0] - node_x[0, 0], xb - s * span, what="fastener")
        cy, wy = _girder_field("y", s, e, xi, le, girder_raw)
        cz, wz = _girder_field("z", s, e, xi, le, girder_raw)
        ct, wt = _girder_field("rx", s, e, xi, le, girder_raw)
        for r in (0, 1):
            cols[r, 0, on_bridge, 1:5] = cy
            coef[r, 0, on_bridge, 1:5] = -wy
            cols[r, 0, on_bridge, 5:7] = ct
            coef[r, 0, on_bridge, 5:7] = h_r * wt  # −(−h_r θx)
            cols[r, 1, on_bridge, 1:5] = cz
            coef[r, 1, on_bridge, 1:5] = -wz
            cols[r, 1, on_bridge, 5:7] = ct
            coef[r, 1, on_bridge, 5:7] = -rail_y[r] * wt
    if tr.approach_ground == "abutment":
        off = ~on_bridge
        g_sup = np.where(left[off], 0, ns)  # support index (0-based) of the adjacent abutment
        for r in (0, 1):
            for d in (0, 1):
                cols[r, d, off, 1] = ground_raw[g_sup, 1 + d]
                coef[r, d, off, 1] = -1.0
    kf = np.array([tr.fastener_lateral_stiffness_n_m, tr.fastener_vertical_stiffness_n_m])
    cf = np.array([tr.fastener_lateral_damping_ns_m, tr.fastener_vertical_damping_ns_m])
    outer = coef[..., :, None] * coef[..., None, :]  # (2, 2, nrn, 7, 7)
    cflat = cols.reshape(-1, 7)
    k_stack = (outer * kf[None, :, None, None, None]).reshape(-1, 7, 7)
    c_stack = (outer * cf[None, :, None, None, None]).reshape(-1, 7, 7)
    return assemble(k_stack, cflat, n_raw), assemble(c_stack, cflat, n_raw), on_bridge


def _constraint_map(
    n_raw: int,
    n_struct: int,
    girder_raw: IntArray,
    pier_raw: IntArray,
    ground_raw: IntArray,
    e_off: float,
    with_bridge: bool,
) -> tuple[sp.csr_matrix, IntArray]:
    """Master–slave map P (n_raw × (n_free + n_ground)): u_raw = P [u_f; u_g].

    Slaves: pier-base DOFs (translations = the support's ground point, rotations = 0) and
    the tied girder-end DOFs. With bearing offset e the bearing point is the centroid +
    (0, 0, −e), so u_bp = (u_x − e θy, u_y + e θx, u_z); tying it to the support top gives
    θx = θx_s, u_y = u_y,s − e θx_s, u_z = u_z,s, u_x = u_x,s + e θy (θy the girder's own,
    free). At abutments the support top is the ground point (no rotation).
    """
    slave = np.zeros(n_raw, dtype=bool)
    slave[n_struct:] = True  # ground raw DOFs map to ground columns
    rows: list[int] = []
    cols_sup: list[tuple[str, int, int]] = []  # (kind, index, direction) masters
    coefs: list[float] = []
    nb = ground_raw.shape[0]
    ns = girder_raw.shape[0]
    if with_bridge:
        if pier_raw.shape[0]:
            slave[pier_raw[:, 0, :].ravel()] = True
            for p in range(pier_raw.shape[0]):
                for c in range(3):
                    rows.append(int(pier_raw[p, 0, c]))
                    cols_sup.append(("g", p + 1, c))
                    coefs.append(1.0)
        for s in range(ns):
            for end, js, comps in ((0, s, (0, 1, 2, 3)), (-1, s + 1, (1, 2, 3))):
                abut = js in (0, nb - 1)
                for c in comps:
                    r = int(girder_raw[s, end, c])
                    slave[r] = True
                    if c == 3:  # θx = θx_s
                        if not abut:
                            rows.append(r)
                            cols_sup.append(("p", js - 1, 3))
                            coefs.append(1.0)
                        continue
                    rows.append(r)
                    cols_sup.append(("g", js, c) if abut else ("p", js - 1, c))
                    coefs.append(1.0)
                    if c == 1 and not abut and e_off != 0.0:
                        rows.append(r)
                        cols_sup.append(("p", js - 1, 3))
                        coefs.append(-e_off)
                    if c == 0 and e_off != 0.0:
                        rows.append(r)
                        cols_sup.append(("r", int(girder_raw[s, end, 4]), 0))
                        coefs.append(e_off)
    free_raw = np.flatnonzero(~slave)
    n_free = free_raw.size
    raw_to_free = -np.ones(n_raw, dtype=np.int64)
    raw_to_free[free_raw] = np.arange(n_free)
    pr = [*free_raw.tolist(), *range(n_struct, n_raw)]
    pc = [*range(n_free), *(n_free + np.arange(n_raw - n_struct)).tolist()]
    pv = [1.0] * len(pr)
    for r, (kind, i, c), v in zip(rows, cols_sup, coefs, strict=True):
        if kind == "g":
            col = n_free + 3 * i + c
        elif kind == "p":
            col = int(raw_to_free[pier_raw[i, -1, c]])
        else:  # a free raw DOF
            col = int(raw_to_free[i])
        if col < 0:
            raise RuntimeError("constraint master is not free")  # pragma: no cover
        pr.append(r)
        pc.append(col)
        pv.append(v)
    P = sp.csr_matrix((pv, (pr, pc)), shape=(n_raw, n_free + 3 * nb))
    return P, free_raw

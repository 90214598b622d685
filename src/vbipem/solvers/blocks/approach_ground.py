r"""The travelling ground under the approaches, as the wheels feel it through the rail
(decisions.md D-36, D-190).

Under wave passage the ground under the approach track moves at its own arrival time: a
fastener j of the left approach, at x_j, sits on ground that moves as the first abutment
shifted in time by Δ_j = σ (x_j − x_a)/V_app (σ = dξ/dx = ±1 along the wave's path ξ,
:func:`~vbipem.solvers.blocks.source_blocks.wave_path`), and likewise on the right with the last
abutment. The structure model ties every approach fastener to the adjacent abutment (exact
under uniform motion), so what it leaves out is the extra base displacement of the approach
fasteners,

.. math:: D_j(t) = u_a(t - \Delta_j) - u_a(t)

(zero on the bridge's fasteners, whose seats the structure already moves). At seismic
frequencies the rail follows its seats quasi-statically (D-36), so it answers D_j with its
static influence: fastener j's spring pushes the rail by k_f D_j, and the rail on its
fasteners spreads that over its elastic-foundation length, on both sides of the joint. The
rail displacement under a wheelset at x = x_l(t) gains

.. math:: c(x, t) = \sum_j g(x - x_j)\, D_j(t),

g(s) the displacement at distance s of the rail on its fasteners (the structure's Hermite
rail elements, ``track.rail_elements_per_spacing`` per fastener spacing, its springs on a
fixed base) from a unit base displacement of one fastener: translation invariant on the
uniform fastener grid, computed once from a rail strip (:func:`rail_kernel`). As the spacing
a → 0 at fixed k_f/a, g(s)/a tends to Hetényi's (Winkler) kernel
(β/2) e^{−β|s|}(cos βs + sin β|s|), β⁴ = k_f/(4 E I a). Σ_j g(x − x_j) = 1 and a linear
base raises the rail without bending it, so deep in an approach c → D(x, t), the local
ground less the abutment, and at the joint the transition is the rail's own. Along the wheel's
path (ẋ = V, the fastener positions fixed)

.. math:: \dot c = \sum_j \bigl[V g'\, D_j + g\, \dot D_j\bigr],\qquad
          \ddot c = \sum_j \bigl[V^2 g''\, D_j + 2 V g'\, \dot D_j + g\, \ddot D_j\bigr],

the Doppler factor κ = 1 − σ V/V_app of the wheels' input emerging from the V g' terms
(deep in an approach Σ_j V g' D_j → V ∂D/∂x). Each wheelset sums over a window of the
fasteners within reach R of it (:func:`~vbipem.kinematics.rail_kernel_reach_m`): beyond
r₀, where Hetényi's envelope e^{−βr₀} = :data:`~vbipem.kinematics.RAIL_KERNEL_TOLERANCE`,
g is tapered C² to zero at R = r₀ + 2/β, so a fastener leaves the window without a step in
the wheels' input, and the weights still sum to 1 within ~10⁻⁵; wheelsets on the
bridge within that reach of an abutment feel the approach ground too. Left out, as measured
against the full structure with every approach fastener a ground input of its own
(docs/validation.md, "The approach–abutment joint"): the girder's give under the rail's
extra fastener forces (1–7·10⁻³ of the transition c − D·[on the approach]) and the fasteners'
dashpots and the rail's inertia on its bending (≈ ωc_f/k_f of the transition, 5 % at
5 Hz laterally).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from vbipem.config import Case
from vbipem.kinematics import Kinematics, rail_kernel_reach_m, seismic_acts

Array = NDArray[np.float64]

#: wheelset row (y 0, z 1) driven by a ground DOF offset (y 1, z 2)
_WHEEL_ROW = {1: 0, 2: 1}


def rail_constants(case: Case, direction: int) -> tuple[float, float]:
    """(k_f in N/m, E I in N m²) of one rail on one fastener in ground direction
    ``direction`` (y 1, z 2)."""
    tr = case.track
    if direction == 1:
        k, inertia = tr.fastener_lateral_stiffness_n_m, tr.rail_lateral_inertia_m4
    else:
        k, inertia = tr.fastener_vertical_stiffness_n_m, tr.rail_vertical_inertia_m4
    return float(k), float(tr.rail_elastic_modulus_pa * inertia)


def _taper(u: Array) -> tuple[Array, Array, Array]:
    """1 − (10u³ − 15u⁴ + 6u⁵) on [0, 1] (1 below, 0 above) and its two u-derivatives: a C²
    step down."""
    u = np.clip(u, 0.0, 1.0)
    w = 1.0 - u**3 * (10.0 - 15.0 * u + 6.0 * u * u)
    w1 = -30.0 * u * u * (1.0 - u) ** 2
    w2 = -60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)
    return w, w1, w2


@dataclass(frozen=True)
class RailKernel:
    """g(s): the rail displacement at s (m from the fastener) per unit base displacement of
    one fastener, the others fixed; nodal displacements ``w`` (–) and slopes ``theta``
    (1/m) on nodes −reach + i h, i = 0 … n, interpolated with the rail elements' Hermite
    cubics (exact: between nodes the static rail carries no load). Beyond ``r0`` it is
    tapered C² to zero at ``reach`` (where it is ~10⁻⁵ of its peak), so that a fastener
    leaves a moving wheelset's window without a step in any of g, g′, g″."""

    h: float
    r0: float
    reach: float
    w: Array
    theta: Array

    def __call__(self, s: Array) -> tuple[Array, Array, Array]:
        """g, dg/ds (1/m), d²g/ds² (1/m²) at s (m), any shape."""
        s = np.asarray(s, dtype=np.float64)
        h, n_el = self.h, self.w.size - 1
        u = (s + self.reach) / h
        i = np.clip(np.floor(u).astype(np.intp), 0, n_el - 1)
        xi = u - i
        x2, x3 = xi * xi, xi * xi * xi
        w0, w1 = self.w[i], self.w[i + 1]
        t0, t1 = self.theta[i] * h, self.theta[i + 1] * h
        g = (1 - 3 * x2 + 2 * x3) * w0 + (xi - 2 * x2 + x3) * t0
        g += (3 * x2 - 2 * x3) * w1 + (x3 - x2) * t1
        g1 = (-6 * xi + 6 * x2) * w0 + (1 - 4 * xi + 3 * x2) * t0
        g1 += (6 * xi - 6 * x2) * w1 + (3 * x2 - 2 * xi) * t1
        g1 /= h
        g2 = (-6 + 12 * xi) * w0 + (-4 + 6 * xi) * t0
        g2 += (6 - 12 * xi) * w1 + (6 * xi - 2) * t1
        g2 /= h * h
        # the taper in |s|: d/ds = sign(s) d/d|s|
        span = self.reach - self.r0
        tw, tw1, tw2 = _taper((np.abs(s) - self.r0) / span)
        sgn = np.sign(s)
        tw1 = sgn * tw1 / span
        tw2 = tw2 / (span * span)
        inside = np.abs(s) <= self.reach
        return (
            np.where(inside, g * tw, 0.0),
            np.where(inside, g1 * tw + g * tw1, 0.0),
            np.where(inside, g2 * tw + 2.0 * g1 * tw1 + g * tw2, 0.0),
        )


def rail_kernel(
    spacing: float,
    k_f: float,
    ei: float,
    reach: tuple[float, float],
    subdivisions: int = 1,
) -> RailKernel:
    """The kernel g of a rail (bending stiffness ``ei``, N m²) on fasteners of stiffness
    ``k_f`` (N/m) every ``spacing`` m on a fixed base, tapered over ``reach`` = (r₀, R) m,
    from a static solve of a strip of Euler–Bernoulli Hermite elements (``subdivisions`` per
    spacing) reaching 2R either side of the displaced fastener (its free ends then move the
    kept part by ~e^{−3βR})."""
    sub = int(subdivisions)
    if sub < 1:
        raise ValueError(f"subdivisions = {subdivisions} must be at least 1")
    r0, r1 = float(reach[0]), float(reach[1])
    if not 0.0 < r0 < r1:
        raise ValueError(f"reach = {reach}: must be 0 < r0 < R")
    n_half = math.ceil(r1 / spacing - 1e-9)
    m_half = 2 * n_half  # strip half-length in spacings
    h = spacing / sub
    n_el = 2 * m_half * sub
    n_nodes = n_el + 1
    ke = (ei / h**3) * np.array(
        [
            [12.0, 6 * h, -12.0, 6 * h],
            [6 * h, 4 * h * h, -6 * h, 2 * h * h],
            [-12.0, -6 * h, 12.0, -6 * h],
            [6 * h, 2 * h * h, -6 * h, 4 * h * h],
        ]
    )
    e = np.arange(n_el)
    dofs = np.stack([2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3], axis=1)
    rows = np.repeat(dofs, 4, axis=1).ravel()
    cols = np.tile(dofs, (1, 4)).ravel()
    vals = np.tile(ke.ravel(), n_el)
    fast_nodes = np.arange(0, n_nodes, sub)
    rows = np.concatenate([rows, 2 * fast_nodes])
    cols = np.concatenate([cols, 2 * fast_nodes])
    vals = np.concatenate([vals, np.full(fast_nodes.size, k_f)])
    k = sp.csc_matrix((vals, (rows, cols)), shape=(2 * n_nodes, 2 * n_nodes))
    f = np.zeros(2 * n_nodes)
    f[2 * (m_half * sub)] = k_f  # unit base displacement of the middle fastener
    u = spla.spsolve(k, f)
    keep = slice((m_half - n_half) * sub, (m_half + n_half) * sub + 1)
    return RailKernel(
        h=h,
        r0=r0,
        reach=n_half * spacing,
        w=np.ascontiguousarray(u[0::2][keep]),
        theta=np.ascontiguousarray(u[1::2][keep]),
    )


def case_kernel(case: Case, direction: int, subdivisions: int | None = None) -> RailKernel:
    """The rail kernel of ``case`` in ground direction ``direction`` (y 1, z 2), on the
    structure's rail mesh (``track.rail_elements_per_spacing`` unless ``subdivisions``)."""
    k_f, ei = rail_constants(case, direction)
    sub = case.track.rail_elements_per_spacing if subdivisions is None else subdivisions
    reach = rail_kernel_reach_m(case, direction)
    return rail_kernel(case.track.fastener_spacing_m, k_f, ei, reach, sub)


@dataclass(frozen=True)
class ApproachState:
    """The wheelsets that feel approach fasteners at one time, and the weights.

    ``wheels`` (n,): wheelset indices; ``rows`` (n_dirs, n_f): the ground-input row of the
    adjacent abutment of each fastener felt, per direction; ``t_shift`` (n_f,): t − Δ_j, s;
    ``g0, g1, g2`` (n_dirs, n, n_f): g(x_l − x_j), V g' and V² g'' (–, 1/s, 1/s²)."""

    wheels: NDArray[np.intp]
    rows: NDArray[np.intp]
    t_shift: Array
    g0: Array
    g1: Array
    g2: Array


@dataclass(frozen=True)
class ApproachGround:
    """The travelling approach ground of a case on a system's geometry (see the module)."""

    kinematics: Kinematics
    x_first: float
    x_last: float
    sigma: float  # dξ/dx: +1 with the train, −1 against it
    v_app: float
    n_b: int
    directions: tuple[int, ...]
    kernels: tuple[RailKernel, ...]  # per direction
    spacing: float
    x_origin: float  # a fastener's x; the grid is x_origin + j·spacing

    @classmethod
    def from_case(
        cls,
        case: Case,
        kinematics: Kinematics,
        x_supports: Array,
        directions: tuple[int, ...],
        fastener_x: Array | None = None,
    ) -> ApproachGround | None:
        """The correction for ``case``, or None where it vanishes: no seismic source, no
        train, uniform motion, or approach ground other than ``"travelling"``.
        ``fastener_x``: the structure's fastener positions (a uniform grid; default
        ½ spacing off x = 0)."""
        s = case.seismic
        if (
            not seismic_acts(case)
            or kinematics.n_wheelsets == 0
            or math.isinf(s.v_app_m_s)
            or case.track.approach_ground != "travelling"
        ):
            return None
        xs = np.asarray(x_supports, dtype=float)
        spacing = float(case.track.fastener_spacing_m)
        fx = np.zeros(0) if fastener_x is None else np.asarray(fastener_x, dtype=float)
        return cls(
            kinematics=kinematics,
            x_first=float(xs[0]),
            x_last=float(xs[-1]),
            sigma=1.0 if s.propagation == "with_train" else -1.0,
            v_app=float(s.v_app_m_s),
            n_b=int(xs.size),
            directions=tuple(directions),
            kernels=tuple(case_kernel(case, d) for d in directions),
            spacing=spacing,
            x_origin=float(fx[0]) if fx.size else 0.5 * spacing,
        )

    @property
    def reach(self) -> float:
        """The farthest fastener a wheelset feels, m."""
        return max(k.reach for k in self.kernels)

    def state(self, t: float) -> ApproachState | None:
        """The wheelsets within reach of an approach fastener at t, or None if there is
        none."""
        x = self.kinematics.positions(t)
        reach, s = self.reach, self.spacing
        near = np.flatnonzero((x < self.x_first + reach) | (x > self.x_last - reach))
        if near.size == 0:
            return None
        xw = x[near]
        n_win = math.ceil(reach / s) + 1
        jc = np.rint((xw - self.x_origin) / s).astype(np.intp)
        jj = jc[:, None] + np.arange(-n_win, n_win + 1)[None, :]  # (n, window)
        xj = self.x_origin + s * jj
        sep = xw[:, None] - xj
        felt = ((xj < self.x_first) | (xj > self.x_last)) & (np.abs(sep) <= reach)
        has = felt.any(axis=1)
        if not has.any():
            return None
        wheels = near[has]
        felt, jj, xj, sep = felt[has], jj[has], xj[has], sep[has]
        uniq, inv = np.unique(jj[felt], return_inverse=True)
        xu = self.x_origin + s * uniq
        on_right = xu > self.x_last
        x_a = np.where(on_right, self.x_last, self.x_first)
        abut = np.where(on_right, self.n_b - 1, 0)
        t_shift = t - self.sigma * (xu - x_a) / self.v_app
        wi = np.nonzero(felt)[0]
        v = self.kinematics.speed_m_s
        n_d = len(self.directions)
        shape = (n_d, wheels.size, uniq.size)
        g0, g1, g2 = np.zeros(shape), np.zeros(shape), np.zeros(shape)
        for i, ker in enumerate(self.kernels):
            a, b, c = ker(sep[felt])
            g0[i, wi, inv], g1[i, wi, inv], g2[i, wi, inv] = a, v * b, v * v * c
        rows = np.stack([i * self.n_b + abut for i in range(n_d)]).astype(np.intp)
        return ApproachState(wheels.astype(np.intp), rows, t_shift, g0, g1, g2)

    def add_to(
        self,
        t: float,
        block: Any,
        ug: tuple[Any, Any, Any],
        r3: tuple[Any, Any, Any],
        state: ApproachState,
        material: Any = None,
    ) -> None:
        """Add the correction of ``block``'s columns to the wheel inputs ``r3`` = (r, ṙ, r̈)
        (3 N_w × m_block views), given the block's support motions ``ug`` = (u_g, u̇_g, ü_g)
        at t (n_g × m_block). ``block.ground_at(times, rows)`` gives the ground motions of
        the rows at per-row times. ``material`` (3 N_w × m_block), if given, receives the
        part of the added ṙ that is the rails' own velocity at the wheel, Σ_j g_j ΔV_j
        (contact "creep")."""
        n_d, n_f = state.rows.shape
        rows = state.rows.reshape(-1)
        d_s, v_s, a_s = block.ground_at(np.tile(state.t_shift, n_d), rows)
        dD = d_s - ug[0][rows]
        dV = v_s - ug[1][rows]
        dA = a_s - ug[2][rows]
        r, rd, rdd = r3  # the rows are distinct: plain fancy-index updates
        for i, d in enumerate(self.directions):
            sl = slice(i * n_f, (i + 1) * n_f)
            g0, g1, g2 = state.g0[i], state.g1[i], state.g2[i]
            out = (3 * state.wheels + _WHEEL_ROW[d]).astype(np.intp)
            r[out] += g0 @ dD[sl]
            rd[out] += g1 @ dD[sl] + g0 @ dV[sl]
            rdd[out] += g2 @ dD[sl] + 2.0 * (g1 @ dV[sl]) + g0 @ dA[sl]
            if material is not None:  # the rails' own velocity in ṙ (contact "creep")
                material[out] += g0 @ dV[sl]

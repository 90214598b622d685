"""One railway car: car body, two bogies, four wheelsets (27 DOFs; paper §2.3, Eq. 24, Table 2).

The matrices are assembled by :mod:`vbipem.vehicle.rigid` from the suspension elements and
their attachment geometry (docs/conventions.md "Vehicle", D-8), never typed in.

Geometry (car frame, origin at the car centre on the level of the wheelset centres;
x forward, y to the left, z up):

=========================  ===================================================
body                       CG at (0, 0, h3 + h2 + h1)
bogie 1 (front), 2 (rear)  CG at (±s, 0, h3)
wheelsets 1..4             centres at (s + d, s − d, −s + d, −s − d; 0; 0)
secondary springs          per bogie and side: at (±s, ±b, h3 + h2), vertical and
                           lateral, each k₂ᵛ/c₂ᵛ resp. k₂ʰ/c₂ʰ (4 per car body)
primary springs            per axle box: at (x_wheelset, ±a, 0), vertical and lateral,
                           each k₁ᵛ/c₁ᵛ resp. k₁ʰ/c₁ʰ (4 per bogie)
=========================  ===================================================

DOF order (27): ``[body (y, z, roll, pitch, yaw), bogie 1 (5), bogie 2 (5), wheelset 1..4
(y, z, roll each)]``; the v partition is the first 15, the w partition the last 12.
Units: m and rad; forces N, moments N m.

Kinematics with these springs (no longitudinal elements in Table 2): with the wheelsets free
and no ground, K has a 9-dimensional null space, not 5. Besides the five rigid motions of the
whole car (lateral, vertical, roll, pitch, yaw), each bogie can pitch and yaw together with
its two wheelsets (a rigid motion of the bogie–wheelset sub-assembly) against the car body
without straining any spring: the secondary springs sit at the bogie centre (no moment arm in
pitch or yaw) and act only vertically and laterally. With the wheelsets held (perfect contact)
these mechanisms are restrained by the primary springs and :math:`K_{vv}` is positive
definite.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from vbipem.config import G_ACC, VehicleParams
from vbipem.config.run_in import register_decay_rate
from vbipem.vehicle.rigid import Assembly, RigidBody, SpringDamper
from vbipem.vehicle.wheel_loads import WheelLoads, wheel_loads

__all__ = [
    "BODY_DOFS",
    "BOGIE_DOFS",
    "CAR_BODY_NAMES",
    "N_CAR_DOF",
    "N_V",
    "N_W",
    "WHEELSET_DOFS",
    "CarModel",
    "build_car",
    "car_assembly",
]

logger = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

BODY_5: tuple[str, ...] = ("y", "z", "roll", "pitch", "yaw")
WHEELSET_3: tuple[str, ...] = ("y", "z", "roll")

N_V = 15
"""Car-body and bogie DOFs per car (partition v)."""
N_W = 12
"""Wheelset DOFs per car (partition w)."""
N_CAR_DOF = N_V + N_W
"""DOFs per car (27)."""

CAR_BODY_NAMES: tuple[str, ...] = (
    "body",
    "bogie1",
    "bogie2",
    "wheelset1",
    "wheelset2",
    "wheelset3",
    "wheelset4",
)
"""Body names in DOF order; DOF labels are ``"{name}.{dof}"``."""

BODY_DOFS: IntArray = np.arange(0, 5, dtype=np.intp)
"""Indices (in the 27 and in the v numbering) of the car body's y, z, roll, pitch, yaw."""
BOGIE_DOFS: IntArray = np.arange(5, 15, dtype=np.intp).reshape(2, 5)
"""Indices (27 and v numbering) of the bogies' DOFs, shape (2, 5): front, rear."""
WHEELSET_DOFS: IntArray = np.arange(0, 12, dtype=np.intp).reshape(4, 3)
"""Indices in the w numbering of each wheelset's y, z, roll, shape (4, 3), front first
(add :data:`N_V` for the 27 numbering)."""


@dataclass(frozen=True, eq=False)
class CarModel:
    """Linear model of one car (27 DOFs; Eq. 24). Arrays are read-only.

    Attributes
    ----------
    params : VehicleParams
        The car type it was built from (Table 2).
    assembly : Assembly
        The rigid bodies and suspension elements (for inspection and rigid motions).
    labels : tuple of str
        The 27 DOF labels, e.g. ``"body.y"``, ``"bogie1.pitch"``, ``"wheelset4.roll"``.
    M : ndarray, shape (27, 27)
        Diagonal mass matrix, kg and kg m² (19 + 12 DOFs with the wheelsets' yaw).
    K : ndarray, shape (27, 27)
        Symmetric stiffness matrix, N/m, N/rad, N m/rad.
    C : ndarray, shape (27, 27)
        Symmetric damping matrix (same units per s).
    wheelset_offsets_m : ndarray, shape (4,)
        x of the wheelsets relative to the car centre, front first: (s+d, s−d, −s+d, −s−d), m.
    F_g : ndarray, shape (27,)
        Weights as generalised forces: −m·g on every z DOF, N (g = ``G_ACC``).
    u_static_v : ndarray, shape (15,)
        Static deflection of body and bogies under gravity with the wheelsets held, m, rad.
    F_static_w : ndarray, shape (12,)
        Static contact force of the rails on each wheelset (y: N, z: N upward, roll: N m)
        with the wheelsets held: ``K_wv u_static_v − F_g_w``; the z entries sum to the weight.
    """

    params: VehicleParams
    assembly: Assembly
    labels: tuple[str, ...]
    M: FloatArray
    K: FloatArray
    C: FloatArray
    wheelset_offsets_m: FloatArray
    F_g: FloatArray
    u_static_v: FloatArray
    F_static_w: FloatArray
    #: v DOFs: 15, or 19 with the wheelsets' yaw (:func:`build_car` ``wheelset_yaw``)
    n_v: int = N_V

    # ---- partition (Eq. 24) ----------------------------------------------------------------
    @property
    def M_v(self) -> FloatArray:
        """Mass of body and bogies, (15, 15)."""
        return self.M[: self.n_v, : self.n_v]

    @property
    def M_w(self) -> FloatArray:
        """Mass of the wheelsets, (12, 12)."""
        return self.M[self.n_v :, self.n_v :]

    @property
    def K_vv(self) -> FloatArray:
        """Stiffness, body/bogie rows and columns, (15, 15)."""
        return self.K[: self.n_v, : self.n_v]

    @property
    def K_vw(self) -> FloatArray:
        """Stiffness, body/bogie rows, wheelset columns, (15, 12)."""
        return self.K[: self.n_v, self.n_v :]

    @property
    def K_wv(self) -> FloatArray:
        """Stiffness, wheelset rows, body/bogie columns, (12, 15) (= K_vwᵀ)."""
        return self.K[self.n_v :, : self.n_v]

    @property
    def K_ww(self) -> FloatArray:
        """Stiffness, wheelset rows and columns, (12, 12)."""
        return self.K[self.n_v :, self.n_v :]

    @property
    def C_vv(self) -> FloatArray:
        """Damping, body/bogie block, (15, 15)."""
        return self.C[: self.n_v, : self.n_v]

    @property
    def C_vw(self) -> FloatArray:
        """Damping, body/bogie rows, wheelset columns, (15, 12)."""
        return self.C[: self.n_v, self.n_v :]

    @property
    def C_wv(self) -> FloatArray:
        """Damping, wheelset rows, body/bogie columns, (12, 15)."""
        return self.C[self.n_v :, : self.n_v]

    @property
    def C_ww(self) -> FloatArray:
        """Damping, wheelset block, (12, 12)."""
        return self.C[self.n_v :, self.n_v :]

    @property
    def F_g_v(self) -> FloatArray:
        """Gravity forces on body and bogie DOFs, (15,), N."""
        return self.F_g[: self.n_v]

    @property
    def F_g_w(self) -> FloatArray:
        """Gravity forces on wheelset DOFs, (12,), N."""
        return self.F_g[self.n_v :]

    @property
    def v_labels(self) -> tuple[str, ...]:
        """Labels of the 15 v DOFs."""
        return self.labels[: self.n_v]

    @property
    def w_labels(self) -> tuple[str, ...]:
        """Labels of the 12 w DOFs."""
        return self.labels[self.n_v :]

    @property
    def wheelset_masses_kg(self) -> FloatArray:
        """Mass of each wheelset, (4,), kg."""
        return np.full(4, self.params.wheelset_mass_kg)

    @property
    def weight_n(self) -> float:
        """Weight of the whole car, N."""
        return self.params.total_mass_kg * G_ACC

    # ---- static contact ----------------------------------------------------------------------
    @property
    def F_z(self) -> FloatArray:
        """Static vertical contact force on each wheelset, upward positive, (4,), N."""
        return self.F_static_w.reshape(4, 3)[:, 1].copy()

    @property
    def M_x(self) -> FloatArray:
        """Static contact roll moment on each wheelset (about +x), (4,), N m."""
        return self.F_static_w.reshape(4, 3)[:, 2].copy()

    def wheel_loads(self, gauge_m: float) -> WheelLoads:
        """Static wheel loads of the four wheelsets for gauge ``gauge_m`` (m), N."""
        return wheel_loads(self.F_z, self.M_x, gauge_m)

    # ---- free vibration ----------------------------------------------------------------------
    def natural_frequencies_hz(self) -> tuple[FloatArray, FloatArray]:
        """Undamped natural frequencies and modes of body + bogies with the wheelsets held.

        Returns
        -------
        f : ndarray, shape (15,)
            Natural frequencies in ascending order, Hz.
        modes : ndarray, shape (15, 15)
            Mass-normalised mode shapes as columns (v DOF order).
        """
        lam, modes = scipy.linalg.eigh(self.K_vv, self.M_v)
        return np.sqrt(np.clip(lam, 0.0, None)) / (2 * np.pi), modes

    def decay_rates(self) -> FloatArray:
        """Decay rates σ = −Re λ = ζω of the damped modes of body + bogies with the wheelsets
        held (the rigid track under perfect contact), ascending, 1/s: the eigenvalues λ of
        M_v ẍ + C_vv ẋ + K_vv x = 0 in first-order form, each conjugate pair once. The pencil
        (A, B) is solved as it stands, M_v not inverted, so that a mass at the bottom of its
        allowed range gives infinite eigenvalues (dropped) instead of an overflow."""
        n = self.n_v
        eye, zero = np.eye(n), np.zeros((n, n))
        a = np.block([[zero, eye], [-self.K_vv, -self.C_vv]])
        b = np.block([[eye, zero], [zero, self.M_v]])
        with np.errstate(all="ignore"):
            lam = scipy.linalg.eigvals(a, b)
        lam = lam[np.isfinite(lam) & (lam.imag >= 0.0)]
        return np.asarray(np.sort(-lam.real), dtype=np.float64)

    def mode_names(self) -> tuple[str, ...]:
        """For each mode of :meth:`natural_frequencies_hz`, the v DOF label holding the largest
        share of its kinetic energy (a quick identification, e.g. ``"body.z"`` = bounce)."""
        _, modes = self.natural_frequencies_hz()
        energy = np.diag(self.M_v)[:, None] * modes**2
        return tuple(self.v_labels[i] for i in np.argmax(energy, axis=0))


def car_assembly(params: VehicleParams) -> Assembly:
    """Bodies and suspension elements of one car (geometry in the module docstring).

    Parameters
    ----------
    params : VehicleParams
        Table 2 values of the car type (SI, per spring).

    Returns
    -------
    Assembly
        Seven bodies in :data:`CAR_BODY_NAMES` order and 24 spring–dashpot elements
        (8 secondary, 16 primary).
    """
    geo = _CarGeometry.of(params)
    return Assembly(
        _car_bodies(params, geo),
        [*_secondary_elements(params, geo), *_primary_elements(params, geo)],
    )


_EX = np.array([1.0, 0.0, 0.0])
_EY, _EZ = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])
_SIDES = ((1.0, "L"), (-1.0, "R"))


@dataclass(frozen=True)
class _CarGeometry:
    """The attachment geometry of the module docstring: bogie and wheelset x positions
    (front first), the heights of the bogie CG, the secondary springs and the body CG, and
    the lateral half spans a (primary) and b (secondary), m."""

    x_bogie: tuple[float, float]
    x_ws: FloatArray
    z_bogie: float
    z_sec: float
    z_body: float
    a: float
    b: float

    @classmethod
    def of(cls, p: VehicleParams) -> _CarGeometry:
        s, d = p.half_bogie_spacing_m, p.half_wheelbase_m
        z_bogie = p.bogie_cg_above_wheelset_m
        z_sec = z_bogie + p.secondary_above_bogie_cg_m
        return cls(
            x_bogie=(s, -s),
            x_ws=np.array([s + d, s - d, -s + d, -s - d]),
            z_bogie=z_bogie,
            z_sec=z_sec,
            z_body=z_sec + p.body_cg_above_secondary_m,
            a=p.primary_half_span_m,
            b=p.secondary_half_span_m,
        )


def _car_bodies(p: VehicleParams, geo: _CarGeometry) -> list[RigidBody]:
    """The car body, the two bogies and the four wheelsets, in :data:`CAR_BODY_NAMES` order."""
    body = RigidBody(
        "body",
        p.body_mass_kg,
        (p.body_roll_inertia_kg_m2, p.body_pitch_inertia_kg_m2, p.body_yaw_inertia_kg_m2),
        np.array([0.0, 0.0, geo.z_body]),
        BODY_5,
    )
    bogie_inertia = (
        p.bogie_roll_inertia_kg_m2,
        p.bogie_pitch_inertia_kg_m2,
        p.bogie_yaw_inertia_kg_m2,
    )
    bogies = [
        RigidBody(
            f"bogie{j + 1}",
            p.bogie_mass_kg,
            bogie_inertia,
            np.array([geo.x_bogie[j], 0.0, geo.z_bogie]),
            BODY_5,
        )
        for j in range(2)
    ]
    # wheelset pitch/yaw inertia is irrelevant: those DOFs are not modelled
    wheelsets = [
        RigidBody(
            f"wheelset{i + 1}",
            p.wheelset_mass_kg,
            (p.wheelset_roll_inertia_kg_m2, 0.0, 0.0),
            np.array([geo.x_ws[i], 0.0, 0.0]),
            WHEELSET_3,
        )
        for i in range(4)
    ]
    return [body, *bogies, *wheelsets]


def _spring_pair(
    tag: str,
    upper: str,
    lower: str,
    pt: FloatArray,
    vertical: tuple[float, float],
    lateral: tuple[float, float],
) -> list[SpringDamper]:
    """The vertical (``tag.z``) and lateral (``tag.y``) spring–dashpots between ``upper``
    and ``lower`` at ``pt``; ``vertical`` and ``lateral`` are (stiffness, damping)."""
    return [
        SpringDamper(f"{tag}.z", upper, pt, lower, pt, _EZ, *vertical),
        SpringDamper(f"{tag}.y", upper, pt, lower, pt, _EY, *lateral),
    ]


def _secondary_elements(p: VehicleParams, geo: _CarGeometry) -> list[SpringDamper]:
    """Per bogie and side, the secondary springs between the car body and the bogie."""
    vertical = (p.secondary_vertical_stiffness_n_m, p.secondary_vertical_damping_ns_m)
    lateral = (p.secondary_lateral_stiffness_n_m, p.secondary_lateral_damping_ns_m)
    out: list[SpringDamper] = []
    for j in range(2):
        for sign, side in _SIDES:
            pt = np.array([geo.x_bogie[j], sign * geo.b, geo.z_sec])
            out += _spring_pair(
                f"secondary{j + 1}{side}", "body", f"bogie{j + 1}", pt, vertical, lateral
            )
    return out


def _primary_elements(p: VehicleParams, geo: _CarGeometry) -> list[SpringDamper]:
    """Per axle box, the primary springs between the bogie and the wheelset."""
    vertical = (p.primary_vertical_stiffness_n_m, p.primary_vertical_damping_ns_m)
    lateral = (p.primary_lateral_stiffness_n_m, p.primary_lateral_damping_ns_m)
    out: list[SpringDamper] = []
    for i in range(4):
        for sign, side in _SIDES:
            pt = np.array([geo.x_ws[i], sign * geo.a, 0.0])
            out += _spring_pair(
                f"primary{i + 1}{side}",
                f"bogie{i // 2 + 1}",
                f"wheelset{i + 1}",
                pt,
                vertical,
                lateral,
            )
    return out


def _longitudinal_elements(p: VehicleParams, geo: _CarGeometry) -> list[SpringDamper]:
    """The longitudinal elements of ``contact = "creep"`` (decisions.md D-203): per axle box
    k₁ˣ/c₁ˣ between bogie and wheelset at y = ±a, per bogie and side k₂ˣ/c₂ˣ between body and
    bogie at y = ±b. Each end sits at the height of its own body's centre of gravity, so the
    elements act on yaw only: the bodies' longitudinal motion (a wheelset's by rolling) is not
    modelled and follows freely, and the vertical model stays that of the other contacts."""
    out: list[SpringDamper] = []
    k1, c1 = p.primary_longitudinal_stiffness_n_m, p.primary_longitudinal_damping_ns_m
    k2, c2 = p.secondary_longitudinal_stiffness, p.secondary_longitudinal_damping_ns_m
    for i in range(4):
        for sign, side in _SIDES:
            out.append(
                SpringDamper(
                    f"primary{i + 1}{side}.x",
                    f"bogie{i // 2 + 1}",
                    np.array([geo.x_ws[i], sign * geo.a, geo.z_bogie]),
                    f"wheelset{i + 1}",
                    np.array([geo.x_ws[i], sign * geo.a, 0.0]),
                    _EX,
                    k1,
                    c1,
                )
            )
    for j in range(2):
        for sign, side in _SIDES:
            out.append(
                SpringDamper(
                    f"secondary{j + 1}{side}.x",
                    "body",
                    np.array([geo.x_bogie[j], sign * geo.b, geo.z_body]),
                    f"bogie{j + 1}",
                    np.array([geo.x_bogie[j], sign * geo.b, geo.z_bogie]),
                    _EX,
                    k2,
                    c2,
                )
            )
    return out


def yaw_assembly(params: VehicleParams) -> Assembly:
    """:func:`car_assembly` with the wheelsets' yaw (inertia: their roll inertia, a body of
    revolution about its axle) and the longitudinal elements of :func:`_longitudinal_elements`
    (``contact = "creep"``, D-203)."""
    geo = _CarGeometry.of(params)
    bodies = []
    for b in _car_bodies(params, geo):
        if b.name.startswith("wheelset"):
            j = b.inertia[0]
            b = dataclasses.replace(b, inertia=(j, 0.0, j), dofs=(*WHEELSET_3, "yaw"))
        bodies.append(b)
    return Assembly(
        bodies,
        [
            *_secondary_elements(params, geo),
            *_primary_elements(params, geo),
            *_longitudinal_elements(params, geo),
        ],
    )


def build_car(params: VehicleParams, *, wheelset_yaw: bool = False) -> CarModel:
    """Assemble the 27-DOF model of one car and its static state on a rigid, perfect track.

    Parameters
    ----------
    params : VehicleParams
        Table 2 values of the car type (SI, per spring; docs/conventions.md "Vehicle").
    wheelset_yaw : bool
        Add the wheelsets' yaw and the longitudinal elements (``contact = "creep"``,
        :func:`yaw_assembly`): 31 DOFs, the four yaws last in the v partition
        (``wheelsetI.yaw``, v indices 15–18), the w partition unchanged.

    Returns
    -------
    CarModel
        M, K, C (27 × 27), gravity loads, and the static contact forces with the wheelsets held
        (u_w = 0): body/bogie deflection ``u_static_v = K_vv⁻¹ F_g_v`` and, from the wheelset
        rows of Eq. 24, ``F_static_w = K_wv u_static_v − F_g_w``.
    """
    asm = yaw_assembly(params) if wheelset_yaw else car_assembly(params)
    labels = asm.labels
    M = asm.mass_matrix()
    K = asm.stiffness_matrix()
    C = asm.damping_matrix()
    F_g = asm.gravity_vector(G_ACC)
    n_v = N_V
    if wheelset_yaw:  # v = [body, bogies, the four wheelset yaws], then w as without yaw
        yaw = [asm.dof(f"wheelset{i + 1}", "yaw") for i in range(4)]
        rest = [k for k in range(asm.ndof) if k not in yaw]
        perm = np.array([*rest[:N_V], *yaw, *rest[N_V:]], dtype=np.intp)
        M, K, C = (a[np.ix_(perm, perm)] for a in (M, K, C))
        F_g = F_g[perm]
        labels = tuple(labels[k] for k in perm)
        n_v = N_V + 4

    K_vv = K[:n_v, :n_v]
    u_static_v = scipy.linalg.solve(K_vv, F_g[:n_v], assume_a="pos")
    F_static_w = K[n_v:, :n_v] @ u_static_v - F_g[n_v:]

    s, d = params.half_bogie_spacing_m, params.half_wheelbase_m
    offsets = np.array([s + d, s - d, -s + d, -s - d])
    arrays = (M, K, C, offsets, F_g, u_static_v, F_static_w)
    for arr in arrays:
        arr.setflags(write=False)
    logger.debug(
        "car built: %d DOFs, %d elements, static wheelset loads %s N",
        len(labels),
        len(asm.elements),
        np.array2string(F_static_w[1::3], precision=1),
    )
    return CarModel(params, asm, labels, *arrays, n_v=n_v)


@functools.lru_cache(maxsize=64)
def slowest_decay_rate(params: VehicleParams) -> float:
    """The smallest decay rate σ_min of car type ``params`` (:meth:`CarModel.decay_rates`),
    1/s: what ``analysis.run_in_s = "auto"`` is sized by (:mod:`vbipem.config.run_in`).
    Called while a case is validated: the car's static solve may be ill-conditioned at the
    edge of the parameters' ranges, which the decay rates do not use (the run builds the car
    again and warns there)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", scipy.linalg.LinAlgWarning)
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            car = build_car(params)
            rates = car.decay_rates()
        except (np.linalg.LinAlgError, ValueError):  # singular at the parameters' edge
            return 0.0  # no decay rate: the run-in is cut at its longest, and warned about
    return float(rates[0]) if rates.size else 0.0


register_decay_rate(slowest_decay_rate)

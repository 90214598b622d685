"""Helpers for the moving-load benchmarks: a bare girder case and a point 'train'."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vbipem.config import G_ACC, Case


def girder_case(base: Case, span: float, ei: float, m: float, n_el: int = 10) -> Case:
    """One simply supported span whose girder has bending stiffness ``ei`` (N m²) and mass
    ``m`` (kg/m); rails nearly massless on very stiff, undamped fasteners, no damping."""
    e = 3.0e10
    return base.with_overrides(
        {
            "bridge.n_spans": 1,
            "bridge.span_m": span,
            "bridge.elements_per_span": n_el,
            "bridge.damping_ratio": 0.0,
            "bridge.girder.elastic_modulus_pa": e,
            "bridge.girder.vertical_inertia_m4": ei / e,
            "bridge.girder.area_m2": 1.0,
            "bridge.girder.density_kg_m3": m,
            "track.rail_mass_per_length_kg_m": 1e-3,
            "track.rail_vertical_inertia_m4": 1e-9,
            "track.rail_lateral_inertia_m4": 1e-9,
            "track.fastener_vertical_stiffness_n_m": 1e12,
            "track.fastener_lateral_stiffness_n_m": 1e12,
            "track.fastener_vertical_damping_ns_m": 0.0,
            "track.fastener_lateral_damping_ns_m": 0.0,
            "track.left_approach_m": 3.0,
            "track.right_approach_m": 3.0,
            "train.cars": [],
            # the closed forms start the load at the span's end at t = 0, from rest
            "analysis.run_in_s": 0.0,
        }
    )


@dataclass
class PointTrain:
    """A duck-typed TrainModel: one wheelset, optionally carrying a sprung mass (z only)."""

    mass: float = 0.0  # sprung mass, kg (0: a bare moving force)
    k: float = 0.0  # suspension stiffness, N/m
    load: float = 0.0  # static vertical contact force, N
    x0: float = 0.0
    M_v: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        nv = 1 if self.mass > 0 else 0
        self.M_v = np.eye(nv) * self.mass
        self.K_vv = np.eye(nv) * self.k
        self.C_vv = np.zeros((nv, nv))
        self.M_w = np.zeros((3, 3))
        self.C_ww = np.zeros((3, 3))
        self.K_ww = np.diag([0.0, self.k if nv else 0.0, 0.0])
        self.K_vw = np.zeros((nv, 3))
        if nv:
            self.K_vw[0, 1] = -self.k
        self.K_wv = self.K_vw.T.copy()
        self.C_vw = np.zeros((nv, 3))
        self.C_wv = np.zeros((3, nv))
        self.x_w0 = np.array([self.x0])
        self.body_lateral_v_index = np.array([0] if nv else [], dtype=int)
        self.body_vertical_v_index = np.array([0] if nv else [], dtype=int)
        weight = self.load if self.load else self.mass * G_ACC
        self.F_static_w = np.array([[0.0, weight, 0.0]])
        self.P_bar = np.array([weight / 2])

"""Deterministic time histories through the same engine.

Given track-irregularity profiles along the track and ground-motion histories at the
supports, return the time histories of every output of the result schema. Columns of the
blocks are independent runs (e.g. Monte-Carlo samples); a single run has one column.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from vbipem.config import Case
from vbipem.coupling.system import CoupledSystem
from vbipem.kinematics import Kinematics
from vbipem.response.outputs import OUTPUTS
from vbipem.solvers.blocks.contract import BlockDefaults
from vbipem.solvers.blocks.source_blocks import COMPONENT_DOF, run_in_taper
from vbipem.solvers.columns.engine import Engine, time_grid
from vbipem.solvers.integration.modal_trapezoid import prepared_system

Array = NDArray[np.float64]


@dataclass
class TrackProfiles(BlockDefaults):
    """Irregularity profiles on a uniform grid along the track, read by every wheelset.

    ``profiles[component] = (r, r_x, r_xx)``, each (n_x, m): the irregularity (m), its first
    (–) and second (1/m) derivative in x at ``x`` (uniform grid, m). The wheelset l at
    x_l(t) sees r(x_l(t)), ṙ = V r_x, r̈ = V² r_xx (Eq. 30); linear interpolation between grid
    points (choose the grid step well below the shortest wavelength).
    """

    x: Array
    profiles: dict[str, tuple[Array, Array, Array]]
    #: speed, start positions and run-in (decisions.md D-34), the coupled system's object;
    #: the input is tapered in over the run-in before the window starts (as PEM)
    kinematics: Kinematics
    gauge: float
    name: str = "track"
    complex: bool = False
    drives_wheels = True

    @property
    def speed(self) -> float:
        """Train speed V, m/s (``kinematics.speed_m_s``)."""
        return self.kinematics.speed_m_s

    @property
    def x_w0(self) -> Array:
        """Wheelset positions at t = 0, m (``kinematics.x_w0``)."""
        return self.kinematics.x_w0

    @property
    def run_in(self) -> float:
        """Run-in T, s (``kinematics.run_in_s``)."""
        return self.kinematics.run_in_s

    @property
    def m(self) -> int:
        first = next(iter(self.profiles.values()))[0]
        return int(first.shape[1])

    def wheel_inputs(self, t: float) -> tuple[Array, Array, Array]:
        nw = self.x_w0.size
        xs = self.kinematics.positions(t)
        h = self.x[1] - self.x[0]
        s = (xs - self.x[0]) / h
        if np.any(s < 0) or np.any(s > self.x.size - 1):
            raise ValueError(
                f"irregularity profile covers x in [{self.x[0]}, {self.x[-1]}] m; a wheelset "
                f"is at {xs.min():.3f}..{xs.max():.3f} m"
            )
        i = np.minimum(s.astype(int), self.x.size - 2)
        f = (s - i)[:, None]
        r = np.zeros((3 * nw, self.m))
        rd = np.zeros_like(r)
        rdd = np.zeros_like(r)
        for comp, (p, px, pxx) in self.profiles.items():
            dof, scale = COMPONENT_DOF[comp]
            sc = 1.0 / self.gauge if scale is None else scale

            def at(a: Array) -> Array:
                return np.asarray((1 - f) * a[i] + f * a[i + 1], dtype=np.float64)

            r[dof::3] += sc * at(p)
            rd[dof::3] += sc * self.speed * at(px)
            rdd[dof::3] += sc * self.speed**2 * at(pxx)
        t_first = self.kinematics.t_first_s
        if t < t_first:
            w, w1, w2 = run_in_taper(t - t_first, self.run_in)
            return w * r, w * rd + w1 * r, w * rdd + 2.0 * w1 * rd + w2 * r
        return r, rd, rdd


@dataclass
class GroundHistories(BlockDefaults):
    """Support motions of the seismic components on a uniform time grid.

    ``disp, vel, acc``: (n_g, n_t, m) (m, m/s, m/s²) at t_k = t0 + k dt, n_g = n_b · n_dirs
    rows, direction-major: rows i · n_b … (i + 1) · n_b − 1 move the supports' ground DOF
    ``directions[i]`` (y 1, z 2). ``directions = None``: the system's
    ``seismic_directions`` (from ``seismic.direction``; lateral only by default). The grid
    starts at the analysis window (before it the ground is at rest, D-36) and may run past
    its end, for the approach ground that moves later than the abutments (:meth:`ground_at`).
    """

    #: the ground is at rest before the window starts: a run-in has nothing to integrate
    at_rest_before_zero = True
    drives_ground = True
    ground_off_grid = True
    dt: float
    disp: Array
    vel: Array
    acc: Array
    name: str = "seismic"
    complex: bool = False
    directions: tuple[int, ...] | None = None
    t0: float = 0.0

    @property
    def m(self) -> int:
        return int(self.acc.shape[2])

    def ground_inputs(self, t: float) -> tuple[Array, Array, Array]:
        k = round((t - self.t0) / self.dt)
        if k < 0:  # run-in before the window: the ground is at rest
            z = np.zeros_like(self.acc[:, 0])
            return z, z, z
        return self.disp[:, k], self.vel[:, k], self.acc[:, k]

    def ground_at(self, times: Array, rows: NDArray[np.intp]) -> tuple[Array, Array, Array]:
        """Rows ``rows`` (n,) of the motions, each at its own time ``times`` (n,), s, off the
        grid: cubic Hermite interpolation of u from (u, u̇) and of u̇ from (u̇, ü), linear of
        ü (n × m each; zero before the grid)."""
        s = (np.asarray(times, dtype=float) - self.t0) / self.dt
        n_t = self.acc.shape[1]
        if np.any(s > n_t - 1 + 1e-9):
            raise ValueError(
                f"ground histories end at t = {self.t0 + (n_t - 1) * self.dt:.4g} s; "
                f"asked for {float(np.max(times)):.4g} s"
            )
        before = s < 0.0
        s = np.clip(s, 0.0, n_t - 1 - 1e-12)
        i = np.minimum(s.astype(np.intp), n_t - 2)
        f = (s - i)[:, None]
        h = self.dt
        d0, d1 = self.disp[rows, i], self.disp[rows, i + 1]
        v0, v1 = self.vel[rows, i], self.vel[rows, i + 1]
        a0, a1 = self.acc[rows, i], self.acc[rows, i + 1]
        h00, h10 = 2 * f**3 - 3 * f**2 + 1, f**3 - 2 * f**2 + f
        h01, h11 = -2 * f**3 + 3 * f**2, f**3 - f**2
        d = h00 * d0 + h10 * h * v0 + h01 * d1 + h11 * h * v1
        v = h00 * v0 + h10 * h * a0 + h01 * v1 + h11 * h * a1
        a = (1.0 - f) * a0 + f * a1
        if np.any(before):
            d[before], v[before], a[before] = 0.0, 0.0, 0.0
        return d, v, a


@dataclass
class SelfWeight(BlockDefaults):
    """The train's weight as moving loads: the static contact forces on the rails.

    The vehicle starts in static equilibrium on an undeformed rigid track; the rails feel
    −Wᵀ F_static (Eq. 26 with F_w), so the outputs are the total (static + dynamic) motion.
    """

    carries_loads = True
    loads: Array  # (3 N_w,)
    m: int = 1
    name: str = "self_weight"
    complex: bool = False
    #: start in static equilibrium under the loads instead of at rest (decisions.md D-42)
    static_start: bool = False
    _cols: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        col = np.asarray(self.loads, dtype=float).reshape(-1, 1)
        self._cols = np.repeat(col, self.m, axis=1)

    def wheel_loads(self, t: float) -> Array:
        return self._cols


def self_weight_block(case: Case, system: CoupledSystem) -> SelfWeight | None:
    """The self-weight as one extra (real) column of the PEM integrator, or ``None``.

    ``None`` when ``case.safety.self_weight_mean`` is off or the case has no train. The column
    gives the deterministic mean of every output (static contact loads included, as
    :func:`simulate` with ``self_weight=True``) at the cost of one column more in the PEM
    block (the operator and its factorisation are shared; decisions.md D-324).
    """
    if not case.safety.self_weight_mean or not system.n_wheelsets:
        return None
    return SelfWeight(
        np.asarray(system.train.F_static_w, dtype=float).reshape(-1), 1, static_start=True
    )


def simulate(
    case: Case,
    track: TrackProfiles | None = None,
    ground: GroundHistories | None = None,
    self_weight: bool = False,
    system: CoupledSystem | None = None,
    times: Array | None = None,
    static_start: bool = False,
    steps: Callable[[int, int], None] | None = None,
) -> xr.Dataset:
    """Time histories of every output for given excitations (one column per run).

    ``steps(i, n)`` is called after each of the n steps integrated (progress).

    ``static_start`` (with the weight alone) starts the train in static equilibrium on a
    track deflected under it (decisions.md D-42) instead of at rest on an undeformed one.

    Returns
    -------
    xarray.Dataset
        Variables of the result schema with an extra ``run`` dimension, plus the modal
        coordinates ``q`` (time, mode, run) — total response of all given excitations.
    """
    sys_ = system if system is not None else prepared_system(case, with_seismic=ground is not None)
    tt = time_grid(sys_) if times is None else times
    blocks: list[Any] = []
    m = 1
    for b in (track, ground):
        if b is not None:
            blocks.append(b)
            m = b.m
    if static_start and (blocks or not self_weight):
        raise ValueError("static_start applies to the train's weight alone (self_weight=True)")
    if self_weight:
        loads = np.asarray(sys_.train.F_static_w, dtype=float).reshape(-1)
        blocks.append(SelfWeight(loads, m, static_start=static_start))
    merged = _Merged(blocks, m)
    eng = Engine(sys_, [merged])
    n_out = eng.layout.size
    Y = np.zeros((tt.size, n_out, m))
    Q = np.zeros((tt.size, sys_.n_q, m))

    def reduce(k: int, y: Any) -> None:
        Y[k] = y

    def keep_q(k: int, x: Any, v: Any, a: Any) -> None:
        Q[k] = x[sys_.q_offset :]

    eng.run(tt, reduce, state=keep_q, steps=steps)
    data: dict[str, Any] = {}
    for name, (dim, units, long) in OUTPUTS.items():
        data[name] = (
            ("time", dim, "run"),
            Y[:, eng.layout.slices[name], :],
            {"units": units, "long_name": long},
        )
    data["q"] = (("time", "mode", "run"), Q, {"units": "kg1/2 m", "long_name": "modal coordinate"})
    return xr.Dataset(data, coords={"time": ("time", tt, {"units": "s"})})


class _Merged(BlockDefaults):
    """Several excitations acting together on the same columns (their sum): at most one
    block of each kind (wheels, ground, loads)."""

    def __init__(self, blocks: list[Any], m: int) -> None:
        self.blocks = blocks
        self.m = m
        self.name = "+".join(b.name for b in blocks)
        self.complex = False
        self.at_rest_before_zero = all(b.at_rest_before_zero for b in blocks)
        self.static_start = len(blocks) == 1 and blocks[0].static_start
        self._wheels = next((b for b in blocks if b.drives_wheels), None)
        self._ground = next((b for b in blocks if b.drives_ground), None)
        self._loads = next((b for b in blocks if b.carries_loads), None)
        self.drives_wheels = self._wheels is not None
        self.drives_ground = self._ground is not None
        self.carries_loads = self._loads is not None
        if self._ground is not None:
            self.directions = self._ground.directions
            self.ground_off_grid = self._ground.ground_off_grid

    def wheel_inputs(self, t: float) -> tuple[Array, Array, Array]:
        if self._wheels is None:
            raise self._not("wheel inputs")
        out: tuple[Array, Array, Array] = self._wheels.wheel_inputs(t)
        return out

    def ground_inputs(self, t: float) -> tuple[Array, Array, Array]:
        if self._ground is None:
            raise self._not("ground inputs")
        out: tuple[Array, Array, Array] = self._ground.ground_inputs(t)
        return out

    def ground_at(self, times: Array, rows: NDArray[np.intp]) -> tuple[Array, Array, Array]:
        if self._ground is None:
            raise self._not("ground motions off the support grid")
        out: tuple[Array, Array, Array] = self._ground.ground_at(times, rows)
        return out

    def wheel_loads(self, t: float) -> Array:
        if self._loads is None:
            raise self._not("wheel loads")
        out: Array = self._loads.wheel_loads(t)
        return out

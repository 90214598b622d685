"""Where the train is: wheelset positions along the track and the end of the analysis.

The wheelsets run at the constant speed V of the train, x_l(t) = x_l0 + V t (the wheel
positions of Eq. 30's W(t) = Γ N(x(t)) Φ), with t = 0 the start of the analysis window
(a run-in, decisions.md D-24, is t < 0). The analysis ends when the last wheelset leaves
the bridge, plus ``analysis.end_margin_s``, or, without a train, when the modulation of the
last support's ground motion has fallen to 1 % (docs/conventions.md "Time origin and
analysis window"). Every layer that needs either asks this module: the case's size estimate,
the vehicle, the coupled system and the solvers' time grid.

:class:`Kinematics` gathers all of it for one case (speed, start positions, run-in, end of
the window): the train, the coupled system and the track pseudo-excitation blocks hold the
same object (decisions.md D-34), so none keeps a copy of its own.

This is a base module: it reads a case's fields but imports nothing of the package.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

__all__ = [
    "Kinematics",
    "analysis_end",
    "analysis_start",
    "front_position_at_end",
    "start_positions",
    "wheelset_positions",
]


def start_positions(front_position_m: float, offsets_m: ArrayLike) -> Array:
    """x of every wheelset at t = 0, m: the front wheelset's position plus each wheelset's
    offset from it (``Case.wheelset_offsets_m``, ≤ 0, front first)."""
    return np.asarray(front_position_m + np.asarray(offsets_m, dtype=float), dtype=np.float64)


def wheelset_positions(x_w0: ArrayLike, speed_m_s: float, t: float | ArrayLike) -> Array:
    """x(t) = x_w0 + V t of every wheelset, m.

    Parameters
    ----------
    x_w0
        Positions at t = 0, (n_w,), m.
    speed_m_s
        Train speed V, m/s.
    t
        Time, s: a scalar gives (n_w,), an array of shape (n_t,) gives (n_t, n_w).
    """
    # a time beyond any run (a case value the size check refuses) overflows to ±inf quietly
    with np.errstate(over="ignore"):
        return np.asarray(x_w0, dtype=float) + speed_m_s * np.asarray(t, dtype=float)[..., None]


def analysis_end(
    case: Any, x_w0: ArrayLike | None = None, x_supports: ArrayLike | None = None
) -> float:
    """End of the analysis window (it starts at t = 0), s.

    ``analysis.t_end_s`` where set. Otherwise, with a train, the time the last wheelset
    leaves the bridge (x = ``bridge.length_m``) plus ``analysis.end_margin_s``; without one,
    the time the modulation of the last support falls below 1 % (start + wave-passage lag
    across the supports + t_c + ln(100)/c) plus the margin. ``inf`` where the window is
    unbounded (no speed).

    Parameters
    ----------
    case
        A :class:`~vbipem.config.Case` (its ``analysis``, ``train``, ``bridge`` and
        ``seismic`` tables are read).
    x_w0
        Wheelset positions at t = 0, m; default the case's own (:func:`start_positions`).
    x_supports
        Support positions along the bridge, m (only the first and last are used); default
        the bridge ends, 0 and ``bridge.length_m``.
    """
    a = case.analysis
    if a.t_end_s is not None:
        return float(a.t_end_s)
    if x_w0 is None:
        x_w0 = start_positions(case.train.front_position_m, case.wheelset_offsets_m())
    x0 = np.asarray(x_w0, dtype=float)
    if x0.size:
        v = case.train.speed_m_s
        if v <= 0.0:
            return math.inf
        x_last = float(np.min(x0))
        return float((case.bridge.length_m - x_last) / v + a.end_margin_s)
    s = case.seismic
    xs = np.asarray((0.0, case.bridge.length_m) if x_supports is None else x_supports, float)
    lag_last = 0.0 if math.isinf(s.v_app_m_s) else float(xs[-1] - xs[0]) / s.v_app_m_s
    return float(s.start_s + lag_last + s.tc_s + math.log(100.0) / s.c + a.end_margin_s)


def seismic_acts(case: Any) -> bool:
    """Whether the case has a seismic source that moves anything (``analysis.sources`` holds
    it and the intensity is not 0)."""
    return "seismic" in case.analysis.sources and case.seismic.intensity != "0"


#: relative size of the rail's static influence (the kernel g of
#: :mod:`vbipem.solvers.blocks.approach_ground`) where the fastener window a wheelset sums over
#: begins to taper off: e^{−β r₀} = ε
RAIL_KERNEL_TOLERANCE = 1e-5
#: the taper's length past r₀, in units of 1/β (the kernel is C² to zero over it)
RAIL_KERNEL_TAPER = 2.0


def rail_beta(case: Any, direction: int) -> float:
    """β = (k_f/(4 E I s))^{1/4} of one rail on its fasteners, 1/m, in ground direction
    ``direction`` (y 1, z 2): the decay rate of Hetényi's beam on elastic foundation."""
    tr = case.track
    if direction == 1:
        k, inertia = tr.fastener_lateral_stiffness_n_m, tr.rail_lateral_inertia_m4
    else:
        k, inertia = tr.fastener_vertical_stiffness_n_m, tr.rail_vertical_inertia_m4
    return float((k / tr.fastener_spacing_m / (4.0 * tr.rail_elastic_modulus_pa * inertia)) ** 0.25)


def rail_kernel_reach_m(case: Any, direction: int | None = None) -> tuple[float, float]:
    """Where the fastener window a wheelset sums over starts to taper and where it ends, m,
    (r₀, R): r₀ = ln(1/ε)/β (Hetényi's decay e^{−β|s|} down to ε =
    :data:`RAIL_KERNEL_TOLERANCE`), R = r₀ + :data:`RAIL_KERNEL_TAPER`/β, both in whole
    fastener spacings; in ground direction ``direction`` (y 1, z 2), or the farther of the
    two (decisions.md D-190)."""
    s = float(case.track.fastener_spacing_m)
    beta = min(rail_beta(case, d) for d in ((1, 2) if direction is None else (direction,)))
    r0 = math.ceil(math.log(1.0 / RAIL_KERNEL_TOLERANCE) / (beta * s) - 1e-9) * s
    return r0, r0 + math.ceil(RAIL_KERNEL_TAPER / (beta * s) - 1e-9) * s


def analysis_start(
    case: Any, x_w0: ArrayLike | None = None, x_supports: ArrayLike | None = None
) -> float:
    """Start of the analysis window, s (≤ 0; decisions.md D-36).

    t = 0 is the moment the wave reaches the first bridge support it meets. The window starts
    earlier where something modelled moves before: a negative ``seismic.start_s``, or, with
    the wave travelling with the train over approaches whose ground moves at its own arrival
    time (``track.approach_ground = "travelling"``), the moment the wave front reaches the
    first approach fastener a wheelset feels, R = :func:`rail_kernel_reach_m` behind it.
    Ground at x < x_1 is reached at t_0 + (x − x_1)/V_app; the point R behind wheelset l,
    at x_l0 − R + V t, is reached at
    t_l* = (V_app t_0 + x_l0 − R − x_1)/(V_app − V), which needs V_app > V (the case refuses
    otherwise: the train would outrun the wave and be on moving ground forever before).
    0 without a seismic source, under uniform motion, against the train, or without a train.
    A start before 0 is a whole number of time steps ``analysis.dt_s`` (t = 0 stays on the
    time grid), rounded outwards.
    """
    if not seismic_acts(case):
        return 0.0
    s = case.seismic
    t_first = min(0.0, float(s.start_s))
    v_app = float(s.v_app_m_s)
    if (
        math.isinf(v_app)
        or s.propagation != "with_train"
        or case.track.approach_ground != "travelling"
    ):
        return t_first
    if x_w0 is None:
        x_w0 = start_positions(case.train.front_position_m, case.wheelset_offsets_m())
    x0 = np.asarray(x_w0, dtype=float)
    v = float(case.train.speed_m_s)
    if not x0.size or v_app <= v:
        return t_first
    x1 = 0.0 if x_supports is None else float(np.asarray(x_supports, dtype=float)[0])
    reach = rail_kernel_reach_m(case)[1]
    caught = min(t_first, float(np.min((v_app * s.start_s + x0 - reach - x1) / (v_app - v))))
    # whole time steps before t = 0, so that t = 0 stays on the grid (a lead below a
    # millionth of a step counts as none: V_app → ∞ gives the uniform window)
    dt = float(case.analysis.dt_s)
    return -math.ceil(-caught / dt - 1e-6) * dt


def front_position_at_end(case: Any) -> float:
    """x of the front wheelset at the end of the analysis (:func:`analysis_end`), m: how far
    the right approach must reach (decisions.md D-11).

    x_front(t_end) = x_front0 + V t_end; for the default end, when the last wheelset has left
    the bridge and travelled the margin, written as L + (x_front0 − x_last0) + V·margin,
    which needs no division by V and so stays finite for a train that hardly moves. The case
    must have a train.
    """
    a = case.analysis
    v = case.train.speed_m_s
    if a.t_end_s is not None:
        return float(wheelset_positions([case.train.front_position_m], v, a.t_end_s)[0])
    train_length = -min(case.wheelset_offsets_m())
    return float(case.bridge.length_m + train_length + v * a.end_margin_s)


@dataclass(frozen=True, eq=False)
class Kinematics:
    """How the train moves through one analysis: x_l(t) = x_l0 + V t (Eq. 30's wheel
    positions) over the window t_first ≤ t ≤ t_end, after a run-in from t_first − run_in
    (D-24, D-36).

    Built once per model (:meth:`from_case`) and held by reference by the train, the coupled
    system and the track blocks. The window follows the case run, not the model (a run-in or
    an end time changes no matrix, D-34): :meth:`with_window` gives the kinematics of another
    run of the same model, sharing speed and start positions.

    Attributes
    ----------
    speed_m_s : float
        Train speed V, m/s.
    x_w0 : ndarray, shape (n_w,)
        x of every wheelset at t = 0, front first, m (read-only).
    run_in_s : float
        Run-in T before the window (``analysis.run_in_s``), s.
    t_first_s : float
        Start of the analysis window (:func:`analysis_start`), s, ≤ 0.
    t_end_s : float
        End of the analysis window (:func:`analysis_end`), s; ``inf`` where unbounded.
    x_supports : tuple of float
        First and last support position, m, for the window without a train.
    """

    speed_m_s: float
    x_w0: Array
    run_in_s: float = 0.0
    t_end_s: float = math.inf
    t_first_s: float = 0.0
    x_supports: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        x0 = np.asarray(self.x_w0, dtype=np.float64)
        if x0 is self.x_w0 and not x0.flags.writeable:
            return
        x0 = np.array(x0, dtype=np.float64)
        x0.setflags(write=False)
        object.__setattr__(self, "x_w0", x0)

    @classmethod
    def from_case(cls, case: Any, x_supports: ArrayLike | None = None) -> Kinematics:
        """The kinematics of ``case``: ``train.speed_m_s``, the start positions
        (:func:`start_positions`), ``analysis.run_in_s`` and the end (:func:`analysis_end`;
        ``x_supports`` as there, default the bridge ends)."""
        x0 = start_positions(case.train.front_position_m, case.wheelset_offsets_m())
        x0.setflags(write=False)
        ends = None if x_supports is None else _ends(x_supports)
        return cls(
            speed_m_s=case.train.speed_m_s,
            x_w0=x0,
            run_in_s=case.run_in_s,
            t_end_s=analysis_end(case, x0, ends),
            t_first_s=analysis_start(case, x0, ends),
            x_supports=ends,
        )

    def with_window(self, case: Any) -> Kinematics:
        """The same motion over the window of ``case`` (its run-in and end); ``self`` where
        the window is the same. ``case`` must imply the same speed and start positions."""
        t_end = analysis_end(case, self.x_w0, self.x_supports)
        t_first = analysis_start(case, self.x_w0, self.x_supports)
        run_in = case.run_in_s
        if t_end == self.t_end_s and run_in == self.run_in_s and t_first == self.t_first_s:
            return self
        return dataclasses.replace(self, run_in_s=run_in, t_end_s=t_end, t_first_s=t_first)

    @property
    def n_wheelsets(self) -> int:
        """Number of wheelsets."""
        return int(self.x_w0.shape[0])

    @property
    def t_start_s(self) -> float:
        """Start of the integration, t_first − run_in, s (the window proper starts at
        t_first)."""
        return self.t_first_s - self.run_in_s

    def positions(self, t: float | ArrayLike) -> Array:
        """x(t) = x_w0 + V t of every wheelset, m (:func:`wheelset_positions`)."""
        return wheelset_positions(self.x_w0, self.speed_m_s, t)

    @functools.cached_property
    def lags(self) -> Array:
        """τ_l = (x_1,0 − x_l,0)/V, s: when wheelset l reaches the front wheelset's start
        (Eqs. 50–51); computed once (the track blocks read it every time step)."""
        x0 = self.x_w0
        return np.asarray((x0[0] - x0) / self.speed_m_s if x0.size else x0, dtype=np.float64)


def _ends(x_supports: ArrayLike) -> tuple[float, float]:
    xs = np.asarray(x_supports, dtype=float)
    return float(xs[0]), float(xs[-1])

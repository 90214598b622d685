"""Right-hand-side blocks shared by PEM and MCM.

A *block* is a set of columns of the integrator that belong to one random source. For PEM a
column is one (frequency, pseudo-excitation vector) pair with its quadrature weight folded into
the amplitude, so that the variance of any output is Σ_columns |ỹ|² (Eqs. 47, 52–54). For MCM a
column is one sample. Each block returns, at time t, what the coupled system needs:

- ``r, rd, rdd`` (3 N_w × m): the wheelset-level irregularity and its time derivatives
  (track sources: Eqs. 49–51 with every wheelset's lag);
- ``ug, ugd, ugdd`` (n_g × m): the support motions of every seismic component (Eqs. 42–44),
  n_b rows per component (``seismic.direction``: lateral y and/or vertical z), direction-major.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vbipem.config import Case
from vbipem.config.run_in import RUN_IN_TAPER_S
from vbipem.coupling.directions import seismic_components, seismic_directions
from vbipem.excitation import make_coherency_model, time_psd
from vbipem.excitation.compatible import CompatiblePSD
from vbipem.excitation.ground import ground_psd
from vbipem.excitation.seismic import (
    CloughPenzien,
    arrival_phase,
    pseudo_ground_motion,
)
from vbipem.excitation.track import TRACK_SPECTRA, TrackSpectrum, band_from_wavelengths
from vbipem.kinematics import Kinematics
from vbipem.solvers.blocks.contract import BlockDefaults
from vbipem.solvers.integration.newmark import prewarped_frequency

Array = NDArray[np.float64]
CArray = NDArray[np.complex128]
#: the stationary ground-acceleration spectra (``.psd(omega)``, two-sided, m² s⁻³)
PSD = CloughPenzien | CompatiblePSD

#: wheelset DOF (y, z, φ) that each irregularity component drives, and its scale
COMPONENT_DOF = {"alignment": (0, 1.0), "vertical": (1, 1.0), "cross_level": (2, None)}


def frequency_grid(low: float, high: float, n: int, kind: str = "log") -> tuple[Array, Array]:
    """Quadrature nodes and weights on [low, high] rad/s.

    ``"log"``: midpoints of n equal intervals of ln ω (constant relative resolution Δω/ω,
    matched to lightly damped resonances at any frequency); ``"uniform"``: midpoints of n
    equal intervals of ω. Weights are the interval widths, so Σ w f(ω) ≈ ∫ f dω.
    """
    if kind == "uniform":
        edges = np.linspace(low, high, n + 1)
        return 0.5 * (edges[1:] + edges[:-1]), np.diff(edges)
    if kind == "log":
        edges = np.geomspace(low, high, n + 1)
        return np.sqrt(edges[1:] * edges[:-1]), np.diff(edges)
    raise ValueError(f"unknown frequency grid {kind!r}; expected 'log', 'uniform' or 'hybrid'")


def hybrid_grid(low: float, high: float, n: int, crossover: float) -> tuple[Array, Array]:
    """Log-spaced below ``crossover`` rad/s, uniform above, continuous spacing, n intervals.

    The interval width is h(ω) = c · min(ω, ω*): constant relative resolution where lightly
    damped resonances need it (car bodies, bridge modes) and constant absolute resolution
    where the excitation's phase differences need it — the track input of wheelsets a
    distance L apart oscillates in ω with period 2πV/L, which a log grid aliases at high
    frequency (docs/validation.md "Frequency grid of the track source"). Midpoint nodes,
    interval widths as weights; ``crossover`` outside (low, high) gives the pure log or
    uniform grid.
    """
    ws = min(max(crossover, low), high)
    # s(ω) = ln(ω/low) below ω*, ln(ω*/low) + (ω − ω*)/ω* above: h = c ω on the left, c ω* on
    # the right; equal steps in s give the edges
    s_hi = np.log(ws / low) + (high - ws) / ws
    s = np.linspace(0.0, s_hi, n + 1)
    s_star = np.log(ws / low)
    edges = np.where(s <= s_star, low * np.exp(np.minimum(s, s_star)), ws + (s - s_star) * ws)
    edges[0], edges[-1] = low, high
    # geometric midpoints in the log part (as the log grid), arithmetic in the uniform part
    lo_e, hi_e = edges[:-1], edges[1:]
    nodes = np.where(hi_e <= ws, np.sqrt(lo_e * hi_e), 0.5 * (lo_e + hi_e))
    return nodes, np.diff(edges)


#: relative resolution (Δω/ω) and lag-period sampling (points per period 2πV/L) that fix the
#: crossover of the track grid: ω* = 2πV / (κ L ρ); see :func:`track_crossover`
TRACK_GRID_RHO = 0.02
TRACK_GRID_KAPPA = 1.5


def lag_crossover(lag_s: float) -> float:
    """ω* (rad/s) of the hybrid grid of a source whose longest lag is ``lag_s`` seconds:
    where a 2 % log step reaches 1/1.5 of the lag's period 2π/τ, ω* = 2π/(κ τ ρ); ∞ (the
    log grid) without a lag."""
    if not lag_s > 0.0:
        return float("inf")
    return 2.0 * np.pi / (TRACK_GRID_KAPPA * lag_s * TRACK_GRID_RHO)


def track_crossover(x_w0: Array, speed: float) -> float:
    """ω* (rad/s) of the hybrid track grid: where a 2 % log step reaches 1/1.5 lag period.

    L is the largest distance between two wheelsets of the train; with one wheelset (or
    none) there are no lags and the grid stays logarithmic (ω* = ∞).
    """
    if x_w0.size < 2:
        return float("inf")
    length = float(np.max(x_w0) - np.min(x_w0))
    return lag_crossover(length / speed)


def seismic_spectrum(case: Case) -> PSD:
    """The horizontal stationary ground-acceleration PSD (two-sided, m² s⁻³):
    :func:`vbipem.excitation.ground_psd`."""
    return ground_psd(case, "lateral")


def vertical_spectrum(case: Case) -> PSD:
    """PSD of the vertical ground acceleration (two-sided, m² s⁻³):
    :func:`vbipem.excitation.ground_psd` ``(case, "vertical")``.

    Clough–Penzien: the spectrum whose Kanai–Tajimi variance matches PGA_v = r · PGA_h
    (Eq. 2), r = ``seismic.vertical_ratio``, with the vertical filter keys
    (``seismic.vertical_omega_g_rad_s``, ``vertical_zeta_g``, ``vertical_omega_f_rad_s``,
    ``vertical_zeta_f``) where set and the horizontal ones otherwise — so that S_v(ω) =
    r² S_h(ω) when none is set. A design spectrum: r² S_h.
    """
    return ground_psd(case, "vertical")


def component_factor(case: Case) -> Array:
    """Lower Cholesky factor L (n_dirs × n_sets) of the components' correlation matrix.

    ``[[1]]`` for one component; ``[[1, 0], [ρ, √(1 − ρ²)]]`` for lateral + vertical with
    ρ = ``seismic.component_correlation``, its second column dropped when ρ = ±1 (rank one).
    Component d of pseudo-vector set c is L[d, c] · a_d(ω) · P_k(ω), so that the cross-PSD of
    components d and e at supports j, l is (L Lᵀ)_de a_d a_e P_jk P_lk* (PEM), and the same
    factor with one random phase per (set, vector, frequency) gives MCM its cross-covariance.
    """
    if len(seismic_components(case)) == 1:
        return np.ones((1, 1))
    rho = float(case.seismic.component_correlation)
    if abs(rho) == 1.0:
        return np.array([[1.0], [rho]])
    return np.array([[1.0, 0.0], [rho, float(np.sqrt(1.0 - rho * rho))]])


def component_amplitudes(case: Case, omega: Array) -> Array:
    """√(S_d(ω) / S_ref(ω)) of every component d (n_dirs, n_ω), –.

    S_ref is the spectrum the coherency pseudo-vectors are built with (:func:`seismic_psd_ref`):
    the horizontal one, or the vertical one for ``direction = "vertical"``; so the reference
    component's row is exactly 1.
    """
    comps = seismic_components(case)
    ref = seismic_psd_ref(case)
    rows = []
    for c in comps:
        spec = seismic_spectrum(case) if c == "lateral" else vertical_spectrum(case)
        if c == comps[0] or spec == ref:
            rows.append(np.ones_like(omega))
        else:
            rows.append(np.sqrt(spec.psd(omega) / ref.psd(omega)))
    return np.asarray(np.stack(rows), dtype=np.float64)


def seismic_psd_ref(case: Case) -> PSD:
    """The spectrum of the first seismic component (the coherency pseudo-vectors' PSD)."""
    first = seismic_components(case)[0]
    return seismic_spectrum(case) if first == "lateral" else vertical_spectrum(case)


def track_spectrum(case: Case) -> TrackSpectrum:
    irr = case.track.irregularity
    cls: Any = TRACK_SPECTRA[irr.spectrum]
    # grade and k are FRA keys; the tabulated spectra (German, Chinese) take no parameters
    spec: TrackSpectrum = cls(grade=irr.grade, k=irr.k) if irr.spectrum == "FRA" else cls()
    return spec


def track_band_rad_s(case: Case) -> tuple[float, float]:
    """Time-domain band of the irregularity, ω = V Ω over the wavelength range, rad/s."""
    lo, hi = band_from_wavelengths(*case.track.irregularity.wavelength_m)
    v = case.train.speed_m_s
    return lo * v, hi * v


@dataclass
class TrackPseudoBlock(BlockDefaults):
    """PEM columns of one irregularity component (alignment, vertical or cross-level).

    r̃_l(t) = √(S_t(ω) Δω) e^{iω(t − τ_l)} on the DOF the component drives (Eqs. 50–51),
    τ_l = (x_1,0 − x_l,0)/V; ṙ = iω r̃, r̈ = −ω² r̃. S_t is the one-sided time-domain PSD
    S(ω/V)/V (Eq. 19). With ``time_omega`` (prewarped, decisions.md D-48) the time runs at
    ω_t instead, r̃_l(t) = √(S_t Δω) e^{i(ω_t t − ω τ_l)}, while ṙ = iω r̃, r̈ = −ω² r̃ and
    the lags keep ω: the time integration then answers as the continuous system at ω.
    """

    drives_wheels = True
    name: str
    omega: Array
    amp: Array  # √(S_t Δω), m (or rad for cross-level after /G)
    dof: int
    #: speed, start positions and run-in of the run (decisions.md D-34), the coupled
    #: system's object; the input is tapered in over the run-in before the window starts
    #: (run_in_taper)
    kinematics: Kinematics
    #: the frequency the columns run at in time, rad/s (default ``omega``; prewarped:
    #: :func:`vbipem.solvers.integration.newmark.prewarped_frequency`)
    time_omega: Array | None = None

    @property
    def prewarped(self) -> bool:
        """Whether the columns run at a prewarped frequency (``time_omega`` is not ω)."""
        return self.time_omega is not None and not np.array_equal(self.time_omega, self.omega)

    @property
    def x_w0(self) -> Array:
        """Wheelset positions at t = 0, m (``kinematics.x_w0``)."""
        return self.kinematics.x_w0

    @property
    def speed(self) -> float:
        """Train speed V, m/s (``kinematics.speed_m_s``)."""
        return self.kinematics.speed_m_s

    @property
    def run_in(self) -> float:
        """Run-in T, s (``kinematics.run_in_s``)."""
        return self.kinematics.run_in_s

    @property
    def m(self) -> int:
        return int(self.omega.size)

    def subset(self, idx: Any) -> TrackPseudoBlock:
        """The same source on a subset of its columns (for splitting a run over workers)."""
        wt = None if self.time_omega is None else self.time_omega[idx]
        return dataclasses.replace(self, omega=self.omega[idx], amp=self.amp[idx], time_omega=wt)

    def _phase(self, t: float) -> Any:
        tau = self.kinematics.lags
        w, wt = self.omega[None, :], self.omega if self.time_omega is None else self.time_omega
        return np.exp(1j * (wt[None, :] * t - w * tau[:, None])) * self.amp[None, :]

    def wheel_inputs(self, t: float) -> tuple[Any, Any, Any]:
        r = np.zeros((3 * self.x_w0.size, self.m), dtype=complex)
        rd, rdd = np.zeros_like(r), np.zeros_like(r)
        self.wheel_inputs_into(t, r, rd, rdd)
        return r, rd, rdd

    def wheel_inputs_into(self, t: float, r: Any, rd: Any, rdd: Any) -> None:
        """Write r̃, ṙ, r̈ into the rows of the driven DOF of r, rd, rdd (3 N_w × m views, the
        other rows left as they are: zero)."""
        ph = self._phase(t)
        d = self.dof
        ph1, ph2 = 1j * self.omega * ph, -(self.omega**2) * ph
        t_first = self.kinematics.t_first_s
        if t < t_first:
            w, w1, w2 = run_in_taper(t - t_first, self.run_in)
            ph, ph1, ph2 = w * ph, w * ph1 + w1 * ph, w * ph2 + 2.0 * w1 * ph1 + w2 * ph
        r[d::3], rd[d::3], rdd[d::3] = ph, ph1, ph2


def run_in_taper(t: float, run_in: float) -> tuple[float, float, float]:
    """w, ẇ, ẅ of the track-input taper over the run-in T: 0 before −T, the C²
    "smootherstep" w = 10s³ − 15s⁴ + 6s⁵, s = (t + T)/T_w, over the first
    T_w = min(T, ``RUN_IN_TAPER_S``) of it, 1 from −T + T_w on (t counted from the start of
    the analysis window).

    Starting the train at rest under the full irregularity gives the wheelsets a step input;
    the taper lets it in smoothly, and the rest of the run-in at full input lets the
    vehicles' free vibration decay before t = 0 (decisions.md D-24, D-70). w, ẇ and ẅ are
    continuous, so r, ṙ and r̈ of the tapered input w·r (w r, w ṙ + ẇ r, w r̈ + 2ẇ ṙ + ẅ r)
    have no steps.
    """
    if t >= 0.0:
        return 1.0, 0.0, 0.0
    if run_in <= 0.0 or t <= -run_in:
        return 0.0, 0.0, 0.0
    t_w = min(run_in, RUN_IN_TAPER_S)
    s = (t + run_in) / t_w
    if s >= 1.0:
        return 1.0, 0.0, 0.0
    w = s**3 * (10.0 - 15.0 * s + 6.0 * s * s)
    w1 = 30.0 * s * s * (1.0 - s) ** 2 / t_w
    w2 = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / t_w**2
    return float(w), float(w1), float(w2)


def make_track_blocks(
    case: Case, kinematics: Kinematics, n: int, kind: str = "log"
) -> list[TrackPseudoBlock]:
    """The PEM blocks of the case's irregularity components on an n-point ``kind`` grid, each
    holding ``kinematics`` (the system's, over the run's window)."""
    v = kinematics.speed_m_s
    lo, hi = track_band_rad_s(case)
    if kind == "hybrid":
        omega, w = hybrid_grid(lo, hi, n, track_crossover(kinematics.x_w0, v))
    else:
        omega, w = frequency_grid(lo, hi, n, kind)
    return [
        track_block_at(case, kinematics, comp, omega, w)
        for comp in case.track.irregularity.components
    ]


def track_block_at(
    case: Case, kinematics: Kinematics, component: str, omega: Array, weights: Array
) -> TrackPseudoBlock:
    """The PEM block of one irregularity component on given quadrature nodes ``omega``
    (rad/s) and weights (rad/s), the weights folded into the amplitudes."""
    dof, scale = COMPONENT_DOF[component]
    s_t = time_psd(track_spectrum(case), component, omega, kinematics.speed_m_s)
    amp = np.sqrt(s_t * weights)
    if scale is None:  # cross-level is an elevation difference: roll = r_c / G
        amp = amp / case.track.gauge_m
    a = case.analysis
    wt = prewarped_frequency(omega, a.dt_s) if a.frequency_prewarp else None
    return TrackPseudoBlock(f"track_{component}", omega, amp, dof, kinematics, time_omega=wt)


@dataclass
class SeismicPseudoBlock(BlockDefaults):
    """PEM columns of the seismic source: ü̃_g,j = g(t − t0 − τ_j) P_j(ω) e^{iωt} (Eq. 42).

    P (n_ω, n_b, n_vec) from the coherency model with the one-sided weighted PSD 2 S(ω) Δω, so
    that Σ_columns |ỹ|² is the variance. With several components (``seismic.direction =
    "lateral+vertical"``) every (ω, vector k) has one column per set c of
    :func:`component_factor` with rows [L_0c a_0 P_k; L_1c a_1 P_k] (n_g = n_b · n_dirs rows,
    direction-major); all are one source. Pseudo velocity and displacement divide by iω and
    −ω² (Eqs. 43–44, slowly varying modulation): :func:`vbipem.excitation.pseudo_ground_motion`.
    """

    #: the modulated ground is at rest before the window starts (D-36): a run-in has
    #: nothing to integrate
    at_rest_before_zero = True
    drives_ground = True
    ground_off_grid = True
    name: str
    omega: Array  # per column, rad/s
    p: CArray  # (n_g, m): pseudo ground acceleration amplitudes, m/s² (weights folded in)
    lags: Array  # (n_g,): arrival lag of every ground row, s
    start: float
    tb: float
    tc: float
    c: float
    #: ground DOF offsets (y 1, z 2) of the row groups of ``p``
    directions: tuple[int, ...] = (1,)
    #: displacement–velocity construction (``seismic.ground_motion``, D-37)
    kind: str = "consistent"
    #: P e^{iω(t0 + τ)} of every row and column, constant in time (arrival_phase)
    phase: CArray = dataclasses.field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.p.ndim != 2 or self.p.shape != (self.lags.size, self.omega.size):
            raise ValueError(
                f"p must have shape (lags.size, omega.size) = ({self.lags.size}, "
                f"{self.omega.size}), got {self.p.shape}"
            )
        if np.any(self.omega <= 0.0):
            raise ValueError("omega must be > 0 for pseudo ground velocities and displacements")
        self.phase = arrival_phase(self.p, self.omega, self.lags, self.start)

    @property
    def m(self) -> int:
        return int(self.omega.size)

    def subset(self, idx: Any) -> SeismicPseudoBlock:
        """The same source on a subset of its columns (for splitting a run over workers)."""
        return dataclasses.replace(
            self, omega=self.omega[idx], p=np.ascontiguousarray(self.p[:, idx])
        )

    def ground_inputs(self, t: float) -> tuple[Any, Any, Any]:
        """ũ_g, u̇̃_g, ü̃_g (n_g × m) at time t (Eqs. 42–44)."""
        return pseudo_ground_motion(
            self.p,
            self.omega,
            t,
            self.lags,
            self.start,
            self.tb,
            self.tc,
            self.c,
            self.kind,
            phase=self.phase,
        )

    def ground_at(self, times: Array, rows: NDArray[np.intp]) -> tuple[Any, Any, Any]:
        """The motions of ground rows ``rows`` (n,) each at its own time ``times`` (n,), s:
        (n × m) each (the approach ground, :mod:`vbipem.solvers.blocks.approach_ground`)."""
        return pseudo_ground_motion(
            self.p[rows],
            self.omega,
            np.asarray(times, dtype=np.float64),
            self.lags[rows],
            self.start,
            self.tb,
            self.tc,
            self.c,
            self.kind,
            phase=self.phase[rows],
        )


def wave_path(case: Case, x_supports: Array) -> tuple[Array, float]:
    """Support coordinates along the wave's path and the time its lag origin is reached.

    With the train (``seismic.propagation = "with_train"``) the path is x itself and the
    wave reaches support 1 at ``seismic.start_s``. Against the train the path is −x: the
    lags of the coherency model, (ξ_j − ξ_1)/V_app with ξ = −x, are then −(x_j − x_1)/V_app,
    and the origin ξ_1 is reached (x_N − x_1)/V_app after the last support, which the wave
    meets at ``seismic.start_s``: every support j is reached at start_s + (x_N − x_j)/V_app.
    Separations |ξ_j − ξ_k| are those of x, so incoherence models are unchanged.

    Returns
    -------
    xi : numpy.ndarray
        Coordinates along the path, m, shape (n_b,), support 1 first.
    start : float
        The time the wave reaches ξ_1, s (the lag origin of the blocks and samples).
    """
    x = np.asarray(x_supports, dtype=np.float64)
    s = case.seismic
    if s.propagation == "with_train":
        return x, float(s.start_s)
    crossing = 0.0 if math.isinf(s.v_app_m_s) else float(x[-1] - x[0]) / s.v_app_m_s
    return -x, float(s.start_s) + crossing


def make_seismic_block(
    case: Case, x_supports: Array, n: int, kind: str = "hybrid"
) -> SeismicPseudoBlock:
    """The PEM block of the seismic source of ``case`` on n frequencies (rad/s grid ``kind``;
    ``"hybrid"``: log below the crossover of its support lags, :func:`lag_crossover`,
    uniform above, the log grid for a coherent wave at V_app = ∞, decisions.md D-63).

    Parameters
    ----------
    case : Case
        The case (``seismic.*`` keys).
    x_supports : numpy.ndarray
        Support coordinates, m, shape (n_b,).
    n : int
        Number of frequency intervals.
    kind : str
        Frequency grid, ``"hybrid"`` (:func:`hybrid_grid` at :func:`lag_crossover` of
        :func:`seismic_lag_span_s`), ``"log"`` or ``"uniform"`` (:func:`frequency_grid`).

    Returns
    -------
    SeismicPseudoBlock
        m = n · n_vec · n_sets columns (n_sets from :func:`component_factor`), n_b · n_dirs
        ground rows.
    """
    s = case.seismic
    lo, hi = s.band_rad_s
    cross = lag_crossover(seismic_lag_span_s(case, x_supports)) if kind == "hybrid" else 0.0
    if kind == "hybrid" and cross < hi:
        omega, w = hybrid_grid(lo, hi, n, cross)
    elif kind == "hybrid":  # the crossover beyond the band: the log grid itself
        omega, w = frequency_grid(lo, hi, n, "log")
    else:
        omega, w = frequency_grid(lo, hi, n, kind)
    return seismic_block_at(case, x_supports, omega, w)


def seismic_lag_span_s(case: Case, x_supports: Array) -> float:
    """The largest difference between two supports' arrival lags of the coherency model, s
    (0 for a coherent wave at infinite apparent velocity)."""
    s = case.seismic
    model = make_coherency_model(s.coherency, v_app=s.v_app_m_s, **s.coherency_params)
    lags = np.asarray(model.lags(wave_path(case, x_supports)[0]), dtype=np.float64)
    return float(np.ptp(lags)) if lags.size else 0.0


def seismic_block_at(
    case: Case, x_supports: Array, omega: Array, weights: Array
) -> SeismicPseudoBlock:
    """The PEM block of the seismic source on given quadrature nodes ``omega`` (rad/s) and
    weights (rad/s): n_vec · n_sets columns per node, node-major (:func:`make_seismic_block`)."""
    s = case.seismic
    cp = seismic_psd_ref(case)
    w = weights
    one_sided = 2.0 * cp.psd(omega) * w  # two-sided S over ±ω folded onto ω > 0
    model = make_coherency_model(s.coherency, v_app=s.v_app_m_s, **s.coherency_params)
    xi, start = wave_path(case, x_supports)
    # (n_ω, n_b, n_vec); ε-truncated eigenpairs for incoherent models
    pv = model.pseudo_vectors(omega, xi, one_sided, tol=s.eigen_tolerance)
    n_om, n_b, n_vec = pv.shape
    factor = component_factor(case)  # (n_dirs, n_sets)
    amp = component_amplitudes(case, omega)  # (n_dirs, n_ω)
    n_dirs, n_sets = factor.shape
    # p[d, j, ω, k, c] = L_dc a_d(ω) P_jk(ω); columns ordered (ω, k, c)
    full = (
        factor[:, None, None, None, :]
        * amp[:, None, :, None, None]
        * np.transpose(pv, (1, 0, 2))[None, :, :, :, None]
    )
    p = full.reshape(n_dirs * n_b, n_om * n_vec * n_sets)
    om = np.repeat(omega, n_vec * n_sets)
    lags = np.tile(model.lags(xi), n_dirs)
    return SeismicPseudoBlock(
        "seismic",
        om,
        np.ascontiguousarray(p),
        lags,
        start,
        s.tb_s,
        s.tc_s,
        s.c,
        seismic_directions(case),
        s.ground_motion,
    )

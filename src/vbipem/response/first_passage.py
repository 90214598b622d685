"""First-passage running safety from PEM spectral moments (docs/conventions.md "Running safety
by first passage"; decisions.md FP-1 … FP-12).

For an output y(t) = m(t) + x(t) with deterministic mean m (the response to the train's
self-weight) and a zero-mean Gaussian part x whose time-dependent spectral moments
λ0, λ1, λ2 PEM accumulates (summed over the independent sources, Eq. 53), this module gives

- the bandwidth q = √(1 − λ1²/(λ0 λ2)) (Vanmarcke 1972);
- the Poisson (Rice) rate of up-crossings of a level b above the mean,
  ν⁺(b) = ν0 exp(−b²/(2λ0)) with ν0 = √(λ2/λ0)/(2π) (Rice 1944; Lin 1967, §4.4);
- Vanmarcke's (1975) clump-corrected out-crossing rate for one- and two-sided barriers;
- P_f = 1 − exp(−∫ α dt) over the analysis window (the train's crossing);

and, on top, the running-safety checks (FP-6 … FP-9): offload factor (one-sided, per wheel),
derailment coefficient Q/P (linearised, two-sided) and wheelset lateral force H ≤ a + b·P0
(two-sided), written into a PEM result by :func:`add_safety`.

Approximation of the moments: vbipem's λ1 and λ2 weight |ỹ(ω, t)|² by ω and ω²
(stationary-style moments), not the pseudo-velocity forms λ1 = Σ Im(ỹ* dỹ/dt) and
λ2 = Σ |dỹ/dt|². The two agree where ỹ ≈ H(ω, t) e^{iωt} with slowly varying H (slow
modulation of the ground motion, slowly moving train); the terms dropped are of the order of
the relative rate of change of |ỹ| per radian of oscillation (FP-1). decisions.md FP-1 …
FP-12 list every modelling choice; docs/results.md the Monte-Carlo verification.

References
----------
Rice, S. O. (1944). Mathematical analysis of random noise. Bell Syst. Tech. J. 23, 282-332.
Lin, Y. K. (1967). Probabilistic Theory of Structural Dynamics. McGraw-Hill.
Vanmarcke, E. H. (1975). On the distribution of the first-passage time for normal stationary
random processes. J. Appl. Mech. 42, 215-220.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray
from scipy.special import erfc

if TYPE_CHECKING:
    from vbipem.config import Case
    from vbipem.response.outputs import OutputLayout

log = logging.getLogger(__name__)

Array = NDArray[np.float64]
Mask = NDArray[np.bool_]
Method = Literal["vanmarcke", "poisson"]

#: Vanmarcke's empirical exponent: the equivalent bandwidth is q_e = q**(1 + b), b = 0.2
VANMARCKE_EXPONENT = 1.2

#: |Q̄|/(limit·P̄) above which the dropped term −Q̄ p/P̄² of the linearised Q/P is reported
DERAILMENT_MEAN_WARNING = 0.01

#: the output groups the safety checks read
SAFETY_OUTPUTS = ("wheel_left_load", "wheel_right_load", "wheel_lateral_force")

_SQRT_2PI = math.sqrt(2.0 * math.pi)

#: standardised levels beyond which φ(r) is 0 in double precision
R_MAX = 40.0


def _phi(x: Array) -> Array:
    """Standard normal density."""
    return np.asarray(np.exp(-0.5 * x * x) / _SQRT_2PI)


def _Phi(x: Array) -> Array:
    """Standard normal distribution function."""
    return np.asarray(0.5 * erfc(-x / math.sqrt(2.0)))


# ---- spectral-moment quantities -------------------------------------------------------------
def bandwidth(lam0: ArrayLike, lam1: ArrayLike, lam2: ArrayLike) -> Array:
    """Vanmarcke's bandwidth parameter q = √(1 − λ1²/(λ0 λ2)), clipped to [0, 1].

    Parameters
    ----------
    lam0, lam1, lam2
        Spectral moments of orders 0, 1, 2 (units u², u² rad/s, u² (rad/s)² for an output in
        units u), broadcastable.

    Returns
    -------
    ndarray
        q (–); 1 where λ0 λ2 = 0 (no information: the Poisson-like, broad-band value).
        Round-off can make λ1² exceed λ0 λ2 slightly; q is then 0, never NaN.
    """
    l0, l1, l2 = np.broadcast_arrays(
        np.asarray(lam0, float), np.asarray(lam1, float), np.asarray(lam2, float)
    )
    den = l0 * l2
    ok = den > 0
    ratio = np.divide(l1 * l1, den, out=np.zeros_like(den), where=ok)
    q2 = np.where(ok, 1.0 - ratio, 1.0)
    return np.asarray(np.sqrt(np.clip(q2, 0.0, 1.0)))


def zero_upcrossing_rate(lam0: ArrayLike, lam2: ArrayLike) -> Array:
    """Mean rate of up-crossings of the mean, ν0 = √(λ2/λ0)/(2π), 1/s (0 where λ0 = 0)."""
    l0, l2 = np.broadcast_arrays(np.asarray(lam0, float), np.asarray(lam2, float))
    ok = l0 > 0
    r = np.divide(np.maximum(l2, 0.0), l0, out=np.zeros_like(l0), where=ok)
    return np.asarray(np.sqrt(r) / (2.0 * math.pi))


def upcrossing_rate(
    level: ArrayLike,
    lam0: ArrayLike,
    lam2: ArrayLike,
    sigma_dot: ArrayLike = 0.0,
    level_dot: ArrayLike = 0.0,
) -> Array:
    """Rice's rate of up-crossings of ``level`` by a zero-mean Gaussian process x(t), 1/s.

    Stationary (``sigma_dot = level_dot = 0``): ν⁺(b) = (1/2π) √(λ2/λ0) exp(−b²/(2 λ0))
    (Rice 1944, §3.3; Lin 1967, Eq. 4-64). In general Rice's integral
    ν⁺ = ∫ (ẋ − ḃ)⁺ p(b, ẋ) dẋ for a process with growing or decaying variance and a moving
    level b(t) (Madsen, Krenk & Lind 1986, §10): with σ = √λ0, r = b/σ and the conditional
    velocity ẋ | x = b ~ N(σ̇ r, λ2) — the "common envelope" reading of PEM's moments, in
    which E ẋ² = λ2 + σ̇² and E[x ẋ] = σ σ̇ = ½ dλ0/dt —

        ν⁺ = φ(r)/σ · [√λ2 φ(c) + μ Φ(c)],  μ = σ̇ r − ḃ,  c = μ/√λ2,

    which is the stationary formula for μ = 0.

    Parameters
    ----------
    level
        b(t) (output units u), distance of the level above the mean.
    lam0, lam2
        Spectral moments λ0 (u²) and λ2 (u² (rad/s)²) of x.
    sigma_dot
        dσ/dt (u/s), 0 for a stationary process.
    level_dot
        db/dt (u/s), 0 for a fixed level.

    Returns
    -------
    ndarray
        ν⁺ (1/s); 0 where λ0 = 0.
    """
    b, l0, l2, sd, bd = np.broadcast_arrays(
        np.asarray(level, float),
        np.asarray(lam0, float),
        np.asarray(lam2, float),
        np.asarray(sigma_dot, float),
        np.asarray(level_dot, float),
    )
    ok = l0 > 0
    sig = np.sqrt(np.where(ok, l0, 1.0))
    # φ(r) underflows to 0 for r > 38.6: clip so that nothing below overflows
    r = np.clip(b / sig, -R_MAX, R_MAX)
    s = np.sqrt(np.maximum(l2, 0.0))
    mu = sd * r - bd
    pos = s > 0
    c = np.divide(mu, s, out=np.zeros_like(mu), where=pos)
    mean_pos = np.where(pos, s * _phi(c) + mu * _Phi(c), np.maximum(mu, 0.0))
    return np.asarray(np.where(ok, _phi(r) / sig * mean_pos, 0.0))


def crossing_rate(
    lam0: ArrayLike,
    lam1: ArrayLike,
    lam2: ArrayLike,
    upper: ArrayLike,
    lower: ArrayLike | None = None,
    method: Method = "vanmarcke",
    times: ArrayLike | None = None,
) -> Array:
    """Rate of first out-crossings of the safe domain −lower < x < upper, 1/s.

    Parameters
    ----------
    lam0, lam1, lam2
        Spectral moments of the zero-mean random part x(t) (output units u², u² rad/s,
        u² (rad/s)²), broadcastable, e.g. (n_t, n).
    upper
        Distance from the mean up to the upper barrier, b_u(t) = limit − m(t) (units u).
    lower
        Distance from the mean down to the lower barrier, b_l(t) = limit + m(t) for a
        two-sided limit |y| ≤ limit; ``None`` for a one-sided barrier.
    method
        ``"poisson"``: independent crossings, α = ν⁺(b_u) + ν⁺(b_l) (Rice's rate of each
        barrier, :func:`upcrossing_rate`).
        ``"vanmarcke"``: Vanmarcke's (1975) clump correction
        α = ν_b · [1 − exp(−ν_A/ν_b)] / [1 − exp(−r²/2)], with ν_b the Poisson rate above,
        r = min(b_u, b_l)/√λ0 and ν_A = √(2π) q_e r ν⁺(r√λ0) the rate of up-crossings of the
        level r√λ0 by the envelope, q_e = q^1.2. For a symmetric two-sided barrier this is
        his double-barrier formula α_P [1 − exp(−√(π/2) q_e r)]/[1 − exp(−r²/2)], for a
        one-sided barrier his single-barrier formula ν⁺ [1 − exp(−√(2π) q_e r)]/[1 − exp(−r²/2)]
        (not half the double-barrier rate: a narrow-band clump that reaches +b also reaches
        −b). Unequal distances (non-zero mean) interpolate between the two.
    times
        (n_t,) time grid of axis 0, s. Given, the barrier crossing rates ν⁺ are Rice's
        non-stationary ones with σ̇ = (dλ0/dt)/(2σ) and the barriers' own motion db/dt
        (central differences; :func:`upcrossing_rate`); Vanmarcke's clump factor stays the
        stationary one (FP-2). ``None``: the stationary formulas.

    Returns
    -------
    ndarray
        α(t) (1/s); 0 where λ0 = 0 and the mean is inside the safe domain; ``inf`` where the
        mean is on or beyond a barrier (b ≤ 0: the limit is exceeded with probability ≥ 1/2,
        P_f is taken as 1).
    """
    l0, l1, l2, bu = np.broadcast_arrays(
        np.asarray(lam0, float),
        np.asarray(lam1, float),
        np.asarray(lam2, float),
        np.asarray(upper, float),
    )
    bl = None if lower is None else np.broadcast_to(np.asarray(lower, float), bu.shape)
    certain = (bu <= 0) if bl is None else (bu <= 0) | (bl <= 0)
    ok = (l0 > 0) & ~certain
    nu_b = _barrier_rates(l0, l2, bu, bl, ok, times)
    if method == "poisson":
        alpha = nu_b
    elif method == "vanmarcke":
        alpha = _clump_corrected(nu_b, l0, l1, l2, bu, bl, ok)
    else:
        raise ValueError(f"unknown first-passage method {method!r}; expected vanmarcke|poisson")
    return np.asarray(np.where(certain, np.inf, np.where(ok, alpha, 0.0)))


def _barrier_rates(
    l0: Array, l2: Array, bu: Array, bl: Array | None, ok: Mask, times: ArrayLike | None
) -> Array:
    """Rice's rate ν_b of up-crossings of the upper barrier plus, where ``bl`` is given, of
    the lower one (:func:`crossing_rate`'s ``"poisson"`` rate); non-stationary with σ̇ and
    db/dt by central differences where ``times`` is given. Barriers of the points not ``ok``
    are replaced by 1 and their λ0 by 1 (their rate is discarded)."""
    l0s = np.where(ok, l0, 1.0)
    sdot: Array | float = 0.0
    bu_dot: Array | float = 0.0
    bl_dot: Array | float = 0.0
    if times is not None and bu.shape[0] > 2:
        t = np.asarray(times, float)
        sdot = np.gradient(l0, t, axis=0) / (2.0 * np.sqrt(l0s))
        bu_dot = np.gradient(bu, t, axis=0)
        if bl is not None:
            bl_dot = np.gradient(bl, t, axis=0)
    nu_b = upcrossing_rate(np.where(ok, bu, 1.0), l0s, l2, sdot, bu_dot)
    if bl is not None:
        nu_b = nu_b + upcrossing_rate(np.where(ok, bl, 1.0), l0s, l2, sdot, bl_dot)
    return nu_b


def _clump_corrected(
    nu_b: Array, l0: Array, l1: Array, l2: Array, bu: Array, bl: Array | None, ok: Mask
) -> Array:
    """Vanmarcke's clump correction of the barrier rate ``nu_b`` (:func:`crossing_rate`):
    ν_b [1 − exp(−ν_A/ν_b)] / [1 − exp(−r²/2)], r from the nearer barrier (``bl`` ``None``:
    one-sided)."""
    sig = np.sqrt(np.where(ok, l0, 1.0))
    ru = np.where(ok, bu, 1.0) / sig
    rl = np.full_like(ru, np.inf) if bl is None else np.where(ok, bl, np.inf) / sig
    qe = bandwidth(l0, l1, l2) ** VANMARCKE_EXPONENT
    rmin = np.minimum(ru, rl)
    rmax = np.maximum(ru, rl)
    # ν_A/ν_b (stationary) without under/overflow: the exponentials of r_min cancel
    share = 1.0 + np.exp(-0.5 * (rmax - rmin) * (rmax + rmin))  # 1 one-sided, 2 symmetric
    x = _SQRT_2PI * qe * rmin / share
    return np.asarray(nu_b * (-np.expm1(-x)) / (-np.expm1(-0.5 * rmin * rmin)))


def exceedance_probability(times: ArrayLike, rate: ArrayLike) -> Array:
    """First-passage probability P_f = 1 − exp(−∫ α dt) over ``times`` (trapezoidal rule).

    Parameters
    ----------
    times
        (n_t,) time grid, s.
    rate
        (n_t, ...) out-crossing rate α(t), 1/s (``inf`` allowed: P_f = 1).

    Returns
    -------
    ndarray
        P_f (–), shape ``rate.shape[1:]``. The response starts at rest (PEM's zero initial
        state), so the probability of starting outside the safe domain is 0.
    """
    t = np.asarray(times, float)
    a = np.asarray(rate, float)
    if t.size < 2:
        return np.asarray(np.where(np.isinf(a).any(axis=0), 1.0, 0.0)) if a.size else a[0]
    dt = np.diff(t).reshape((-1,) + (1,) * (a.ndim - 1))
    integral = np.sum(0.5 * (a[1:] + a[:-1]) * dt, axis=0)
    return np.asarray(-np.expm1(-integral))


def total_moments(ds: xr.Dataset, name: str) -> tuple[Array, Array, Array]:
    """λ0, λ1, λ2 of output ``name`` summed over the sources (Eq. 53), each (n_t, n).

    Reads ``<name>_variance``, ``<name>_lambda1`` and ``<name>_lambda2`` of a PEM result.
    """
    out = []
    for var in (f"{name}_variance", f"{name}_lambda1", f"{name}_lambda2"):
        da = ds[var]
        out.append(np.asarray(da.sum("source").values if "source" in da.dims else da.values))
    return out[0], out[1], out[2]


def union_rate(
    alpha_a: ArrayLike, alpha_b: ArrayLike, alpha_pair: ArrayLike, rho: ArrayLike
) -> Array:
    """Out-crossing rate of "barrier a or barrier b" for two correlated outputs, 1/s.

    Exact in three limits and linear in the correlation ρ between them: ρ = 0 (independent
    clumps) α_a + α_b; ρ = −1 (one process x_b ∝ −x_a: a two-sided barrier on x_a)
    ``alpha_pair``, the two-sided rate of x_a with the barrier of b mirrored; ρ = +1 (the same
    process: the lower barrier governs) max(α_a, α_b). In between
    α = (1 − |ρ|)(α_a + α_b) + ρ⁻ α_pair + ρ⁺ max(α_a, α_b) — an interpolation, bounded by
    max(α_a, α_b) and α_a + α_b. ``inf`` in any input gives ``inf``.
    """
    a, b, d, r = np.broadcast_arrays(
        np.asarray(alpha_a, float),
        np.asarray(alpha_b, float),
        np.asarray(alpha_pair, float),
        np.clip(np.asarray(rho, float), -1.0, 1.0),
    )
    inf = np.isinf(a) | np.isinf(b) | np.isinf(d)
    fa, fb, fd = (np.where(inf, 0.0, z) for z in (a, b, d))
    alpha = (
        (1.0 - np.abs(r)) * (fa + fb)
        + np.maximum(-r, 0.0) * fd
        + np.maximum(r, 0.0) * np.maximum(fa, fb)
    )
    return np.asarray(np.where(inf, np.inf, alpha))


def wheel_load_correlation(ds: xr.Dataset) -> Array:
    """Correlation of the left and right dynamic wheel loads (n_t, n_wheelsets), –.

    From the variances alone, since F_z = P_L + P_R: Cov = (Var F_z − Var P_L − Var P_R)/2.
    0 where a variance is 0.
    """
    vl = total_moments(ds, "wheel_left_load")[0]
    vr = total_moments(ds, "wheel_right_load")[0]
    vz = np.asarray(ds["wheel_vertical_force_variance"].sum("source").values)
    den = 2.0 * np.sqrt(vl * vr)
    rho = np.divide(vz - vl - vr, den, out=np.zeros_like(den), where=den > 0)
    return np.asarray(np.clip(rho, -1.0, 1.0))


# ---- running safety -------------------------------------------------------------------------
def lateral_force_limit(static_wheel_load: ArrayLike, a_kn: float, b: float) -> Array:
    """Wheelset lateral force limit H = (a + b·P0/kN) kN with P0 = 2 P̄ the static axle load.

    Parameters
    ----------
    static_wheel_load
        P̄ per wheelset, N.
    a_kn, b
        The constants of H ≤ a + b P0 (a in kN, b dimensionless; 10 and 1/3 in Chinese
        practice, FP-9).

    Returns
    -------
    ndarray
        H limit per wheelset, N.
    """
    p0_kn = 2.0 * np.asarray(static_wheel_load, float) / 1000.0
    return np.asarray((a_kn + b * p0_kn) * 1000.0)


def safety_rates(
    ds: xr.Dataset,
    safety: Any,
    mean: Mapping[str, Array] | None = None,
) -> dict[str, Array]:
    """Out-crossing rates (n_t, n_wheelsets), 1/s, of the three running-safety checks.

    Parameters
    ----------
    ds
        PEM result with λ moments of ``wheel_left_load``, ``wheel_right_load`` and
        ``wheel_lateral_force`` and ``static_wheel_load``.
    safety
        :class:`vbipem.config.SafetyParams`.
    mean
        Means of the total outputs, (n_t, n_wheelsets) each, keyed by output name: the wheel
        loads including the static loads (N) and the lateral force (N). Missing keys: the
        static state (wheel loads P̄, lateral force 0).

    Returns
    -------
    dict
        ``offload_left``, ``offload_right`` (one-sided, per wheel), ``offload`` (either wheel,
        :func:`union_rate` with the wheel-load correlation), ``derailment`` and
        ``lateral_force`` (two-sided).
    """
    method: Method = safety.method
    times = np.asarray(ds["time"].values, float) if safety.nonstationary else None
    pbar = np.asarray(ds["static_wheel_load"].values, float)
    n_t = ds.sizes["time"]
    mean = dict(mean or {})
    out: dict[str, Array] = {}
    # offload: unloading (P̄ − P_w)/P̄ > limit  ⇔  −p_w > P_mean,w − (1 − limit) P̄
    moments: dict[str, tuple[Array, Array, Array]] = {}
    barrier: dict[str, Array] = {}
    for side in ("left", "right"):
        name = f"wheel_{side}_load"
        moments[side] = total_moments(ds, name)
        pm = np.asarray(mean.get(name, np.broadcast_to(pbar, (n_t, pbar.size))), float)
        barrier[side] = pm - (1.0 - safety.offload_limit) * pbar[None, :]
        out[f"offload_{side}"] = crossing_rate(*moments[side], barrier[side], None, method, times)
    # either wheel: the pair as one process with two barriers where the loads are perfectly
    # anti-correlated (roll), independent sums where uncorrelated (union_rate)
    rho = wheel_load_correlation(ds)
    l0l, l0r = moments["left"][0], moments["right"][0]
    scale = np.sqrt(np.divide(l0l, l0r, out=np.ones_like(l0l), where=l0r > 0))
    pair = crossing_rate(*moments["left"], barrier["left"], barrier["right"] * scale, method, times)
    out["offload"] = union_rate(out["offload_left"], out["offload_right"], pair, rho)
    # lateral force: |Q̄ + q| > limit, two-sided
    l0, l1, l2 = total_moments(ds, "wheel_lateral_force")
    qm = np.asarray(mean.get("wheel_lateral_force", np.zeros((n_t, pbar.size))), float)
    # derailment Q/P ≈ Q̄/P̄ + q/P̄ (whole wheelset force on the flanging wheel)
    lim_q = safety.derailment_limit * pbar[None, :]
    worst = float(np.max(np.abs(qm) / lim_q)) if qm.size else 0.0
    if worst > DERAILMENT_MEAN_WARNING:
        log.warning(
            "derailment: mean lateral force up to %.1f %% of the Q/P limit; the term −Q̄p/P̄² "
            "of the linearised Q/P (needs the q–p cross-covariance) is not included",
            100 * worst,
        )
    out["derailment"] = crossing_rate(l0, l1, l2, lim_q - qm, lim_q + qm, method, times)
    h = lateral_force_limit(pbar, safety.lateral_force_a_kn, safety.lateral_force_b)[None, :]
    out["lateral_force"] = crossing_rate(l0, l1, l2, h - qm, h + qm, method, times)
    return out


def _mean_arrays(mean: Any, n_t: int) -> dict[str, Array]:
    """Means keyed by output name from a mapping or a :func:`simulate` Dataset (run 0)."""
    if mean is None:
        return {}
    out: dict[str, Array] = {}
    for name in SAFETY_OUTPUTS:
        if name not in mean:
            continue
        val = mean[name]
        if isinstance(val, xr.DataArray):
            if "run" in val.dims:
                val = val.isel(run=0)
            val = val.transpose("time", ...).values
        arr = np.asarray(val, float)
        if arr.shape[0] != n_t:
            raise ValueError(f"mean[{name!r}] has {arr.shape[0]} time points, result has {n_t}")
        out[name] = arr
    return out


_CHECKS = {
    "offload": (
        "offload factor of either wheel above the limit (one-sided, per wheel)",
        "offload_limit",
    ),
    "derailment": ("derailment coefficient |Q/P| above the limit (linearised)", "derailment_limit"),
    "lateral_force": ("wheelset lateral force |H| above the limit 10 + P0/3 kN", None),
}


def add_safety(ds: xr.Dataset, case: Case, mean: Any = None) -> xr.Dataset:
    """Add first-passage running-safety probabilities and crossing rates to a PEM result.

    Parameters
    ----------
    ds
        PEM result (docs/result-files.md, with the per-source ``*_variance``, ``*_lambda1``,
        ``*_lambda2`` of the wheel outputs).
    case
        The case; ``case.safety`` gives the limits and the method.
    mean
        Deterministic mean of the total outputs (the self-weight response, static loads
        included): a mapping output name → (n_t, n_wheelsets) array, or the Dataset of
        :func:`vbipem.solvers.deterministic.simulate` with ``self_weight=True``. ``None``:
        the static state (wheel loads P̄, lateral force 0).

    Returns
    -------
    xarray.Dataset
        ``ds`` with ``offload_exceedance_probability``, ``derailment_exceedance_probability``,
        ``lateral_force_exceedance_probability`` (wheelset; probability that the check fails
        at least once in the analysis window), the matching ``*_upcrossing_rate``
        (time, wheelset; 1/s), ``lateral_force_limit`` (wheelset; N) and, where given, the
        means ``<output>_mean`` (time, wheelset; N). Unchanged if the result has no
        wheelsets or no spectral moments.
    """
    if ds.sizes.get("wheelset", 0) == 0 or "wheel_left_load_lambda2" not in ds:
        return ds
    sp = case.safety
    times = ds["time"].values
    means = _mean_arrays(mean, times.size)
    new = _check_variables(times, safety_rates(ds, sp, means), sp, bool(means))
    hlim = lateral_force_limit(
        ds["static_wheel_load"].values, sp.lateral_force_a_kn, sp.lateral_force_b
    )
    new["lateral_force_limit"] = (
        ("wheelset",),
        hlim,
        {"units": "N", "long_name": "wheelset lateral force limit a + b P0 (P0 static axle load)"},
    )
    new.update(_mean_variables(means))
    return ds.assign(new)


def _check_variables(
    times: Array, rates: Mapping[str, Array], sp: Any, with_mean: bool
) -> dict[str, Any]:
    """``<check>_exceedance_probability`` (wheelset) and ``<check>_upcrossing_rate`` (time,
    wheelset) of every check of :data:`_CHECKS` from its rate (:func:`safety_rates`), with
    the limit, method and mean (``with_mean``: the self-weight response) as attributes."""
    window = f"analysis window {times[0]:g}-{times[-1]:g} s"
    new: dict[str, Any] = {}
    for key, (text, field) in _CHECKS.items():
        limit = (
            getattr(sp, field)
            if field is not None
            else f"{sp.lateral_force_a_kn:g} + {sp.lateral_force_b:.3g} P0 kN"
        )
        attrs = {
            "limit": limit,
            "first_passage_method": sp.method,
            "nonstationary_rice": int(sp.nonstationary),
            "mean": "self-weight response" if with_mean else "static state",
        }
        new[f"{key}_exceedance_probability"] = (
            ("wheelset",),
            exceedance_probability(times, rates[key]),
            {
                "units": "1",
                "long_name": f"first-passage probability: {text}, {window}",
                "statistic": "exceedance probability",
                **attrs,
            },
        )
        new[f"{key}_upcrossing_rate"] = (
            ("time", "wheelset"),
            rates[key],
            {
                "units": "s-1",
                "long_name": f"out-crossing rate: {text}",
                "statistic": "crossing rate",
                **attrs,
            },
        )
    return new


def _mean_variables(means: Mapping[str, Array]) -> dict[str, Any]:
    """``<output>_mean`` (time, wheelset; N) of every given mean."""
    return {
        f"{name}_mean": (
            ("time", "wheelset"),
            arr,
            {
                "units": "N",
                "long_name": f"mean (self-weight response, static load included) of {name}",
                "statistic": "mean",
            },
        )
        for name, arr in means.items()
    }


def layout_means(mean: Array, layout: OutputLayout) -> dict[str, Array]:
    """Split a stacked (n_t, n_out) mean into the safety output groups."""
    return {name: np.asarray(mean[:, layout.slices[name]]) for name in SAFETY_OUTPUTS}

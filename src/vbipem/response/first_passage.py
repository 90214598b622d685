"""First-passage running safety from PEM spectral moments (docs/conventions.md "Running safety
by first passage"; decisions.md D-320 … D-331).

For an output y(t) = m(t) + x(t) with deterministic mean m (the response to the train's
self-weight) and a zero-mean Gaussian part x whose time-dependent spectral moments
λ0, λ1, λ2 PEM accumulates (summed over the independent sources, Eq. 53), this module gives

- the bandwidth q = √(1 − λ1²/(λ0 λ2)) (Vanmarcke 1972);
- the Poisson (Rice) rate of up-crossings of a level b above the mean,
  ν⁺(b) = ν0 exp(−b²/(2λ0)) with ν0 = √(λ2/λ0)/(2π) (Rice 1944; Lin 1967, §4.4);
- Vanmarcke's (1975) clump-corrected out-crossing rate for one- and two-sided barriers;
- P_f = 1 − exp(−∫ α dt) over the analysis window (the train's crossing)

(these formulas are in :mod:`vbipem.response.crossing`, imported here);

and, on top, the running-safety checks (D-325 … D-328): offload factor (one-sided, per wheel),
derailment coefficient Q/P (linearised, two-sided) and wheelset lateral force H ≤ a + b·P0
(two-sided), written into a PEM result by :func:`add_safety`.

Approximation of the moments: vbipem's λ1 and λ2 weight |ỹ(ω, t)|² by ω and ω²
(stationary-style moments), not the pseudo-velocity forms λ1 = Σ Im(ỹ* dỹ/dt) and
λ2 = Σ |dỹ/dt|². The two agree where ỹ ≈ H(ω, t) e^{iωt} with slowly varying H (slow
modulation of the ground motion, slowly moving train); the terms dropped are of the order of
the relative rate of change of |ỹ| per radian of oscillation (D-320). decisions.md D-320 …
D-331 list every modelling choice; docs/results.md the Monte-Carlo verification.

References
----------
Rice, S. O. (1944). Mathematical analysis of random noise. Bell Syst. Tech. J. 23, 282-332.
Lin, Y. K. (1967). Probabilistic Theory of Structural Dynamics. McGraw-Hill.
Vanmarcke, E. H. (1975). On the distribution of the first-passage time for normal stationary
random processes. J. Appl. Mech. 42, 215-220.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray

from vbipem.response.crossing import (
    R_MAX,
    VANMARCKE_EXPONENT,
    Method,
    bandwidth,
    crossing_rate,
    exceedance_probability,
    upcrossing_rate,
    zero_upcrossing_rate,
)

if TYPE_CHECKING:
    from vbipem.config import Case
    from vbipem.response.outputs import OutputLayout

log = logging.getLogger(__name__)

Array = NDArray[np.float64]

__all__ = [
    "R_MAX",
    "VANMARCKE_EXPONENT",
    "Method",
    "add_safety",
    "bandwidth",
    "crossing_rate",
    "exceedance_probability",
    "lateral_force_limit",
    "safety_rates",
    "total_moments",
    "two_sided_rates",
    "union_rate",
    "unloading_rates",
    "upcrossing_rate",
    "wheel_load_correlation",
    "zero_upcrossing_rate",
]

#: |Q̄|/(limit·P̄) above which the dropped term −Q̄ p/P̄² of the linearised Q/P is reported
DERAILMENT_MEAN_WARNING = 0.01

#: the output groups the safety checks read
SAFETY_OUTPUTS = ("wheel_left_load", "wheel_right_load", "wheel_lateral_force")

#: outputs whose self-weight mean a PEM result keeps (``<output>_mean``): the safety outputs
#: and those of the deck and comfort checks (vbipem.response.checks); name → (dim, units)
MEAN_OUTPUTS: dict[str, tuple[str, str]] = {
    "wheel_left_load": ("wheelset", "N"),
    "wheel_right_load": ("wheelset", "N"),
    "wheel_lateral_force": ("wheelset", "N"),
    "bridge_vertical_acceleration": ("span", "m s-2"),
    "car_vertical_acceleration": ("car", "m s-2"),
    "car_lateral_acceleration": ("car", "m s-2"),
}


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
        practice, D-328).

    Returns
    -------
    ndarray
        H limit per wheelset, N.
    """
    p0_kn = 2.0 * np.asarray(static_wheel_load, float) / 1000.0
    return np.asarray((a_kn + b * p0_kn) * 1000.0)


def _levels(level: ArrayLike, n: int) -> Array:
    """A level argument as (n, L): a scalar, (n,) per element, or (n, L)."""
    b = np.asarray(level, float)
    if b.ndim == 0:
        return np.full((n, 1), float(b))
    if b.ndim == 1:
        return b[:, None] if b.size == n else np.broadcast_to(b, (n, b.size))
    return b


def two_sided_rates(
    moments: tuple[Array, Array, Array],
    mean: ArrayLike,
    level: ArrayLike,
    method: Method,
    times: Array | None,
) -> Array:
    """Out-crossing rate of |m(t) + x(t)| > b, (n_t, n, L), 1/s.

    ``moments`` λ0, λ1, λ2 of x, each (n_t, n); ``mean`` m (n_t, n) or a scalar; ``level`` b
    per element and level (n, L), (n,) or a scalar; ``times`` for the non-stationary Rice
    rate (None: stationary). The barriers are b − m above and b + m below the mean.
    """
    l0, l1, l2 = (np.asarray(m, float)[..., None] for m in moments)
    b = _levels(level, l0.shape[1])[None]
    m = np.broadcast_to(np.asarray(mean, float), l0.shape[:2])[..., None]
    return crossing_rate(l0, l1, l2, b - m, b + m, method, times)


def unloading_rates(
    ds: xr.Dataset,
    level: ArrayLike,
    method: Method,
    times: Array | None,
    mean: Mapping[str, Array] | None = None,
) -> dict[str, Array]:
    """Out-crossing rates (n_t, n_wheelsets, L), 1/s, of the wheel unloading (P̄ − P_w)/P̄
    above ``level`` (n_wheelsets, L), (n,) or a scalar: ``offload_left``, ``offload_right``
    (one-sided, per wheel) and ``offload`` (either wheel: :func:`union_rate` with the
    wheel-load correlation). ``mean``: the total wheel loads' means keyed by output name
    (static load included), missing: P̄."""
    pbar = np.asarray(ds["static_wheel_load"].values, float)
    n_t = ds.sizes["time"]
    mean = dict(mean or {})
    b = _levels(level, pbar.size)[None]
    out: dict[str, Array] = {}
    # unloading (P̄ − P_w)/P̄ > b  ⇔  −p_w > P_mean,w − (1 − b) P̄
    moments: dict[str, tuple[Array, Array, Array]] = {}
    barrier: dict[str, Array] = {}
    for side in ("left", "right"):
        name = f"wheel_{side}_load"
        l0, l1, l2 = total_moments(ds, name)
        moments[side] = (l0[..., None], l1[..., None], l2[..., None])
        pm = np.asarray(mean.get(name, np.broadcast_to(pbar, (n_t, pbar.size))), float)
        barrier[side] = pm[..., None] - (1.0 - b) * pbar[None, :, None]
        out[f"offload_{side}"] = crossing_rate(*moments[side], barrier[side], None, method, times)
    # either wheel: the pair as one process with two barriers where the loads are perfectly
    # anti-correlated (roll), independent sums where uncorrelated (union_rate)
    rho = wheel_load_correlation(ds)[..., None]
    l0l, l0r = moments["left"][0], moments["right"][0]
    scale = np.sqrt(np.divide(l0l, l0r, out=np.ones_like(l0l), where=l0r > 0))
    pair = crossing_rate(*moments["left"], barrier["left"], barrier["right"] * scale, method, times)
    out["offload"] = union_rate(out["offload_left"], out["offload_right"], pair, rho)
    return out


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
        ``lateral_force`` (two-sided). The same functions (:func:`unloading_rates`,
        :func:`two_sided_rates`) give the code checks of :mod:`vbipem.response.checks`.
    """
    method: Method = safety.method
    times = np.asarray(ds["time"].values, float) if safety.nonstationary else None
    pbar = np.asarray(ds["static_wheel_load"].values, float)
    n_t = ds.sizes["time"]
    mean = dict(mean or {})
    out = {
        k: v[..., 0]
        for k, v in unloading_rates(ds, safety.offload_limit, method, times, mean).items()
    }
    # lateral force: |Q̄ + q| > limit, two-sided
    lam = total_moments(ds, "wheel_lateral_force")
    qm = np.asarray(mean.get("wheel_lateral_force", np.zeros((n_t, pbar.size))), float)
    # derailment Q/P ≈ Q̄/P̄ + q/P̄ (whole wheelset force on the flanging wheel)
    lim_q = safety.derailment_limit * pbar
    worst = float(np.max(np.abs(qm) / lim_q[None, :])) if qm.size else 0.0
    if worst > DERAILMENT_MEAN_WARNING:
        log.warning(
            "derailment: mean lateral force up to %.1f %% of the Q/P limit; the term −Q̄p/P̄² "
            "of the linearised Q/P (needs the q–p cross-covariance) is not included",
            100 * worst,
        )
    out["derailment"] = two_sided_rates(lam, qm, lim_q, method, times)[..., 0]
    h = lateral_force_limit(pbar, safety.lateral_force_a_kn, safety.lateral_force_b)
    out["lateral_force"] = two_sided_rates(lam, qm, h, method, times)[..., 0]
    return out


def _mean_arrays(mean: Any, n_t: int) -> dict[str, Array]:
    """Means keyed by output name from a mapping or a :func:`simulate` Dataset (run 0)."""
    if mean is None:
        return {}
    out: dict[str, Array] = {}
    for name in MEAN_OUTPUTS:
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
        :func:`vbipem.solvers.drivers.deterministic.simulate` with ``self_weight=True``. ``None``:
        the static state (wheel loads P̄, lateral force 0).

    Returns
    -------
    xarray.Dataset
        ``ds`` with ``offload_exceedance_probability``, ``derailment_exceedance_probability``,
        ``lateral_force_exceedance_probability`` (wheelset; probability that the check fails
        at least once in the analysis window), the matching ``*_upcrossing_rate``
        (time, wheelset; 1/s), ``lateral_force_limit`` (wheelset; N) and, where given, the
        means ``<output>_mean`` (time, wheelset; N) of the wheel outputs and, where the
        mean came from the self-weight column, of the deck's vertical and the car bodies'
        accelerations (:data:`MEAN_OUTPUTS`; time, span | car; m s-2). Unchanged if the result
        has no wheelsets or no spectral moments.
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
    """``<output>_mean`` (time, wheelset | span | car; its units) of every given mean."""
    return {
        f"{name}_mean": (
            ("time", MEAN_OUTPUTS[name][0]),
            arr,
            {
                "units": MEAN_OUTPUTS[name][1],
                "long_name": f"mean (self-weight response, static load included) of {name}",
                "statistic": "mean",
            },
        )
        for name, arr in means.items()
    }


def layout_means(mean: Array, layout: OutputLayout) -> dict[str, Array]:
    """Split a stacked (n_t, n_out) mean into the output groups of :data:`MEAN_OUTPUTS`."""
    return {name: np.asarray(mean[:, layout.slices[name]]) for name in MEAN_OUTPUTS}

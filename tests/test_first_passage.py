"""First-passage running safety (docs/decisions.md D-320 … D-331).

(a) The formulas of ``vbipem.response.first_passage`` against closed forms (Rice 1944; Lin
1967; Vanmarcke 1975) and their limits; a stationary Gaussian process synthesised here
shows what the Poisson and Vanmarcke rates are worth. (b) PEM first-passage probabilities
on the reduced coupled case against the fraction of Monte-Carlo samples whose peak exceeds
the barrier (99 % Wilson intervals), through the whole pipeline: self-weight mean column,
``add_safety`` with limits from the case, MCM per-sample peaks.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy import integrate
from scipy.stats import multivariate_normal, norm

from vbipem.config import load_case
from vbipem.coupling.system import build_system
from vbipem.response.first_passage import (
    add_safety,
    bandwidth,
    crossing_rate,
    exceedance_probability,
    lateral_force_limit,
    safety_rates,
    total_moments,
    upcrossing_rate,
    zero_upcrossing_rate,
)
from vbipem.solvers.drivers.deterministic import simulate
from vbipem.solvers.drivers.mcm import PeakTracker, mcm_driver
from vbipem.solvers.drivers.pem import pem_driver

Z99 = 2.5758293035489  # two-sided 99 % normal quantile


def wilson(k: int, n: int, z: float = Z99) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k/n (Wilson 1927)."""
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return c - h, c + h


# ---- (a) closed forms ---------------------------------------------------------------------
def test_rice_stationary_closed_form_and_integral():
    """ν⁺(b) = (1/2π)√(λ2/λ0) exp(−b²/2λ0) (Rice 1944 Eq. 3.3-11, Lin 1967 Eq. 4-64), and the
    same number from Rice's integral ∫₀^∞ v p(b, v) dv with x, ẋ independent Gaussians."""
    lam0, lam2 = 2.3, 41.0
    for b in (0.0, 1.0, 3.7):
        closed = math.sqrt(lam2 / lam0) / (2 * math.pi) * math.exp(-(b**2) / (2 * lam0))
        px = norm.pdf(b, scale=math.sqrt(lam0))
        rice = integrate.quad(
            lambda v, px=px: v * px * norm.pdf(v, scale=math.sqrt(lam2)), 0, np.inf
        )[0]
        assert float(upcrossing_rate(b, lam0, lam2)) == pytest.approx(closed, rel=1e-12)
        assert closed == pytest.approx(rice, rel=1e-8)
    assert float(zero_upcrossing_rate(lam0, lam2)) == pytest.approx(
        math.sqrt(lam2 / lam0) / (2 * math.pi)
    )


@pytest.mark.parametrize(("sdot", "bdot"), [(0.8, 0.0), (-0.5, 0.0), (0.3, 2.0), (0.0, -4.0)])
def test_rice_nonstationary_equals_rice_integral(sdot, bdot):
    """The non-stationary rate equals Rice's integral ∫ (v − ḃ)⁺ p(b, v) dv for the joint
    Gaussian (x, ẋ) with E x² = λ0, E x ẋ = σσ̇ and E ẋ² = λ2 + σ̇² (the reading of PEM's
    moments documented in the module)."""
    lam0, lam2, b = 1.7, 30.0, 2.2
    sig = math.sqrt(lam0)
    cov = [[lam0, sig * sdot], [sig * sdot, lam2 + sdot**2]]
    pdf = multivariate_normal(mean=[0, 0], cov=cov).pdf
    rice = integrate.quad(lambda v: (v - bdot) * pdf([b, v]), bdot, np.inf)[0]
    got = float(upcrossing_rate(b, lam0, lam2, sigma_dot=sdot, level_dot=bdot))
    assert got == pytest.approx(rice, rel=1e-7)


def test_poisson_two_sided_and_mean_shift():
    """Two-sided Poisson rate = ν⁺(L − m) + ν⁺(L + m); for m = 0 the reference's
    α_P = (1/π)√(λ2/λ0) exp(−b²/2λ0) (docs/conventions.md, "Running safety by first
    passage"; docs/decisions.md D-323)."""
    lam0, lam1, lam2, L = 4.0, 9.0, 50.0, 5.0
    a0 = float(crossing_rate(lam0, lam1, lam2, L, L, "poisson"))
    assert a0 == pytest.approx(math.sqrt(lam2 / lam0) / math.pi * math.exp(-(L**2) / (2 * lam0)))
    m = 1.3
    am = float(crossing_rate(lam0, lam1, lam2, L - m, L + m, "poisson"))
    assert am == pytest.approx(
        float(upcrossing_rate(L - m, lam0, lam2) + upcrossing_rate(L + m, lam0, lam2))
    )
    assert am > a0  # moving the mean towards one barrier raises the rate (convexity)
    one = float(crossing_rate(lam0, lam1, lam2, L, None, "poisson"))
    assert one == pytest.approx(a0 / 2)  # Poisson: one-sided is half the two-sided rate


def test_vanmarcke_formulas_and_limits():
    """Vanmarcke (1975): double barrier α_P [1 − e^{−√(π/2) q_e r}]/[1 − e^{−r²/2}], single
    barrier ν⁺ [1 − e^{−√(2π) q_e r}]/[1 − e^{−r²/2}], q_e = q^1.2; the limits."""
    lam0, lam2 = 1.0, 100.0
    for q in (0.05, 0.3, 0.9):
        lam1 = math.sqrt((1 - q**2) * lam0 * lam2)
        assert float(bandwidth(lam0, lam1, lam2)) == pytest.approx(q)
        qe = q**1.2
        for r in (0.7, 2.0, 4.0):
            ap = float(crossing_rate(lam0, lam1, lam2, r, r, "poisson"))
            nup = float(upcrossing_rate(r, lam0, lam2))
            den = 1 - math.exp(-(r**2) / 2)
            two = ap * (1 - math.exp(-math.sqrt(math.pi / 2) * qe * r)) / den
            one = nup * (1 - math.exp(-math.sqrt(2 * math.pi) * qe * r)) / den
            assert float(crossing_rate(lam0, lam1, lam2, r, r)) == pytest.approx(two, rel=1e-12)
            assert float(crossing_rate(lam0, lam1, lam2, r, None)) == pytest.approx(one, rel=1e-12)
            # the two-sided rate is below Poisson exactly when r > √(2π) q_e
            assert (two < ap) == (r > math.sqrt(2 * math.pi) * qe)
    # r → ∞ at q = 1: Poisson recovered; q → 0: no out-crossings (clumps never start)
    lam1 = 0.0
    r = 12.0
    ratio = float(crossing_rate(1.0, lam1, 100.0, r, r)) / float(
        crossing_rate(1.0, lam1, 100.0, r, r, "poisson")
    )
    assert ratio == pytest.approx(1.0, abs=1e-6)
    q, r = 1e-4, 3.0
    lam1_narrow = math.sqrt((1 - q**2) * 100.0)
    ratio = float(crossing_rate(1.0, lam1_narrow, 100.0, r, r)) / float(
        crossing_rate(1.0, lam1_narrow, 100.0, r, r, "poisson")
    )
    small_q = math.sqrt(math.pi / 2) * q**1.2 * r / (1 - math.exp(-(r**2) / 2))
    assert ratio == pytest.approx(small_q, rel=1e-3)  # ∝ q^1.2 → 0
    # narrow band, high barrier: one- and two-sided rates both tend to the envelope rate
    # ν_A = √(2π) q_e r ν⁺ (a clump reaching +b also reaches −b)
    q, r = 0.002, 6.0
    lam1 = math.sqrt((1 - q**2) * 100.0)
    nu_a = math.sqrt(2 * math.pi) * q**1.2 * r * float(upcrossing_rate(r, 1.0, 100.0))
    assert float(crossing_rate(1.0, lam1, 100.0, r, None)) == pytest.approx(nu_a, rel=0.01)
    assert float(crossing_rate(1.0, lam1, 100.0, r, r)) == pytest.approx(nu_a, rel=0.01)


def test_bandwidth_closed_forms_and_clipping():
    """Ideal band-limited white noise on [ω1, ω2]: λk = (ω2^{k+1} − ω1^{k+1})/(k+1); low-pass
    (ω1 = 0) gives q = 1/2 for every ω2. Round-off beyond Cauchy–Schwarz clips to 0."""
    for w2 in (1.0, 37.0):
        lam = [w2 ** (k + 1) / (k + 1) for k in range(3)]
        assert float(bandwidth(*lam)) == pytest.approx(0.5)
    w1, w2 = 10.0, 11.0
    lam = [(w2 ** (k + 1) - w1 ** (k + 1)) / (k + 1) for k in range(3)]
    assert float(bandwidth(*lam)) == pytest.approx(math.sqrt(1 - lam[1] ** 2 / lam[0] / lam[2]))
    assert float(bandwidth(1.0, 1.0 + 1e-12, 1.0)) == 0.0
    assert float(bandwidth(0.0, 0.0, 0.0)) == 1.0


def test_guards_and_probability():
    """λ0 = 0: rate 0 (no warning); mean on/beyond a barrier: rate inf, P_f = 1; constant
    rate: P_f = 1 − exp(−αT)."""
    t = np.linspace(0.0, 2.0, 201)
    lam0 = np.where(t < 0.5, 0.0, 1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        a = crossing_rate(lam0, 0.5 * lam0, 4.0 * lam0, 3.0, 3.0, times=t)
        assert np.all(a[t < 0.49] == 0) and np.all(np.isfinite(a)) and np.all(a[t > 0.51] > 0)
        b = crossing_rate(lam0, lam0, lam0, np.where(t > 1.5, -0.1, 2.0), None)
        assert np.isinf(b[-1]) and float(exceedance_probability(t, b)) == 1.0
        tiny = crossing_rate(1e-300, 1e-300, 1e-298, 1.0, 1.0, times=None)
        assert float(tiny) == 0.0
    alpha = 0.37
    assert float(exceedance_probability(t, np.full(t.size, alpha))) == pytest.approx(
        1 - math.exp(-alpha * 2.0)
    )


def test_lateral_force_limit():
    # P̄ = 71.1 kN: P0 = 142.2 kN, H = 10 + 47.4 = 57.4 kN
    assert float(lateral_force_limit(71098.2125, 10.0, 1 / 3)) == pytest.approx(57398.8083, 1e-6)


def _stationary_samples(
    zeta: float, n: int, seed: int, duration: float
) -> tuple[np.ndarray, list[float]]:
    """Samples (n, n_t) over ``duration`` of the stationary response of an oscillator
    (f0 = 1 Hz, damping ζ) to white noise by a random-phase series on an FFT grid (period
    164 s, Δω = 0.038 rad/s, a sixteenth of the half-power bandwidth at ζ = 5 %), made in
    chunks; and its spectral moments λ0, λ1, λ2."""
    rng = np.random.default_rng(seed)
    dt, n_fft, w0 = 0.02, 2**13, 2 * math.pi
    n_t = round(duration / dt) + 1
    w = np.arange(n_fft // 2) * 2 * math.pi / (n_fft * dt)
    s = np.where(w < 20 * w0, 1.0 / ((w0**2 - w**2) ** 2 + (2 * zeta * w0 * w) ** 2), 0.0)
    amp = np.sqrt(2 * s * w[1])
    amp[0] = 0.0
    chunks = []
    for m in [500] * (n // 500) + ([n % 500] if n % 500 else []):
        c = np.zeros((m, n_fft), complex)
        c[:, : w.size] = amp * np.exp(1j * rng.uniform(0, 2 * math.pi, (m, w.size)))
        chunks.append(np.fft.ifft(c, axis=1).real[:, :n_t] * n_fft)
    lam = [float(np.sum(w**k * amp**2) / 2) for k in range(3)]
    return np.concatenate(chunks), lam


def test_stationary_process_poisson_conservative_vanmarcke_close():
    """A narrow-band stationary process (ζ = 5 %, q ≈ 0.24) over 50 s: crossings come in
    clumps, so the Poisson estimate is conservative (well above the sampled fraction);
    Vanmarcke's is within 20 % of it for both barrier types, and his single-barrier formula
    beats "half the double-barrier rate" (which is unconservative). Samples that start
    outside the safe domain are excluded (P_f here is conditional on a safe start)."""
    x, (l0, l1, l2) = _stationary_samples(0.05, 2000, seed=5, duration=50.0)
    tt = np.array([0.0, 50.0])
    b = 3.0 * math.sqrt(l0)

    def pf(a):
        return float(exceedance_probability(tt, np.full(2, a)))

    inside2 = np.abs(x[:, 0]) < b
    mc2 = float(np.mean((np.abs(x).max(axis=1) > b)[inside2]))
    inside1 = x[:, 0] < b
    mc1 = float(np.mean((x.max(axis=1) > b)[inside1]))
    _, hi2 = wilson(int(mc2 * inside2.sum()), int(inside2.sum()))
    lo1, hi1 = wilson(int(mc1 * inside1.sum()), int(inside1.sum()))
    v2 = pf(crossing_rate(l0, l1, l2, b, b))
    v1 = pf(crossing_rate(l0, l1, l2, b, None))
    p2 = pf(crossing_rate(l0, l1, l2, b, b, "poisson"))
    p1 = pf(crossing_rate(l0, l1, l2, b, None, "poisson"))
    half = pf(0.5 * crossing_rate(l0, l1, l2, b, b))
    assert p2 > 1.2 * hi2 and p1 > 1.1 * hi1  # Poisson: conservative
    assert abs(v2 / mc2 - 1) < 0.2 and abs(v1 / mc1 - 1) < 0.2
    assert abs(v1 - mc1) < abs(half - mc1) and half < lo1


# ---- (b) PEM vs MCM on the reduced coupled case ------------------------------------------
N_SAMPLES = 2000


@pytest.fixture(scope="module")
def fp_case(small_case):
    """The reduced case under the seismic source: 2 spans, 1 car, 30 modes, dt = 5 ms; PEM on
    128 frequencies (SDs converged to < 1 %: an error δ in σ changes P_f by ≈ r²δ). The
    first-passage formulas are compared with MCM on one input, whichever it is: the paper's
    ground motion (Eqs. 43–44), for which the limits below were scaled (the consistent
    default is compared with MCM in tests/test_ground_motion_consistent.py), on the modal
    rail of the paper, on which the limits were scaled. On the residual rail the self-weight
    mean wheel load carries the fastener passing (97 Hz), a swing the size of the scaled
    offload barrier that dt = 5 ms aliases (docs/results.md, "The rail of the seismic
    comparison")."""
    return small_case.with_overrides(
        {
            "analysis.rail_model": "modal",
            "analysis.n_modes": 30,
            "analysis.n_frequencies": 128,
            "analysis.sources": ["seismic"],
            "seismic.ground_motion": "paper",
            "analysis.samples": N_SAMPLES,
            "analysis.seed": 3,
        }
    )


@pytest.fixture(scope="module")
def fp_runs(fp_case):
    """PEM (with safety limits scaled to this weak excitation so that P_f is 1–50 %) and MCM
    with per-sample peaks of the total output (random part + the PEM self-weight mean)."""
    case = fp_case.with_overrides(
        {
            "safety.offload_limit": 0.0115,
            "safety.derailment_limit": 0.039,
            "safety.lateral_force_a_kn": 3.0,
            "safety.lateral_force_b": 0.0,
        }
    )
    system = build_system(case, with_seismic=True)
    pem = pem_driver(case, system=system)
    names = ("wheel_left_load", "wheel_right_load", "wheel_lateral_force")
    mcm = mcm_driver(
        case,
        system=system,
        peaks=True,
        peak_offset={n: pem[f"{n}_mean"].values for n in names},
        block_size=500,
    )
    return case, system, pem, mcm


def test_mean_column_equals_deterministic_self_weight(fp_runs):
    """The self-weight column riding along in the PEM block gives the same mean as a separate
    deterministic run (simulate with self_weight=True, static_start=True)."""
    case, system, pem, _ = fp_runs
    det = simulate(case, self_weight=True, system=system, static_start=True)
    for name in ("wheel_left_load", "wheel_right_load", "wheel_lateral_force"):
        np.testing.assert_allclose(
            pem[f"{name}_mean"].values, det[name].isel(run=0).values, rtol=1e-9, atol=1e-6
        )
    # the dynamic part of the mean wheel load is small but not zero on the flexible bridge
    dyn = np.abs(pem["wheel_left_load_mean"].values - pem["static_wheel_load"].values)
    assert 10.0 < dyn.max() < 0.01 * float(pem["static_wheel_load"].max())


#: measured conservatism of the first-passage estimate (8000 samples, docs/results.md,
#: "First-passage running safety"): PEM/MCM ≤ 1.16 for the lateral checks (ν0 T ≈ 10), ≤ 1.45 for
#: the offload of the slow (≈ 1 Hz, ν0 T ≈ 1) seismic wheel loads
CONSERVATISM = {"lateral_force": 0.25, "derailment": 0.25, "offload": 0.6, "wheel": 0.6}


def _mcm_fails(case, pem, mcm):
    """Per sample and wheelset: did the check fail at least once during the run?"""
    pbar = pem["static_wheel_load"].values
    sp = case.safety
    low = (1 - sp.offload_limit) * pbar
    left = mcm["wheel_left_load_sample_min"].values < low
    right = mcm["wheel_right_load_sample_min"].values < low
    qmax = mcm["wheel_lateral_force_sample_max"].values
    qmin = mcm["wheel_lateral_force_sample_min"].values
    dlim = sp.derailment_limit * pbar
    hlim = pem["lateral_force_limit"].values
    return {
        "offload": left | right,
        "offload_left": left,
        "offload_right": right,
        "derailment": (qmax > dlim) | (qmin < -dlim),
        "lateral_force": (qmax > hlim) | (qmin < -hlim),
    }


def _pem_probabilities(case, pem):
    """PEM P_f of every check (the stored ones and the per-wheel offload), per wheelset."""
    means = {n: pem[f"{n}_mean"].values for n in ("wheel_left_load", "wheel_right_load")}
    means["wheel_lateral_force"] = pem["wheel_lateral_force_mean"].values
    rates = safety_rates(pem, case.safety, means)
    t = pem["time"].values
    return {k: exceedance_probability(t, a) for k, a in rates.items()}


def _check_against_mcm(case, pem, mcm, min_compared):
    """Every check and wheelset with PEM P_f in 1–50 %: P_f is not below the 99 % Wilson
    interval of the MCM fraction (never unconservative beyond the sampling error) and not
    above it by more than the measured conservatism."""
    n = mcm.sizes["sample"]
    fails = _mcm_fails(case, pem, mcm)
    probs = _pem_probabilities(case, pem)
    compared = inside = 0
    for key, f in fails.items():
        p_pem = probs[key]
        if key in ("offload", "derailment", "lateral_force"):  # the stored variables
            np.testing.assert_allclose(p_pem, pem[f"{key}_exceedance_probability"].values)
        tol = CONSERVATISM["wheel" if key.startswith("offload_") else key]
        for j in range(p_pem.size):
            if not 0.01 <= p_pem[j] <= 0.5:
                continue
            lo, hi = wilson(int(f[:, j].sum()), n)
            info = (key, j + 1, float(p_pem[j]), float(f[:, j].mean()), (lo, hi))
            assert lo <= p_pem[j] <= (1 + tol) * hi, info
            compared += 1
            inside += int(p_pem[j] <= hi)
    assert compared >= min_compared
    return compared, inside


def test_pem_first_passage_against_mcm(fp_runs):
    """Seismic source, 2000 samples, limits scaled so that P_f is 1–50 %: the default
    estimate (Vanmarcke, non-stationary Rice rate, barriers from the self-weight mean) is
    within or conservatively just above the MCM 99 % intervals for the offload (either wheel
    and per wheel), derailment and lateral-force checks of all wheelsets; most comparisons
    fall inside the interval."""
    case, _, pem, mcm = fp_runs
    compared, inside = _check_against_mcm(case, pem, mcm, min_compared=12)
    assert inside >= 0.6 * compared


def test_stationary_rate_misses_slow_wheel_loads(fp_runs):
    """What the non-stationary Rice rate buys: the seismic wheel loads oscillate at ≈ 1 Hz
    while their variance grows and the self-weight mean moves, over a 1.2 s crossing; the
    stationary formulas (docs/conventions.md, "Running safety by first passage") then
    underestimate the per-wheel offload probability, the non-stationary ones do not; for the
    ≈ 8 Hz lateral force both agree (docs/decisions.md D-321)."""
    case, _, pem, mcm = fp_runs
    fails = _mcm_fails(case, pem, mcm)
    ns = _pem_probabilities(case, pem)
    st = _pem_probabilities(case.with_overrides({"safety.nonstationary": False}), pem)
    n = mcm.sizes["sample"]
    lo = np.array([wilson(int(k), n)[0] for k in fails["offload_left"].sum(axis=0)])
    assert np.all(st["offload_left"] < ns["offload_left"])
    assert np.all(ns["offload_left"] >= lo) and np.any(st["offload_left"] < lo)
    np.testing.assert_allclose(st["lateral_force"], ns["lateral_force"], rtol=0.05)


def test_mcm_peaks_do_not_change_moments(fp_case):
    """Peak tracking is additive: same SDs with and without it; every sample's max ≥ min."""
    case = fp_case.with_overrides({"analysis.samples": 20, "analysis.n_modes": 20})
    system = build_system(case, with_seismic=True)
    a = mcm_driver(case, system=system, block_size=7)
    b = mcm_driver(case, system=system, block_size=20, peaks=True)
    np.testing.assert_allclose(a["wheel_lateral_force"], b["wheel_lateral_force"], rtol=1e-10)
    assert b["wheel_lateral_force_sample_max"].dims == ("sample", "wheelset")
    assert np.all(b["bridge_lateral_acceleration_sample_max"] >= 0)
    assert np.all(b["wheel_left_load_sample_max"].values >= b["wheel_left_load_sample_min"].values)


def test_peak_tracker_parabolic_refinement():
    """Samples of cos(ωt + φ) at 8 points per period: the sampled maximum misses the amplitude
    by up to 1 − cos(π/8) = 7.6 %; the parabolic vertex recovers it to < 1 %, never
    overshooting."""
    from vbipem.response.outputs import output_layout

    lay = output_layout(1, 0, 0)
    m = 50
    phases = np.random.default_rng(0).uniform(0, 2 * np.pi, m)
    t = np.arange(0, 3.0, 1 / 8)
    tr = PeakTracker(m, lay)
    sampled = np.full(m, -np.inf)
    for k, tk in enumerate(t):
        y = np.cos(2 * np.pi * tk + phases)
        sampled = np.maximum(sampled, y)
        tr.update(k, np.tile(y, (lay.size, 1)), 0)
    assert sampled.min() < 0.95
    np.testing.assert_allclose(tr.hi[:, 0], 1.0, atol=1e-2)
    np.testing.assert_allclose(tr.lo[:, 0], -1.0, atol=1e-2)
    assert np.max(1 - tr.hi[:, 0]) < 0.15 * np.max(1 - sampled)
    assert np.all(tr.hi[:, 0] >= sampled) and np.all(tr.hi[:, 0] <= 1.0 + 1e-12)


def test_result_variables_and_options(small_case):
    """add_safety runs inside pem_driver: variables, units, attributes; without the self-weight
    column the barriers are measured from the static state."""
    case = small_case.with_overrides({"analysis.n_frequencies": 8, "analysis.n_modes": 20})
    ds = pem_driver(case)
    for key in ("offload", "derailment", "lateral_force"):
        p = ds[f"{key}_exceedance_probability"]
        assert p.dims == ("wheelset",) and p.attrs["units"] == "1"
        assert np.all((p.values >= 0) & (p.values <= 1))
        assert ds[f"{key}_upcrossing_rate"].attrs["units"] == "s-1"
        assert ds[f"{key}_upcrossing_rate"].dims == ("time", "wheelset")
    assert ds["wheel_left_load_mean"].attrs["statistic"] == "mean"
    assert ds["lateral_force_limit"].attrs["units"] == "N"
    off = pem_driver(case.with_overrides({"safety.self_weight_mean": False}))
    assert "wheel_left_load_mean" not in off
    assert off["offload_exceedance_probability"].attrs["mean"] == "static state"
    np.testing.assert_allclose(off["wheel_lateral_force"], ds["wheel_lateral_force"], rtol=1e-12)
    # recomputing from the stored moments and means reproduces the stored probabilities
    means = {n: ds[f"{n}_mean"] for n in ("wheel_left_load", "wheel_right_load")}
    means["wheel_lateral_force"] = ds["wheel_lateral_force_mean"]
    again = add_safety(ds.drop_vars([v for v in ds.data_vars if "exceedance" in v]), case, means)
    np.testing.assert_allclose(
        again["offload_exceedance_probability"], ds["offload_exceedance_probability"]
    )
    # at these high barriers (r ≈ 3.5) Vanmarcke's clump factor is < 1: Poisson is higher
    lam0 = total_moments(ds, "wheel_lateral_force")[0]
    assert lam0.shape == (ds.sizes["time"], ds.sizes["wheelset"])
    poisson = pem_driver(case.with_overrides({"safety.method": "poisson"}))
    for key in ("derailment", "lateral_force"):
        var = f"{key}_exceedance_probability"
        assert np.all(poisson[var].values > ds[var].values)


def test_no_train_no_safety(small_case):
    # half a second of the seismic window (without a train it runs until the modulation
    # has decayed, some 16 s): whether the safety variables exist does not depend on it
    case = small_case.with_overrides(
        {"train.cars": [], "analysis.n_frequencies": 6, "analysis.n_modes": 10,
         "analysis.t_end_s": 0.5}
    )  # fmt: skip
    ds = pem_driver(case)
    assert "offload_exceedance_probability" not in ds


def test_safety_settings_round_trip(paper_case, tmp_path):
    c = paper_case.with_overrides({"safety.offload_limit": 0.65, "safety.method": "poisson"})
    f = tmp_path / "c.toml"
    f.write_text(c.to_toml())
    assert load_case(f) == c and load_case(f).safety.method == "poisson"
    assert "[safety]" in paper_case.to_toml()
    from vbipem.config import CaseError

    with pytest.raises(CaseError) as exc:
        paper_case.with_overrides({"safety.method": "gumbel"})
    assert "safety.method" in str(exc.value)


def test_exceedance_figure(small_case, tmp_path):
    from vbipem.plots import exceedance_probabilities, plot_result, probability_axis

    case = small_case.with_overrides({"analysis.n_frequencies": 6, "analysis.n_modes": 20})
    ds = pem_driver(case)
    fig = exceedance_probabilities([ds], ["pem"])
    ax = fig.axes[0]
    scale, lo, hi = probability_axis(ds["offload_exceedance_probability"].values)
    assert ax.get_yscale() == scale and ax.get_ylim() == pytest.approx((lo, hi))
    assert ax.get_xlabel() == "wheelset number"
    assert "probability" in ax.get_ylabel() and "(s$^{-1}$)" in fig.axes[3].get_ylabel()
    keep = [v for v in ds.data_vars if "exceedance" in v or "upcrossing" in v]
    written = plot_result(ds[[*keep, "bridge_lateral_acceleration"]], tmp_path)
    assert tmp_path / "exceedance_probability.png" in written


@pytest.mark.slow
def test_pem_first_passage_against_mcm_track(small_case):
    """Track irregularities (FRA grade 6 at 210 km/h; wheel forces at ≈ 25–30 Hz), 1000
    samples: the running-safety limits of docs/conventions.md for derailment (0.8) and lateral
    force (10 + P0/3 kN), and an offload limit of 0.45 (0.6 gives P_f < 1 % here); same
    criterion as the seismic test."""
    case = small_case.with_overrides(
        {
            "analysis.n_modes": 30,
            "analysis.n_frequencies": 128,
            "analysis.sources": ["track"],
            "analysis.samples": 1000,
            "analysis.seed": 4,
            "safety.offload_limit": 0.45,
        }
    )
    system = build_system(case)
    pem = pem_driver(case, system=system)
    names = ("wheel_left_load", "wheel_right_load", "wheel_lateral_force")
    mcm = mcm_driver(
        case,
        system=system,
        peaks=True,
        peak_offset={n: pem[f"{n}_mean"].values for n in names},
        block_size=250,
    )
    _check_against_mcm(case, pem, mcm, min_compared=8)

"""Tests of the consistent ground motion (decisions.md D-37): the baseline-corrected
modulated harmonic of :func:`vbipem.excitation.seismic.modulated_motion`.

a_c(s) = g(s) e^{iωs} − β g(s) − γ s g(s), v = ∫_0^s a_c, d = ∫_0^s v, with β, γ such that
v and d return to zero after the motion. What the tests prove:

* the closed forms are integrals of one another: central differences of d and v on a fine
  grid equal v and a_c (the paper's Eqs. 43–44 fail the same check during the rise);
* v and d vanish far in the decay, and ∫ a_c = ∫ s a_c = 0 by quadrature (the defining
  conditions of β and γ, checked independently of their formulas);
* d, v and a_c are continuous at t_b and t_c (the correction shapes are continuous);
* on the plateau the acceleration and velocity approach the paper's as ω grows (relative
  differences ~ 1/(ω t_b)), β and γ fall like 1/ω²; the displacement keeps a smooth
  residual of order t_c/(t_b ω²) (bounded, not a convergence);
* ω → 0 is free of cancellation (the corrected harmonic vanishes like ω²); shapes
  broadcast; s < 0 gives zeros; c = 0 and t_b = 0 are refused.

Tolerances: the central difference (f(s+h) − f(s−h))/(2h) has the error h² f‴/6, with
|f‴| <= (ω + 2/t_b)² |f′| up to the modulation's own derivatives; with h = 1e-4 s the
bound 1e-9 + (h (ω + 4))² of the scale is far below the O(1) error of an inconsistent
triple. Below ω ≈ 0.05 rad/s (far below any seismic band) the round-off of the O(1) parts,
divided by 2h, exceeds that bound; the small-ω test covers that range by ratios instead.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate

from vbipem.excitation.seismic import baseline_coefficients, modulated_motion

TB, TC, C = 0.5, 5.5, 0.45
OMEGAS = [0.05, 0.6, 4.4, 30.0, 314.0]  # ω → 0: test_small_omega_is_free_of_cancellation
#: local times away from the kinks at 0, t_b and t_c: rise, plateau, decay
POINTS = np.array([0.13, 0.37, 0.84, 2.0, 5.2, 6.3, 9.0, 17.0])


def triple(s: object, w: object, kind: str = "consistent") -> tuple[np.ndarray, ...]:
    return modulated_motion(np.asarray(s), np.asarray(w), TB, TC, C, kind)


@pytest.mark.parametrize("w", OMEGAS)
def test_closed_forms_are_integrals_of_one_another(w: float) -> None:
    h = 1e-4
    s = POINTS[:, None] + h * np.array([-1.0, 0.0, 1.0])
    d, v, a = triple(s, w)
    for lo, hi in [(d, v), (v, a)]:
        diff = (lo[:, 2] - lo[:, 0]) / (2 * h)
        scale = np.abs(hi[:, 1]).max()
        tol = (1e-9 + (h * (w + 4.0)) ** 2) * scale
        np.testing.assert_allclose(diff, hi[:, 1], rtol=0, atol=tol)


def test_paper_triple_fails_the_same_check_during_the_rise() -> None:
    h, w = 1e-4, 4.4
    s = np.array([0.2, 0.4])[:, None] + h * np.array([-1.0, 0.0, 1.0])
    d, v, _ = triple(s, w, "paper")
    diff = (d[:, 2] - d[:, 0]) / (2 * h)
    assert np.max(np.abs(diff - v[:, 1])) > 0.1 * np.max(np.abs(v[:, 1]))


@pytest.mark.parametrize("w", OMEGAS)
def test_motion_returns_to_rest(w: float) -> None:
    """v, d → 0 in the decay (tails: g times a bracket that grows at most like ωs), where
    g < 1e-6; ∫a_c = ∫s a_c = 0 by quadrature."""
    s = np.arange(0.0, TC + 50.0 / C, 5e-4)
    d, v, a = triple(s, w)
    far = s > TC + math.log(1e6) / C
    assert np.max(np.abs(v[far])) <= 1e-4 * np.max(np.abs(v))
    assert np.max(np.abs(d[far])) <= 1e-4 * np.max(np.abs(d))
    # the defining integrals, Simpson's rule (a_c jumps at t_b, t_c: O(h) error there)
    a_scale = np.max(np.abs(a)) * s[-1]
    assert abs(integrate.simpson(a, x=s)) <= 1e-3 * a_scale
    assert abs(integrate.simpson(s * a, x=s)) <= 1e-3 * a_scale * s[-1]
    # and the closed forms against the same quadrature of a_c
    v_num = integrate.cumulative_simpson(a, x=s, initial=0.0)
    np.testing.assert_allclose(v_num, v, rtol=0, atol=2e-3 * np.max(np.abs(v)) + 1e-12)


@pytest.mark.parametrize("w", OMEGAS)
def test_continuity_at_tb_and_tc(w: float) -> None:
    """d, v and a_c are continuous at the kinks of g: the correction shapes g and s g are
    continuous, so the corrected acceleration has no step (only g's kinks)."""
    eps = 1e-9
    for knot in (TB, TC):
        d, v, a = triple(knot + np.array([-eps, eps]), w)
        for y, rate in [(d, v), (v, a)]:  # a step of 2ε moves y by at most 2ε |rate|
            tol = 1e-7 * np.max(np.abs(y)) + 4 * eps * np.max(np.abs(rate))
            assert abs(y[1] - y[0]) <= tol
        _, _, a_all = triple(np.linspace(0.0, 2 * TC, 4001), w)
        assert abs(a[1] - a[0]) <= 1e-6 * np.max(np.abs(a_all)), knot


def test_plateau_approaches_the_paper_at_high_frequency() -> None:
    """On the plateau a_c − a and (v_c − v) ω shrink like 1/ω; β, γ are O(1/ω²) (the
    kink of g at t_b, Δġ = −2/t_b, sets the velocity left by the rise, 2/(t_b ω²)).

    The displacement does not converge to the paper's: that velocity integrates to a smooth
    residual of order t_c/(t_b ω²), which the correction bends back to zero only after the
    motion: ω² |d_c − d_paper| lies between 1 and 2 t_c/t_b on the plateau."""
    s = np.linspace(2.0, 4.0, 9)
    rel_a, rel_v, scaled = [], [], []
    for w in (30.0, 100.0, 300.0, 1000.0):
        dc, vc, ac = triple(s, w)
        dp, vp, ap = triple(s, w, "paper")
        beta, gamma = baseline_coefficients(w, TB, TC, C)
        scaled.append((abs(beta) * w**2, abs(gamma) * w**2))
        rel_a.append(np.max(np.abs(ac - ap)))
        rel_v.append(np.max(np.abs(vc - vp)) * w)
        assert 1.0 < np.max(np.abs(dc - dp)) * w**2 < 2 * TC / TB
    assert rel_a[-1] < 1e-5 and rel_v[-1] < 2e-3
    assert np.all(np.diff(rel_a) < 0) and np.all(np.diff(rel_v) < 0)
    # 1/ω² scaling of β and γ: ω² |β|, ω² |γ| settle (within 5 % from 300 to 1000 rad/s)
    assert scaled[-1][0] == pytest.approx(scaled[-2][0], rel=0.05)
    assert scaled[-1][1] == pytest.approx(scaled[-2][1], rel=0.05)


def test_small_omega_is_free_of_cancellation() -> None:
    """ω → 0: the corrections β g + γ s g take out the constant and linear parts of
    e^{iωs} ≈ 1 + iωs (β → 1, γ → iω), so the corrected harmonic vanishes like ω²: d/ω²,
    v/ω² and a/ω² converge; at ω = 1e-5 they agree with ω = 1e-4 to 1e-3 (O(ω) differences
    and round-off of the O(1) terms)."""
    s = np.array([0.2, 0.7, 3.0, 6.0, 12.0])
    lo = [y / 1e-5**2 for y in triple(s, 1e-5)]
    hi = [y / 1e-4**2 for y in triple(s, 1e-4)]
    for a, b in zip(lo, hi, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-3, atol=1e-3 * np.max(np.abs(b)))
    beta, gamma = baseline_coefficients(np.array([1e-8, 1e-3]), TB, TC, C)
    np.testing.assert_allclose(beta, 1.0, atol=2e-2)
    assert np.all(np.abs(gamma) < 1e-2)


def test_shapes_broadcast_and_zero_before_arrival() -> None:
    s = np.linspace(-2.0, 12.0, 15).reshape(3, 1, 5)
    w = np.array([0.7, 3.0, 40.0, 250.0]).reshape(1, 4, 1)
    out = triple(s, w)
    for y in out:
        assert y.shape == (3, 4, 5) and y.dtype == np.complex128
        assert np.all(y[np.broadcast_to(s < 0.0, y.shape)] == 0.0)
    # elementwise: the same values one (s, ω) pair at a time
    for idx in [(0, 0, 0), (1, 2, 3), (2, 3, 4)]:
        single = triple(s[idx[0], 0, idx[2]], w[0, idx[1], 0])
        for y, z in zip(out, single, strict=True):
            np.testing.assert_allclose(y[idx], z, rtol=1e-13)
    d, v, a = triple(0.0, 5.0)
    assert d == 0.0 and v == 0.0 and a == 0.0


@pytest.mark.parametrize(("kw", "fragment"), [({"c": 0.0}, "c"), ({"tb": 0.0}, "tb")])
def test_zero_decay_or_rise_is_refused(kw: dict[str, float], fragment: str) -> None:
    args = {"tb": TB, "tc": TC, "c": C, **kw}
    with pytest.raises(ValueError, match=fragment):
        modulated_motion(np.array([1.0]), np.array([2.0]), kind="consistent", **args)
    modulated_motion(np.array([1.0]), np.array([2.0]), kind="paper", **args)  # allowed


# -- PEM (closed forms) against MCM (numerical integration of the samples) ------------------

N_SAMPLES = 600
#: 5 standard deviations of a sample variance, √(2/n) for Gaussian samples (the observed
#: scatter over the record matches it); the maximum is taken over ~1300 correlated times
VARIANCE_BAND = 5.0 * math.sqrt(2.0 / N_SAMPLES)


def test_pem_ground_motion_variance_matches_consistent_samples() -> None:
    """Σ_l |ũ_l(t)|² (closed forms, 4000 midpoint frequencies) against the sample variance
    of 600 MCM records (numerical integration and baseline correction of each sample), at
    every time from before the arrival through rise, plateau and decay, at two supports
    (wave passage, τ = 0.2 s): within VARIANCE_BAND (0.29) relative, plus a floor of 1e-6 of
    the record's largest variance for the first steps after the arrival (d ~ s⁴ there,
    where the grid's quadrature of the first step dominates). Exactly zero before the
    arrival. The paper's triple (Eqs. 43–44) against the same samples misses the band for
    the displacement, which it lacks the velocity the rise leaves."""
    from vbipem.excitation import (
        SEISMIC_BAND_PAPER,
        CloughPenzien,
        WavePassage,
        pseudo_ground_motion,
        support_histories,
    )

    cp = CloughPenzien.from_intensity("VI")
    x = np.array([0.0, 60.0])
    model = WavePassage(300.0)
    t = -0.3 + 0.01 * np.arange(1300)
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(21).spawn(N_SAMPLES)]
    smp = support_histories(cp.psd, model, x, t, rngs, n_terms=1000)
    edges = np.linspace(*SEISMIC_BAND_PAPER, 4001)
    w = 0.5 * (edges[1:] + edges[:-1])
    p = np.ascontiguousarray(model.pseudo_vectors(w, x, 2 * cp.psd(w) * np.diff(edges))[:, :, 0].T)
    lags = model.lags(x)
    for kind in ("consistent", "paper"):
        times = t
        pem = np.zeros((3, x.size, times.size))
        for i, now in enumerate(times):
            out = pseudo_ground_motion(p, w, now, lags, kind=kind, tb=TB, tc=TC, c=C)
            pem[:, :, i] = [np.sum(np.abs(y) ** 2, axis=-1) for y in out]
        for k in range(3):
            mc = np.mean(smp[k] ** 2, axis=-1)
            if kind == "paper":
                if k == 0:  # the displacement's rise-borne velocity: far outside the band
                    moving = pem[k] > 0.0
                    rel = np.abs(mc[moving] - pem[k][moving]) / pem[k][moving]
                    assert np.max(rel) > 2 * VARIANCE_BAND
                continue
            assert np.all(mc[t[None, :] < lags[:, None] - 1e-9] == 0.0)  # before the arrival
            tol = VARIANCE_BAND * pem[k] + 1e-6 * np.max(pem[k])
            assert np.all(np.abs(mc - pem[k]) <= tol)


def test_row_layout_equals_the_elementwise_forms() -> None:
    """One local time per row and one ω per column (the pseudo ground motion's layout, formed
    piece by piece of g with one exponential per entry) gives the elementwise closed forms
    that the tests above prove: before the arrival, at the knots 0, t_b, t_c exactly, in
    each piece, and at small ω s where E_k is summed as its series."""
    s = np.array([-0.3, 0.0, 1e-3, 0.13, TB, 0.84, 2.0, TC - 1e-9, TC, 6.3, 17.0])
    w = np.array([1e-3, 0.05, 0.6, 4.4, 30.0, 314.0])
    rows = triple(s[:, None], w[None, :])
    full = triple(*np.broadcast_arrays(s[:, None], w[None, :]))
    for got, want in zip(rows, full, strict=True):
        scale = np.abs(want).max(axis=0)
        np.testing.assert_allclose(got / scale, want / scale, rtol=0, atol=1e-13)
    assert np.all(rows[0][:2] == 0.0)  # at rest until the wave arrives

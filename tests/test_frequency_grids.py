"""Frequency grids: quadrature properties and the multi-wheelset aliasing they must avoid.

The track input of wheelsets at x_l is a common irregularity seen with lags, so a response
summed over wheelsets carries |Σ_l e^{−iΩ x_l}|², which oscillates in Ω with periods 2π/Δx
up to the train length. ∫ |Σ_l e^{−iΩ x_l}|² dΩ over [a, b] has the closed form
Σ_l Σ_m sin-terms (direct integration of e^{−iΩ d}); a grid that under-resolves those periods
aliases the cross terms. The log grid does at short wavelengths, the hybrid grid does not.
"""

from __future__ import annotations

import numpy as np
import pytest

from vbipem.config import load_case
from vbipem.solvers.blocks.source_blocks import (
    frequency_grid,
    hybrid_grid,
    track_band_rad_s,
    track_crossover,
)
from vbipem.vehicle import build_train


def _interference_exact(x: np.ndarray, a: float, b: float) -> float:
    """∫_a^b |Σ_l e^{−iΩ x_l}|² dΩ = Σ_lm ∫ cos(Ω d_lm) dΩ (d = x_l − x_m)."""
    d = (x[:, None] - x[None, :]).ravel()
    out = np.where(d == 0, b - a, (np.sin(b * d) - np.sin(a * d)) / np.where(d == 0, 1, d))
    return float(out.sum())


def _interference_grid(x: np.ndarray, om: np.ndarray, w: np.ndarray) -> float:
    return float((np.abs(np.exp(-1j * np.outer(om, x)).sum(axis=1)) ** 2 * w).sum())


@pytest.mark.parametrize("n", [7, 50, 301])
@pytest.mark.parametrize("crossover", [0.5, 3.0, 40.0, 1e9])
def test_hybrid_grid_is_a_partition(n, crossover):
    om, w = hybrid_grid(1.0, 50.0, n, crossover)
    assert om.size == n and np.all(w > 0)
    assert np.isclose(w.sum(), 49.0, rtol=1e-12)
    edges = np.concatenate([[1.0], 1.0 + np.cumsum(w)])
    assert np.all((om > edges[:-1]) & (om < edges[1:]))


def test_hybrid_grid_limits_are_log_and_uniform():
    om_l, w_l = frequency_grid(2.0, 300.0, 64, "log")
    om_h, w_h = hybrid_grid(2.0, 300.0, 64, np.inf)
    np.testing.assert_allclose(om_h, om_l, rtol=1e-10)
    np.testing.assert_allclose(w_h, w_l, rtol=1e-10)
    _, w_u = frequency_grid(2.0, 300.0, 64, "uniform")
    _, w_h0 = hybrid_grid(2.0, 300.0, 64, 1.0)
    np.testing.assert_allclose(w_h0, w_u, rtol=1e-10)


def test_hybrid_spacing_is_relative_then_absolute():
    om, w = hybrid_grid(1.0, 100.0, 400, 10.0)
    low, high = om < 9.0, om > 11.0
    rel = w[low] / om[low]
    np.testing.assert_allclose(rel, rel.mean(), rtol=0.02)  # Δω/ω constant below ω*
    np.testing.assert_allclose(w[high], w[high].mean(), rtol=1e-9)  # Δω constant above


def test_hybrid_grid_resolves_the_paper_train_where_log_aliases():
    case = load_case("paper")
    x = np.asarray(build_train(case).x_w0)
    v = case.train.speed_m_s
    lo, hi = track_band_rad_s(case)
    exact = _interference_exact(x / v, lo, hi)  # in ω: phases ω x_l / V
    om_h, w_h = hybrid_grid(lo, hi, 400, track_crossover(x, v))
    om_l, w_l = frequency_grid(lo, hi, 400, "log")
    err_h = abs(_interference_grid(x / v, om_h, w_h) / exact - 1)
    err_l = abs(_interference_grid(x / v, om_l, w_l) / exact - 1)
    assert err_h < 1e-3, err_h
    assert err_l > 0.05, err_l  # the failure mode the hybrid grid exists for


# --- the fixed grid sized for the case (decisions.md D-63) --------------------------------

SEISMIC_BAND = (0.2 * np.pi, 100.0 * np.pi)


def _rule(lag: float, window: float = 30.0):
    from vbipem.solvers.blocks.source_blocks import lag_crossover
    from vbipem.solvers.sizing.frequency_rule import SourceRule

    return SourceRule("seismic", *SEISMIC_BAND, lag, 0.02, window, "hybrid", lag_crossover(lag))


def test_the_rule_count_grows_with_the_longest_lag_and_is_the_log_grid_without_one():
    """The paper's 200 log points resolve its coherent wave (no lag: 198 asked); a wave
    crossing the 240 m bridge at 100 m/s (2.4 s) or 720 m at 100 m/s (7.2 s) asks for more,
    growing with the lag; the rule's grid without a lag is the log grid."""
    counts = [_rule(lag).count() for lag in (0.0, 0.48, 2.4, 7.2)]
    assert counts[0] <= 200 and counts[0] == counts[1]
    assert counts[1] < counts[2] < counts[3], counts
    om, w = _rule(0.0).grid(64)
    om_l, w_l = frequency_grid(*SEISMIC_BAND, 64, "log")
    np.testing.assert_allclose(om, om_l, rtol=1e-10)
    np.testing.assert_allclose(w, w_l, rtol=1e-10)
    # a shorter input holds shorter lags: the window caps what the rule asks
    assert _rule(7.2, window=3.0).count() < counts[3]


@pytest.fixture(scope="module")
def slow_wave_case():
    """Two spans (48 m), no train, a lateral wave at 20 m/s: a 2.4 s support lag, as the
    paper's 240 m at 100 m/s; 20 modes, 5 ms, an 8 s window."""
    return load_case("paper").with_overrides(
        {
            "train.cars": [],
            "bridge.n_spans": 2,
            "bridge.elements_per_span": 4,
            "analysis.n_modes": 20,
            "analysis.sources": ["seismic"],
            "analysis.dt_s": 0.005,
            "analysis.t_end_s": 8.0,
            "analysis.workers": 1,
            "seismic.v_app_m_s": 20.0,
        }
    )


def _largest_sd_error(ds, ref) -> float:
    """max over outputs and spans of |max_t σ − max_t σ_ref| / max_t σ_ref (the bridge's
    vertical response to a lateral wave, round-off, left out)."""
    worst = 0.0
    for v in ("bridge_lateral_acceleration", "bridge_lateral_displacement"):
        a, b = ds[v].max("time").values, ref[v].max("time").values
        worst = max(worst, float(np.max(np.abs(a - b) / b)))
    return worst


def test_the_preset_grid_rule_resolves_a_slow_wave_and_a_count_below_the_rule_warns(
    slow_wave_case,
):
    """The preset's ``n_frequencies = "rule"`` takes the rule's count, which resolves the lag
    (within 1 % of a grid four times finer on every output's largest SD); the former grid
    (200 log points, what a rule ignoring the lag keeps) is not within 1 %, and an explicit
    count below the rule's runs as asked with a warning naming the key, the count and the
    rule's count, in the log and in the result's ``warnings``."""
    import logging

    import vbipem
    from vbipem.solvers.blocks.source_blocks import make_seismic_block
    from vbipem.solvers.drivers import pem
    from vbipem.solvers.sizing.frequency_rule import FixedCounts

    model = vbipem.build_model(slow_wave_case)
    sized = model.run_pem(slow_wave_case, progress=False)
    n = int(sized.attrs["n_frequencies_seismic"])
    assert sized.attrs["n_frequencies"] == "rule" and n == sized.attrs["frequency_rule_seismic"]
    assert n > 200
    assert "warnings" not in sized.attrs
    fine = model.run_pem(
        slow_wave_case.with_overrides({"analysis.n_frequencies": 4 * n}), progress=False
    )
    assert _largest_sd_error(sized, fine) <= 0.01
    # the former fixed grid: 200 log points
    saved = pem.fixed_counts, pem.make_seismic_block
    pem.fixed_counts = lambda case, system, times: FixedCounts({"seismic": 200}, {}, [])
    pem.make_seismic_block = lambda case, x, m: make_seismic_block(case, x, m, "log")
    try:
        old = model.run_pem(slow_wave_case, progress=False)
    finally:
        pem.fixed_counts, pem.make_seismic_block = saved
    assert int(old.attrs["n_columns"]) == 200
    assert _largest_sd_error(old, fine) > 0.01
    # a count of the case's own below the rule's, the former preset's 200 included: kept as
    # given, and warned about
    low = 200
    logger = logging.getLogger("vbipem.solvers.sizing.frequency_rule")
    seen: list[str] = []
    handler = logging.Handler()
    handler.emit = lambda rec: seen.append(rec.getMessage())  # type: ignore[method-assign]
    logger.addHandler(handler)
    try:
        mine = model.run_pem(
            slow_wave_case.with_overrides({"analysis.n_frequencies": low}), progress=False
        )
    finally:
        logger.removeHandler(handler)
    assert int(mine.attrs["n_frequencies_seismic"]) == low
    text = f"analysis.n_frequencies={low} is below the {n} frequencies"
    assert any(text in m for m in seen), seen
    assert text in mine.attrs["warnings"]

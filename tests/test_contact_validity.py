"""The result says when the linear contact leaves its validity: a wheel whose dynamic
unloading exceeds its static load would lift off, which the linear (never separating)
contact model cannot represent (decisions.md D-41)."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from scipy.stats import norm

import vbipem
from vbipem.response.results import UNLOADING_PROBABILITY_LIMIT, contact_validity


def test_unloading_probability_is_the_gaussian_tail():
    """P(ΔP/P̄ > 1) = Φ(−1/σ) for a zero-mean Gaussian offload factor of SD σ; the warning
    starts where it passes the limit (σ = 1/3.09 for 10⁻³)."""
    sig_limit = 1.0 / norm.isf(UNLOADING_PROBABILITY_LIMIT)
    for sig in (0.1, 0.25, sig_limit, 0.5):
        got = contact_validity(np.array([[0.0, sig], [sig / 2, 0.0]]))
        assert got["max_wheel_unloading_probability"] == pytest.approx(norm.sf(1 / sig))
    assert "warnings" not in contact_validity(np.array([0.99 * sig_limit]))
    assert "wheels unload" in contact_validity(np.array([1.01 * sig_limit]))["warnings"]
    assert contact_validity(np.zeros(0))["max_wheel_unloading_probability"] == 0.0


def test_a_rough_track_is_flagged_in_the_result_and_the_log(small_case, caplog):
    """Twenty times the FRA spectrum's k (SD × 4.5) unloads the wheels of the reduced case
    beyond their static load with a probability far above the limit; the standard track does
    not."""
    base = small_case.with_overrides(
        {"analysis.sources": ["track"], "analysis.t_end_s": 0.3, "analysis.n_frequencies": 12}
    )
    calm = vbipem.run_pem(base)
    assert calm.attrs["max_wheel_unloading_probability"] < UNLOADING_PROBABILITY_LIMIT
    assert "wheels unload" not in calm.attrs.get("warnings", "")
    with caplog.at_level(logging.WARNING):
        rough = vbipem.run_pem(base.with_overrides({"track.irregularity.k": 5.0}))
    sd = float(rough["offload_factor"].max())
    assert sd == pytest.approx(float(calm["offload_factor"].max()) * np.sqrt(20.0), rel=1e-6)
    assert rough.attrs["max_wheel_unloading_probability"] == pytest.approx(norm.sf(1 / sd))
    assert "wheels unload" in rough.attrs["warnings"]
    assert any("wheels unload" in r.getMessage() for r in caplog.records)

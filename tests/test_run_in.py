"""The run-in: the train starts before t = 0 with the track input tapered in.

Without it the wheelsets get the full irregularity as a step at t = 0 on a train at rest,
and the car and wheel SDs start with a spike that has nothing to do with the random
vibration; with it the SDs at t ≈ 0 are those of the moving train. The steady response
later in the crossing must not depend on how the run started (the start transient has
decayed), and PEM must still equal MCM (same taper on the sampled profiles).
"""

from __future__ import annotations

import numpy as np
import pytest

from vbipem.coupling.system import build_system
from vbipem.solvers.excitation_blocks import run_in_taper
from vbipem.solvers.mcm import run_mcm
from vbipem.solvers.pem import run_pem


def test_taper_is_smooth_and_consistent():
    T = 0.4
    ts = np.linspace(-0.5, 0.1, 6001)
    w = np.array([run_in_taper(t, T) for t in ts])
    assert w[0, 0] == 0.0 and w[-1, 0] == 1.0
    # derivatives by finite differences
    h = ts[1] - ts[0]
    np.testing.assert_allclose(np.gradient(w[:, 0], h)[10:-10], w[10:-10, 1], atol=2e-2)
    np.testing.assert_allclose(np.gradient(w[:, 1], h)[10:-10], w[10:-10, 2], atol=0.1)
    # C²: no steps in w, ẇ, ẅ anywhere (the input r, ṙ, r̈ stays continuous)
    steps = np.abs(np.diff(w, axis=0)).max(axis=0) / np.abs(w).max(axis=0)
    assert steps.max() < 0.01, steps
    assert run_in_taper(-0.1, 0.0) == (0.0, 0.0, 0.0)


@pytest.fixture(scope="module")
def track_case(small_case):
    # the modal rail: on the residual rail the bridge's vertical acceleration needs a finer
    # track grid than this case's 24 frequencies for PEM to meet MCM (docs/validation.md)
    return small_case.with_overrides(
        {
            "analysis.rail_model": "modal",
            "analysis.sources": ["track"],
            "analysis.t_end_s": 0.8,
            "analysis.n_modes": 40,
            "analysis.dt_s": 0.002,
            # the same discrete model on both routes: MCM's samples are not prewarped (D-48)
            "analysis.frequency_prewarp": False,
        }
    )


def test_run_in_removes_the_start_spike(track_case):
    cold = run_pem(track_case)
    warm = run_pem(track_case.with_overrides({"analysis.run_in_s": 0.5}))
    assert warm.sizes["time"] == cold.sizes["time"] and float(warm.time[0]) == 0.0
    early, late = slice(0.0, 0.1), slice(0.5, None)
    c = cold["car_lateral_acceleration"].isel(car=0)
    w = warm["car_lateral_acceleration"].isel(car=0)
    level = float(w.sel(time=late).mean())
    # at rest under a step input the car body spikes; after a run-in it starts moving
    assert float(c.isel(time=0)) == 0.0 and float(w.isel(time=0)) > 0.5 * level
    assert float(c.sel(time=early).max()) > 1.3 * float(w.sel(time=early).max())
    assert float(w.sel(time=early).max()) < 1.1 * level
    for v in ["wheel_lateral_force", "wheel_vertical_force"]:
        ww = warm[v].isel(wheelset=0)
        assert float(ww.sel(time=early).max()) < 1.1 * float(ww.sel(time=late).mean())
    # the lateral car response has settled by 0.5 s either way
    np.testing.assert_allclose(c.sel(time=late).values, w.sel(time=late).values, rtol=0.1)


def test_pem_equals_mcm_with_run_in(track_case):
    case = track_case.with_overrides({"analysis.run_in_s": 0.3, "analysis.t_end_s": 0.4})
    system = build_system(case)
    pem = run_pem(case, system=system)
    n = 400
    mcm = run_mcm(case.with_overrides({"analysis.samples": n, "analysis.seed": 5}), system=system)
    tol = 4.0 / np.sqrt(2 * n) + 0.02
    for v in ["car_lateral_acceleration", "wheel_vertical_force", "bridge_vertical_acceleration"]:
        p = pem[v].max("time").values
        m = mcm[v].max("time").values
        np.testing.assert_allclose(m, p, rtol=tol)


def test_seismic_only_skips_the_run_in_exactly(small_case, monkeypatch):
    """The ground is at rest before t = 0, so a seismic-only run needs no run-in: skipping it
    must give the result of integrating the zero input over −T ≤ t < 0 (same system)."""
    from vbipem.solvers import excitation_blocks

    case = small_case.with_overrides(
        {
            "analysis.sources": ["seismic"],
            "analysis.run_in_s": 0.2,
            "analysis.t_end_s": 0.3,
            "analysis.n_modes": 40,
            "analysis.n_frequencies": 24,
        }
    )
    system = build_system(case, with_seismic=True)
    skipped = run_pem(case, system=system)
    monkeypatch.setattr(excitation_blocks.SeismicPseudoBlock, "at_rest_before_zero", False)
    integrated = run_pem(case, system=system)
    for v in ["bridge_lateral_acceleration", "car_lateral_acceleration", "wheel_lateral_force"]:
        assert float(skipped[v].max()) > 0.0
        np.testing.assert_allclose(skipped[v].values, integrated[v].values, rtol=1e-9, atol=0)

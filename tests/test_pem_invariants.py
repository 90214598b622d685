"""Invariants of PEM on the reduced coupled case: linearity in √S0, additivity of
independent sources (Eq. 53), V_app = ∞ as the limit of a huge finite V_app, intensity 0,
and the √k scaling of the track part."""

from __future__ import annotations

import numpy as np
import pytest

from vbipem.coupling.system import build_system
from vbipem.solvers.drivers.pem import pem_driver

VARS = [
    "bridge_lateral_acceleration",
    "bridge_vertical_acceleration",
    "bridge_lateral_displacement",
    "car_lateral_acceleration",
    "car_vertical_acceleration",
    "wheel_lateral_force",
    "wheel_vertical_force",
    "offload_factor",
]


@pytest.fixture(scope="module")
def sys_small(small_case):
    return build_system(small_case, with_seismic=True)


def _run(case, system, **over):
    return pem_driver(case.with_overrides(over), system=system)


def _close(a, b, rtol=1e-9, variables=VARS):
    for v in variables:
        x, y = a[v].values, b[v].values
        scale = max(np.abs(y).max(), 1e-300)
        assert np.max(np.abs(x - y)) <= rtol * scale, v


def test_seismic_sd_scales_with_sqrt_s0(small_case, sys_small):
    """S0 ∝ PGA² (Eq. 2): VI → VII doubles the PGA, so every seismic SD doubles exactly."""
    a = _run(small_case, sys_small, **{"analysis.sources": ["seismic"], "seismic.intensity": "VI"})
    b = _run(small_case, sys_small, **{"analysis.sources": ["seismic"], "seismic.intensity": "VII"})
    for v in ("bridge_lateral_acceleration", "car_lateral_acceleration", "wheel_lateral_force"):
        assert float(a[v].max()) > 0
        np.testing.assert_allclose(b[v].values, 2.0 * a[v].values, rtol=1e-9, atol=1e-300)


def test_total_psd_is_seismic_plus_track(small_case, sys_small):
    """Eq. 53: the two sources are independent, so variances add."""
    both = _run(small_case, sys_small)
    s = _run(small_case, sys_small, **{"analysis.sources": ["seismic"]})
    t = _run(small_case, sys_small, **{"analysis.sources": ["track"]})
    for v in VARS[:-1]:
        np.testing.assert_allclose(
            both[v] ** 2, s[v] ** 2 + t[v] ** 2, rtol=1e-9, atol=1e-12 * float((both[v] ** 2).max())
        )
    assert float(s["wheel_lateral_force"].max()) > 0 and float(t["wheel_lateral_force"].max()) > 0


def test_vapp_inf_is_limit_of_huge_vapp(small_case, sys_small):
    a = _run(
        small_case,
        sys_small,
        **{"seismic.v_app_m_s": float("inf"), "analysis.sources": ["seismic"]},
    )
    b = _run(small_case, sys_small, **{"seismic.v_app_m_s": 1e12, "analysis.sources": ["seismic"]})
    _close(a, b, rtol=1e-8)
    # and wave passage matters at 100 m/s (against the train: the window and the approaches
    # stay those of the prebuilt system; with it the window would start earlier, D-36)
    slow = {"seismic.v_app_m_s": 100.0, "seismic.propagation": "against_train"}
    c = _run(small_case, sys_small, **{**slow, "analysis.sources": ["seismic"]})
    diff = np.abs(c["bridge_lateral_acceleration"] - a["bridge_lateral_acceleration"]).max()
    assert float(diff) > 0.01 * float(a["bridge_lateral_acceleration"].max())


def test_intensity_zero_leaves_track_only(small_case, sys_small):
    a = _run(small_case, sys_small, **{"seismic.intensity": "0"})
    b = _run(small_case, sys_small, **{"analysis.sources": ["track"]})
    _close(a, b, rtol=1e-12)


def test_track_sd_scales_with_sqrt_roughness(small_case, sys_small):
    """FRA spectra are linear in k (Eqs. 20–22): doubling k multiplies track SDs by √2."""
    a = _run(small_case, sys_small, **{"analysis.sources": ["track"]})
    b = _run(small_case, sys_small, **{"analysis.sources": ["track"], "track.irregularity.k": 0.5})
    for v in VARS:
        np.testing.assert_allclose(b[v].values, np.sqrt(2) * a[v].values, rtol=1e-9, atol=1e-300)


def test_result_schema(small_case, sys_small):
    """docs/result-files.md: dims, units, statistic, global attributes."""
    ds = _run(small_case, sys_small)
    for v in VARS:
        assert ds[v].attrs["statistic"] == "standard deviation"
        assert "units" in ds[v].attrs and "long_name" in ds[v].attrs
    assert ds["bridge_lateral_acceleration"].dims == ("time", "span")
    assert ds["car_lateral_acceleration"].dims == ("time", "car")
    assert ds["wheel_lateral_force"].dims == ("time", "wheelset")
    assert ds.sizes["span"] == 2 and ds.sizes["car"] == 1 and ds.sizes["wheelset"] == 4
    for key in (
        "method",
        "sources",
        "speed_kmh",
        "intensity",
        "v_app_m_s",
        "n_frequencies",
        "dt_s",
        "n_modes",
        "vbipem_version",
        "case_toml",
    ):
        assert key in ds.attrs
    assert np.all(np.isfinite(ds["offload_factor"]))


def test_workers_split_equals_one_process(small_case):
    """Columns are independent right-hand sides: a run split over 2 forked workers gives the
    same moments (sum of the parts) and the same self-weight mean as one process."""
    case = small_case.with_overrides({"analysis.t_end_s": 0.4})
    one = pem_driver(case.with_overrides({"analysis.workers": 1}))
    two = pem_driver(case.with_overrides({"analysis.workers": 2}))
    assert one.attrs["workers"] == 1
    assert two.attrs["workers"] == 2
    for v in ["bridge_lateral_acceleration", "car_vertical_acceleration", "wheel_left_load"]:
        for suffix in ("_variance", "_lambda1", "_lambda2"):
            a, b = one[v + suffix].values, two[v + suffix].values
            np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-12 * np.abs(a).max())
    if "offload_exceedance_probability" in one:
        np.testing.assert_allclose(
            two["offload_exceedance_probability"], one["offload_exceedance_probability"], atol=1e-9
        )

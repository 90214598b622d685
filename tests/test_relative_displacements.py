"""The relative displacements (span midpoints relative to the girder ends, pier drifts,
docs/result-files.md, decisions.md D-67, D-68): free of the ground's rigid-body motion, and so
of the baseline correction that sets the absolute displacements of the consistent ground
motion (docs/conventions.md)."""

from __future__ import annotations

import numpy as np
import pytest

from vbipem.solvers.drivers.pem import pem_driver

#: relative displacements and the absolute ones they are taken from
RELATIVE = {
    "bridge_lateral_relative_displacement": "bridge_lateral_displacement",
    "bridge_vertical_relative_displacement": "bridge_vertical_displacement",
}
DRIFTS = ("pier_lateral_drift", "pier_longitudinal_drift")


def _peak(ds, name):
    return np.asarray(ds[name].max("time").values, dtype=float)


@pytest.fixture(scope="module")
def bridge_only(paper_case):
    """Three spans, two piers, no train, both seismic components at intensity VI."""
    return paper_case.with_overrides(
        {
            "bridge.n_spans": 3,
            "bridge.elements_per_span": 4,
            "analysis.rail_model": "modal",
            "train.cars": [],
            "analysis.n_modes": 30,
            "analysis.dt_s": 0.01,
            "analysis.workers": 1,
            "seismic.direction": "lateral+vertical",
        }
    )


@pytest.fixture(scope="module")
def formulations(bridge_only):
    return {
        gm: pem_driver(bridge_only.with_overrides({"seismic.ground_motion": gm}))
        for gm in ("consistent", "paper")
    }


def test_relative_displacements_do_not_hinge_on_the_ground_displacement(formulations):
    """The consistent ground motion (baseline-corrected) and Eqs. 43–44 share the ground
    acceleration and differ in its displacement: the absolute displacements differ by a
    factor > 2, the accelerations agree (measured: to 10⁻⁴ here) and so do the relative
    displacements, which the ground's rigid-body motion does not enter (measured: to 10⁻⁴;
    1 % allowed, the bridge's quasi-static part under the small low-frequency differences)."""
    a, b = formulations["consistent"], formulations["paper"]
    acc = _peak(a, "bridge_lateral_acceleration") / _peak(b, "bridge_lateral_acceleration")
    assert np.allclose(acc, 1.0, rtol=0.01)
    for rel, absolute in RELATIVE.items():
        ratio_abs = _peak(a, absolute) / _peak(b, absolute)
        assert np.all(ratio_abs > 2.0), (absolute, ratio_abs)
        assert np.all(_peak(b, rel) > 0)
        np.testing.assert_allclose(_peak(a, rel), _peak(b, rel), rtol=0.01, err_msg=rel)
        # the whole SD curve, not only its peak
        scale = float(b[rel].max())
        assert float(np.abs(a[rel] - b[rel]).max()) < 0.01 * scale, rel
    for drift in DRIFTS:
        if float(b[drift].max()) > 0:
            np.testing.assert_allclose(_peak(a, drift), _peak(b, drift), rtol=0.01)
    assert float(b["pier_lateral_drift"].max()) > 0


def test_relative_displacements_vanish_for_a_rigid_bridge(bridge_only):
    """Uniform ground motion (V_app = ∞) under a bridge 10⁴ times stiffer (its first mode far
    above the ground motion's band): the bridge moves with the ground as a rigid body, so its
    absolute displacements stay those of the ground while the relative ones and the pier
    drifts fall with the flexibility (by ~10⁴). One fixed frequency grid for both: the grid
    rule follows the bridge's modes, of which the stiff bridge has none in the band."""
    grid = {"analysis.n_frequencies": 198, "seismic.v_app_m_s": float("inf")}
    stiff = {"bridge.girder.elastic_modulus_pa": 3.5e14, "bridge.pier.elastic_modulus_pa": 3.15e14}
    flexible = pem_driver(bridge_only.with_overrides(grid))
    rigid = pem_driver(bridge_only.with_overrides({**grid, **stiff}))
    for rel, absolute in RELATIVE.items():
        np.testing.assert_allclose(_peak(rigid, absolute), _peak(flexible, absolute), rtol=0.1)
        assert np.all(_peak(flexible, rel) > 1e-3 * _peak(flexible, absolute)), rel
        assert np.all(_peak(rigid, rel) < 1e-6 * _peak(rigid, absolute)), rel
        assert np.all(_peak(rigid, rel) < 1e-2 * _peak(flexible, rel)), rel
    drift = "pier_lateral_drift"
    assert np.all(_peak(rigid, drift) < 1e-2 * _peak(flexible, drift))
    assert np.all(_peak(rigid, drift) < 1e-6 * _peak(rigid, "bridge_lateral_displacement")[0])


def test_relative_variables_schema(formulations):
    ds = formulations["consistent"]
    assert ds.sizes["pier"] == 2
    assert ds["pier"].attrs == {
        "units": "1",
        "long_name": "pier number (pier p under support p + 1)",
    }
    for name in (*RELATIVE, *DRIFTS):
        a = ds[name].attrs
        assert a["units"] == "m" and a["statistic"] == "standard deviation"
        assert "relative" in a["long_name"] and a["long_name"].startswith("standard deviation")
        assert ds[f"{name}_variance"].attrs["units"] == "m2"
    assert ds["pier_lateral_drift"].dims == ("time", "pier")
    assert ds["bridge_lateral_relative_displacement"].dims == ("time", "span")


@pytest.mark.parametrize("offset", [0.0, 1.5])
def test_relative_rows_vanish_on_every_quasi_static_ground_motion(paper_case, offset):
    """The bridge alone (simply supported spans on cantilever piers) follows any support
    motion u_g quasi-statically as a rigid body span by span, u_f = −K⁻¹ K_fg u_g: the
    relative rows of every ground column (each support's x, y, z on its own, so differential
    motion too) give zero there, while the absolute midspan rows do not."""
    from vbipem.response.relative import pier_drift_rows, relative_midspan_rows
    from vbipem.structure import build_structure

    case = paper_case.with_overrides(
        {"bridge.n_spans": 3, "bridge.elements_per_span": 4, "bridge.bearing_offset_m": offset}
    )
    st = build_structure(case, part="bridge")
    quasi_static = -st.k_factor().solve(np.asarray(st.K_fg.toarray()))  # R: n_free × n_ground
    for direction in ("y", "z"):
        mid_f, mid_g = st.midspan_rows(direction, ground=True)
        absolute = mid_f @ quasi_static + mid_g.toarray()
        assert np.max(np.abs(absolute)) > 0.4  # the midpoint follows its supports
        rel_f, rel_g = relative_midspan_rows(st, direction)
        assert np.max(np.abs(rel_f @ quasi_static + rel_g.toarray())) < 1e-9, direction
    for direction in ("x", "y"):
        drift_f, drift_g = pier_drift_rows(st, direction)
        assert drift_f.shape == (2, st.n_free)
        assert np.max(np.abs(drift_f @ quasi_static)) > 0.9  # the top follows its base
        assert np.max(np.abs(drift_f @ quasi_static + drift_g.toarray())) < 1e-9, direction


def test_pem_and_mcm_agree_on_the_relative_displacements(bridge_only):
    """The relative rows ride in the output rows PEM and MCM share: 200 samples give the
    strong phase's (1 … 5.5 s) mean SD of PEM's (measured: within 1 % lateral, 4 % vertical;
    allowed 10 %, about five times the SD estimate's sampling error of 1/√(2·200) per sample
    time averaged over the phase's ~10 independent stretches)."""
    from vbipem.solvers.drivers.mcm import mcm_driver

    case = bridge_only.with_overrides({"analysis.n_modes": 20})
    pem = pem_driver(case)
    mcm = mcm_driver(case.with_overrides({"analysis.method": "mcm", "analysis.samples": 200}))
    for name in (*RELATIVE, "pier_lateral_drift"):
        a = mcm[name].sel(time=slice(1.0, 5.5)).mean("time").values
        b = pem[name].sel(time=slice(1.0, 5.5)).mean("time").values
        np.testing.assert_allclose(a, b, rtol=0.1, err_msg=name)

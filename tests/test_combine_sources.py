"""Eq. 53 as a tool: independent sources run separately and combined equal one run of all.

Also the linearity behind the intensity study: a seismic-only run at VI scaled by
S0(IX)/S0(VI) equals a run at IX (the PEM response is linear in √S0, Eq. 42).
"""

from __future__ import annotations

import numpy as np
import pytest

from vbipem.coupling.system import build_system
from vbipem.solvers.drivers.pem import pem_driver
from vbipem.studies.combine import combine_sources, intensity_scale

VARS = ["bridge_lateral_acceleration", "car_vertical_acceleration", "wheel_lateral_force"]


@pytest.fixture(scope="module")
def runs(small_case):
    case = small_case.with_overrides({"analysis.t_end_s": 0.6, "analysis.n_modes": 40})
    system = build_system(case)
    both = pem_driver(case, system=system)
    track = pem_driver(case.with_overrides({"analysis.sources": ["track"]}), system=system)
    seis = pem_driver(case.with_overrides({"analysis.sources": ["seismic"]}), system=system)
    ix = pem_driver(
        case.with_overrides({"analysis.sources": ["seismic"], "seismic.intensity": "IX"}),
        system=system,
    )
    return both, track, seis, ix


def test_separate_sources_combine_to_the_joint_run(runs):
    both, track, seis, _ = runs
    tracks = [str(s) for s in track["source"].values]
    comb = combine_sources([(track, tracks, 1.0), (seis, ["seismic"], 1.0)], {})
    for v in [*VARS, "offload_factor"]:
        np.testing.assert_allclose(comb[v].values, both[v].values, rtol=1e-9, atol=0)


def test_intensity_scaling_equals_a_run_at_that_intensity(runs):
    _, _, seis, ix = runs
    s = intensity_scale("IX")
    assert s == pytest.approx(8.0**2, rel=0.05)  # Table 1: each grade doubles the PGA
    comb = combine_sources([(seis, ["seismic"], s)], {"intensity": "IX"})
    for v in VARS:
        np.testing.assert_allclose(comb[v].values, ix[v].values, rtol=1e-9, atol=0)
    assert intensity_scale("0") == 0.0


def test_combined_result_names_the_sources_it_holds(runs):
    """A part of a joint run carries only the sources taken from it (figure titles and the
    `sources` attribute read it), in the order of a run's own attribute."""
    both, track, seis, _ = runs
    tracks = [str(s) for s in track["source"].values]
    assert combine_sources([(both, ["seismic"], 1.0)], {}).attrs["sources"] == "seismic"
    assert combine_sources([(both, tracks, 1.0)], {}).attrs["sources"] == "track"
    joint = combine_sources([(track, tracks, 1.0), (seis, ["seismic"], 1.0)], {})
    assert joint.attrs["sources"] == both.attrs["sources"] == "seismic,track"

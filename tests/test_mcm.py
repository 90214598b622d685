"""Monte Carlo: PEM and MCM agree within the sampling error on the reduced coupled
case for every output group and each source; reproducibility; the statistics of the samples
exactly as the MCM driver generates them."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from vbipem.coupling.system import build_system
from vbipem.excitation.samples import track_profiles
from vbipem.excitation.track import band_from_wavelengths
from vbipem.solvers.blocks.source_blocks import seismic_spectrum, track_spectrum
from vbipem.solvers.drivers.mcm import (
    _block_edges,
    _deal_blocks,
    mcm_driver,
    mcm_nested_driver,
    sample_rngs,
    seismic_histories,
)
from vbipem.solvers.drivers.pem import pem_driver

GROUPS = [
    "bridge_lateral_acceleration",
    "bridge_lateral_displacement",
    "bridge_vertical_acceleration",
    "car_lateral_acceleration",
    "car_vertical_acceleration",
    "wheel_lateral_force",
    "wheel_vertical_force",
    "offload_factor",
]
N_SAMPLES = 400


@pytest.fixture(scope="module")
def mcm_case(small_case):
    return small_case.with_overrides(
        {
            "analysis.n_frequencies": 96,
            "analysis.samples": N_SAMPLES,
            "analysis.seed": 7,
            # the same discrete model on both routes: MCM's samples are not prewarped (D-48)
            "analysis.frequency_prewarp": False,
        }
    )


@pytest.fixture(scope="module")
def mcm_system(mcm_case):
    return build_system(mcm_case, with_seismic=True)


@pytest.mark.parametrize("source", ["seismic", "track"])
def test_pem_equals_mcm_within_sampling_error(mcm_case, mcm_system, source):
    """The sample SD of N Gaussian samples has relative standard error 1/√(2N) (e.g. Kendall &
    Stuart, Advanced Theory of Statistics, §10.8): 3.5 % at N = 400. At the time where PEM
    peaks, |σ_MCM/σ_PEM − 1| must be below 4 standard errors (plus 2 % for the frequency
    quadrature of PEM, shown converged in docs/validation.md)."""
    case = mcm_case.with_overrides({"analysis.sources": [source]})
    p = pem_driver(case, system=mcm_system)
    m = mcm_driver(case, system=mcm_system)
    tol = 4 / np.sqrt(2 * N_SAMPLES) + 0.02
    groups = GROUPS if source == "track" else [g for g in GROUPS if "vertical" not in g]
    for v in groups:
        sp = p[v].values
        k, j = np.unravel_index(np.argmax(sp), sp.shape)
        ratio = m[v].values[k, j] / sp[k, j]
        assert abs(ratio - 1) < tol, (v, ratio)


def test_same_seed_same_result_any_block_size(mcm_case, mcm_system):
    case = mcm_case.with_overrides(
        {"analysis.samples": 12, "analysis.sources": ["seismic", "track"]}
    )
    a = mcm_driver(case, system=mcm_system, block_size=5)
    b = mcm_driver(case, system=mcm_system, block_size=12)
    c = mcm_driver(case.with_overrides({"analysis.seed": 8}), system=mcm_system, block_size=12)
    for v in ("bridge_lateral_acceleration", "wheel_vertical_force"):
        np.testing.assert_allclose(a[v], b[v], rtol=1e-10)
        assert float(np.abs(a[v] - c[v]).max()) > 1e-3 * float(a[v].max())


def test_nested_counts_and_workers_equal_separate_runs(mcm_case, mcm_system):
    """One run of 12 samples gives the statistics of its first 5 and of all 12, equal to
    separate runs of 5 and 12 samples; splitting the blocks over two forked workers changes
    nothing (the blocks' sums are added in block order)."""
    case = mcm_case.with_overrides(
        {"analysis.samples": 12, "analysis.sources": ["seismic", "track"]}
    )
    nested = mcm_nested_driver(case, [5, 12], system=mcm_system, block_size=4)
    five = mcm_driver(case.with_overrides({"analysis.samples": 5}), system=mcm_system)
    twelve = mcm_driver(case, system=mcm_system, block_size=12)
    par = mcm_nested_driver(
        case.with_overrides({"analysis.workers": 2}), [5, 12], system=mcm_system, block_size=3
    )
    for v in ("bridge_lateral_acceleration", "car_lateral_acceleration", "wheel_vertical_force"):
        np.testing.assert_allclose(nested[5][v], five[v], rtol=1e-9)
        np.testing.assert_allclose(nested[12][v], twelve[v], rtol=1e-9)
        np.testing.assert_allclose(par[5][v], five[v], rtol=1e-9)
        np.testing.assert_allclose(par[12][v], twelve[v], rtol=1e-9)
        # the first five samples are not the whole ensemble
        assert float(np.abs(five[v] - twelve[v]).max()) > 1e-3 * float(twelve[v].max())
    assert nested[5].attrs["n_samples"] == 5 and par[12].attrs["n_samples"] == 12


def test_blocks_dealt_to_workers_partition_and_balance():
    """Checkpoints cut blocks of unequal size; the workers get every block exactly once and
    sample counts that differ by at most one block."""
    edges = _block_edges(5000, 250, [50, 100, 200, 500, 1000, 2000, 5000])
    assert edges[:5] == [0, 50, 100, 200, 250] and edges[-1] == 5000
    for workers in (1, 2, 3, 7):
        dealt = _deal_blocks(edges, workers)
        assert sorted(b for d in dealt for b in d) == list(range(len(edges) - 1))
        loads = [sum(edges[b + 1] - edges[b] for b in d) for d in dealt]
        assert max(loads) - min(loads) <= 250, (workers, loads)


def test_seismic_samples_as_driven(mcm_case, mcm_system):
    """Variance of the generated support accelerations in the strong phase (g = 1) equals the
    two-sided integral ∫ S dω over ±band (Eq. 1, two-sided: D-2), and the cross-correlation of
    supports 1 and N_b peaks at their wave-passage lag d/V_app (Eq. 9)."""
    v_app = 120.0
    case = mcm_case.with_overrides({"seismic.v_app_m_s": v_app, "analysis.dt_s": 0.005})
    xs = mcm_system.structure.x_supports
    t = np.arange(0, 8.0, 0.005)
    n = 600
    _, _, acc = seismic_histories(case, xs, t, sample_rngs(3, n))
    cp = seismic_spectrum(case)
    lo, hi = case.seismic.band_rad_s
    target = 2 * quad(lambda w: float(cp.psd(w)), lo, hi, limit=200)[0]
    strong = (t > 1.0) & (t < 5.0)
    var = acc[0, strong, :].var(axis=1).mean()  # average over times, then samples
    # the std error of a variance estimate from n samples is √(2/n); times add little
    assert var == pytest.approx(target, rel=4 * np.sqrt(2 / n))
    # lag correlation between the first and last supports (stationary part)
    a1, a2 = acc[0, strong, :], acc[-1, strong, :]
    tau = (xs[-1] - xs[0]) / v_app
    lags = np.arange(-120, 121)
    cc = [
        np.mean(a1[max(0, -k) : a1.shape[0] - max(0, k)] * a2[max(0, k) : a2.shape[0] - max(0, -k)])
        for k in lags
    ]
    assert lags[int(np.argmax(cc))] * 0.005 == pytest.approx(tau, abs=0.0051)


@pytest.mark.parametrize("component", ["alignment", "vertical", "cross_level"])
def test_track_profiles_as_driven(mcm_case, component):
    """One-sided FRA spectrum (D-2): Var r = ∫ S dΩ, Var r_x = ∫ Ω² S dΩ,
    Var r_xx = ∫ Ω⁴ S dΩ over the wavelength band."""
    spec = track_spectrum(mcm_case)
    band = band_from_wavelengths(*mcm_case.track.irregularity.wavelength_m)
    n = 300
    r, rx, rxx = track_profiles(spec, component, -20.0, 0.03, 4000, band, sample_rngs(5, n))
    for arr, order in ((r, 0), (rx, 2), (rxx, 4)):
        target = quad(lambda om, o=order: om**o * float(spec.psd(component, om)), *band, limit=400)[
            0
        ]
        var = float(np.mean(arr**2))
        assert var == pytest.approx(target, rel=4 * np.sqrt(2 / n))

"""Automatic frequency selection (``analysis.n_frequencies = "auto"``, decisions.md D-46).

The selection is checked on integrands whose integrals are known to high accuracy (a 2 %
damped resonance, a two-point lag oscillation, time-dependent weights) through the same pass
driver PEM uses, with an exact stand-in for the integrator; then on a reduced bridge under
wave passage against a fixed grid four times finer; and the bad-input rules through the CLI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from tests._cli import cli

import vbipem
from vbipem.solvers.sizing import auto_frequencies as af

LOW, HIGH = 1.0, 300.0
LAG_S = 2.0  # the oscillation period in ω is 2π / 2 s = 3.1 rad/s


def psd_resonance(om: Any, wn: float = 20.0) -> Any:
    """|H|² of a 2 % damped oscillator at wn (20 rad/s) under a flat spectrum."""
    z = 0.02
    return 1.0 / ((wn**2 - om**2) ** 2 + (2 * z * wn * om) ** 2) * wn**4


def psd_lagged(om: Any) -> Any:
    """|1 + e^{-iωT}|² of two inputs T apart, under a spectrum falling off above 50 rad/s,
    with a 2 % damped mode at 90 rad/s."""
    lag = np.abs(1.0 + np.exp(-1j * om * LAG_S)) ** 2
    wn, z = 90.0, 0.02
    mode = wn**4 / ((wn**2 - om**2) ** 2 + (2 * z * wn * om) ** 2)
    return lag * mode / (1.0 + (om / 50.0) ** 2) ** 2


def integrand(om: Any, which: int, wn: float = 20.0) -> Any:
    """(n_t = 3, n_out = 2) values per node: outputs (resonance at wn, lagged) at three
    "times" (weights 1, ω/100 and e^{-ω/30})."""
    base = psd_resonance(om, wn) if which == 0 else psd_lagged(om)
    t_w = np.stack([np.ones_like(om), om / 100.0, np.exp(-om / 30.0)])
    out = np.zeros((3, 2, om.size))
    out[:, which, :] = t_w * base
    return out


@dataclass
class FakeBlock:
    """The columns of one pass: nodes ω and weights w of one source."""

    name: str
    omega: Any
    weight: Any
    which: int
    wn: float = 20.0

    @property
    def m(self) -> int:
        return int(self.omega.size)


def exact_integrate(blocks: list[Any], groups: list[Any], first: bool) -> tuple[Any, Any]:
    """What the integrator gives for these blocks: Σ_c groups[c, g] w_c F(ω_c) per time and
    output (the weights are folded into |ỹ|² as in PEM)."""
    n_g = groups[0].shape[1]
    acc = np.zeros((n_g, 3, 2))
    for b, g in zip(blocks, groups, strict=True):
        f = integrand(b.omega, b.which, b.wn) * b.weight  # (3, 2, m)
        acc += np.einsum("tom,mg->gto", f, g)
    return acc.astype(np.float32), None


def sources(lagged_map: bool = True) -> list[af.Source]:
    def maker(name: str, which: int) -> Any:
        return lambda om, w: FakeBlock(name, om, w, which)

    lag = LAG_S if lagged_map else 0.0
    return [
        af.Source("resonance", af.source_map(LOW, HIGH, 0.0), maker("resonance", 0), "track"),
        af.Source("lagged", af.source_map(LOW, HIGH, lag), maker("lagged", 1), "track"),
    ]


def exact_variances(wn: float = 20.0) -> Any:
    """(source, t, o) integrals on 2·10⁶ uniform midpoints (relative error < 1e-8 here)."""
    n = 2_000_000
    edges = np.linspace(LOW, HIGH, n + 1)
    om = 0.5 * (edges[1:] + edges[:-1])
    h = edges[1] - edges[0]
    return np.stack([integrand(om, k, wn).sum(axis=-1) * h for k in (0, 1)])


def sd_error(lam0: Any, exact: Any) -> list[float]:
    """The module's norm: max over t, o of |σ − σ_exact| / max_t σ_total,exact, per source."""
    smax = np.sqrt(exact.sum(axis=0)).max(axis=0)
    return [
        float(np.max(np.abs(np.sqrt(lam0[i]) - np.sqrt(exact[i])) / smax))
        for i in range(exact.shape[0])
    ]


def test_nested_nodes_keep_every_old_node_and_weights_integrate_the_map():
    fmap = af.source_map(LOW, HIGH, LAG_S)
    band = af.Band(0.0, fmap.s_hi, 5)
    s1, h1, d1 = band.pass_nodes()
    band.level = 1
    s2, h2, _ = band.pass_nodes()
    assert h2 == pytest.approx(h1 / 3)
    old = s1[d1 < 0]  # the level-0 nodes inside the pilot
    assert old.size == 5 and np.allclose(old, (np.arange(5) + 0.5) * fmap.s_hi / 5)
    # the level-2 nodes = the level-1 nodes plus the ones a pass adds, none twice
    band.level = 2
    s3, _, _ = band.pass_nodes()
    both = np.sort(np.concatenate([s1, s2]))
    np.testing.assert_allclose(both, (np.arange(45) + 0.5) * fmap.s_hi / 45)
    assert s3.size == 90
    assert np.min(np.abs(s3[:, None] - both[None, :])) > 0.1 * fmap.s_hi / 135
    # midpoint rule in s of ω'(s): Σ w = ω_hi − ω_lo to O(h²) (exact on the linear part)
    band.level = 3
    s, h, _ = af.Band(0.0, fmap.s_hi, 5 * 27).pass_nodes()
    w = h * fmap.derivative(s)
    assert w.sum() == pytest.approx(HIGH - LOW, rel=2e-5)
    assert np.all(np.diff(fmap.omega(np.linspace(0, fmap.s_hi, 1000))) > 0)
    assert fmap.omega(np.array([fmap.s_hi]))[0] == pytest.approx(HIGH)


def test_merged_sums_equal_the_direct_midpoint_sums_at_every_level():
    """Pilot + two refinements give, for λ0, λ1 and λ2, the midpoint sums of the finest level
    computed directly, and Δλ0 = (that level) − (the level below)."""
    fmap = af.source_map(LOW, HIGH, 0.0)
    src = af.Source("resonance", fmap, lambda om, w: FakeBlock("r", om, w, 0), "track")
    src.bands = [af.Band(0.0, fmap.s_hi / 2, 2), af.Band(fmap.s_hi / 2, fmap.s_hi / 2, 2)]
    for _ in range(3):
        marked = [(0, 0), (0, 1)]
        blocks, groups, order = af.pass_blocks([src], marked)
        acc, _ = exact_integrate(blocks, groups, False)
        for k, (_, j) in enumerate(order):
            src.bands[j].merge(acc[4 * k : 4 * k + 4])

    def direct(level: int) -> Any:
        out = np.zeros((3, 3, 2))
        for b in src.bands:
            n = b.n0 * 3**level
            h = b.width / n
            s = b.s0 + (np.arange(n) + 0.5) * h
            om = fmap.omega(s)
            f = integrand(om, 0) * (h * fmap.derivative(s))
            out += np.stack([f.sum(-1), (f * om).sum(-1), (f * om**2).sum(-1)])
        return out

    got = sum(b.sums for b in src.bands)
    want3, want2 = direct(3), direct(2)
    np.testing.assert_allclose(got[:3], want3, rtol=2e-5)
    np.testing.assert_allclose(got[3], want3[0] - want2[0], rtol=2e-4, atol=1e-6 * want3[0].max())


@pytest.mark.parametrize("tol", [0.01, 0.002])
def test_the_result_meets_the_tolerance_and_the_estimate_bounds_the_error(tol):
    """Against integrals known to 1e-8: the error of every source's SD, in the stated norm,
    is within the tolerance and below the estimate the result reports."""
    exact = exact_variances()
    res = af.select(sources(), exact_integrate, tol, 3, 2)
    err = sd_error(res.lam[0], exact)
    assert max(res.errors) <= tol and res.total_error <= tol
    for e, est in zip(err, res.errors, strict=True):
        assert e <= tol
        assert e <= est
    assert res.passes >= 2  # the pilot alone does not meet either tolerance


def test_the_pilot_estimate_is_not_fooled_by_an_unresolved_resonance_or_lag(monkeypatch):
    """One pass only: the pilot's estimate must exceed its own actual error (it is the change
    from a grid three times coarser), so that a selection stopping on it is safe."""
    monkeypatch.setattr(af, "MAX_PASSES", 1)
    exact = exact_variances()
    res = af.select(sources(), exact_integrate, 1e-6, 3, 2)
    err = sd_error(res.lam[0], exact)
    assert res.passes == 1
    for e, est in zip(err, res.errors, strict=True):
        assert e > 1e-3  # the pilot is coarse: a real error to estimate
        assert e <= est


def test_a_resonance_anywhere_between_the_nodes_meets_the_tolerance():
    """Wherever a sharp peak falls relative to the nodes, the result meets the tolerance.

    By Poisson summation the error of an equispaced rule is a sum of harmonics
    e^{2πi j x₀/h} of the peak's position x₀ (Davis & Rabinowitz, *Methods of Numerical
    Integration*, §4.6). Trisection's change Δ = A(h) − A(3h) holds the harmonics j ≢ 0
    (mod 3) and the finer grid's error those with j ≡ 0, so where Δ's leading term vanishes
    (the phase π/2) so does the finer error's; under halving the finer error is largest
    there, and a selection on halved grids (same pilot step) stops 11 % off for some of these
    positions. 25 positions of a 2 % damped resonance between 18 and 22 rad/s (3.3 pilot
    steps)."""
    fmap = af.source_map(LOW, HIGH, 0.0)
    worst = 0.0
    for wn in np.linspace(18.0, 22.0, 25):
        src = af.Source(
            "resonance", fmap, lambda om, w, wn=wn: FakeBlock("r", om, w, 0, wn), "track"
        )
        res = af.select([src], exact_integrate, 0.01, 3, 2)
        exact = exact_variances(wn)[0][:, 0]
        err = np.max(np.abs(np.sqrt(res.lam[0][0][:, 0]) - np.sqrt(exact))) / np.sqrt(exact).max()
        assert err <= 0.01 and res.errors[0] <= 0.01, wn
        worst = max(worst, float(err))
    assert worst > 1e-5  # a real error, not an exact rule


def test_the_lag_part_of_the_map_is_what_keeps_the_estimate_honest(monkeypatch):
    """With the map's fixed step above the crossover (2/3 of the lag period) the pilot's
    estimate of the lagged source bounds its error, and the selection meets the tolerance; on
    a purely logarithmic map of the same pilot step (steps beyond the period above 50 rad/s)
    the nested grids alias the lag alike and the pilot's estimate is below its error."""
    fmap = af.source_map(LOW, HIGH, LAG_S)
    period = 2 * math.pi / LAG_S
    assert fmap.omega_star * af.PILOT_RHO == pytest.approx(period / af.PILOT_KAPPA)
    exact = exact_variances()
    with_lag = af.select(sources(True), exact_integrate, 0.01, 3, 2)
    err = sd_error(with_lag.lam[0], exact)[1]
    assert err <= with_lag.errors[1] <= 0.01
    monkeypatch.setattr(af, "MAX_PASSES", 1)
    pilot = af.select(sources(True), exact_integrate, 0.01, 3, 2)
    assert 0.01 < sd_error(pilot.lam[0], exact)[1] <= pilot.errors[1]
    log_only = af.select(sources(False), exact_integrate, 0.01, 3, 2)
    assert sd_error(log_only.lam[0], exact)[1] > log_only.errors[1] > 0.01


def test_a_small_source_is_held_to_the_tolerance_of_its_own_sd():
    """Two sources on one output, the second (the lagged integrand) 10⁻⁴ of the first in
    variance, as the seismic part of a wheel force is small beside the track's: each source's
    error is measured against its own largest SD, so the small one, which a study may scale
    up (the intensity study multiplies it by up to 64), is within the tolerance of itself.
    Measured against the total's largest SD its pilot's few-% error would pass unrefined."""
    small = 1e-4

    def one_output(blocks: list[Any], groups: list[Any], first: bool) -> tuple[Any, Any]:
        n_g = groups[0].shape[1]
        acc = np.zeros((n_g, 3, 1))
        for b, g in zip(blocks, groups, strict=True):
            f = integrand(b.omega, b.which)[:, b.which : b.which + 1] * b.weight
            f *= 1.0 if b.which == 0 else small
            acc += np.einsum("tom,mg->gto", f, g)
        return acc.astype(np.float32), None

    srcs = sources()
    res = af.select(srcs, one_output, 0.01, 3, 1)
    exact = exact_variances()
    lagged = exact[1][:, 1] * small  # (t,): the small source's exact variance
    got = res.lam[0][1][:, 0]
    own = float(np.max(np.abs(np.sqrt(got) - np.sqrt(lagged))) / np.sqrt(lagged).max())
    assert res.errors[1] <= 0.01
    assert own <= 0.01, own
    assert own <= res.errors[1]
    # its pilot alone is off by more than the tolerance of itself: refining it was needed
    assert res.n_frequencies[1] > sum(3 * b.n0 for b in srcs[1].bands)


# --- through PEM --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def bridge_case():
    """Two spans, no train, wave passage at V_app = 100 m/s (lag 0.5 s), 20 modes, 5 ms, one
    process."""
    return vbipem.load_case("paper").with_overrides(
        {
            "train.cars": [],
            "bridge.n_spans": 2,
            "bridge.elements_per_span": 8,
            "analysis.n_modes": 20,
            "analysis.sources": ["seismic"],
            "analysis.dt_s": 0.005,
            "analysis.t_end_s": 8.0,
            "seismic.v_app_m_s": 100.0,
            "analysis.n_frequencies": "auto",
            # one process (the suite runs one test process per core): the split over two
            # forked workers is then the one run below that differs
            "analysis.workers": 1,
        }
    )


OUTPUTS = [
    "bridge_lateral_acceleration",
    "bridge_lateral_displacement",
]


def sd_norm(ds: Any, ref: Any) -> float:
    worst = 0.0
    for name in OUTPUTS:
        a, b = ds[name].values, ref[name].values
        worst = max(worst, float(np.max(np.abs(a - b) / b.max(axis=0))))
    return worst


def test_pem_auto_matches_a_four_times_finer_fixed_grid_and_reports_what_it_did(
    bridge_case, tmp_path
):
    model = vbipem.build_model(bridge_case)
    auto = model.run_pem(bridge_case)
    n = int(auto.attrs["n_frequencies_seismic"])
    fine = model.run_pem(bridge_case.with_overrides({"analysis.n_frequencies": 4 * n}))
    assert auto.attrs["n_frequencies"] == "auto"
    assert auto.attrs["frequency_error_estimate"] <= 0.01
    assert auto.attrs["frequency_passes"] >= 2
    assert int(np.sum(auto.attrs["columns_per_pass"])) == auto.attrs["n_columns"]
    assert sd_norm(auto, fine) <= 0.01
    # the pilot grid alone (the first pass's nodes as a fixed log grid) is not within 1 %
    pilot = int(auto.attrs["columns_per_pass"][0])
    coarse = model.run_pem(bridge_case.with_overrides({"analysis.n_frequencies": pilot // 3}))
    assert sd_norm(coarse, fine) > 0.01
    # two workers: the same sums
    two = model.run_pem(bridge_case.with_overrides({"analysis.workers": 2}))
    np.testing.assert_allclose(
        two["bridge_lateral_acceleration"].values,
        auto["bridge_lateral_acceleration"].values,
        rtol=1e-5,
    )
    from vbipem.io import read_dataset, write_dataset

    back = read_dataset(write_dataset(auto, tmp_path / "auto.nc"))
    assert back.attrs["n_frequencies"] == "auto"
    assert back.attrs["n_frequencies_seismic"] == n


@pytest.mark.parametrize(
    ("sets", "key"),
    [
        (["analysis.frequency_tolerance=0"], "analysis.frequency_tolerance"),
        (["analysis.frequency_tolerance=1"], "analysis.frequency_tolerance"),
        (["analysis.frequency_tolerance=-0.01"], "analysis.frequency_tolerance"),
        (["analysis.n_frequencies=0"], "analysis.n_frequencies"),
        (["analysis.n_frequencies=2.5"], "analysis.n_frequencies"),
        (['analysis.n_frequencies="many"'], "analysis.n_frequencies"),
        (["analysis.workers=0"], "analysis.workers"),
        (["analysis.workers=2.5"], "analysis.workers"),
        (['analysis.workers="many"'], "analysis.workers"),
    ],
)
def test_bad_frequency_and_worker_settings_are_refused(tmp_path, sets, key):
    """Exit 2, the key named, no traceback, nothing written."""
    args = [a for s in sets for a in ("--set", s)]
    r = cli("run", *args, "--out", str(tmp_path / "r.nc"), cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert key in r.stderr and "Traceback" not in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_auto_pilot_is_counted_in_the_size_estimate(paper_case):
    """The size check counts the pilot's least ln(ω_hi/ω_lo)/step nodes of every source."""
    from vbipem.config import analysis_size
    from vbipem.solvers.blocks.source_blocks import track_band_rad_s

    auto = analysis_size(paper_case.with_overrides({"analysis.n_frequencies": "auto"}))
    fixed = analysis_size(paper_case.with_overrides({"analysis.n_frequencies": 2}))
    per_column = fixed.column_bytes / (2 * 4)  # three track components and the seismic one
    lo, hi = paper_case.seismic.band_rad_s
    t_lo, t_hi = track_band_rad_s(paper_case)
    nodes = (math.log(hi / lo) + 3 * math.log(t_hi / t_lo)) / af.PILOT_RHO
    assert auto.column_bytes == pytest.approx(per_column * nodes, rel=1e-9)


def test_outputs_negligible_within_their_unit_are_left_out_of_the_norm():
    """A bridge's vertical response to a lateral wave is round-off (10⁻¹² of the lateral);
    the norm leaves it out, but not an output alone in its unit, however small."""
    smax = np.array([0.4, 1e-12, 3e-3, 2e-14, 5.0])
    units = ["m s-2", "m s-2", "m", "m", "N"]
    np.testing.assert_array_equal(af.counted(smax, units), [0.4, 0.0, 3e-3, 0.0, 5.0])
    np.testing.assert_array_equal(af.counted(np.array([1e-20]), ["1"]), [1e-20])
    np.testing.assert_array_equal(af.counted(smax, None), smax)


def test_compare_can_leave_out_what_the_norm_leaves_out():
    """vbipem.compare.differences(..., negligible=...) drops elements below the fraction of
    their unit's largest SD, as the selection's norm does."""
    import xarray as xr

    from vbipem.compare import differences

    t = np.linspace(0.0, 1.0, 5)

    def ds(lat: float, vert: float) -> Any:
        attrs = {"units": "m s-2"}
        return xr.Dataset(
            {
                "bridge_lateral_acceleration": (("time", "span"), np.full((5, 1), lat), attrs),
                "bridge_vertical_acceleration": (("time", "span"), np.full((5, 1), vert), attrs),
            },
            coords={"time": t, "span": [1]},
        )

    a, b = ds(0.404, 1.5e-12), ds(0.4, 1e-12)
    plain = {d.variable: d.max_rel for d in differences(a, b)}
    kept = {d.variable: d.max_rel for d in differences(a, b, negligible=af.NEGLIGIBLE)}
    assert plain["bridge_vertical_acceleration"] == pytest.approx(0.5)
    assert kept["bridge_vertical_acceleration"] == 0.0
    assert kept["bridge_lateral_acceleration"] == pytest.approx(0.01)

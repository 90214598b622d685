"""Code checks (``vbipem.response.checks``, ``vbipem check``) and the seismic running-safety
map (``vbipem.studies.safety_map``, ``vbipem safety-map``); docs/checks.md.

(a) The largest-value distribution of a check against closed forms for a stationary Gaussian
process: Rice's Poisson crossings (Rice 1944; its peak distribution and fractile in closed
form, the mean by quadrature and Davenport's 1964 asymptote), Vanmarcke's (1975) clump
correction, and a synthesised narrow-band process. (b) A check's exceedance probability,
expected largest value and fractile on the reduced coupled case against the Monte-Carlo
samples' own maxima (99 % Wilson interval). (c) Verdicts, limits and the command line's
exit codes. (d) The map: intensity scaling equals a run at that intensity, the grid, resume
and its refusals.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import xarray as xr
from scipy import integrate

from test_first_passage import _stationary_samples, wilson
from vbipem.cli import main
from vbipem.config import CaseError
from vbipem.config.checks import CHECK_NAMES
from vbipem.coupling.system import build_system
from vbipem.response.checks import check_limit, comfort_level, run_check, run_checks
from vbipem.solvers.drivers.mcm import mcm_driver
from vbipem.solvers.drivers.pem import pem_driver
from vbipem.studies.combine import intensity_scale, scale_source

EULER_GAMMA = 0.5772156649015329


def _stationary_result(lam, duration, mean=0.0, n_t=201):
    """A result holding one span's deck acceleration as a stationary process with moments
    ``lam`` (λ0, λ1, λ2) and a constant mean, over ``duration`` s."""
    t = np.linspace(0.0, duration, n_t)
    coords = {"time": t, "span": [1], "source": ["track_vertical"]}
    out = {}
    for k, name in enumerate(("variance", "lambda1", "lambda2")):
        out[f"bridge_vertical_acceleration_{name}"] = (
            ("source", "time", "span"),
            np.full((1, n_t, 1), lam[k]),
        )
    out["bridge_vertical_acceleration_mean"] = (("time", "span"), np.full((n_t, 1), mean))
    return xr.Dataset(out, coords=coords, attrs={"method": "pem"})


# ---- (a) closed forms ---------------------------------------------------------------------
def test_largest_value_poisson_closed_form(paper_case):
    """Poisson crossings of a stationary Gaussian process (σ = 1, ν0 = 5 Hz, T = 200 s, two
    barriers ±b): P(max|x| > b) = 1 − exp(−2ν0T e^{−b²/2}) (Rice 1944), so the fractile with
    P = 1 − p is b_p = √(2 ln(2ν0T/(−ln p))) and E[max] = ∫₀^∞ P db (quadrature here);
    Davenport's (1964) asymptote √(2 ln 2ν0T) + γ/√(2 ln 2ν0T) is within 1 % of it. The
    limit's probability is the closed form; a mean m gives barriers b ∓ m."""
    nu0, T = 5.0, 200.0
    lam = (1.0, 0.0, (2 * math.pi * nu0) ** 2)
    case = paper_case.with_overrides(
        {"safety.method": "poisson", "checks.deck_acceleration.limit": 4.0}
    )
    r = run_check(_stationary_result(lam, T), case, "deck_acceleration")
    n = 2 * nu0 * T
    assert r.probability == pytest.approx(-math.expm1(-n * math.exp(-8.0)), rel=1e-9)
    p = 1 - case.checks.target_probability
    assert r.fractile == pytest.approx(math.sqrt(2 * math.log(n / -math.log(p))), rel=2e-3)
    quad = integrate.quad(lambda b: -math.expm1(-n * math.exp(-b * b / 2)), 0, 12)[0]
    assert r.expected_max == pytest.approx(quad, rel=1e-3)
    z = math.sqrt(2 * math.log(n))
    assert quad == pytest.approx(z + EULER_GAMMA / z, rel=0.01)
    # a constant mean: barriers 4 − m above and 4 + m below
    m = 0.7
    r2 = run_check(_stationary_result(lam, T, mean=m), case, "deck_acceleration")
    rate = nu0 * (math.exp(-((4 - m) ** 2) / 2) + math.exp(-((4 + m) ** 2) / 2))
    assert r2.probability == pytest.approx(-math.expm1(-rate * T), rel=1e-9)


def test_largest_value_vanmarcke_closed_form(paper_case):
    """Vanmarcke's (1975) double-barrier rate α = 2ν0 e^{−r²/2} (1 − e^{−√(π/2) q^1.2 r}) /
    (1 − e^{−r²/2}) for a stationary process of bandwidth q (here q = 0.3), written out here
    independently of the code: the check's probability at the limit is 1 − e^{−αT}."""
    nu0, T, q, r = 1.0, 50.0, 0.3, 3.2
    w = 2 * math.pi * nu0
    lam = (1.0, w * math.sqrt(1 - q * q), w * w)  # λ1²/(λ0λ2) = 1 − q²
    case = paper_case.with_overrides({"checks.deck_acceleration.limit": r})
    res = run_check(_stationary_result(lam, T), case, "deck_acceleration")
    e = math.exp(-r * r / 2)
    alpha = 2 * nu0 * e * (1 - math.exp(-math.sqrt(math.pi / 2) * q**1.2 * r)) / (1 - e)
    assert res.probability == pytest.approx(-math.expm1(-alpha * T), rel=1e-6)


def test_largest_value_of_a_narrow_band_process_against_samples(paper_case):
    """The synthesised oscillator response of tests/test_first_passage.py (ζ = 5 %, q ≈ 0.24,
    50 s, 2000 samples, seed 5): the expected largest |x| and the 95 % fractile of the
    Vanmarcke distribution match the samples' mean maximum and empirical 95 % quantile within
    4 % (the clump correction's own error at these levels, docs/results.md); Poisson
    overestimates both (clumps)."""
    x, lam = _stationary_samples(0.05, 2000, seed=5, duration=50.0)
    peaks = np.abs(x).max(axis=1) / math.sqrt(lam[0])
    lam = (1.0, lam[1] / lam[0], lam[2] / lam[0])
    ds = _stationary_result(lam, 50.0)
    case = paper_case.with_overrides({"checks.deck_acceleration.limit": 3.0})
    v = run_check(ds, case, "deck_acceleration")
    p = run_check(ds, case.with_overrides({"safety.method": "poisson"}), "deck_acceleration")
    assert v.expected_max == pytest.approx(peaks.mean(), rel=0.04)
    assert v.fractile == pytest.approx(np.quantile(peaks, 0.95), rel=0.04)
    assert p.expected_max > v.expected_max and p.fractile > v.fractile


def test_presets_and_levels(paper_case):
    """The presets' limits: EN 1990 A2.4.4.2.1(4) 3.5 / 5 m/s², the TB 10621 values in g;
    A2.4.4.3.2 Table A2.9 levels; the running-safety limits are the safety.* keys."""
    c = paper_case
    assert check_limit(c, "deck_acceleration") == 3.5
    assert (
        check_limit(c.with_overrides({"checks.deck_ballastless": True}), "deck_acceleration") == 5.0
    )
    gb = c.with_overrides({"checks.code": "gb"})
    assert check_limit(gb, "deck_acceleration") == pytest.approx(0.35 * 9.80665)
    assert check_limit(gb, "comfort_lateral") == pytest.approx(0.981, abs=1e-3)
    assert check_limit(c.with_overrides({"safety.offload_limit": 0.5}), "wheel_unloading") == 0.5
    h = check_limit(c, "lateral_force", np.array([70e3]))
    assert float(np.asarray(h)[0]) == pytest.approx((10 + 140 / 3) * 1e3)
    assert [comfort_level(a) for a in (0.9, 1.2, 1.9, 2.5)] == [
        "very good", "good", "acceptable", "below acceptable"
    ]  # fmt: skip


# ---- (b) against Monte Carlo on the reduced coupled case ----------------------------------
N_MC = 1000


@pytest.fixture(scope="module")
def seismic_runs(small_case):
    """The reduced case under the seismic source (modal rail, 30 modes, 128 frequencies, as
    the first-passage comparison of tests/test_first_passage.py) by PEM and by MCM (1000
    samples, seed 7) with per-sample peaks of the total outputs."""
    case = small_case.with_overrides(
        {
            "analysis.rail_model": "modal",
            "analysis.n_modes": 30,
            "analysis.n_frequencies": 128,
            "analysis.sources": ["seismic"],
            "seismic.ground_motion": "paper",
            "analysis.samples": N_MC,
            "analysis.seed": 7,
        }
    )
    system = build_system(case, with_seismic=True)
    pem = pem_driver(case, system=system)
    names = ("wheel_lateral_force", "car_lateral_acceleration")
    offset = {n: pem[f"{n}_mean"].values for n in names}
    mcm = mcm_driver(case, system=system, peaks=True, peak_offset=offset, block_size=500)
    return case, pem, mcm


@pytest.mark.parametrize(
    ("name", "output", "scale", "r"),
    [
        ("comfort_lateral", "car_lateral_acceleration", 1.0, 2.2),
        ("lateral_force", "wheel_lateral_force", 1.0, 2.8),
        ("derailment_quotient", "wheel_lateral_force", None, 2.8),
    ],
)
def test_check_against_mcm(seismic_runs, name, output, scale, r):
    """A limit near the response (r × the largest SD: P ≈ 0.05–0.6; the ≈ 1 Hz car body
    crosses less often than the ≈ 8 Hz wheel forces, so its r is lower): the check's
    probability is within the 99 % Wilson interval of the MCM fraction of samples whose
    |y| exceeds it during the crossing, or conservatively above by at most the 25 % that
    docs/results.md measured for Vanmarcke's rate on these lateral outputs; the expected
    largest value and the 95 % fractile match the samples' within 5 %."""
    case, pem, mcm = seismic_runs
    dim = pem[output].dims[1]
    pbar = pem["static_wheel_load"].values if scale is None else np.ones(pem.sizes[dim])
    sd = (pem[output].max("time").values / pbar).max()
    limit = float(r * sd)
    c = case.with_overrides({f"checks.{name}.limit": limit})
    res = run_check(pem, c, name)
    j = res.per_element[dim].index(res.where[dim])
    peak = (
        np.maximum(
            mcm[f"{output}_sample_max"].values[:, j], -mcm[f"{output}_sample_min"].values[:, j]
        )
        / pbar[j]
    )
    k = int((peak > limit).sum())
    lo, hi = wilson(k, N_MC)
    info = (name, res.probability, k / N_MC, (lo, hi))
    assert 0.05 < res.probability < 0.6, info
    assert lo <= res.probability <= 1.25 * hi, info
    assert res.per_element["expected_max"][j] == pytest.approx(peak.mean(), rel=0.05)
    assert res.per_element["fractile"][j] == pytest.approx(np.quantile(peak, 0.95), rel=0.05)


# ---- (c) verdicts and the command line -----------------------------------------------------
@pytest.fixture(scope="module")
def result_file(small_case, tmp_path_factory):
    case = small_case.with_overrides({"analysis.n_frequencies": 8, "analysis.n_modes": 20})
    path = tmp_path_factory.mktemp("check") / "r.nc"
    pem_driver(case).to_netcdf(path)
    return path


def test_changed_limit_changes_verdict(result_file, paper_case):
    """A limit above the 95 % fractile passes, one below it fails, for every check; the
    probability falls as the limit rises; every check reports where it peaks."""
    from vbipem.config import case_from_dict

    ds = xr.open_dataset(result_file)
    import tomllib

    case = case_from_dict(tomllib.loads(ds.attrs["case_toml"]))
    base = {r.name: r for r in run_checks(ds, case)}
    assert list(base) == list(CHECK_NAMES)
    for name, r in base.items():
        assert r.expected_max < r.fractile
        assert set(r.where) >= {"time_s"} and len(r.where) == 2
        lo = run_check(ds, case.with_overrides({f"checks.{name}.limit": 0.8 * r.fractile}), name)
        assert not lo.passed and lo.probability > case.checks.target_probability, name
        high = 1.3 * r.fractile
        if name == "wheel_unloading" and high > 1.0:  # unloading is limited to <= 1
            continue
        hi = run_check(ds, case.with_overrides({f"checks.{name}.limit": high}), name)
        assert hi.passed and hi.probability < case.checks.target_probability, name
    # a looser target turns a failing check into a passing one
    fail = next(r for r in base.values() if not r.passed)
    loose = case.with_overrides({"checks.target_probability": min(0.99, fail.probability * 1.1)})
    assert run_check(ds, loose, fail.name).passed


def test_check_command_exit_codes_and_files(result_file, tmp_path, capsys):
    """Exit 1 when a check fails, 0 when the selected ones pass; checks.json carries the
    fixed fields; the table is printed."""
    out = tmp_path / "rep"
    code = main(["check", str(result_file), "--out", str(out)])
    doc = json.loads((out / "checks.json").read_text())
    assert [c["name"] for c in doc["checks"]] == list(CHECK_NAMES)
    for c in doc["checks"]:
        assert {"name", "limit", "expected_max", "probability", "passed", "where"} <= set(c)
    assert code == (0 if doc["all_passed"] else 1)
    assert {p.name for p in out.iterdir()} == {
        "checks.json",
        "checks.md",
        "checks.html",
        "checks.png",
    }
    assert "deck_acceleration" in capsys.readouterr().out
    failing = [c["name"] for c in doc["checks"] if not c["passed"]]
    passing = [c["name"] for c in doc["checks"] if c["passed"]]
    assert failing and passing
    assert main(["check", str(result_file), "--checks", ",".join(passing), "--out", str(out)]) == 0
    big = [f"--set=checks.{n}.limit={1 if n == 'wheel_unloading' else 1e9}" for n in failing]
    assert main(["check", str(result_file), *big, "--out", str(tmp_path / "b")]) == 0


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--checks", "deck_twist"], "unknown check 'deck_twist'"),
        (["--code", "aashto"], "checks.code"),
        (["--set", "checks.target_probability=1"], "checks.target_probability"),
        (["--set", "checks.target_probability=0"], "checks.target_probability"),
        (["--set", "checks.lateral_force.limit=-1"], "checks.lateral_force.limit"),
        (["--set", "bridge.n_spans=3"], "bridge.n_spans"),
    ],
)
def test_check_bad_input_exit_2_nothing_written(result_file, tmp_path, capsys, args, needle):
    out = tmp_path / "nothing"
    assert main(["check", str(result_file), *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()


def test_check_refuses_results_without_what_it_needs(small_case, tmp_path, capsys):
    """An MCM result has no spectral moments: the check names itself and why; a result
    without a train has no car or wheelset checks (the deck check alone runs)."""
    case = small_case.with_overrides(
        {"analysis.method": "mcm", "analysis.samples": 4, "analysis.n_modes": 20}
    )
    f = tmp_path / "mcm.nc"
    mcm_driver(case).to_netcdf(f)
    assert main(["check", str(f), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "check deck_acceleration needs the spectral moments" in err and "MCM" in err
    assert not (tmp_path / "x").exists()
    # without a train the seismic window lasts until the modulation decays (some 16 s); the
    # first half second is enough for which checks apply
    ds = pem_driver(
        small_case.with_overrides(
            {"train.cars": [], "analysis.n_frequencies": 6, "analysis.n_modes": 10,
             "analysis.t_end_s": 0.5}
        )
    )  # fmt: skip
    with pytest.raises(CaseError, match="comfort_vertical needs the car outputs"):
        run_checks(ds, small_case, ["deck_acceleration", "comfort_vertical"])
    assert run_checks(ds, small_case, ["deck_acceleration"])[0].passed


# ---- (d) the safety map --------------------------------------------------------------------
def test_intensity_scaling_equals_a_run_at_that_intensity(small_case):
    """Eq. 53 with Eq. 2: the seismic moments of a run at VIII equal those of the run at VI
    times S0(VIII)/S0(VI), so the checks agree; the track sources are untouched."""
    case = small_case.with_overrides(
        {"analysis.n_frequencies": 8, "analysis.n_modes": 20, "seismic.intensity": "VI"}
    )
    vi = pem_driver(case)
    viii = pem_driver(case.with_overrides({"seismic.intensity": "VIII"}))
    scaled = scale_source(vi, "seismic", intensity_scale("VIII", "VI"))
    for v in ("wheel_lateral_force_lambda2", "car_lateral_acceleration_variance"):
        np.testing.assert_allclose(scaled[v].values, viii[v].values, rtol=1e-9, atol=1e-30)
    np.testing.assert_allclose(
        scaled["wheel_lateral_force"], viii["wheel_lateral_force"], rtol=1e-9
    )
    a = run_check(scaled, case, "lateral_force")
    b = run_check(viii, case, "lateral_force")
    assert a.probability == pytest.approx(b.probability, rel=1e-9, abs=1e-300)


MAP_CASE = [
    "--set=bridge.n_spans=1",
    "--set=bridge.elements_per_span=4",
    '--set=analysis.rail_model="modal"',
    '--set=train.cars=["motor"]',
    "--set=analysis.n_modes=12",
    "--set=analysis.n_frequencies=6",
    "--set=analysis.dt_s=0.005",
    "--set=analysis.run_in_s=0",
    # one process: the suite runs one test process per core
    "--set=analysis.workers=1",
]


def test_safety_map_grid_resume_and_cost(tmp_path, capsys):
    """Two speeds × two intensities from two runs; the probabilities grow with the
    intensity; --resume reuses the runs (their files untouched); the output states the
    cost."""
    out = tmp_path / "map"
    args = ["safety-map", "--vary-speed", "150:250:100", "--intensities", "0,IX"]
    assert main([*args, "--out", str(out), "-q", *MAP_CASE]) == 0
    text = capsys.readouterr().out
    assert "2 PEM runs (one per speed) for 4 speed x intensity cells" in text
    grid = xr.open_dataset(out / "safety_map.nc")
    p = grid["failure_probability"].values
    assert p.shape == (3, 2, 2)
    assert np.all(np.diff(p, axis=2) >= -1e-12)  # more shaking, never safer
    assert np.any(p[:, :, 1] > p[:, :, 0])
    assert (out / "safety_map.csv").read_text().count("\n") == 1 + 3 * 2 * 2
    runs = sorted((out / "runs").glob("speed_kmh=*.nc"))
    stamp = [f.stat().st_mtime_ns for f in runs]
    assert len(runs) == 2
    assert main([*args, "--out", str(out), "-q", "--resume", *MAP_CASE]) == 0
    assert [f.stat().st_mtime_ns for f in runs] == stamp
    assert main([*args, "--out", str(out), "-q", *MAP_CASE]) == 2  # exists, no --resume


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--vary-speed", "300:200:50"], "empty"),
        (["--vary-speed", "200:1500:650"], "train.speed_kmh"),
        (["--vary-speed", "fast"], "--vary-speed"),
        (["--vary-speed", "200", "--intensities", "X"], "unknown intensity 'X'"),
        (["--vary-speed", "200", '--set=analysis.sources=["track"]'], "seismic source"),
        (["--vary-speed", "200", "--checks", "deck_acceleration"], "unknown check"),
    ],
)
def test_safety_map_bad_input(tmp_path, capsys, args, needle):
    out = tmp_path / "m"
    assert main(["safety-map", *args, "--out", str(out), *MAP_CASE]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err
    assert not out.exists()


def test_acceleration_means_are_the_self_weight_response(small_case):
    """The means the deck and comfort checks add (D-102) are those of a separate
    deterministic self-weight run (simulate, static start), bridge accelerations low-passed
    alike; units m s-2 on the element dimension."""
    from vbipem.solvers.drivers.deterministic import simulate

    case = small_case.with_overrides({"analysis.n_frequencies": 6, "analysis.n_modes": 20})
    system = build_system(case)
    pem = pem_driver(case, system=system)
    det = simulate(case, self_weight=True, system=system, static_start=True)
    for name, dim in (
        ("bridge_vertical_acceleration", "span"),
        ("car_vertical_acceleration", "car"),
        ("car_lateral_acceleration", "car"),
    ):
        m = pem[f"{name}_mean"]
        assert m.dims == ("time", dim) and m.attrs["units"] == "m s-2"
        ref = det[name].isel(run=0).transpose("time", dim).values
        np.testing.assert_allclose(m.values, ref, rtol=1e-8, atol=1e-9 * np.abs(ref).max())
    assert np.abs(pem["bridge_vertical_acceleration_mean"]).max() > 0.01

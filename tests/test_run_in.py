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
from tests._cli import cli

from vbipem.coupling.system import build_system
from vbipem.solvers.blocks.source_blocks import run_in_taper
from vbipem.solvers.drivers.mcm import mcm_driver
from vbipem.solvers.drivers.pem import pem_driver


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
    cold = pem_driver(track_case)
    warm = pem_driver(track_case.with_overrides({"analysis.run_in_s": 0.5}))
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
    pem = pem_driver(case, system=system)
    n = 400
    mcm = mcm_driver(
        case.with_overrides({"analysis.samples": n, "analysis.seed": 5}), system=system
    )
    tol = 4.0 / np.sqrt(2 * n) + 0.02
    for v in ["car_lateral_acceleration", "wheel_vertical_force", "bridge_vertical_acceleration"]:
        p = pem[v].max("time").values
        m = mcm[v].max("time").values
        np.testing.assert_allclose(m, p, rtol=tol)


def test_seismic_only_skips_the_run_in_exactly(small_case, monkeypatch):
    """The ground is at rest before t = 0, so a seismic-only run needs no run-in: skipping it
    must give the result of integrating the zero input over −T ≤ t < 0 (same system)."""
    from vbipem.solvers.blocks import source_blocks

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
    skipped = pem_driver(case, system=system)
    monkeypatch.setattr(source_blocks.SeismicPseudoBlock, "at_rest_before_zero", False)
    integrated = pem_driver(case, system=system)
    for v in ["bridge_lateral_acceleration", "car_lateral_acceleration", "wheel_lateral_force"]:
        assert float(skipped[v].max()) > 0.0
        np.testing.assert_allclose(skipped[v].values, integrated[v].values, rtol=1e-9, atol=0)


# ---- the run-in long enough for the train's slowest mode (decisions.md D-69 to D-71) --------

#: the outputs whose SD at t = 0 must be the stationary one of the train on the approach
STATIONARY_OUTPUTS = (
    "car_vertical_acceleration",
    "car_lateral_acceleration",
    "wheel_vertical_force",
    "wheel_lateral_force",
    "offload_factor",
)


def _slowest_decay_rate(params) -> float:
    """min ζω over the damped modes of body + bogies on held wheelsets, from the car's M, C,
    K by the quadratic eigenvalue problem (λ² M + λ C + K) x = 0 as a generalised one."""
    import scipy.linalg

    from vbipem.vehicle import build_car

    car = build_car(params)
    n = car.M_v.shape[0]
    eye, zero = np.eye(n), np.zeros((n, n))
    a = np.block([[zero, eye], [-car.K_vv, -car.C_vv]])
    b = np.block([[eye, zero], [zero, car.M_v]])
    lam = scipy.linalg.eigvals(a, b)
    return float(-lam.real.max())


def test_auto_run_in_is_sized_by_the_slowest_vehicle_mode(paper_case):
    from vbipem.config.analysis import AnalysisParams

    assert AnalysisParams.model_fields["run_in_s"].default == "auto"
    assert paper_case.analysis.run_in_s == "auto"
    sigma = min(_slowest_decay_rate(paper_case.vehicles[c]) for c in set(paper_case.train.cars))
    # the paper's cars: a lateral body mode at 0.55 Hz with ζω = 0.31 1/s is the slowest
    assert 0.2 < sigma < 0.4
    # the transient's SD e^{−σ(T − 1 s)} below 1 % of the stationary SD at t = 0
    expected = 1.0 + np.log(100.0) / sigma
    np.testing.assert_allclose(paper_case.run_in_s, expected, rtol=1e-9)
    # a number stays the user's choice; no train, nothing to run in
    assert paper_case.with_overrides({"analysis.run_in_s": 2.5}).run_in_s == 2.5
    # the "auto" left approach holds the train over the whole run-in
    short = paper_case.with_overrides({"analysis.run_in_s": 1.0})
    grow = paper_case.approach_lengths_m()[0] - short.approach_lengths_m()[0]
    np.testing.assert_allclose(grow, paper_case.train.speed_m_s * (expected - 1.0), rtol=1e-9)


def test_run_in_needs_an_approach_under_the_train(paper_case):
    from vbipem.errors import CaseError

    need = paper_case.approach_lengths_required()[0]
    with pytest.raises(CaseError, match="run_in_s") as exc:
        paper_case.with_overrides({"track.left_approach_m": need - 1.0})
    assert exc.value.key == "track.left_approach_m"


def test_taper_spans_the_first_second_of_a_long_run_in():
    T = 5.0
    ts = np.linspace(-T - 0.1, 0.1, 20001)
    w = np.array([run_in_taper(t, T) for t in ts])
    # smootherstep over −T ≤ t ≤ −T + 1 s, full input after it
    assert np.all(w[ts <= -T, 0] == 0.0) and np.all(w[ts >= -T + 1.0, 0] == 1.0)
    np.testing.assert_allclose(run_in_taper(-T + 0.5, T)[0], 0.5, rtol=1e-12)
    h = ts[1] - ts[0]
    np.testing.assert_allclose(np.gradient(w[:, 0], h)[10:-10], w[10:-10, 1], atol=2e-2)
    steps = np.abs(np.diff(w, axis=0)).max(axis=0) / np.abs(w).max(axis=0)
    assert steps.max() < 0.01, steps


@pytest.fixture(scope="module")
def approach_case(paper_case):
    """One motor car on two spans, the track source on the modal rail, a window of a few
    steps at t = 0 (the train at the first abutment) and a left approach long enough for a
    25 s run-in: one system for every run-in compared."""
    return paper_case.with_overrides(
        {
            "bridge.n_spans": 2,
            "train.cars": ["motor"],
            "bridge.elements_per_span": 8,
            "track.rail_elements_per_spacing": 1,
            "track.left_approach_m": 1700.0,
            "analysis.rail_model": "modal",
            "analysis.sources": ["track"],
            "analysis.n_modes": 40,
            "analysis.n_frequencies": 24,
            "analysis.dt_s": 0.005,
            "analysis.t_end_s": 0.05,
            "analysis.workers": 1,
        }
    )


def test_default_run_in_starts_the_window_in_the_stationary_state(approach_case):
    """At t = 0 the SDs of the default run-in are those of a 25 s run-in (the transient of
    the slowest mode, ζω = 0.31 1/s, down to 6e-4 of its start) within 1 %; a 1 s run-in
    leaves the car-body accelerations far below theirs."""
    from vbipem.config.analysis import AnalysisParams

    default = AnalysisParams.model_fields["run_in_s"].default
    system = build_system(approach_case.with_overrides({"analysis.run_in_s": 25.0}))
    sd = {}
    for run_in in (default, 25.0, 1.0):
        ds = pem_driver(approach_case.with_overrides({"analysis.run_in_s": run_in}), system=system)
        sd[run_in] = {v: ds[v].isel(time=0).values for v in STATIONARY_OUTPUTS}
        if run_in == default:
            assert ds.attrs["run_in_s"] == approach_case.run_in_s > 10.0
    for v in STATIONARY_OUTPUTS:
        ref = sd[25.0][v]
        assert np.all(ref > 0.0), v
        np.testing.assert_allclose(sd[default][v], ref, rtol=0.01, err_msg=v)
    # the former 1 s: the car body's vertical SD about 30 % low, the lateral about 11 %
    for v in ("car_vertical_acceleration", "car_lateral_acceleration"):
        assert np.all(sd[1.0][v] < 0.95 * sd[25.0][v]), v


def test_mcm_runs_the_same_run_in_as_pem(approach_case, monkeypatch):
    """PEM's pseudo-excitations and MCM's sampled profiles go through one engine and one
    kinematics: the steps integrated before t = 0 and the taper's run-in are the same."""
    from vbipem.solvers.columns import engine

    seen: list[tuple[int, list[float]]] = []
    real = engine.run_in_steps

    def spy(case, blocks, dt):
        k0 = real(case, blocks, dt)
        runs = [b.run_in for b in blocks if hasattr(b, "run_in")]
        runs += [s.run_in for b in blocks for s in getattr(b, "blocks", ()) if hasattr(s, "run_in")]
        seen.append((k0, runs))
        return k0

    monkeypatch.setattr(engine, "run_in_steps", spy)
    case = approach_case.with_overrides({"analysis.t_end_s": 0.01})
    system = build_system(case)
    pem_driver(case, system=system)
    pem_seen = list(seen)
    seen.clear()
    mcm_driver(case.with_overrides({"analysis.samples": 2, "analysis.seed": 1}), system=system)
    expected = round(case.run_in_s / case.analysis.dt_s)
    assert expected > 2000
    for k0, runs in [*pem_seen, *seen]:
        assert k0 == expected
        assert runs and all(r == case.run_in_s for r in runs)
    assert pem_seen and seen


@pytest.mark.parametrize("value", ["-1", "nan", "inf", "fast"])
def test_bad_run_in_is_refused_naming_the_key(value, tmp_path):
    r = cli("run", "--out", str(tmp_path / "x.nc"), "--set", f"analysis.run_in_s={value}")
    assert r.returncode == 2, r.stderr
    assert "analysis.run_in_s" in r.stderr and "Traceback" not in r.stderr
    assert not list(tmp_path.iterdir())


def test_case_keys_show_the_auto_default():
    r = cli("case", "keys")
    assert r.returncode == 0, r.stderr
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("analysis.run_in_s "))
    assert '"auto"' in line and "auto" in line.split('"auto"', 1)[1]

"""The seismic input as the train feels it: the approach ground at its own arrival time, the
direction of travel of the wave, and the window that starts before the wave reaches the
bridge (solvers.blocks.approach_ground, kinematics.analysis_start, decisions.md D-36)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from tests._cli import cli

import vbipem
from vbipem.config import load_case
from vbipem.kinematics import analysis_start, rail_kernel_reach_m, start_positions
from vbipem.solvers.blocks.source_blocks import make_seismic_block
from vbipem.solvers.drivers.deterministic import GroundHistories

V_APP, SPEED = 30.0, 20.0  # m/s: Doppler factors 1 ∓ V/V_app = 1/3 and 5/3


@pytest.fixture(scope="module")
def doppler_case(paper_case):
    """One motor car that stays on the left approach for the whole record, under a
    stationary lateral wave (modulation: a 0.05 s rise, no decay), paper triple (exactly
    harmonic on the plateau)."""
    return paper_case.with_overrides(
        {
            "bridge.n_spans": 1,
            "bridge.elements_per_span": 4,
            "analysis.rail_model": "modal",
            "train.cars": ["motor"],
            "train.speed_kmh": SPEED * 3.6,
            "train.front_position_m": -260.0,
            "analysis.n_modes": 20,
            "analysis.n_frequencies": 24,
            "analysis.dt_s": 0.005,
            "analysis.run_in_s": 0.0,
            "analysis.t_end_s": 12.0,
            "analysis.sources": ["seismic"],
            "seismic.v_app_m_s": V_APP,
            "seismic.ground_motion": "paper",
            "seismic.tb_s": 0.05,
            "seismic.tc_s": 1000.0,
            "analysis.workers": 1,  # one process: the suite runs one per core
        }
    )


def _doppler_sd(case, model) -> float:
    """Stationary SD of the car-body lateral acceleration from the vehicle's own matrices:
    wheelset l moves with the ground at its position, the first abutment's motion delayed by
    Δ_l(t) = σ (x_l0 + V t − x_a)/V_app; a ground harmonic e^{iω s} reaches it as
    e^{iω(κ t − c_l)}, κ = 1 − σ V/V_app, so the car responds at κω with the phases c_l:
    σ² = Σ_ω |P(ω)/ω²|² |Σ_l H_l(κω) e^{−iω c_l}|², H_l the body acceleration per unit lateral
    displacement of wheelset l (suspension forces only: the wheelsets follow the ground)."""
    tr, st = model.system.train, model.system.structure
    blk = make_seismic_block(case, st.x_supports, case.analysis.n_frequencies)
    sigma = 1.0 if case.seismic.propagation == "with_train" else -1.0
    kap = 1.0 - sigma * SPEED / V_APP
    om = blk.omega
    amp = blk.p[0] * np.exp(1j * om * (blk.start + blk.lags[0]))
    c_l = sigma * (tr.x_w0 - st.x_supports[0]) / V_APP + blk.start + blk.lags[0]
    ib = tr.body_lateral_v_index[0]
    total = 0.0
    for w, a in zip(om, amp, strict=True):
        big = kap * w
        z = -(big**2) * tr.M_v + 1j * big * tr.C_vv + tr.K_vv
        uw = np.zeros(tr.n_w, complex)
        uw[0::3] = -a / w**2 * np.exp(-1j * w * c_l)  # the lateral row of every wheelset
        uv = np.linalg.solve(z, -(1j * big * tr.C_vw + tr.K_vw) @ uw)
        total += abs(big**2 * uv[ib]) ** 2
    return math.sqrt(total)


@pytest.mark.parametrize(("propagation", "start"), [("with_train", 9.5), ("against_train", -6.0)])
def test_stationary_travelling_wave_is_doppler_shifted_at_the_wheels(
    doppler_case, propagation, start
):
    """The time-stepped coupled run (modal rail on fasteners, approach correction) against the
    closed form of a car whose wheelsets follow the travelling ground. With the wave, the car
    meets the ground frequencies stretched by 1/κ = 3; against it, compressed by 1/κ = 3/5:
    the two SDs differ about sevenfold, so a missing or wrong Doppler factor fails. The rest
    (the rail's compliance under the wheels, the start transient left after 12 s) stays
    within 2.5 %."""
    case = doppler_case.with_overrides(
        {"seismic.propagation": propagation, "seismic.start_s": start}
    )
    model = vbipem.build_model(case)
    ds = model.run_pem(case, progress=False)
    sd = float(ds["car_lateral_acceleration"].values[-1, 0])
    expected = _doppler_sd(case, model)
    assert sd == pytest.approx(expected, rel=0.025)


def test_window_starts_when_the_wave_catches_the_train(small_case):
    """With the wave travelling with the train, the farthest approach fastener wheelset l
    (left of the bridge) feels through the rail, R behind it, is reached at
    t_l* = (x_l0 − R − x_1)/(V_app − V), the rear wheelset first: the window begins there,
    rounded out to whole steps, and nothing the train feels moves before it."""
    case = small_case.with_overrides(
        {
            "analysis.sources": ["seismic"],
            "seismic.v_app_m_s": 150.0,
            "seismic.ground_motion": "paper",
        }
    )
    v = case.train.speed_m_s
    x0 = start_positions(case.train.front_position_m, case.wheelset_offsets_m())
    reach = rail_kernel_reach_m(case)[1]
    assert reach == pytest.approx(10.8)  # (ln 10⁵ + 2)/β in whole spacings, β = 1.34 /m
    lead = float(np.max((0.0 - x0 + reach) / (150.0 - v)))  # −min t_l*
    dt = case.analysis.dt_s
    t_first = analysis_start(case)
    assert t_first < 0.0
    assert -t_first == pytest.approx(math.ceil(lead / dt) * dt)
    ds = vbipem.run_pem(case, progress=False)
    assert float(ds.time[0]) == pytest.approx(t_first)
    assert np.any(np.isclose(ds.time.values, 0.0, atol=1e-12))  # t = 0 on the grid
    for name in ("car_lateral_acceleration", "wheel_lateral_force"):
        first = ds[name].values[0]
        assert np.all(first == 0.0), name
        assert float(ds[name].max()) > 0.0
    # against the train nothing moves before t = 0
    against = case.with_overrides({"seismic.propagation": "against_train"})
    assert analysis_start(against) == 0.0


def test_bridge_alone_mirrors_with_the_direction_of_travel(paper_case):
    """A bridge of equal spans is symmetric about its middle: the wave from the right gives
    span k what the wave from the left gives span N + 1 − k (lateral, no train)."""
    case = paper_case.with_overrides(
        {
            "bridge.n_spans": 3,
            "bridge.elements_per_span": 4,
            "analysis.rail_model": "modal",
            "train.cars": [],
            "analysis.n_modes": 30,
            "analysis.n_frequencies": 24,
            "analysis.dt_s": 0.01,
            "analysis.sources": ["seismic"],
            "seismic.v_app_m_s": 200.0,
            "seismic.ground_motion": "paper",
        }
    )
    a = vbipem.run_pem(case, progress=False)
    b = vbipem.run_pem(
        case.with_overrides({"seismic.propagation": "against_train"}), progress=False
    )
    for name in ("bridge_lateral_acceleration", "bridge_lateral_displacement"):
        x, y = a[name].values, b[name].values[:, ::-1]
        assert np.max(np.abs(x - y)) <= 1e-9 * np.max(np.abs(x)), name
        # and the direction matters: span 1 is not span 3
        assert np.max(np.abs(x[:, 0] - x[:, -1])) > 0.01 * np.max(np.abs(x))


def test_histories_off_the_grid_interpolate_consistently():
    """MCM reads the approach ground between grid points: cubic Hermite from (u, u̇) and
    (u̇, ü) is fourth-order accurate; for u = sin(ω t) at ω dt = 0.1 the error is far below
    1e-5 of the amplitude, and zero before the grid."""
    dt, w = 0.01, 10.0
    t = np.arange(200) * dt
    u = np.sin(w * t)[None, :, None]
    ud = (w * np.cos(w * t))[None, :, None]
    udd = (-(w**2) * np.sin(w * t))[None, :, None]
    gh = GroundHistories(dt, u, ud, udd)
    ts = np.array([0.1234, 1.0, 1.5555, -0.5])
    d, v, a = gh.ground_at(ts, np.zeros(4, dtype=np.intp))
    on = ts >= 0
    assert np.allclose(d[on, 0], np.sin(w * ts[on]), atol=1e-5)
    assert np.allclose(v[on, 0], w * np.cos(w * ts[on]), atol=1e-4 * w)
    assert np.allclose(a[on, 0], -(w**2) * np.sin(w * ts[on]), atol=2e-3 * w**2)
    assert np.all(d[~on] == 0.0) and np.all(a[~on] == 0.0)
    with pytest.raises(ValueError, match="end"):
        gh.ground_at(np.array([3.0]), np.zeros(1, dtype=np.intp))


# slow: PEM against MCM on the travelling approach ground stays in the default suite through
# tests/test_pem_mcm_travelling_wave.py (a wave with the train); this one is the wave against
# the train over a long stationary record
@pytest.mark.slow
def test_pem_and_mcm_agree_on_the_travelling_approach(doppler_case):
    """MCM draws the abutment's motion and shifts it along the approach by interpolation;
    PEM shifts each harmonic exactly. Averaged over the last 4 s of the stationary record
    (about 2 independent correlation times a second), 300 samples agree with PEM within
    4 standard errors of the SD (1/√(2N) each, Kendall & Stuart §10.8)."""
    case = doppler_case.with_overrides(
        {"seismic.propagation": "against_train", "analysis.samples": 300, "analysis.seed": 3}
    )
    model = vbipem.build_model(case)
    p = model.run_pem(case, progress=False)["car_lateral_acceleration"].values[:, 0]
    m = model.run_mcm(case, progress=False)["car_lateral_acceleration"].values[:, 0]
    late = slice(-800, None)
    ratio = np.sqrt(np.mean(m[late] ** 2) / np.mean(p[late] ** 2))
    assert abs(ratio - 1.0) < 4 / math.sqrt(2 * 300), ratio


def test_a_wave_slower_than_the_train_with_it_is_refused(tmp_path):
    sets = ["--set", "seismic.v_app_m_s=50", "--set", "train.speed_kmh=300"]
    r = cli("case", "show", *sets, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert "seismic.v_app_m_s" in r.stderr and "Traceback" not in r.stderr
    ok = load_case("paper").with_overrides(
        {
            "seismic.v_app_m_s": 50.0,
            "train.speed_kmh": 300.0,
            "seismic.propagation": "against_train",
        }
    )
    assert ok.seismic.propagation == "against_train"
    assert list(tmp_path.iterdir()) == []


def test_direction_is_a_sweep_key_and_a_wrong_one_is_refused(tmp_path):
    """`vbipem sweep --vary seismic.propagation=…` runs both directions (one file each, the
    direction in the stored case); an unknown direction is exit 2 naming the key."""
    import xarray as xr

    tiny = [
        "--set", "bridge.n_spans=1", "--set", "bridge.elements_per_span=4",
        "--set", 'analysis.rail_model="modal"',
        "--set", 'train.cars=["motor"]', "--set", "analysis.n_modes=10",
        "--set", "analysis.n_frequencies=4", "--set", "analysis.dt_s=0.005",
        "--set", "analysis.run_in_s=0", "--set", 'analysis.sources=["seismic"]',
        "--set", "seismic.v_app_m_s=500", "--set", "analysis.workers=1",
    ]  # fmt: skip
    bad = cli("case", "show", "--set", 'seismic.propagation="sideways"', cwd=tmp_path)
    assert bad.returncode == 2 and "seismic.propagation" in bad.stderr, bad.stderr
    out = tmp_path / "s"
    vary = ["--vary", "seismic.propagation=with_train,against_train"]
    r = cli("sweep", *tiny, *vary, "--out", str(out), "-q", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    files = sorted(out.glob("propagation=*.nc"))
    assert len(files) == 2
    starts = {}
    for f in files:
        with xr.open_dataset(f) as ds:
            toml = ds.attrs["case_toml"]
            starts["with" if 'propagation = "with_train"' in toml else "against"] = float(
                ds.time[0]
            )
    assert starts["with"] < 0.0 == starts["against"]  # the wave with the train starts early

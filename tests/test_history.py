"""``vbipem history``: a recorded accelerogram through the coupled model.

The cross-check: the Monte-Carlo engine's own path for one sample (``simulate_sample``:
the sample's ground motion at every support and its irregularity, through the engine) and
the history given that sample's ground acceleration at the first support as its "record"
(and the same seed, hence the same irregularity) must agree to round-off. They share the
integrator, not the ground motion: MCM synthesizes every support's motion from the
coherency model's pseudo vectors and corrects each row's baseline itself; the history
copies one record to every support at its wave-passage arrival and integrates and
corrects it on its own (decisions.md D-140). The sample's record is made to end at rest
(the modulation's tail after the record's end below 1e-30 instead of 1e-6) so that the
two describe the same finite motion; a one-step delay of the record must then show.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
from tests._records import synthetic_record, write_at2, write_columns

import vbipem
import vbipem.excitation.samples as samples
from vbipem.cli import main
from vbipem.errors import CaseError
from vbipem.excitation.record import Record
from vbipem.response.outputs import OUTPUTS, SD_VARIABLES
from vbipem.solvers.columns.engine import time_grid
from vbipem.solvers.drivers.history import history_driver, support_arrivals
from vbipem.solvers.drivers.mcm import sample_block, sample_rngs

DT = 0.005
#: a short, quickly decaying modulation: the whole sample fits a 2.2 s window
TB, TC, C = 0.2, 0.5, 40.0
SEED = 3


@pytest.fixture(scope="module")
def fast_case(small_case):
    """The reduced coupled case: one motor car on two spans, modal rail, one process."""
    return small_case.with_overrides(
        {
            "analysis.n_modes": 20,
            "analysis.workers": 1,
            "analysis.rail_model": "modal",
            "seismic.v_app_m_s": 480.0,  # 50 ms per span: 10 steps
            "seismic.intensity": "VII",
            "analysis.seed": SEED,
        }
    )


@pytest.fixture(scope="module")
def crosscheck(fast_case):
    """(case, model, MCM sample 0, its record, the history)."""
    mp = pytest.MonkeyPatch()
    mp.setattr(samples, "RECORD_END_MODULATION", 1e-30)
    try:
        k_end = math.ceil((TC + math.log(1e30) / C) / DT - 1e-9)
        case = fast_case.with_overrides(
            {"seismic.tb_s": TB, "seismic.tc_s": TC, "seismic.c": C, "analysis.t_end_s": k_end * DT}
        )
        model = vbipem.build_model(case, progress=False)
        ref = model.simulate_sample(case, seed=SEED, sample=0)
        times = time_grid(model.system)
        blk = sample_block(case, model.system, times, sample_rngs(SEED, 1))
        ground = next(b for b in blk.blocks if b.drives_ground)
        k0 = round(-times[0] / DT)  # t = 0: the wave reaches support 1
        acc = ground.acc[0, k0 : k0 + k_end + 1, 0]
    finally:
        mp.undo()
    rec = Record(acc, DT)
    hist = history_driver(case, rec, system=model.system)
    return case, model, ref, rec, hist


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300))


def test_history_is_the_mcm_sample_path_to_round_off(crosscheck):
    """Every output of the history equals MCM's path of the same sample to 1e-10 of its
    peak (observed ≤ 1.2e-12: the rows of MCM's sample are FFT evaluations of the lagged
    series, the history's exact copies); a record one step late differs by > 1 %."""
    case, model, ref, rec, hist = crosscheck
    assert hist.attrs["sources"] == "seismic,track" and hist.attrs["seed"] == SEED
    np.testing.assert_array_equal(hist["time"].values, ref["time"].values)
    compared = 0
    for name in OUTPUTS:
        r = ref[name].values
        if r.size and np.max(np.abs(r)) > 0:
            assert _rel(hist[name].values, r) < 1e-10, name
            compared += 1
    assert compared >= 12
    late = history_driver(case, Record(rec.acc, DT, t0=DT), system=model.system)
    for name in ("bridge_lateral_acceleration", "car_lateral_acceleration"):
        assert _rel(late[name].values, ref[name].values) > 1e-2, name


def test_history_result_schema_and_safety_peaks(crosscheck):
    """Values under the SD variables' names (statistic "value", the outputs' units), the
    offload factor as the larger unloading of the two wheels over P̄, and the peaks as the
    maxima over the window of the indices."""
    _, _, _, rec, ds = crosscheck
    assert ds.attrs["method"] == "history" and ds.attrs["intensity"] == "record"
    for name in SD_VARIABLES:
        assert ds[name].attrs["statistic"] == "value", name
        assert ds[name].dims[0] == "time"
        if name in OUTPUTS:
            assert ds[name].attrs["units"] == OUTPUTS[name][1]
    pbar = ds["static_wheel_load"].values
    unload = np.maximum(-ds["wheel_left_load"].values, -ds["wheel_right_load"].values) / pbar
    np.testing.assert_allclose(ds["offload_factor"].values, unload, rtol=1e-15)
    np.testing.assert_allclose(ds["offload_factor_peak"].values, unload.max(axis=0))
    q = np.abs(ds["wheel_lateral_force"].values)
    np.testing.assert_allclose(ds["lateral_force_peak"].values, q.max(axis=0))
    np.testing.assert_allclose(ds["derailment_quotient_peak"].values, (q / pbar).max(axis=0))
    k = np.argmax(q, axis=0)
    np.testing.assert_allclose(ds["lateral_force_peak_time"].values, ds["time"].values[k])
    assert ds.attrs["record_npts"] == rec.n and ds.attrs["record_dt_s"] == DT


def test_without_a_train_the_window_ends_with_the_record(fast_case):
    """train.cars = [] and no analysis.t_end_s: the window runs to the record's end at the
    first support (seismic.start_s + its last sample); with the train's window a short
    record is refused before anything is built."""
    rec = Record(synthetic_record(1, 0.01, 101, 0.5), 0.01)
    bare = fast_case.with_overrides({"train.cars": [], "bridge.n_spans": 1})
    ds = history_driver(bare, rec)
    assert ds["time"].values[-1] == pytest.approx(1.0, abs=1e-12)
    assert ds.sizes["wheelset"] == 0 and ds.attrs["sources"] == "seismic"
    with pytest.raises(CaseError, match=r"lasts 1 s.*before the analysis window ends") as exc:
        history_driver(fast_case, rec)
    assert exc.value.key == "record"


def test_what_one_record_cannot_drive_is_refused(fast_case):
    rec = Record(np.ones(50), 0.005)
    for key, value in (
        ("seismic.direction", "lateral+vertical"),
        ("seismic.intensity", "0"),
        ("analysis.sources", ["track"]),
        ("seismic.coherency", "luco_wong_1986"),
    ):
        with pytest.raises(CaseError) as exc:
            history_driver(fast_case.with_overrides({key: value}), rec)
        assert exc.value.key == key
    coarse = Record(np.ones(50), 0.02)  # π/0.02 = 157 rad/s < the band's 100π
    with pytest.raises(CaseError, match="resolves frequencies up to") as exc:
        history_driver(fast_case, coarse)
    assert exc.value.key == "record"


# ---- the command line ----------------------------------------------------------------------
BARE = [
    "--set",
    "train.cars=[]",
    "--set",
    "bridge.n_spans=1",
    "--set",
    "analysis.n_modes=20",
    "--set",
    "analysis.dt_s=0.005",
    "--set",
    "analysis.workers=1",
    "--set",
    'analysis.rail_model="modal"',
    "--set",
    "bridge.elements_per_span=8",
    "--set",
    "track.rail_elements_per_spacing=1",
    "--vapp",
    "500",
    "--sources",
    "seismic",
]


def _nothing_written(folder) -> bool:
    return not any(p.suffix == ".nc" or p.name.endswith(".lock") for p in folder.iterdir())


@pytest.mark.parametrize(
    ("edit", "extra", "needle"),
    [
        ("bad_line", [], "line 6: cannot read '1.0.0'"),
        (None, ["--units", "furlong/s2"], "units = 'furlong/s2'"),
        (None, ["--scale", "x"], "--scale 'x'"),
        ("coarse", [], "resolves frequencies up to"),
        (None, ["--set", "analysis.t_end_s=9.0"], "before the analysis window ends"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, edit, extra, needle):
    acc = synthetic_record(2, 0.01, 301, 0.05)
    path = write_at2(tmp_path / "rec.AT2", acc, 0.01)
    if edit == "bad_line":
        lines = path.read_text().splitlines()
        lines[5] = "  1.0.0 " + lines[5]
        path.write_text("\n".join(lines))
    if edit == "coarse":
        path = write_at2(tmp_path / "rec.AT2", acc[::2], 0.02)
    out = tmp_path / "h.nc"
    code = main(["history", "--record", str(path), *BARE, *extra, "--out", str(out), "-q"])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert needle in err and "Traceback" not in err and len(err.splitlines()) == 1
    assert _nothing_written(tmp_path)


def test_command_writes_values_and_keeps_an_existing_file(tmp_path, capsys):
    t = np.arange(201) * 0.005
    path = write_columns(tmp_path / "rec.txt", t, synthetic_record(4, 0.005, 201, 0.5))
    out = tmp_path / "h.nc"
    args = ["history", "--record", str(path), "--units", "m/s2", "--scale", "2", *BARE]
    assert main([*args, "--out", str(out), "-q"]) == 0
    with xr.open_dataset(out) as ds:
        assert ds.attrs["method"] == "history" and ds.attrs["record_scale"] == 2.0
        assert ds["bridge_lateral_acceleration"].attrs["statistic"] == "value"
        assert float(ds["time"][-1]) == pytest.approx(1.0)
        peak = float(np.abs(ds["bridge_lateral_displacement"]).max())
    assert peak > 0
    capsys.readouterr()
    assert main([*args, "--out", str(out), "-q"]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert main([*args, "--out", str(out), "-q", "--overwrite"]) == 0


def test_arrivals_follow_the_wave_path(fast_case):
    """With the train the wave reaches support j at start + x_j / V_app, against it at
    start + (x_N − x_j) / V_app (decisions.md D-36); V_app = ∞ moves all at once."""
    x = np.array([0.0, 24.0, 48.0])
    base = fast_case.with_overrides({"seismic.start_s": 0.3})
    np.testing.assert_allclose(support_arrivals(base, x), 0.3 + x / 480.0, rtol=1e-15)
    against = base.with_overrides({"seismic.propagation": "against_train"})
    np.testing.assert_allclose(support_arrivals(against, x), 0.3 + (48.0 - x) / 480.0)
    uniform = base.with_overrides({"seismic.v_app_m_s": float("inf")})
    np.testing.assert_array_equal(support_arrivals(uniform, x), [0.3, 0.3, 0.3])


def test_a_vertical_record_moves_the_bridge_vertically_only(fast_case):
    """seismic.direction = "vertical": the record drives the supports' vertical DOF; the
    lateral outputs stay zero (to round-off), and under uniform motion the bridge follows
    the ground quasi-statically (a 0.5 Hz record far below the span's first vertical mode:
    the midpoint within 1 % of the ground's displacement)."""
    t = np.arange(0.0, 6.0, 0.005)
    acc = 0.3 * np.sin(2 * np.pi * 0.5 * t) * np.sin(np.pi * t / t[-1]) ** 2
    rec = Record(acc, 0.005)
    case = fast_case.with_overrides(
        {
            "train.cars": [],
            "bridge.n_spans": 1,
            "analysis.sources": ["seismic"],
            "seismic.direction": "vertical",
            "seismic.v_app_m_s": float("inf"),
        }
    )
    ds = history_driver(case, rec)
    d = ds["bridge_vertical_displacement"].values[:, 0]
    # round-off couples the two planes (the sections are symmetric)
    assert np.max(np.abs(ds["bridge_lateral_displacement"].values)) < 1e-12 * np.max(np.abs(d))
    from vbipem.excitation.record import record_support_motion

    ground = record_support_motion(rec, [0.0], ds["time"].values)[0][0]
    assert np.max(np.abs(ground)) > 1e-3
    assert _rel(d, ground) < 1e-2

"""The time each car and wheelset is on the bridge and the SD maxima over it: entry and exit
times from x = x_w0 + V t, checked by hand; maxima against masks built by hand; NaN for an
element that a short record never sees on the bridge; compare and plot show both maxima."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
import xarray as xr

import vbipem
from vbipem.io import read_dataset, write_dataset
from vbipem.response.on_bridge import (
    ON_BRIDGE_STATISTIC,
    bridge_entry_exit_times,
    car_entry_exit_times,
    on_bridge_maxima,
)
from vbipem.response.outputs import ON_BRIDGE_OUTPUTS, OUTPUTS
from vbipem.solvers.drivers.pem import pem_driver

#: the car and wheelset outputs of a result, by name → (dimension, units), by hand
EXPECTED_OUTPUTS = {
    "car_lateral_acceleration": ("car", "m s-2"),
    "car_vertical_acceleration": ("car", "m s-2"),
    "wheel_lateral_force": ("wheelset", "N"),
    "wheel_vertical_force": ("wheelset", "N"),
    "wheel_left_load": ("wheelset", "N"),
    "wheel_right_load": ("wheelset", "N"),
    "offload_factor": ("wheelset", "1"),
}

FRONT_M = -6.0  # the front wheelset starts on the left approach: every entry time is > 0


@pytest.fixture(scope="module")
def tiny(paper_case):
    """One 32 m span, a motor and a trailer car, the train starting 6 m before the bridge."""
    return paper_case.with_overrides(
        {
            "bridge.n_spans": 1,
            "bridge.elements_per_span": 4,
            "analysis.rail_model": "modal",
            "train.cars": ["motor", "trailer"],
            "train.front_position_m": FRONT_M,
            "analysis.n_modes": 20,
            "analysis.n_frequencies": 6,
            "analysis.dt_s": 0.004,
            "analysis.run_in_s": 0.0,
        }
    )


@pytest.fixture(scope="module")
def pem(tiny):
    return pem_driver(tiny)


@pytest.fixture(scope="module")
def short(tiny):
    """The same train, the record cut short before the second car reaches the bridge."""
    return pem_driver(tiny.with_overrides({"analysis.t_end_s": 0.3}))


def by_hand_times(case) -> tuple[np.ndarray, np.ndarray]:
    """(x_first_support − x_w0)/V and (x_last_support − x_w0)/V from the case's numbers:
    supports at 0 and n_spans · span, x_w0 the front position plus the offsets of each car's
    four wheelsets (±half bogie spacing ± half wheelbase about its centre, cars 25 m apart)."""
    v = case.train.speed_kmh / 3.6
    x_last = case.bridge.n_spans * case.bridge.span_m
    x0 = [
        -i * case.train.car_spacing_m
        + sb * case.vehicles[name].half_bogie_spacing_m
        + sw * case.vehicles[name].half_wheelbase_m
        for i, name in enumerate(case.train.cars)
        for sb in (1.0, -1.0)
        for sw in (1.0, -1.0)
    ]
    x_w0 = case.train.front_position_m + np.asarray(x0) - x0[0]
    return (0.0 - x_w0) / v, (x_last - x_w0) / v


def by_hand_max(ds: xr.Dataset, name: str) -> np.ndarray:
    dim = EXPECTED_OUTPUTS[name][0]
    if name in ds:
        sd = ds[name].transpose("time", dim).values
    else:  # the per-wheel loads: SD from the per-source variances
        sd = np.sqrt(ds[f"{name}_variance"].sum("source").transpose("time", dim).values)
    t = ds["time"].values
    out = []
    for j in range(sd.shape[1]):
        t_in = float(ds[f"{dim}_bridge_entry_time"].values[j])
        t_out = float(ds[f"{dim}_bridge_exit_time"].values[j])
        inside = [sd[k, j] for k in range(t.size) if t_in <= t[k] <= t_out]
        out.append(max(inside) if inside else math.nan)
    return np.asarray(out)


def test_every_car_and_wheelset_output_has_an_on_bridge_maximum():
    assert set(ON_BRIDGE_OUTPUTS) == set(EXPECTED_OUTPUTS)
    for name, (dim, units) in EXPECTED_OUTPUTS.items():
        if name in OUTPUTS:
            assert OUTPUTS[name][:2] == (dim, units)


def test_entry_and_exit_times_follow_the_motion(tiny, pem):
    entry, exit_ = by_hand_times(tiny)
    np.testing.assert_allclose(pem["wheelset_bridge_entry_time"].values, entry, rtol=1e-12)
    np.testing.assert_allclose(pem["wheelset_bridge_exit_time"].values, exit_, rtol=1e-12)
    assert entry[0] == pytest.approx(-FRONT_M / (tiny.train.speed_kmh / 3.6))
    # a car: from its first wheelset reaching the first support to its last one passing the
    # last support (decisions.md D-35)
    np.testing.assert_allclose(pem["car_bridge_entry_time"].values, entry[[0, 4]], rtol=1e-12)
    np.testing.assert_allclose(pem["car_bridge_exit_time"].values, exit_[[3, 7]], rtol=1e-12)
    for name in ("wheelset_bridge_entry_time", "car_bridge_exit_time"):
        assert pem[name].attrs["units"] == "s"


@pytest.mark.parametrize("name", sorted(EXPECTED_OUTPUTS))
def test_on_bridge_maximum_is_the_max_over_the_masked_record(pem, name):
    got = pem[f"{name}_max_on_bridge"]
    dim, units = EXPECTED_OUTPUTS[name]
    assert got.dims == (dim,)
    np.testing.assert_array_equal(got.values, by_hand_max(pem, name))
    assert np.all(np.isfinite(got.values))  # the default record sees every element pass
    whole = (
        pem[name].max("time")
        if name in pem
        else np.sqrt(pem[f"{name}_variance"].sum("source")).max("time")
    )
    assert np.all(got.values <= whole.values)
    # the approach is not the bridge: for the front car, the record holds samples before it
    # enters, and the on-bridge maximum ignores them
    assert float(pem["time"][0]) < float(pem[f"{dim}_bridge_entry_time"][0])
    a = got.attrs
    assert a["units"] == units
    assert a["statistic"] == ON_BRIDGE_STATISTIC
    assert a["long_name"].startswith(
        "maximum over the time on the bridge of the standard deviation of "
    )


def test_short_record_gives_nan_for_elements_never_on_the_bridge(short):
    t_end = float(short["time"][-1])
    assert t_end == pytest.approx(0.3)
    entry = short["wheelset_bridge_entry_time"].values
    on = entry <= t_end
    assert on[:4].any() and not on[4:].any()  # the trailer car never reaches the bridge
    for name, (dim, _) in EXPECTED_OUTPUTS.items():
        got = short[f"{name}_max_on_bridge"].values
        mask = on if dim == "wheelset" else np.array([on[:4].any(), on[4:].any()])
        assert np.all(np.isnan(got[~mask])), name
        assert np.all(np.isfinite(got[mask])), name
        np.testing.assert_array_equal(got, by_hand_max(short, name))


def test_nan_survives_the_file(short, tmp_path):
    back = read_dataset(write_dataset(short, tmp_path / "short.nc"))
    for name in EXPECTED_OUTPUTS:
        v = f"{name}_max_on_bridge"
        np.testing.assert_array_equal(back[v].values, short[v].values)
        assert back[v].attrs["long_name"] == short[v].attrs["long_name"]


def test_maxima_use_the_time_coordinate_not_a_start_at_zero(pem):
    """A time axis that begins before t = 0: the same samples, the axis shifted by −0.1 s,
    give maxima over the samples whose (shifted) times lie within entry … exit."""
    shifted = pem.assign_coords(time=pem["time"].values - 0.1)
    got = on_bridge_maxima(shifted)
    for name in EXPECTED_OUTPUTS:
        np.testing.assert_array_equal(
            got[f"{name}_max_on_bridge"].values, by_hand_max(shifted, name)
        )
    # the shift moves the window over the samples: the front car's maximum changes
    assert not np.array_equal(
        got["car_lateral_acceleration_max_on_bridge"].values,
        pem["car_lateral_acceleration_max_on_bridge"].values,
    )


def test_mcm_result_has_the_same_on_bridge_variables(tiny):
    ds = vbipem.run_mcm(tiny, samples=2, seed=3, progress=False)
    for name in EXPECTED_OUTPUTS:
        np.testing.assert_array_equal(ds[f"{name}_max_on_bridge"].values, by_hand_max(ds, name))


def test_entry_exit_times_at_rest_and_backwards():
    entry, exit_ = bridge_entry_exit_times([-1.0, 5.0], 0.0, 0.0, 10.0)
    assert np.isnan(entry[0]) and np.isnan(exit_[0])
    assert entry[1] == -np.inf and exit_[1] == np.inf
    entry, exit_ = bridge_entry_exit_times([12.0], -2.0, 0.0, 10.0)  # running towards x = 0
    assert entry[0] == pytest.approx(1.0) and exit_[0] == pytest.approx(6.0)
    # a car with one wheelset never on the bridge keeps the others' interval; none: NaN
    e, x = car_entry_exit_times(
        np.array([np.nan, 1.0, 2.0, np.nan]),
        np.array([np.nan, 3.0, 4.0, np.nan]),
        np.array([0, 0, 0, 1]),
        2,
    )
    np.testing.assert_array_equal(e, [1.0, np.nan])
    np.testing.assert_array_equal(x, [4.0, np.nan])


def test_combined_sources_keep_the_on_bridge_maxima(pem):
    from vbipem.studies.combine import combine_sources

    comb = combine_sources([(pem, list(pem["source"].values), 1.0)], {})
    for name in EXPECTED_OUTPUTS:
        v = f"{name}_max_on_bridge"
        np.testing.assert_allclose(comb[v].values, pem[v].values, rtol=1e-12)


def test_compare_table_gives_both_maxima(pem, short, tmp_path):
    from vbipem.compare import differences, report, write_csv

    diffs = {d.variable: d for d in differences(short, pem)}
    d = diffs["car_lateral_acceleration"]
    j = d.element
    assert d.max_b == pytest.approx(float(pem["car_lateral_acceleration"].sel(car=j).max()))
    assert d.bridge_max_b == float(pem["car_lateral_acceleration_max_on_bridge"].sel(car=j))
    want_a = float(short["car_lateral_acceleration_max_on_bridge"].sel(car=j))
    assert d.bridge_max_a == want_a or (math.isnan(d.bridge_max_a) and math.isnan(want_a))
    assert math.isnan(diffs["bridge_lateral_acceleration"].bridge_max_b)
    text = report(list(diffs.values()), "short", "full")
    assert "bridge A" in text and "bridge B" in text
    row = next(ln for ln in text.splitlines() if ln.startswith("offload_factor"))
    assert f"{diffs['offload_factor'].bridge_max_b:.4g}" in row
    write_csv(list(diffs.values()), tmp_path / "c.csv")
    rows = list(csv.DictReader((tmp_path / "c.csv").open()))
    r = next(r for r in rows if r["variable"] == "wheel_lateral_force")
    assert float(r["bridge_max_b"]) == pytest.approx(diffs["wheel_lateral_force"].bridge_max_b)


def test_time_curves_shade_the_time_on_the_bridge_and_give_both_maxima(pem, short):
    from matplotlib.patches import Rectangle

    from vbipem.plots import sd_curves, study_time_curves

    fig = sd_curves([pem], ["full"], "wheel_lateral_force", 5)
    ax = fig.axes[0]
    (band,) = [p for p in ax.patches if isinstance(p, Rectangle)]
    x0, x1 = band.get_x(), band.get_x() + band.get_width()
    assert x0 == pytest.approx(float(pem["wheelset_bridge_entry_time"].sel(wheelset=5)))
    assert x1 == pytest.approx(float(pem["wheelset_bridge_exit_time"].sel(wheelset=5)))
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    whole = float(pem["wheel_lateral_force"].sel(wheelset=5).max())
    on = float(pem["wheel_lateral_force_max_on_bridge"].sel(wheelset=5))
    assert texts[0] == f"full\nmax {whole:.3g}, on bridge {on:.3g} N"
    assert texts[1] == "wheelset 5 on the bridge"
    # a bridge output has no band; an element never on the bridge in the record says "–"
    assert not sd_curves([pem], ["x"], "bridge_lateral_acceleration", 1).axes[0].patches
    fig = sd_curves([short], ["short"], "car_vertical_acceleration", 2)
    assert not fig.axes[0].patches
    assert "on bridge –" in fig.axes[0].get_legend().get_texts()[0].get_text()
    # two results, different intervals within the record: dashed lines at each one's ends
    fig = study_time_curves([pem, short], ["full", "short"], element={"car": 1, "wheelset": 1})
    car_panel = fig.axes[1]
    assert not car_panel.patches
    marks = sorted(ln.get_xdata()[0] for ln in car_panel.get_lines() if ln.get_linestyle() == "--")
    t_in, t_out = (float(pem[f"car_bridge_{e}_time"].sel(car=1)) for e in ("entry", "exit"))
    assert marks == pytest.approx(sorted([t_in, t_out, t_in, float(short["time"][-1])]))
    texts = [t.get_text() for t in car_panel.get_legend().get_texts()]
    assert texts[0].startswith("full\nmax ") and texts[1].startswith("short\nmax ")
    assert texts[2] == "car 1 on the bridge (between dashed lines)"
    # a dimensionless output: no unit after the maxima
    offload = [t.get_text() for t in fig.axes[3].get_legend().get_texts()]
    assert offload[0].startswith("full\nmax ") and not offload[0].endswith("–")

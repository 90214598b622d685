"""Figures: produced for a tiny result set and for small datasets built by hand, with the
titles, elements, axes and labels checked on the matplotlib objects."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from vbipem.cli import main
from vbipem.errors import CaseError
from vbipem.io import write_dataset
from vbipem.plots import (
    exceedance_probabilities,
    max_profiles,
    pick_element,
    plot_result,
    probability_axis,
    sd_curves,
    study_time_curves,
)
from vbipem.solvers.drivers.pem import pem_driver


@pytest.fixture(scope="module")
def results(paper_case, tmp_path_factory):
    case = paper_case.with_overrides(
        {
            "bridge.n_spans": 2,
            "bridge.elements_per_span": 4,
            "analysis.rail_model": "modal",
            "train.cars": ["motor"],
            "analysis.n_modes": 20,
            "analysis.n_frequencies": 6,
            "analysis.dt_s": 0.01,
            # start at rest: what is tested here does not depend on the run-in, whose
            # auto length (16 s) would be 13 times the window; tests/test_run_in.py tests it
            "analysis.run_in_s": 0.0,
            "analysis.workers": 1,  # one process: the suite runs one per core
        }
    )
    a = pem_driver(case)
    b = pem_driver(case.with_overrides({"seismic.intensity": "VII"}))
    d = tmp_path_factory.mktemp("res")
    write_dataset(a, d / "VI.nc")
    write_dataset(b, d / "VII.nc")
    return a, b, d


def test_max_profiles_axes(results):
    a, b, _ = results
    fig = max_profiles([a, b], ["VI", "VII"])
    axes = fig.axes
    assert len(axes) == 6
    assert axes[0].get_xlabel() == "span number"
    assert "m s$^{-2}$" in axes[0].get_ylabel()
    assert axes[2].get_xlabel() == "car number"
    assert axes[4].get_xlabel() == "wheelset number" and "(N)" in axes[4].get_ylabel()
    assert [t.get_text() for t in axes[0].get_legend().get_texts()] == ["VI", "VII"]
    assert len(axes[0].get_lines()) == 2
    for ax in axes:  # element numbers are whole: no tick at span 1.5
        ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
        assert all(float(t).is_integer() for t in ticks), ticks


def test_many_curves_share_one_legend_in_order(results):
    """A 32-point study: one figure legend with every label in order, curves along a colormap
    (distinct colours), no per-panel legend; the exceedance figure does the same."""
    from vbipem.plots import MANY_CURVES, exceedance_probabilities

    a, b, _ = results
    n = 3 * MANY_CURVES + 2
    labels = [f"{110 + 10 * i} km/h" for i in range(n)]
    for fig in (
        max_profiles([a, b] * (n // 2), labels),
        exceedance_probabilities([a, b] * (n // 2), labels),
    ):
        assert fig.axes[0].get_legend() is None
        (legend,) = fig.legends
        assert [t.get_text() for t in legend.get_texts()] == labels
        colors = {tuple(line.get_color()) for line in fig.axes[0].get_lines()}
        assert len(colors) == n


def test_sd_curves_and_time_curves(results):
    a, b, _ = results
    fig = sd_curves([a, b], ["A", "B"], "bridge_lateral_acceleration", 2)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "time (s)" and "span 2 (selected)" in ax.get_title()
    assert len(ax.get_lines()) == 2
    fig2 = study_time_curves([a, b], ["A", "B"])
    peak = np.maximum(
        a["bridge_lateral_acceleration"].max("time"), b["bridge_lateral_acceleration"].max("time")
    )
    span = int(peak.idxmax("span"))
    assert len(fig2.axes) == 4 and f"span {span} (largest SD)" in fig2.axes[0].get_title()
    # what the two results share is the figure title; the intensity differs
    title = fig2.get_suptitle()
    assert "210 km/h" in title and "intensity" not in title


def test_cli_plot_folder_and_file(results, tmp_path):
    _, _, d = results
    assert main(["plot", str(d), "--out", str(tmp_path / "f")]) == 0
    assert (tmp_path / "f" / "max_sd.png").is_file() and (tmp_path / "f" / "max_sd.pdf").is_file()
    assert (tmp_path / "f" / "sd_time_curves.png").is_file()
    assert main(["plot", str(d / "VI.nc"), "--out", str(tmp_path / "g")]) == 0
    assert (tmp_path / "g" / "wheel_lateral_force.png").is_file()
    assert main(["plot", str(tmp_path / "missing.nc")]) == 2


# --- small datasets built by hand -------------------------------------------------------


def synthetic(
    speed: float = 210.0,
    intensity: str = "VI",
    v_app: float = math.inf,
    sources: str = "seismic,track",
    method: str = "pem",
    n_spans: int = 4,
    n_cars: int = 2,
    probabilities: list[float] | None = None,
) -> xr.Dataset:
    """SD curves where the element of largest max-over-time SD is known: span 3, car 2,
    wheelset 5 peak once (0.2 elsewhere) above span 1, car 1, wheelset 1, which are the
    largest at every other time (so the mean or the last value would pick those)."""
    t = np.linspace(0.0, 2.0, 41)
    nw = 4 * n_cars

    def curves(n: int, peak: int) -> np.ndarray:
        y = np.full((t.size, n), 0.5)
        y[:, 0] = 1.0
        y[:, peak - 1] = 0.2
        y[20, peak - 1] = 3.0
        return y

    data = {
        "bridge_lateral_acceleration": (("time", "span"), curves(n_spans, 3), {"units": "m s-2"}),
        "car_lateral_acceleration": (("time", "car"), curves(n_cars, 2), {"units": "m s-2"}),
        "wheel_lateral_force": (("time", "wheelset"), 1e4 * curves(nw, 5), {"units": "N"}),
        "offload_factor": (("time", "wheelset"), 0.1 * curves(nw, 5), {"units": "1"}),
    }
    p = np.asarray(probabilities if probabilities is not None else np.linspace(0.2, 0.4, nw))
    for key in ("offload", "derailment", "lateral_force"):
        data[f"{key}_exceedance_probability"] = (("wheelset",), p, {"limit": 0.6})
        data[f"{key}_upcrossing_rate"] = (("time", "wheelset"), np.ones((t.size, nw)))
    coords = {
        "time": t,
        "span": np.arange(1, n_spans + 1),
        "car": np.arange(1, n_cars + 1),
        "wheelset": np.arange(1, nw + 1),
    }
    attrs = {
        "method": method,
        "speed_kmh": speed,
        "intensity": intensity,
        "v_app_m_s": v_app,
        "sources": sources,
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def all_figures(ds: xr.Dataset, tmp_path: Path, monkeypatch, **kwargs) -> dict[str, object]:
    """The figures that plot_result makes, by file stem."""
    import vbipem.plots as plots

    made: dict[str, object] = {}

    def keep(fig, stem):
        made[stem.name] = fig
        return []

    monkeypatch.setattr(plots, "save", keep)
    plot_result(ds, tmp_path, **kwargs)
    return made


def test_titles_name_the_case(tmp_path, monkeypatch):
    ds = synthetic(speed=250.0, intensity="VIII", v_app=1500.0, sources="seismic,track")
    figs = [
        sd_curves([ds], ["x"], "bridge_lateral_acceleration"),
        max_profiles([ds], ["x"]),
        study_time_curves([ds], ["x"]),
        exceedance_probabilities([ds], ["x"]),
        *all_figures(ds, tmp_path, monkeypatch).values(),
    ]
    assert len(figs) == 4 + 4 + 2
    for fig in figs:
        title = fig.get_suptitle()
        for want in ("PEM", "250 km/h", "intensity VIII", "V_app = 1500 m/s", "seismic + track"):
            assert want in title, (want, title)
    inf = synthetic(v_app=math.inf, sources="track", method="mcm").assign_attrs(n_samples=100)
    title = max_profiles([inf], ["x"]).get_suptitle()
    assert "V_app = ∞" in title and "sources track" in title and "MCM (100 samples)" in title


def test_several_results_title_what_they_share_and_label_what_differs():
    a, b = synthetic(speed=210.0), synthetic(speed=250.0)
    for make in (
        lambda: max_profiles([a, b]),
        lambda: study_time_curves([a, b]),
        lambda: sd_curves([a, b], None, "car_lateral_acceleration"),
        lambda: exceedance_probabilities([a, b]),
    ):
        fig = make()
        title = fig.get_suptitle()
        assert "km/h" not in title and "intensity VI" in title and "V_app = ∞" in title
        texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
        assert texts[0].startswith("210 km/h") and texts[1].startswith("250 km/h"), texts
    # given labels are kept
    fig = max_profiles([a, b], ["slow", "fast"])
    assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()] == ["slow", "fast"]


def line_data(ax) -> list[np.ndarray]:
    return [np.asarray(line.get_ydata()) for line in ax.get_lines()]


def test_default_element_is_the_largest_max_over_time(tmp_path, monkeypatch):
    ds = synthetic()
    assert pick_element([ds], "bridge_lateral_acceleration") == ("span", 3, "largest SD")
    fig = sd_curves([ds], ["x"], "bridge_lateral_acceleration")
    ax = fig.axes[0]
    assert "span 3 (largest SD)" in ax.get_title()
    np.testing.assert_array_equal(
        line_data(ax)[0], ds["bridge_lateral_acceleration"].sel(span=3).values
    )
    fig = study_time_curves([ds], ["x"])
    want = ["span 3", "car 2", "wheelset 5", "wheelset 5"]
    for ax, el in zip(fig.axes, want, strict=True):
        assert f"{el} (largest SD)" in ax.get_title()
    figs = all_figures(ds, tmp_path, monkeypatch)
    assert "span 3 (largest SD)" in figs["bridge_lateral_acceleration"].axes[0].get_title()
    assert "car 2 (largest SD)" in figs["car_lateral_acceleration"].axes[0].get_title()


def test_largest_over_several_results():
    """Over several results: the element whose SD is largest in any of them."""
    a = synthetic()
    b = a.copy(deep=True)
    b["bridge_lateral_acceleration"].loc[{"span": 4}] = 5.0
    assert pick_element([a, b], "bridge_lateral_acceleration")[1] == 4
    assert pick_element([a], "bridge_lateral_acceleration")[1] == 3


def test_chosen_element_is_honoured(tmp_path, monkeypatch):
    ds = synthetic()
    v = "bridge_lateral_acceleration"
    for choice in (2, {"span": 2}):
        ax = sd_curves([ds], ["x"], v, choice).axes[0]
        assert "span 2 (selected)" in ax.get_title()
        np.testing.assert_array_equal(line_data(ax)[0], ds[v].sel(span=2).values)
    fig = study_time_curves([ds], ["x"], element={"span": 4, "wheelset": 7})
    titles = [ax.get_title() for ax in fig.axes]
    assert "span 4 (selected)" in titles[0] and "car 2 (largest SD)" in titles[1]
    assert "wheelset 7 (selected)" in titles[2] and "wheelset 7 (selected)" in titles[3]
    np.testing.assert_array_equal(line_data(fig.axes[0])[0], ds[v].sel(span=4).values)
    # a plain number: that element where the dimension has it, the largest elsewhere
    fig = study_time_curves([ds], ["x"], element=4)
    titles = [ax.get_title() for ax in fig.axes]
    assert "span 4 (selected)" in titles[0] and "wheelset 4 (selected)" in titles[2]
    assert "car 2 (largest SD; no car 4)" in titles[1]
    figs = all_figures(ds, tmp_path, monkeypatch, element=1)
    assert "span 1 (selected)" in figs[v].axes[0].get_title()
    assert "wheelset 1 (selected)" in figs["offload_factor"].axes[0].get_title()


def test_missing_chosen_element_is_an_error():
    ds = synthetic()
    with pytest.raises(CaseError) as exc:
        sd_curves([ds], ["x"], "bridge_lateral_acceleration", 9)
    assert exc.value.key == "element" and "span 9" in str(exc.value)
    with pytest.raises(CaseError):
        study_time_curves([ds], ["x"], element={"car": 3})


@pytest.mark.parametrize(
    ("p", "scale"),
    [
        ([0.2, 0.25, 0.3, 0.4, 0.35, 0.3, 0.3, 0.3], "linear"),
        ([2.1e-3, 2.9e-3, 2.5e-3, 2.2e-3, 2.3e-3, 2.4e-3, 2.5e-3, 2.6e-3], "linear"),
        ([1e-6, 1e-4, 1e-2, 1e-1, 3e-2, 1e-3, 1e-5, 1e-6], "log"),
        ([0.0, 1e-5, 1e-3, 0.02, 0.0, 0.0, 1e-4, 1e-3], "log"),
        ([0.0, 0.1, 0.2, 0.3, 0.0, 0.1, 0.1, 0.1], "linear"),
    ],
)
def test_exceedance_axis_follows_the_data(p, scale):
    fig = exceedance_probabilities([synthetic(probabilities=p)], ["x"])
    values = np.asarray(p)
    for ax in fig.axes[:3]:
        assert ax.get_yscale() == scale
        y0, y1 = ax.get_ylim()
        pos = values[values > 0]
        lo, hi = (pos.min(), pos.max()) if scale == "log" else (values.min(), values.max())
        assert y0 < lo and hi < y1  # every value inside, with a margin
        if scale == "log":
            decades = math.log10(hi / lo)
            assert math.log10(lo / y0) < 0.1 * decades and math.log10(y1 / hi) < 0.1 * decades
            # zeros sit on the lower edge
            assert np.all(line_data(ax)[0] >= y0)
        else:
            assert lo - y0 < 0.1 * (hi - lo) and y1 - hi < 0.1 * (hi - lo)
    assert probability_axis(values)[0] == scale


def test_exceedance_axis_without_any_exceedance():
    fig = exceedance_probabilities([synthetic(probabilities=[0.0] * 8)], ["x"])
    ax = fig.axes[0]
    assert ax.get_yscale() == "linear" and ax.get_ylim()[0] < 0 < 1 < ax.get_ylim()[1]
    assert any("P = 0" in t.get_text() for t in ax.texts)


def test_synthetic_figures_render(tmp_path):
    """The figures of a hand-built result are written (and can be looked at)."""
    written = plot_result(synthetic(v_app=1000.0), tmp_path, label="synthetic")
    names = {p.name for p in written}
    assert {"max_sd.png", "exceedance_probability.png", "offload_factor.pdf"} <= names
    assert all(p.stat().st_size > 1000 for p in written)


def test_compare_figures_say_why_and_label_a_b(results):
    from vbipem.compare import differences, figures

    a, b, _ = results
    diffs = differences(a, b)
    figs = figures(a, b, diffs, "VI.nc", "VII.nc")
    assert set(figs) == {d.variable for d in diffs}
    d = diffs[0]
    fig = figs[d.variable]
    dim = next(x for x in b[d.variable].dims if x != "time")
    assert f"{dim} {d.element} (largest difference)" in fig.axes[0].get_title()
    texts = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert texts == ["A: VI.nc (intensity VI)", "B: VII.nc, reference (intensity VII)"]
    assert "intensity" not in fig.get_suptitle() and "210 km/h" in fig.get_suptitle()

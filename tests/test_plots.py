"""Figures (issue 7): produced for a tiny result set, with the expected axes and labels
checked on the matplotlib objects."""

from __future__ import annotations

import pytest

from vbipem.cli import main
from vbipem.io import write_dataset
from vbipem.plots import max_profiles, sd_curves, study_time_curves
from vbipem.solvers.pem import run_pem


@pytest.fixture(scope="module")
def results(paper_case, tmp_path_factory):
    case = paper_case.with_overrides(
        {
            "bridge.n_spans": 2,
            "bridge.elements_per_span": 4,
            "train.cars": ["motor"],
            "analysis.n_modes": 20,
            "analysis.n_frequencies": 6,
            "analysis.dt_s": 0.01,
        }
    )
    a = run_pem(case)
    b = run_pem(case.with_overrides({"seismic.intensity": "VII"}))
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
    assert ax.get_xlabel() == "time (s)" and "span 2" in ax.get_title()
    assert len(ax.get_lines()) == 2
    fig2 = study_time_curves([a, b], ["A", "B"])
    assert len(fig2.axes) == 4 and "span 2" in fig2.axes[0].get_title()


def test_cli_plot_folder_and_file(results, tmp_path):
    _, _, d = results
    assert main(["plot", str(d), "--out", str(tmp_path / "f")]) == 0
    assert (tmp_path / "f" / "max_sd.png").is_file() and (tmp_path / "f" / "max_sd.pdf").is_file()
    assert (tmp_path / "f" / "sd_time_curves.png").is_file()
    assert main(["plot", str(d / "VI.nc"), "--out", str(tmp_path / "g")]) == 0
    assert (tmp_path / "g" / "wheel_lateral_force.png").is_file()
    assert main(["plot", str(tmp_path / "missing.nc")]) == 2

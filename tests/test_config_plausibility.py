"""Values the case refuses (types, physical bounds, analysis size, names, encodings) and the
warnings for values that run but defeat the model."""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np
import pytest

from vbipem.config import (
    MAX_STRUCTURE_DOFS,
    MAX_TIME_STEPS,
    CaseError,
    analysis_size,
    analysis_window_s,
    effective_sources,
    load_case,
    log_plausibility_warnings,
    plausibility_warnings,
)


@pytest.fixture(scope="module")
def paper():
    return load_case("paper")


def _leaves(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict) and v:
            out.update(_leaves(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _numeric_leaves(paper) -> dict[str, Any]:
    """Every number of the paper case, and the number lists (given as lists)."""
    out = {}
    for key, v in _leaves(paper.model_dump()).items():
        if _is_number(v):
            out[key] = v
        elif isinstance(v, (list, tuple)) and v and all(_is_number(x) for x in v):
            out[key] = list(v)
    return out


def _refused(case, key: str, value: Any, expect_key: str | None = None) -> CaseError:
    with pytest.raises(CaseError) as exc:
        case.with_overrides({key: value})
    assert exc.value.key == (expect_key or key), str(exc.value)
    return exc.value


# ---- 1. numbers are numbers ------------------------------------------------------------------
def test_every_number_of_the_case_is_found(paper):
    keys = _numeric_leaves(paper)
    assert "train.speed_kmh" in keys and "bridge.n_spans" in keys
    assert "track.irregularity.wavelength_m" in keys and "seismic.band_rad_s" in keys
    assert "vehicles.trailer.bogie_cg_above_wheelset_m" in keys
    assert len(keys) > 100


@pytest.mark.parametrize("bad", [True, False, "text-of-the-number"])
def test_numbers_refuse_booleans_and_strings(paper, bad):
    for key, value in _numeric_leaves(paper).items():
        if isinstance(value, list):
            given: Any = [bad if bad != "text-of-the-number" else str(value[0]), *value[1:]]
            shown = repr(given[0])
        else:
            given = bad if bad != "text-of-the-number" else str(value)
            shown = repr(given)
        err = _refused(paper, key, given)
        assert shown in str(err), (key, str(err))


def test_integers_refuse_floats_and_floats_take_integers(paper):
    for key, value in _numeric_leaves(paper).items():
        if isinstance(value, int):
            err = _refused(paper, key, float(value))
            assert repr(float(value)) in str(err)
            assert paper.with_overrides({key: np.int64(value)}) == paper  # numpy ints are ints
        elif isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
            c = paper.with_overrides({key: int(value)})
            assert c == paper, key


def test_the_documented_exceptions_still_hold(paper):
    assert paper.with_overrides({"bridge.n_spans": 3}).bridge.n_spans == 3
    assert paper.with_overrides({"train.speed_kmh": 300}).train.speed_kmh == 300.0
    c = paper.with_overrides({"track.irregularity.wavelength_m": [2, 50]})
    assert c.track.irregularity.wavelength_m == (2.0, 50.0)
    assert paper.with_overrides({"seismic.intensity": 0}).seismic.intensity == "0"
    assert math.isinf(paper.with_overrides({"seismic.v_app_m_s": math.inf}).seismic.v_app_m_s)
    c = paper.with_overrides({"seismic.band_rad_s": [1, 100]})
    assert c.seismic.band_rad_s == (1.0, 100.0)


def test_the_reported_values(paper):
    err = _refused(paper, "train.speed_kmh", True)
    assert "True" in str(err) and "number" in str(err)
    err = _refused(paper, "bridge.n_spans", "3")
    assert "'3'" in str(err) and "integer" in str(err)
    _refused(paper, "track.left_approach_m", True)  # a union of a number and "auto"
    _refused(paper, "seismic.coherency_params", {"a": True}, "seismic.coherency_params.a")
    _refused(paper, "analysis.seismic_damping_term", 1)  # booleans are booleans too
    _refused(paper, "safety.nonstationary", "yes")


# ---- 2. physical bounds and the size of the analysis --------------------------------------
@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("train.speed_kmh", 1e9),
        ("train.speed_kmh", 1000.5),
        ("analysis.dt_s", 1e-9),
        ("bridge.span_m", 1e5),
        ("bridge.span_m", 300.5),
        ("bridge.span_m", 0.5),
    ],
)
def test_physical_bounds(paper, key, value):
    err = _refused(paper, key, value)
    assert repr(value) in str(err)


def test_bounds_keep_the_paper_studies(paper):
    for v in range(110, 430, 10):  # the speed study
        paper.with_overrides({"train.speed_kmh": v})
    paper.with_overrides({"train.speed_kmh": 1000})
    paper.with_overrides({"bridge.span_m": 300})
    paper.with_overrides({"analysis.dt_s": 1e-5})


def test_too_many_time_steps_names_what_to_change(paper):
    # an ordinary window, a tiny step: the step is to blame
    with pytest.raises(CaseError) as exc:
        paper.with_overrides({"bridge.n_spans": 200, "analysis.dt_s": 1e-5})
    assert exc.value.key == "analysis.dt_s" and "analysis.dt_s=1e-05" in str(exc.value)
    assert f"{MAX_TIME_STEPS:,}" in str(exc.value)
    # a window made long by a crawling train or an explicit end
    err = _refused(paper, "train.speed_kmh", 0.01)
    assert "train.speed_kmh=0.01" in str(err)
    err = _refused(paper, "train.speed_kmh", 5e-324)  # the window is infinite
    err = _refused(paper, "analysis.t_end_s", 1e6)
    assert "analysis.t_end_s=1e+06" in str(err)
    err = _refused(paper, "analysis.end_margin_s", 1e6)
    assert "analysis.end_margin_s=1e+06" in str(err)
    err = _refused(paper, "train.front_position_m", -1e6)  # a far-away start
    assert "train.front_position_m=-1e+06" in str(err)
    err = _refused(paper, "train.cars", ["motor"] * 20000)  # a 500 km train
    assert "20000 cars" in str(err)
    # with no train the window is the seismic modulation's
    empty = paper.with_overrides({"train.cars": [], "analysis.sources": ["seismic"]})
    err = _refused(empty, "seismic.c", 1e-6)
    assert "seismic.c=1e-06" in str(err)
    err = _refused(empty, "seismic.v_app_m_s", 1e-6)
    assert "seismic.v_app_m_s=1e-06" in str(err)


def test_too_large_a_structure_names_what_to_change(paper):
    err = _refused(paper, "track.fastener_spacing_m", 1e-3)
    assert "track.fastener_spacing_m=0.001" in str(err)
    assert f"{MAX_STRUCTURE_DOFS:,}" in str(err)
    # a long approach
    err = _refused(paper, "track.left_approach_m", 1e6, "track.fastener_spacing_m")
    assert "approaches 1e+06 m" in str(err)


def test_too_much_memory_names_what_to_reduce(paper):
    with pytest.raises(CaseError) as exc:
        paper.with_overrides({"analysis.n_modes": 20000, "analysis.n_frequencies": 100000})
    assert exc.value.key == "analysis.n_frequencies"
    assert "reduce analysis.n_frequencies=100000" in str(exc.value) and "GiB" in str(exc.value)
    with pytest.raises(CaseError) as exc:
        paper.with_overrides(
            {
                "bridge.n_spans": 200,
                "analysis.n_modes": 20000,
                "track.fastener_spacing_m": 0.15,
                "track.rail_elements_per_spacing": 1,
            }
        )
    assert exc.value.key == "analysis.n_modes" and "analysis.n_modes=20000" in str(exc.value)
    # each alone fits
    paper.with_overrides({"analysis.n_modes": 20000})
    paper.with_overrides({"analysis.n_frequencies": 100000})


def test_size_estimates_follow_the_engine_and_the_structure(paper):
    from vbipem.kinematics import analysis_end
    from vbipem.structure.assembly import build_structure

    cases = [
        paper,
        paper.with_overrides({"train.front_position_m": -30.0, "analysis.end_margin_s": 0.7}),
        paper.with_overrides({"analysis.t_end_s": 2.5}),
        paper.with_overrides({"train.cars": [], "analysis.sources": ["seismic"]}),
        paper.with_overrides({"train.cars": [], "seismic.v_app_m_s": 300.0, "seismic.c": 0.3}),
    ]
    for c in cases:
        x_w0 = c.train.front_position_m + np.asarray(c.wheelset_offsets_m(), dtype=float)
        x_sup = c.bridge.span_m * np.arange(c.bridge.n_spans + 1, dtype=float)
        assert analysis_window_s(c) == pytest.approx(analysis_end(c, x_w0, x_sup), rel=1e-12)
    # 3,305 output steps + 7,910 run-in steps on the paper case (the "auto" run-in of its
    # cars, 15.82 s at dt = 2 ms: tests/test_run_in.py)
    assert analysis_size(paper).time_steps == 3305 + 7910
    small = paper.with_overrides({"bridge.n_spans": 2, "train.cars": ["motor"]})
    n_free = build_structure(small).n_free
    assert n_free <= analysis_size(small).structure_dofs <= 1.05 * n_free


# ---- 3. the name is a file stem --------------------------------------------------------------
@pytest.mark.parametrize(
    "name", ["/srv/x", "a/b", "..", "../x", "", ".hidden", "a\\b", "a b", "x" * 101, "a\nb"]
)
def test_unsafe_names_are_refused(paper, name):
    err = _refused(paper, "name", name)
    assert repr(name)[:50] in str(err)


@pytest.mark.parametrize("name", ["paper", "case-2.v1_a", "x" * 100, "3", "A.b.c"])
def test_safe_names(paper, name):
    assert paper.with_overrides({"name": name}).name == name


# ---- 4. case files are UTF-8 -----------------------------------------------------------------
def test_non_utf8_case_file(tmp_path):
    f = tmp_path / "latin1.toml"
    f.write_bytes('description = "Brücke"\n'.encode("latin-1"))
    with pytest.raises(CaseError) as exc:
        load_case(f)
    assert exc.value.key == "case" and "UTF-8" in str(exc.value) and str(f) in str(exc.value)
    g = tmp_path / "utf8.toml"
    g.write_text('description = "Brücke"\n', encoding="utf-8")
    assert load_case(g).description == "Brücke"


# ---- plausibility warnings -------------------------------------------------------------------
def test_paper_preset_has_no_warnings_over_its_speed_study(paper):
    assert plausibility_warnings(paper) == []
    for v in range(110, 430, 10):
        assert plausibility_warnings(paper.with_overrides({"train.speed_kmh": v})) == [], v


def test_coarse_step_warns_for_each_source(paper):
    w = plausibility_warnings(paper.with_overrides({"analysis.dt_s": 0.1}))
    assert len(w) == 2 and all("analysis.dt_s=0.1" in m for m in w)
    assert any("train.speed_kmh=210" in m and "wavelength_m[0]=1.11" in m for m in w)
    assert any("seismic.band_rad_s[1]=314.159" in m for m in w)
    assert all("aliased" in m for m in w)  # 0.1 s is far below 2 steps per period


def test_track_step_rule(paper):
    # 4 steps per period of V / λ_min: dt = λ_min / (4 V)
    v = paper.train.speed_m_s
    lam = paper.track.irregularity.wavelength_m[0]
    limit = lam / (4 * v)
    track_only = paper.with_overrides({"analysis.sources": ["track"]})
    assert plausibility_warnings(track_only.with_overrides({"analysis.dt_s": 0.99 * limit})) == []
    w = plausibility_warnings(track_only.with_overrides({"analysis.dt_s": 1.05 * limit}))
    assert len(w) == 1 and "period error" in w[0] and f"{limit:.3g}" in w[0]
    # a shorter wavelength raises the track frequency
    short = track_only.with_overrides({"track.irregularity.wavelength_m": [0.3, 120.0]})
    (msg,) = plausibility_warnings(short)
    assert "track.irregularity.wavelength_m[0]=0.3" in msg and "analysis.dt_s=0.002" in msg


def test_seismic_step_rule(paper):
    seismic = paper.with_overrides({"analysis.sources": ["seismic"]})
    # band top 50 Hz: 4 steps per period at dt = 5 ms exactly
    assert plausibility_warnings(seismic.with_overrides({"analysis.dt_s": 0.005})) == []
    (msg,) = plausibility_warnings(seismic.with_overrides({"analysis.dt_s": 0.006}))
    assert "seismic.band_rad_s[1]" in msg and "analysis.dt_s=0.006" in msg
    # no earthquake: no band to resolve, but nothing excites the model at all
    none = seismic.with_overrides({"analysis.dt_s": 0.05, "seismic.intensity": "0"})
    (msg,) = plausibility_warnings(none)
    assert "seismic.intensity='0'" in msg and "every standard deviation is zero" in msg
    # beside the track source, intensity 0 is the paper's no-earthquake point
    assert plausibility_warnings(paper.with_overrides({"seismic.intensity": "0"})) == []


def test_effective_sources(paper):
    assert effective_sources(paper) == ["seismic", "track"]
    assert effective_sources(paper.with_overrides({"train.cars": []})) == ["seismic"]
    assert effective_sources(paper.with_overrides({"seismic.intensity": "0"})) == ["track"]
    both = paper.with_overrides({"seismic.intensity": 0, "train.cars": []})
    assert effective_sources(both) == []
    w = plausibility_warnings(both)
    assert len(w) == 2 and "train.cars=[]" in w[0] and "seismic.intensity='0'" in w[1]


def test_empty_train_with_track_source_warns(paper):
    empty = paper.with_overrides({"train.cars": []})
    (msg,) = plausibility_warnings(empty)
    assert "train.cars=[]" in msg and "'track'" in msg
    assert plausibility_warnings(empty.with_overrides({"analysis.sources": ["seismic"]})) == []


def test_warnings_are_logged_once_each(paper, caplog):
    case = paper.with_overrides({"train.cars": [], "analysis.dt_s": 0.1})
    with caplog.at_level(logging.WARNING, logger="vbipem.config"):
        got = log_plausibility_warnings(case)
    assert got == plausibility_warnings(case) == case.plausibility_warnings()
    assert [r.getMessage() for r in caplog.records if r.name == "vbipem.config"] == got
    assert len(got) == 2

"""The case file: preset values, TOML round trip, overrides and input errors."""

from __future__ import annotations

import itertools
import math
import subprocess
import sys

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vbipem.cli import main
from vbipem.config import CaseError, load_case, parse_set_option


@pytest.fixture(scope="module")
def paper():
    return load_case("paper")


def test_paper_preset_is_si(paper):
    # Table 3: kN/m -> N/m, MPa -> Pa; pier modulus read as 3.15e4 MPa
    # (docs/conventions.md, "Track and bridge structure")
    assert paper.track.fastener_lateral_stiffness_n_m == pytest.approx(3.0e7)
    assert paper.track.fastener_vertical_damping_ns_m == pytest.approx(7.5e4)
    assert paper.track.rail_elastic_modulus_pa == pytest.approx(2.0e11)
    assert paper.bridge.pier.elastic_modulus_pa == pytest.approx(3.15e10)
    # Table 2: motor car primary lateral stiffness 1,320 kN/m
    assert paper.vehicles["motor"].primary_lateral_stiffness_n_m == pytest.approx(1.32e6)
    assert paper.train.cars == ["motor", "trailer", "motor", "motor", "trailer", "motor"]
    assert paper.bridge.n_spans == 10 and paper.bridge.span_m == 24.0
    assert math.isinf(paper.seismic.v_app_m_s)
    assert paper.seismic.band_rad_s == pytest.approx((0.2 * math.pi, 100 * math.pi))


def test_toml_round_trip(paper, tmp_path):
    text = paper.to_toml()
    f = tmp_path / "c.toml"
    f.write_text(text)
    assert load_case(f) == paper
    # also with a finite v_app and a non-default vehicle list
    c2 = paper.with_overrides({"seismic.v_app_m_s": 500.0, "train.cars": ["trailer"]})
    f.write_text(c2.to_toml())
    assert load_case(f) == c2


def test_partial_case_file_lays_over_paper(tmp_path):
    f = tmp_path / "short.toml"
    f.write_text('name = "short"\n[bridge]\nn_spans = 2\n[train]\ncars = ["motor"]\n')
    c = load_case(f)
    assert c.bridge.n_spans == 2 and c.train.cars == ["motor"]
    assert c.bridge.span_m == 24.0  # from the preset


def test_overrides_and_new_vehicle(paper):
    c = paper.with_overrides({"train.speed_kmh": 300, "bridge.n_spans": 3})
    assert c.train.speed_kmh == 300.0 and c.bridge.n_spans == 3
    assert paper.train.speed_kmh == 210.0  # frozen original unchanged
    motor = paper.vehicles["motor"].model_dump()
    c3 = paper.with_overrides(
        {"vehicles.heavy": {**motor, "body_mass_kg": 50000.0}, "train.cars": ["heavy", "motor"]}
    )
    assert c3.vehicles["heavy"].body_mass_kg == 50000.0


def test_wheelset_geometry(paper):
    offs = paper.wheelset_offsets_m()
    assert len(offs) == 24 and offs[0] == 0.0
    # car 1: wheelsets at s+d, s-d, -s+d, -s-d from its centre (front first)
    assert offs[1] == pytest.approx(-2.5) and offs[3] == pytest.approx(-20.5)
    assert offs[4] == pytest.approx(-25.0)
    assert all(a > b for a, b in itertools.pairwise(offs))


@pytest.mark.parametrize(
    ("key", "value", "named"),
    [
        ("train.speed_kmh", -10, "train.speed_kmh"),
        ("seismic.intensity", "X", "seismic.intensity"),
        ("track.irregularity.grade", 7, "track.irregularity.grade"),
        ("seismic.v_app_m_s", 0.0, "seismic.v_app_m_s"),
        ("seismic.v_app_m_s", -5.0, "seismic.v_app_m_s"),
        ("bridge.n_spans", "ten", "bridge.n_spans"),
        ("train.cars", ["motor", "tram"], "train"),
        ("bridge.nonsense", 1, "bridge.nonsense"),
        ("nothing.here", 1, "nothing"),
    ],
)
def test_bad_values_name_the_key(paper, key, value, named):
    with pytest.raises(CaseError) as exc:
        paper.with_overrides({key: value})
    assert named in str(exc.value)


@pytest.mark.parametrize(
    "item",
    [
        "train.speed_kmh=-1",
        'seismic.intensity="X"',
        "track.irregularity.grade=7",
        "seismic.v_app_m_s=0",
        "unknown.key=1",
        "train.speed_kmh=fast",
        "novalue",
    ],
)
def test_cli_bad_input_exit_2(item, capsys):
    assert main(["case", "show", "--set", item]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vbipem: error:") and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_cli_subprocess_no_traceback():
    r = subprocess.run(
        [sys.executable, "-m", "vbipem.cli", "run", "--speed", "-5", "--out", "x.nc"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert r.returncode == 2, r.stderr
    assert "train.speed_kmh" in r.stderr and "Traceback" not in r.stderr


def test_case_show_round_trip(capsys, tmp_path, paper):
    assert main(["case", "show", "paper"]) == 0
    out = capsys.readouterr().out
    f = tmp_path / "shown.toml"
    f.write_text(out)
    assert load_case(f) == paper


def test_set_parsing():
    assert parse_set_option("analysis.dt_s=0.002") == ("analysis.dt_s", 0.002)
    assert parse_set_option("seismic.v_app_m_s=inf") == ("seismic.v_app_m_s", math.inf)
    assert parse_set_option('train.cars=["motor"]') == ("train.cars", ["motor"])
    assert parse_set_option("track.irregularity.spectrum=FRA")[1] == "FRA"


KEYS = [
    "train.speed_kmh",
    "train.cars",
    "train.front_position_m",
    "bridge.n_spans",
    "bridge.span_m",
    "bridge.pier.height_m",
    "bridge.pier.elastic_modulus_pa",
    "bridge.damping_ratio",
    "track.irregularity.spectrum",
    "track.irregularity.grade",
    "track.irregularity.wavelength_m",
    "seismic.intensity",
    "seismic.v_app_m_s",
    "seismic.direction",
    "analysis.sources",
    "analysis.dt_s",
    "analysis.n_modes",
    "analysis.n_frequencies",
    "analysis.t_end_s",
    "track.gauge_m",
    "vehicles.motor",
]
VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.one_of(st.text(max_size=6), st.integers(), st.floats()), max_size=3),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=2),
)


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(key=st.sampled_from(KEYS), value=VALUES)
def test_random_values_never_traceback(paper, key, value):
    """Property: any value of any type for a case key either validates or raises CaseError."""
    try:
        c = paper.with_overrides({key: value})
    except CaseError as exc:
        assert str(exc)
    else:
        assert c.to_toml()


def test_differing_keys_names_exactly_the_changed_leaves(paper_case):
    other = paper_case.with_overrides(
        {"bridge.pier.height_m": 12.0, "seismic.v_app_m_s": 500.0, "name": "other"}
    )
    assert paper_case.differing_keys(other) == [
        "bridge.pier.height_m",
        "name",
        "seismic.v_app_m_s",
    ]
    assert paper_case.differing_keys(other, ignore=("name", "seismic.")) == ["bridge.pier.height_m"]
    assert paper_case.differing_keys(paper_case) == []
    assert "vehicles.motor.body_mass_kg" in paper_case.key_values()

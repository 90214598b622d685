"""The modal basis by a frequency band (``analysis.n_modes = "auto"``, decisions.md D-260):
every mode below the band, however long the bridge, so that the truncation does not change
with the number of spans; the paper case keeps its 250 modes."""

from __future__ import annotations

import numpy as np
import pytest

from vbipem.config import load_case
from vbipem.config.analysis import DEFAULT_MODE_BAND_HZ
from vbipem.structure import build_structure
from vbipem.structure.modal import count_modes_below


@pytest.fixture(scope="module")
def paper():
    return load_case("paper")


def test_the_preset_keeps_a_band_and_the_paper_case_its_250_modes(paper):
    """The preset asks for the band (n_modes = "auto", 124 Hz); on the paper case's structure
    (ten spans, the approaches of 210 km/h and the run-in) exactly 250 modes lie below it,
    counted by Sylvester's law of inertia: the lowest 250 the preset kept before, so the
    paper case's basis is the same one (D-260)."""
    assert paper.analysis.n_modes == "auto"
    assert paper.analysis.mode_band_hz == DEFAULT_MODE_BAND_HZ == 124.0
    st = build_structure(paper, part="structure")
    assert count_modes_below(st, DEFAULT_MODE_BAND_HZ) == 250
    # the band lies in the gap between the 250th mode (123.97 Hz) and the 251st (124.02 Hz)
    assert count_modes_below(st, 123.95) == 249
    assert count_modes_below(st, 124.023) == 251


def test_a_count_keeps_its_meaning(paper):
    """An integer n_modes is the lowest that many (no band), with max_mode_frequency_hz the
    band of at most that many (D-28)."""
    a = paper.with_overrides({"analysis.n_modes": 40}).analysis
    assert a.mode_band_hz is None and a.mode_cap(10_000) == 40
    b = paper.with_overrides({"analysis.n_modes": 40, "analysis.max_mode_frequency_hz": 60.0})
    assert b.analysis.mode_band_hz == 60.0 and b.analysis.mode_cap(10_000) == 40
    c = paper.with_overrides({"analysis.max_mode_frequency_hz": 60.0}).analysis
    assert c.mode_band_hz == 60.0 and c.mode_cap(10_000) == 10_000


def test_ten_and_thirty_spans_reach_the_same_band_a_count_does_not(paper):
    """Thirty spans keep about three times the modes of ten below the band, and on both the
    basis reaches within 1 % of it (a mode lies in [0.99 f_b, f_b]); a fixed count of
    250 modes reaches below 50 Hz on thirty spans (more than 250 modes lie below 50 Hz),
    a coarser basis, 35 % off in the bridge's vertical acceleration."""
    band = paper.analysis.mode_band_hz
    counts = {}
    for n in (10, 30):
        st = build_structure(paper.with_overrides({"bridge.n_spans": n}), part="structure")
        counts[n] = count_modes_below(st, band)
        assert count_modes_below(st, 0.99 * band) < counts[n]
        if n == 30:
            assert count_modes_below(st, 50.0) > 250
    assert 2.9 < counts[30] / counts[10] < 3.1


@pytest.fixture(scope="module")
def reduced(paper):
    return paper.with_overrides(
        {
            "bridge.n_spans": 2,
            "train.cars": ["motor"],
            "bridge.elements_per_span": 8,
            "analysis.n_frequencies": 24,
            "analysis.dt_s": 0.005,
            "track.rail_elements_per_spacing": 1,
            "analysis.run_in_s": 0.0,
            "analysis.sources": ["track"],
            "analysis.workers": 1,
        }
    )


SD_VARIABLES = (
    "bridge_vertical_acceleration",
    "bridge_lateral_acceleration",
    "bridge_vertical_displacement",
    "car_vertical_acceleration",
    "car_lateral_acceleration",
    "wheel_vertical_force",
    "wheel_lateral_force",
)


@pytest.mark.filterwarnings("ignore")
def test_the_sds_converge_as_the_band_rises(reduced):
    """Two spans, one car, the track source: the largest relative error over the outputs'
    max-over-time SDs against every bridge mode below the rails' lowest mode (D-49: a band
    of 1000 Hz stops there, 35 modes) falls as the band rises through 15, 30, 60 and 124 Hz,
    and at the preset's 124 Hz it is below 0.3 % (convergence; measured: 63 %, 1.2 %, 0.29 %,
    0.13 %)."""
    import vbipem

    def sds(band: float) -> dict[str, float]:
        ds = vbipem.run_pem(reduced.with_overrides({"analysis.max_mode_frequency_hz": band}))
        return {v: float(ds[v].max()) for v in SD_VARIABLES}

    ref = sds(1000.0)
    errors = []
    for band in (15.0, 30.0, 60.0, 124.0):
        got = sds(band)
        errors.append(max(abs(got[v] / ref[v] - 1.0) for v in SD_VARIABLES))
    assert np.all(np.diff(errors) < 0), errors
    assert errors[-1] < 3e-3, errors


@pytest.mark.slow
def test_ten_and_thirty_spans_solved_reach_the_same_top_frequency(paper):
    """The eigen solutions themselves (2–5 min on the two-core machine): under the preset's
    band the top mode of ten and of thirty spans lie within 0.5 % of each other and below
    the band."""
    from vbipem.structure.residual_band import bridge_modes

    tops = []
    for n in (10, 30):
        case = paper.with_overrides({"bridge.n_spans": n})
        st = build_structure(case, part="structure")
        modes = bridge_modes(st, st.n_free, max_frequency_hz=case.analysis.mode_band_hz)
        tops.append(float(modes.frequency_hz[-1]))
    assert all(t < DEFAULT_MODE_BAND_HZ for t in tops)
    assert abs(tops[1] / tops[0] - 1.0) < 5e-3, tops

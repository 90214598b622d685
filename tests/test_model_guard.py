"""A coupled system built from one case refuses a case that implies another model, instead
of running it silently on the old one; cases that change only the random inputs, the method
or the time step run on it."""

from __future__ import annotations

import pytest

from vbipem.coupling.system import build_system, model_differences
from vbipem.errors import CaseError
from vbipem.solvers.drivers.pem import pem_driver


@pytest.fixture(scope="module")
def system(small_case):
    return build_system(
        small_case.with_overrides({"analysis.n_modes": 20, "analysis.rail_model": "modal"})
    )


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ({"bridge.n_spans": 3}, "bridge.n_spans"),
        ({"train.speed_kmh": 300.0}, "train.speed_kmh"),
        ({"train.cars": ["motor", "trailer"]}, "train.cars"),
        ({"analysis.n_modes": 40}, "analysis.n_modes"),
        ({"track.fastener_vertical_stiffness_n_m": 1e8}, "track.fastener_vertical_stiffness_n_m"),
        ({"analysis.contact": "static_correction"}, "analysis.contact"),
    ],
)
def test_another_model_is_refused(system, override, key):
    case = system.case.with_overrides(override)
    assert key in model_differences(system.case, case)
    with pytest.raises(CaseError) as exc:
        pem_driver(case, system=system)
    assert exc.value.key == key


def test_wave_with_the_train_needs_longer_approach(system):
    """A finite V_app with the train starts the window before t = 0, when the wave front
    catches the last wheelset on the left approach (D-36): the train starts further back."""
    case = system.case.with_overrides({"seismic.v_app_m_s": 500.0})
    assert any("approach" in k for k in model_differences(system.case, case))
    with pytest.raises(CaseError):
        pem_driver(case, system=system)


def test_longer_run_in_needs_longer_approach(system):
    case = system.case.with_overrides({"analysis.run_in_s": 2.0})
    assert any("approach" in k for k in model_differences(system.case, case))
    with pytest.raises(CaseError):
        pem_driver(case, system=system)


@pytest.mark.parametrize(
    "override",
    [
        # against the train the wave reaches the left approach last: the window and the
        # approaches stay as they are (with the train, a finite V_app starts it earlier)
        {
            "seismic.intensity": "VIII",
            "seismic.v_app_m_s": 500.0,
            "seismic.propagation": "against_train",
        },
        {"analysis.n_frequencies": 8, "analysis.dt_s": 0.01, "analysis.method": "mcm"},
        {"track.irregularity.grade": 5, "safety.offload_limit": 0.5, "name": "other"},
    ],
)
def test_same_model_is_accepted(system, override):
    assert model_differences(system.case, system.case.with_overrides(override)) == []


def test_a_residual_order_that_auto_resolves_otherwise_is_another_model(paper_case):
    """``analysis.residual_order = "auto"`` follows the irregularity's shortest wavelength
    (decisions.md D-50), which is not a model key: a shorter one that takes the residual
    rail to two vectors is another model, one that keeps the order is not."""
    base = paper_case.with_overrides({"train.speed_kmh": 210.0})
    shorter = base.with_overrides({"track.irregularity.wavelength_m": [1.0, 120.0]})
    slightly = base.with_overrides({"track.irregularity.wavelength_m": [1.08, 120.0]})
    assert "analysis.residual_order (resolved)" in model_differences(base, shorter)
    assert model_differences(base, slightly) == []


def test_system_without_seismic_influence_is_refused(small_case):
    bare = build_system(small_case.with_overrides({"analysis.n_modes": 20}), with_seismic=False)
    with pytest.raises(CaseError) as exc:
        pem_driver(bare.case, system=bare)
    assert exc.value.key == "analysis.sources"

"""A model built once from a case (vbipem.build_model, decisions.md D-34): its runs equal
independent runs of the same cases, it holds one kinematics object, and it refuses a case
that implies another model."""

from __future__ import annotations

import numpy as np
import pytest

import vbipem
from vbipem.errors import CaseError
from vbipem.solvers.drivers.pem import pem_blocks


@pytest.fixture(scope="module")
def case(small_case):
    return small_case.with_overrides(
        {
            "analysis.n_modes": 20,
            "analysis.n_frequencies": 6,
            "analysis.dt_s": 0.005,
            # the first second of the crossing: the identities below hold for any window
            "analysis.t_end_s": 1.0,
        }
    )


@pytest.fixture(scope="module")
def model(case):
    return vbipem.build_model(case)


def _assert_same(a, b) -> None:
    assert set(a.data_vars) == set(b.data_vars)
    np.testing.assert_array_equal(a["time"].values, b["time"].values)
    for name in b.data_vars:
        x, y = np.asarray(a[name].values), np.asarray(b[name].values)
        if not np.issubdtype(y.dtype, np.number):
            np.testing.assert_array_equal(x, y)
            continue
        scale = float(np.nanmax(np.abs(y))) if y.size and np.isfinite(y).any() else 0.0
        np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12 * scale, err_msg=name)


def test_a_model_built_once_runs_two_intensities_as_two_independent_runs(case, model):
    for intensity in ("VII", "IX"):
        run = case.with_overrides({"seismic.intensity": intensity})
        _assert_same(model.run_pem(run, progress=False), vbipem.run_pem(run, progress=False))


def test_a_run_takes_its_own_window_and_method(case, model):
    """The window, the time step and the method follow the case run, not the model (D-34):
    a shorter end with another step, by PEM and by MCM, equals its independent runs."""
    run = case.with_overrides(
        {"analysis.t_end_s": 0.3, "analysis.dt_s": 0.004, "seismic.intensity": "VIII"}
    )
    pem = model.run_pem(run, progress=False)
    _assert_same(pem, vbipem.run_pem(run, progress=False))
    assert float(pem["time"].values[-1]) == pytest.approx(0.3)
    mcm = model.run_mcm(run, samples=3, seed=7, progress=False)
    _assert_same(mcm, vbipem.run_mcm(run, samples=3, seed=7, progress=False))


def test_the_model_runs_its_own_case_by_default(case, model):
    short = vbipem.build_model(case.with_overrides({"analysis.t_end_s": 0.2}))
    _assert_same(short.run_pem(progress=False), vbipem.run_pem(short.case, progress=False))


def test_train_system_and_blocks_hold_one_kinematics(case, model):
    kin = model.kinematics
    assert model.system.kinematics is kin
    assert model.system.train.kinematics is kin
    assert model.system.train.x_w0 is kin.x_w0
    assert model.system.speed == kin.speed_m_s == case.train.speed_m_s
    wheel, _ = pem_blocks(case, model.system)
    assert wheel and all(b.kinematics is kin for b in wheel)


def test_a_case_of_another_model_is_refused(case, model):
    with pytest.raises(CaseError) as err:
        model.run_pem(case.with_overrides({"bridge.n_spans": 3}), progress=False)
    assert err.value.key == "bridge.n_spans"
    with pytest.raises(CaseError) as err:
        model.run_mcm(case.with_overrides({"bridge.n_spans": 3}), samples=2, progress=False)
    assert err.value.key == "bridge.n_spans"

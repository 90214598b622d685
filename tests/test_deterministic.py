"""A deterministic run (one irregularity sample + one ground-motion sample + the train's
weight) on the reduced case: finite, and physically plausible in ways that would fail if the
coupling were wrong."""

from __future__ import annotations

import numpy as np
import pytest

from vbipem.config import G_ACC
from vbipem.coupling.system import build_system
from vbipem.solvers.columns.engine import time_grid
from vbipem.solvers.drivers.deterministic import simulate
from vbipem.solvers.drivers.mcm import sample_block, sample_rngs


@pytest.fixture(scope="module")
def run(small_case):
    system = build_system(small_case, with_seismic=True)
    times = time_grid(system)
    blk = sample_block(small_case, system, times, sample_rngs(11, 1))
    track = next(b for b in blk.blocks if b.drives_wheels)
    ground = next(b for b in blk.blocks if b.drives_ground)
    both = simulate(small_case, track=track, ground=ground, self_weight=True, system=system)
    weight = simulate(small_case, self_weight=True, system=system, static_start=True)
    return system, both, weight


def test_outputs_finite(run):
    _, ds, _ = run
    for v in ds.data_vars:
        assert np.all(np.isfinite(ds[v].values)), v


def test_weight_only_wheel_loads_near_static(run):
    """Under its weight alone on a smooth track the train's wheel loads stay within a few per
    cent of the static loads (bridge–train interaction is mild at 210 km/h on stiff spans),
    and the sum of the vertical contact forces of all wheelsets stays near the car weight."""
    system, _, ds = run
    tr = system.train
    fz = ds["wheel_vertical_force"].isel(run=0).values  # (time, wheelset)
    total = fz.sum(axis=1)
    w = float(np.sum(np.asarray(tr.F_static_w)[1::3]))
    car_weight = float(system.case.vehicles["motor"].total_mass_kg * G_ACC)
    assert w == pytest.approx(car_weight, rel=1e-9)
    assert np.max(np.abs(total / car_weight - 1)) < 0.05
    pl = ds["wheel_left_load"].isel(run=0).values
    np.testing.assert_allclose(pl.mean(axis=0), tr.P_L, rtol=0.03)


def test_weight_deflects_bridge_down_where_train_is(run):
    system, _, ds = run
    z = ds["bridge_vertical_displacement"].isel(run=0).values  # (time, span)
    t = ds["time"].values
    x_mid = 0.5 * system.case.bridge.span_m
    # when the car's centre is over span 1's midpoint, span 1 deflects downwards
    xc = system.train.x_w0.mean() + system.speed * t
    k = int(np.argmin(np.abs(xc - x_mid)))
    assert z[k, 0] < 0
    assert z[k, 0] < z[k, 1]


def test_seismic_and_track_add_dynamics(run):
    _, both, weight = run
    a = both["bridge_lateral_acceleration"].isel(run=0).values
    assert np.abs(a).max() > 10 * max(np.abs(weight["bridge_lateral_acceleration"]).max(), 1e-12)
    assert np.abs(both["car_lateral_acceleration"]).max() > 0.01

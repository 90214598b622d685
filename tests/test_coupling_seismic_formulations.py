"""The quasi-static decomposition (Eqs. 34–46) against the absolute-displacement formulation
(docs/conventions.md, "Seismic input and wave passage"; docs/decisions.md D-5) on the coupled
system with a train on the bridge, for a support motion whose displacement, velocity and
acceleration are exact derivatives of each other. With every structural mode kept both are
exact changes of variables (docs/conventions.md, "Coupled equations of motion", support
motion), so they agree to time-discretisation error;
with few modes the absolute formulation converges slowly (the static part needs many modes)."""

from __future__ import annotations

import numpy as np
import pytest

from vbipem.coupling.system import build_system
from vbipem.solvers.columns.engine import time_grid
from vbipem.solvers.drivers.deterministic import GroundHistories, simulate

VARS = [
    "bridge_lateral_displacement",
    "bridge_lateral_acceleration",
    "car_lateral_acceleration",
    "wheel_lateral_force",
    "wheel_left_load",
]
V_APP = 300.0


@pytest.fixture(scope="module")
def tiny(paper_case):
    case = paper_case.with_overrides(
        {
            "bridge.n_spans": 1,
            "bridge.elements_per_span": 4,
            "analysis.rail_model": "modal",
            "train.cars": ["motor"],
            "train.speed_kmh": 120.0,
            "track.left_approach_m": 22.0,
            "track.approach_ground": "abutment",  # supports-only ground histories below
            "track.right_approach_m": 23.0,
            "track.fastener_spacing_m": 2.0,
            # rail nodes at the fasteners only: 303 free DOFs instead of 575, a quarter of
            # the all-mode runs' cost; both formulations stay exact changes of variables
            "track.rail_elements_per_spacing": 1,
            "analysis.sources": ["seismic"],
            "analysis.dt_s": 0.004,
            "analysis.seismic_damping_term": True,
            "seismic.v_app_m_s": V_APP,
            "analysis.run_in_s": 0.0,  # explicit short approaches (a run-in needs v·T more)
        }
    )
    n_free = build_system(case.with_overrides({"analysis.n_modes": 5})).structure.n_free
    return case, n_free


def _ground(system, dt):
    """u_j(t) = 0.01 e(t − τ_j) sin(12 (t − τ_j)) with the smooth envelope
    e = 1 − exp(−(t/0.3)²): displacement, velocity and acceleration exactly consistent."""
    t = time_grid(system)
    xs = system.structure.x_supports
    tt = t[None, :] - ((xs - xs[0]) / V_APP)[:, None]
    on = tt > 0
    ex = np.exp(-((tt / 0.3) ** 2))
    e = np.where(on, 1 - ex, 0.0)
    ed = np.where(on, 2 * tt / 0.09 * ex, 0.0)
    edd = np.where(on, (2 / 0.09 - 4 * tt**2 / 0.09**2) * ex, 0.0)
    w = 12.0
    s, c = np.sin(w * tt), np.cos(w * tt)
    u = 0.01 * e * s
    ud = 0.01 * (ed * s + e * w * c)
    udd = 0.01 * (edd * s + 2 * ed * w * c - e * w * w * s)
    return GroundHistories(dt, u[:, :, None], ud[:, :, None], udd[:, :, None])


def _run(case, form, n_modes):
    c = case.with_overrides({"analysis.n_modes": n_modes, "analysis.seismic_formulation": form})
    s = build_system(c, with_seismic=True)
    return simulate(c, ground=_ground(s, c.analysis.dt_s), system=s)


def _rel(a, b, v):
    return float(np.abs(a[v] - b[v]).max() / np.abs(b[v]).max())


def test_decomposition_equals_absolute_with_all_modes(tiny):
    case, n_free = tiny
    dec = _run(case, "decomposition", n_free)
    ab = _run(case, "absolute", n_free)
    for v in VARS:
        assert float(np.abs(ab[v]).max()) > 0
        assert _rel(dec, ab, v) < 2e-3, v
    # few modes: the decomposition stays close, the absolute formulation does not
    dec_few = _run(case, "decomposition", 30)
    ab_few = _run(case, "absolute", 30)
    assert _rel(dec_few, dec, "bridge_lateral_displacement") < 1e-3
    assert _rel(ab_few, dec, "bridge_lateral_displacement") > 10 * _rel(
        dec_few, dec, "bridge_lateral_displacement"
    )


def test_eq40_damping_term_effect(tiny):
    """Eq. 40 drops −(C R + C_bs) u̇_s (Clough & Penzien: small); the effect is visible but
    small compared with the response itself."""
    case, _ = tiny
    with_term = _run(case, "decomposition", 40)
    without = _run(
        case.with_overrides({"analysis.seismic_damping_term": False}), "decomposition", 40
    )
    d = _rel(without, with_term, "bridge_lateral_acceleration")
    assert 1e-6 < d < 0.1

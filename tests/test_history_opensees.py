"""A recorded accelerogram with wave passage: ``vbipem history`` against OpenSeesPy.

Two routes from one record file to the span midpoints' lateral response of the train-less
track–bridge structure (one span, or two spans on a pier; rails on fasteners, approaches):

* vbipem (``history_driver``): the record read by :func:`vbipem.excitation.record.read_record`,
  copied to every support at its arrival x_j / V_app, resampled from the record's 10 ms to
  the analysis' 5 ms, integrated by the four-point rule and baseline-corrected
  (decisions.md D-140), then the modal decomposition u = R u_g + Φ q through the engine;
* OpenSees (:mod:`tests.crosscheck.opensees_model`, the full-DOF model of the multi-support
  cross-checks, docs/decisions.md D-340 … D-348): the record parsed here by numpy, each
  support's acceleration linearly interpolated at t − x_j / V_app, integrated by the
  trapezoidal rule with its own baseline correction (constant + linear over the record), the
  triple imposed at every support in a ``MultipleSupport`` pattern.

What separates them: the two integration and correction routes of the ground motion, 300
modes in vbipem (of 1,734 free DOFs for two spans; the omitted modes' quasi-static
response is about 1e-5 of the displacement and 1e-3 of the acceleration,
tests/test_opensees_multisupport.py), and the interpolation of a 10 ms record on the 5 ms
grid. The tolerance is 2 % of the peak in displacement and acceleration at every span
midpoint; observed: one span 9.4e-4 and 3.7e-4, two spans at most 1.1e-3 and 1.4e-3.
Uniform motion (V_app = ∞) must miss it: the wave passage is what is checked.
"""

from __future__ import annotations

import numpy as np
import pytest
from tests._records import synthetic_record, write_at2
from tests.crosscheck.harness import GroundMotion, trapezoid_integrate
from tests.crosscheck.reference import require_opensees

from vbipem.config import load_case
from vbipem.excitation.record import read_record
from vbipem.excitation.seismic import STANDARD_GRAVITY
from vbipem.solvers.drivers.history import history_driver

V_APP = 500.0
DT_RECORD = 0.01
TOL = 0.02

OVERRIDES = {
    "train.cars": [],
    "analysis.sources": ["seismic"],
    "seismic.v_app_m_s": V_APP,
    "bridge.n_spans": 2,
    "bridge.elements_per_span": 80,  # a girder node under every fastener (decisions.md D-342)
    "track.rail_elements_per_spacing": 1,
    "analysis.bridge_acceleration_cutoff_hz": "none",
    "analysis.seismic_damping_term": True,
    "analysis.n_modes": 300,
    "analysis.dt_s": 0.005,
    "analysis.workers": 1,
}


def _opensees_ground(path, x_supports: np.ndarray, times: np.ndarray) -> GroundMotion:
    """The support triple from the AT2 file, independently of vbipem's record route."""
    lines = path.read_text().splitlines()
    acc_g = np.array([float(tok) for ln in lines[4:] for tok in ln.split()])
    t_rec = np.arange(acc_g.size) * DT_RECORD
    a_rec = acc_g * STANDARD_GRAVITY
    dt = float(times[1] - times[0])
    tau = x_supports / V_APP
    # long enough for the last support's record to end at rest, then cut to the window
    t_long = np.arange(round((tau[-1] + t_rec[-1]) / dt) + 3) * dt
    acc = np.stack([np.interp(t_long - tj, t_rec, a_rec, left=0.0, right=0.0) for tj in tau])
    vel, disp = trapezoid_integrate(acc, dt)
    out = np.empty_like(acc)
    for j, tj in enumerate(tau):
        inside = (t_long >= tj) & (t_long <= tj + t_rec[-1])
        shapes = np.stack([inside * 1.0, inside * (t_long - tj)])
        vs, us = trapezoid_integrate(shapes, dt)
        m = np.array([[vs[0, -1], vs[1, -1]], [us[0, -1], us[1, -1]]])
        c = np.linalg.solve(m, [vel[j, -1], disp[j, -1]])
        out[j] = acc[j] - c @ shapes
    vel, disp = trapezoid_integrate(out, dt)
    n = times.size
    return GroundMotion(dt, disp[:, :n], vel[:, :n], out[:, :n], acc[:, :n], np.zeros(tau.size))


def _opensees_midspans(case, gm: GroundMotion) -> tuple[np.ndarray, np.ndarray]:
    """OpenSees' absolute lateral displacement and acceleration of every span midpoint."""
    import openseespy.opensees as ops
    from tests.crosscheck import opensees_model as om

    model = om.build_opensees(case, "structure", gm)
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("UmfPack")
    ops.algorithm("Linear", "-factorOnce")
    ops.integrator("Newmark", 0.5, 0.25)
    ops.analysis("Transient")
    nodes = model.midspan_node
    disp = np.zeros((gm.n_t, len(nodes)))
    acc = np.zeros_like(disp)
    for k in range(1, gm.n_t):
        if ops.analyze(1, gm.dt) != 0:
            raise RuntimeError(f"OpenSees analysis failed at step {k}")
        disp[k] = [ops.nodeDisp(nd, 2) for nd in nodes]
        acc[k] = [ops.nodeAccel(nd, 2) for nd in nodes]
    ops.wipe()
    return disp, acc


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize(
    ("n_spans", "n_samples"),
    [(1, 151), pytest.param(2, 251, marks=pytest.mark.slow)],
    ids=["one_span", "two_spans"],
)
def test_history_under_a_record_with_wave_passage_matches_opensees(tmp_path, n_spans, n_samples):
    """One span (1.5 s record) or two spans on a pier (2.5 s, slow), a record at 10 ms,
    V_app = 500 m/s (lag 48 ms per span): every midpoint within 2 % of OpenSees' peak in
    displacement and acceleration; uniform motion misses by more than 2 %."""
    require_opensees()
    case = load_case("paper").with_overrides({**OVERRIDES, "bridge.n_spans": n_spans})
    acc_g = synthetic_record(11, DT_RECORD, n_samples, 0.1)
    path = write_at2(tmp_path / "synthetic.AT2", acc_g, DT_RECORD)
    ds = history_driver(case, read_record(path))
    times = ds["time"].values
    x_sup = np.arange(n_spans + 1) * case.bridge.span_m
    gm = _opensees_ground(path, x_sup, times)
    ops_disp, ops_acc = _opensees_midspans(case, gm)
    vb_disp = ds["bridge_lateral_displacement"].values
    vb_acc = ds["bridge_lateral_acceleration"].values
    for s in range(n_spans):
        d = _rel(vb_disp[:, s], ops_disp[:, s])
        a = _rel(vb_acc[:, s], ops_acc[:, s])
        print(f"span {s + 1}: displacement {d:.2e}, acceleration {a:.2e}")
        assert d < TOL and a < TOL, (s, d, a)
    uniform = history_driver(
        case.with_overrides({"seismic.v_app_m_s": float("inf")}), read_record(path)
    )
    miss = max(
        _rel(uniform["bridge_lateral_acceleration"].values[:, s], ops_acc[:, s])
        for s in range(n_spans)
    )
    print(f"uniform motion: acceleration {miss:.2e}")
    assert miss > TOL

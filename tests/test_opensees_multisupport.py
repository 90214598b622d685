"""Multi-support seismic time histories: vbipem against an independent OpenSeesPy model.

Two routes to one answer. vbipem: the train-less structure in modal coordinates,
quasi-static decomposition u = R u_g + Φ q (Eqs. 34–46), the engine and Newmark integrator
of PEM. OpenSees (McKenna, Fenves & Scott, *OpenSees*, PEER / UC Berkeley): the same
structure in full DOFs — ``elasticBeamColumn`` girders, piers and rails, ``zeroLength``
fasteners with dashpots on ``rigidLink`` seats, ``equalDOF`` bearings, element Rayleigh
damping on girders and piers — driven by ``imposedMotion`` of every support in a
``MultipleSupport`` pattern (absolute formulation), Newmark average acceleration
(:mod:`tests.crosscheck.opensees_model`).

The default tests drive vbipem with the ground motion stored in
``tests/data/opensees_multisupport_<case>.npz`` and compare it with the OpenSees response
stored beside it (OpenSeesPy 3.7.1, UmfPack; written by ``python -m
tests.crosscheck.regenerate``): they need no OpenSees. The cases are
:data:`tests.crosscheck.reference.MULTISUPPORT_CASES`. The live tests at the end run
OpenSees on the stored ground motion and check that it still gives the stored response.

Why the tolerances (the model choices are docs/decisions.md O-1 to O-9; the observed values
are those of the stored data):

* With *all* modes the two codes solve the same discrete problem: the girder has a node
  under every fastener (``bridge.elements_per_span = 80``: 0.3 m elements), so both assemble
  the same element matrices, and the support triple (u, u̇, ü) obeys the Newmark relations
  exactly, so the decomposition is an exact change of variables. The results differ by
  round-off only, as max|a − b| / max|b|: 2.5e-10 in displacement and 1.2e-8 in
  acceleration with rails, 4.7e-13 and 2.3e-11 for the bridge alone; acceleration is
  amplified by the stiff modes (ω dt up to 10²). The tests allow 1e-7 and 1e-6: 40× and
  80× the observed, and far below the smallest modelling difference they must see —
  dropping the damping coupling −(C R + C_fg) u̇_g of Eq. 39 (the paper's Eq. 40) changes the
  acceleration by 6.9e-3 and the displacement by 5.7e-4.
* The Rayleigh coefficients come from each code's own eigen analysis of the bridge's first
  two modes (docs/decisions.md D-19): 6e-11 apart for the two-span bridge (allowed 1e-7),
  8.5e-9 and 1.5e-7 for the rail cases, whose OpenSees value is the ARPACK solution of the
  clustered torsional modes of the finely meshed girder (allowed 1e-6).
* With *truncated* modes the difference is the omitted modes' response. Above the
  excitation they respond quasi-statically, oᵀ(K⁻¹ − ΦΩ⁻²Φᵀ)F(t)
  (:func:`tests.crosscheck.harness.truncation_estimate`): the test requires the difference
  to match that estimate (displacement within 25 %, observed 4.8 %; acceleration — its
  second difference — within 30 %, observed 16 %) and to be small (displacement below 1e-5
  of the peak, observed 6.1e-7; acceleration below 1e-3, observed 1.5e-4).
* The stored OpenSees response is what OpenSees gives now to 1e-9 in displacement and 1e-7
  in acceleration (relative to the peak): the round-off floor of the problem, measured by
  changing OpenSees' linear solver (UmfPack → SparseGeneral or BandGeneral moves the
  response by at most 9.4e-11 and 4.1e-9), with a margin of 10 to 25. More than that means
  the OpenSees model or OpenSees itself gives another answer, and the data must be
  regenerated deliberately.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest
from tests.crosscheck import harness
from tests.crosscheck.reference import MULTISUPPORT_CASES, Stored, load_multisupport

from vbipem.solvers.engine import time_grid
from vbipem.structure import build_structure


def _vbipem(name: str) -> tuple[Any, Stored, harness.GroundMotion, np.ndarray, dict[str, Any]]:
    """vbipem's response of the output span to the stored ground motion of case ``name``:
    (system, stored data, ground motion, times, response)."""
    spec = MULTISUPPORT_CASES[name]
    stored = load_multisupport(name)
    case = spec.case()
    if spec.n_modes is None:  # all modes
        case = case.with_overrides({"analysis.n_modes": build_structure(case, spec.part).n_free})
    system = harness.vbipem_system(case, spec.part)
    if spec.n_modes is not None:
        assert system.n_q == spec.n_modes
    times = time_grid(system)
    assert times.size == stored.n_t
    np.testing.assert_allclose(times[1] - times[0], stored.dt, rtol=1e-15)
    np.testing.assert_allclose(system.structure.x_supports, stored.x_supports, atol=1e-12)
    if spec.part == "structure":  # the fastener layouts of the two models coincide
        np.testing.assert_allclose(system.structure.fastener_x, stored.fastener_x, atol=1e-12)
    gm = stored.ground_motion()
    return system, stored, gm, times, harness.run_vbipem(case, system, gm, times)


def _span(stored: Stored) -> int:
    return int(stored.meta["output_span"])


def test_ground_motion_is_newmark_consistent_and_causal() -> None:
    """The support triple satisfies the trapezoidal relations, starts at rest, is zero before
    the wave arrives (τ_j = x_j / V_app) and ends at rest."""
    case = (
        MULTISUPPORT_CASES["one_span_rails"]
        .case()
        .with_overrides({"bridge.n_spans": 3, "analysis.t_end_s": 6.0})
    )
    x = np.array([0.0, 24.0, 48.0, 72.0])
    t = np.arange(1201) * 0.005
    gm = harness.ground_motion(case, x, t, seed=5)
    dt = gm.dt
    np.testing.assert_allclose(
        np.diff(gm.vel, axis=1), 0.5 * dt * (gm.acc[:, 1:] + gm.acc[:, :-1]), atol=1e-15
    )
    np.testing.assert_allclose(
        np.diff(gm.disp, axis=1), 0.5 * dt * (gm.vel[:, 1:] + gm.vel[:, :-1]), atol=1e-15
    )
    for j, xj in enumerate(x):
        before = t < xj / 500.0
        assert np.all(gm.acc[j, before] == 0.0) and np.all(gm.disp[j, before] == 0.0)
        assert np.any(gm.acc[j, ~before] != 0.0)
    assert np.allclose(gm.vel[:, -1], 0.0, atol=1e-14)
    assert np.allclose(gm.disp[:, -1], 0.0, atol=1e-14)
    # the baseline correction is a small change of the sampled acceleration
    assert gm.correction.max() < 0.05


def test_stored_ground_motion_is_a_multi_support_motion_at_rest_at_both_ends() -> None:
    """The stored support accelerations integrate (trapezoidally) to a motion that starts
    and ends at rest and differs between the supports."""
    for name in MULTISUPPORT_CASES:
        gm = load_multisupport(name).ground_motion()
        scale = np.abs(gm.disp).max()
        assert np.allclose(gm.disp[:, [0, -1]], 0.0, atol=1e-10 * scale), name
        assert np.allclose(gm.vel[:, [0, -1]], 0.0, atol=1e-10 * np.abs(gm.vel).max()), name
        assert not np.allclose(gm.disp[0], gm.disp[1]), name


def test_one_span_with_rails_matches_stored_opensees_with_all_modes() -> None:
    """One span, rails on 2 × 54 fasteners, approaches moving with their abutments: with all
    modes vbipem and OpenSees agree to round-off; dropping the Eq. 39 damping term does not."""
    system, stored, gm, times, vb = _vbipem("one_span_rails")
    span = _span(stored)
    d = harness.agreement(vb["disp"][:, span], stored.opensees_disp)
    a = harness.agreement(vb["acc"][:, span], stored.opensees_acc)
    assert d["max_rel"] < 1e-7, d
    assert a["max_rel"] < 1e-6, a
    np.testing.assert_allclose(system.structure.rayleigh, stored.rayleigh, rtol=1e-6)
    # the paper's Eq. 40 (damping coupling of the quasi-static motion dropped) is visible
    case = system.case
    off = case.with_overrides({"analysis.seismic_damping_term": False})
    vb_off = harness.run_vbipem(off, dataclasses.replace(system, case=off), gm, times)
    assert harness.agreement(vb_off["acc"][:, span], stored.opensees_acc)["max_rel"] > 1e-3


def test_two_span_bridge_with_pier_matches_stored_opensees_with_all_modes() -> None:
    """Two spans on a pier (pier-base motion, equalDOF bearings, Rayleigh on girder and pier
    elements), bridge alone: identical discretisations, so round-off agreement."""
    system, stored, gm, _, vb = _vbipem("two_span_bridge")
    span = _span(stored)
    assert gm.disp.shape[0] == 3
    # Rayleigh coefficients from modes 1-2 of each code's own bridge (D-19) coincide
    np.testing.assert_allclose(stored.rayleigh, system.structure.rayleigh, rtol=1e-7)
    d = harness.agreement(vb["disp"][:, span], stored.opensees_disp)
    a = harness.agreement(vb["acc"][:, span], stored.opensees_acc)
    assert d["max_rel"] < 1e-7, d
    assert a["max_rel"] < 1e-6, a


def test_two_spans_with_rails_truncated_modes_differ_by_the_omitted_modes() -> None:
    """Two spans, one pier, rails on fasteners, the default dt, 300 of 1,734 modes: the
    vbipem − OpenSees difference is the quasi-static response of the omitted modes
    (displacement within 25 %, acceleration within 30 % of that estimate) and small."""
    system, stored, gm, _, vb = _vbipem("two_span_rails_truncated")
    span = _span(stored)
    np.testing.assert_allclose(system.structure.rayleigh, stored.rayleigh, rtol=1e-6)
    est = harness.truncation_estimate(system, gm, span)
    e = vb["disp"][:, span] - stored.opensees_disp
    peak = np.abs(stored.opensees_disp).max()
    assert np.abs(est).max() > 1e-8 * peak  # the truncation is measurable ...
    assert np.abs(e + est).max() < 0.25 * np.abs(est).max()  # ... and explains the difference
    assert np.abs(e).max() < 1e-5 * peak
    dt = gm.dt
    est_dd = np.zeros_like(est)
    est_dd[1:-1] = (est[2:] - 2 * est[1:-1] + est[:-2]) / dt**2
    ea = vb["acc"][:, span] - stored.opensees_acc
    assert np.abs(ea + est_dd).max() < 0.3 * np.abs(est_dd).max()
    assert np.abs(ea).max() < 1e-3 * np.abs(stored.opensees_acc).max()


#: live OpenSees runs longer than about 20 s (3,000 steps of 1,734 equations: about 60 s);
#: the others take about 4 s (one span with rails) and under 1 s (the bridge alone)
SLOW_LIVE = {"two_span_rails_truncated"}


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(name, marks=[pytest.mark.slow] if name in SLOW_LIVE else [])
        for name in MULTISUPPORT_CASES
    ],
)
def test_stored_opensees_response_is_what_opensees_gives(name: str) -> None:
    """OpenSees run now on the stored ground motion gives the stored response."""
    pytest.importorskip("openseespy.opensees")
    from tests.crosscheck.regenerate import check_multisupport

    r = check_multisupport(name)
    assert r["disp"] < 1e-9, r
    assert r["acc"] < 1e-7, r
    assert r["rayleigh"] < 1e-9, r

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

Why the tolerances (the model choices are docs/decisions.md D-340 to D-348; the observed values
are those of the stored data). Every tolerance against the stored output is derived from
what limits the compared quantity; the observed values are quoted to show the margin:

* What the stored file keeps: float64 (``.npz``), 16 significant digits, so storing adds
  1e-16 relative: nothing.
* With *all* modes the two codes solve the same discrete problem: the girder has a node
  under every fastener (``bridge.elements_per_span = 80``: 0.3 m elements), so both assemble
  the same element matrices, and the support triple (u, u̇, ü) obeys the Newmark relations
  exactly, so the decomposition is an exact change of variables. They differ by round-off
  only, whose size is measured by changing each code's linear algebra and nothing else:
  OpenSees' solver UmfPack → BandGeneral or SparseGeneral moves its response (relative to
  the peak) by 1.2e-10 in displacement and 1.0e-8 in acceleration with rails (1.5e-14 and
  2.7e-12 for the bridge alone); vbipem's eigen solver LAPACK ``?sygvx`` → ``?sygvd`` or
  ``?sygv`` moves its response by 3.8e-11 and 3.8e-9 (2.2e-14 and 2.4e-12). Acceleration is
  the worse conditioned quantity: the stiff fastener and rail modes (ω dt up to 2·10⁴ with
  rails) amplify round-off through ü = 4(u_{n+1} − u_n)/dt² − …. The tolerance is 10× the
  larger of the sum of the two floors and the observed difference (:data:`ALL_MODES_TOL`):
  rails, floors 1.6e-10 and 1.4e-8 against observed 1.0e-10 and 1.0e-8, allowed 2e-9 and
  2e-7; bridge alone, observed 2.1e-13 and 9.7e-12 above the floors (3.7e-14, 5.1e-12: the
  quasi-static part R u_g is formed differently by the two codes, which no solver change
  measures), allowed 2e-12 and 1e-10. The eigenvalues the modal route uses must be
  accurate relative to themselves: a relative error ε of a mode's ω² shifts its phase by
  π f t ε, which over the 4 s record of a 20 Hz mode is 250 ε relative; a Rayleigh–Ritz step
  over all 911 modes (λ_max/λ_1 = 8·10⁹) put the lowest eigenvalues ε_mach λ_max/λ_1 ≈ 7e-7
  off and the acceleration 1.3e-6 off (docs/decisions.md D-61). Far below either tolerance
  is the smallest modelling difference the tests must see: dropping the damping coupling
  −(C R + C_fg) u̇_g of Eq. 39 (the paper's Eq. 40) changes the acceleration by 6.9e-3.
* The Rayleigh coefficients come from each code's own eigen analysis of the bridge's first
  two modes (docs/decisions.md D-19); a₀ = 2ζω₁ω₂/(ω₁+ω₂) and a₁ = 2ζ/(ω₁+ω₂) carry the
  frequencies' round-off, measured the same way: OpenSees' ARPACK (``-genBandArpack``) →
  LAPACK (``-fullGenLapack``) moves them by 1.3e-10 on the 80-element girder of the rail
  cases and 2.3e-15 on the two-span bridge, vbipem's dense → ARPACK solver by 2.7e-11 and
  0: allowed 10× the sum, 2e-9 and 5e-14 (:data:`RAYLEIGH_RTOL`); observed 3.0e-12 and
  1.1e-15.
* With *truncated* modes the difference is the omitted modes' response. Above the
  excitation they respond quasi-statically, oᵀ(K⁻¹ − ΦΩ⁻²Φᵀ)F(t)
  (:func:`tests.crosscheck.harness.truncation_estimate`): the test requires the difference
  to match that estimate (displacement within 25 %, observed 3.4 %; acceleration — its
  second difference — within 30 %, observed 14 %: the estimate neglects the omitted modes'
  inertia, O(ω²/ω_omitted²), and damping) and to be small (displacement below 1e-5 of the
  peak, observed 4.3e-7; acceleration below 1e-3, observed 1.4e-4).
* The stored OpenSees response is what OpenSees gives now to 1e-9 in displacement and 1e-7
  in acceleration (relative to the peak): 10× the round-off floor of the problem measured
  above by changing OpenSees' linear solver (1.2e-10 and 1.0e-8). More than that means the
  OpenSees model or OpenSees itself gives another answer, and the data must be regenerated
  deliberately.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest
from tests.crosscheck import harness
from tests.crosscheck.reference import (
    MULTISUPPORT_CASES,
    Stored,
    load_multisupport,
    require_opensees,
)

from vbipem.solvers.columns.engine import time_grid
from vbipem.structure import build_structure

#: max|vbipem − OpenSees| / max|OpenSees| allowed with all modes, (displacement,
#: acceleration): 10× the round-off floor of each case (module docstring)
ALL_MODES_TOL = {"one_span_rails": (2e-9, 2e-7), "two_span_bridge": (2e-12, 1e-10)}
#: relative tolerance of the Rayleigh coefficients: 10× the eigen solvers' floor
RAYLEIGH_RTOL = {"rails": 2e-9, "bridge": 5e-14}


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
    tol_d, tol_a = ALL_MODES_TOL["one_span_rails"]
    assert d["max_rel"] < tol_d, d
    assert a["max_rel"] < tol_a, a
    np.testing.assert_allclose(
        system.structure.rayleigh, stored.rayleigh, rtol=RAYLEIGH_RTOL["rails"]
    )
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
    np.testing.assert_allclose(
        stored.rayleigh, system.structure.rayleigh, rtol=RAYLEIGH_RTOL["bridge"]
    )
    d = harness.agreement(vb["disp"][:, span], stored.opensees_disp)
    a = harness.agreement(vb["acc"][:, span], stored.opensees_acc)
    tol_d, tol_a = ALL_MODES_TOL["two_span_bridge"]
    assert d["max_rel"] < tol_d, d
    assert a["max_rel"] < tol_a, a


def test_two_spans_with_rails_truncated_modes_differ_by_the_omitted_modes() -> None:
    """Two spans, one pier, rails on fasteners, the default dt, 300 of 1,734 modes: the
    vbipem − OpenSees difference is the quasi-static response of the omitted modes
    (displacement within 25 %, acceleration within 30 % of that estimate) and small."""
    system, stored, gm, _, vb = _vbipem("two_span_rails_truncated")
    span = _span(stored)
    np.testing.assert_allclose(
        system.structure.rayleigh, stored.rayleigh, rtol=RAYLEIGH_RTOL["rails"]
    )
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
    require_opensees()
    from tests.crosscheck.regenerate import check_multisupport

    r = check_multisupport(name)
    assert r["disp"] < 1e-9, r
    assert r["acc"] < 1e-7, r
    assert r["rayleigh"] < 1e-9, r

"""The residual rail model (``analysis.rail_model = "residual"``, decisions.md D-39): the
bridge's modes plus one moving residual coordinate per wheelset DOF carrying the rail's
static flexibility and mass that the modes miss."""

from __future__ import annotations

from functools import partial

import numpy as np
import pytest
import scipy.sparse.linalg as spl
from tests._cli import cli

import vbipem
from vbipem.errors import CaseError
from vbipem.structure import (
    build_structure,
    modal_basis,
    residual_flexibility,
    residual_mass_flexibility,
)
from vbipem.structure.residual_band import bridge_modes, rail_energy_fraction, residual_band


@pytest.fixture(scope="module")
def two_spans(paper_case):
    # a 1 s run-in: the automatic one (15.8 s for the motor car) lengthens the approach, and
    # with it the residual band, fivefold; what these tests check does not depend on it
    return paper_case.with_overrides(
        {"bridge.n_spans": 2, "train.cars": ["motor"], "analysis.run_in_s": 1.0}
    )


@pytest.fixture(scope="module")
def structure_and_modes(two_spans):
    st = build_structure(two_spans)
    return st, bridge_modes(st, 40)


def test_bridge_modes_leave_out_only_the_rails_own_modes(structure_and_modes):
    """Below the rails' lateral cut-on √(k_f/(s m))/2π = 144.5 Hz (a rail on its fasteners)
    every mode of the structure is a bridge mode and is kept; the modes left out all lie
    above it and carry most of their kinetic energy in the rails."""
    st, modes = structure_and_modes
    k_f, s, m = 3.0e7, 0.6, 60.64
    cut_on = np.sqrt(k_f / (s * m)) / (2 * np.pi)
    assert cut_on == pytest.approx(144.5, abs=0.1)
    below = modal_basis(st, st.n_free, max_frequency_hz=0.98 * cut_on)
    kept_below = modes.frequency_hz[modes.frequency_hz < 0.98 * cut_on]
    np.testing.assert_allclose(kept_below, below.frequency_hz[: kept_below.size], rtol=1e-8)
    assert kept_below.size == below.n_modes or modes.n_modes == kept_below.size
    everything = modal_basis(st, 200)
    left_out = ~np.isin(np.round(everything.omega, 6), np.round(modes.omega, 6))
    left_out &= everything.omega <= modes.omega[-1]
    assert np.all(everything.frequency_hz[left_out] > cut_on - 1.0)
    assert np.all(rail_energy_fraction(st, everything)[left_out] > 0.5)


def test_the_band_gives_the_residual_flexibility_and_mass_of_its_definition(
    structure_and_modes,
):
    """N (K⁻¹ − Φ Ω⁻² Φᵀ) Nᵀ and N (K⁻¹ M K⁻¹ − Φ Ω⁻⁴ Φᵀ) Nᵀ between contact points 2.5 m
    apart (one bogie): the band of node blocks equals the direct sparse solve of the whole
    matrix to round-off."""
    st, modes = structure_and_modes
    band = residual_band(st, modes, width=12)
    xs = np.array([10.0, 12.5])
    it = st.rail_interpolation(xs)
    f_full, g_full, _ = band.full_parts(it.dofs.reshape(8, 4), it.N.reshape(8, 4))
    nphi = it.matrix(st.n_free) @ modes.phi
    F = f_full - (nphi / modes.omega**2) @ nphi.T
    G = g_full - (nphi / modes.omega**4) @ nphi.T
    F_ref = residual_flexibility(st, modes, xs, coupled=True).reshape(8, 8)
    G_ref = residual_mass_flexibility(st, modes, xs, coupled=True).reshape(8, 8)
    np.testing.assert_allclose(F, F_ref, rtol=0, atol=1e-10 * np.abs(F_ref).max())
    np.testing.assert_allclose(G, G_ref, rtol=0, atol=1e-10 * np.abs(G_ref).max())
    # the two wheels of a bogie share a few per cent of their residual flexibility
    assert 0.005 < abs(F[1, 5] / F[1, 1]) < 0.1


@pytest.mark.slow
def test_the_band_is_the_same_from_two_forked_workers(structure_and_modes):
    """The node chunks shared among two forked workers (each node's blocks written by the
    worker that owns it, the mirrored ones filled after the merge) give the band of one
    process, to the last bit."""
    from vbipem.forked import fork_available

    if not fork_available():
        pytest.skip("no fork on this platform")
    st, modes = structure_and_modes
    one = residual_band(st, modes, width=12, chunk=16, order=2, workers=1)
    two = residual_band(st, modes, width=12, chunk=16, order=2, workers=2)
    assert one.krylov is not None and two.krylov is not None
    for name in ("flex", "mass", "damp"):
        np.testing.assert_array_equal(getattr(one, name), getattr(two, name))
    for name in ("damp12", "mass12", "mass22", "damp22"):
        np.testing.assert_array_equal(getattr(one.krylov, name), getattr(two.krylov, name))


@pytest.mark.parametrize("f_hz, pade_tol", [(25.0, 1e-3), (50.0, 3e-3)])
def test_the_residual_receptance_is_the_pade_approximant(structure_and_modes, f_hz, pade_tol):
    """The driving-point receptance of the rail under a wheel on the bridge, against the
    full model's (K − ω² M)⁻¹ (sparse solve): the bridge modes plus (K_r − ω² M_r)⁻¹ with
    K_r = F⁻¹, M_r = K_r G K_r are within ``pade_tol`` below the rails' cut-on, where the
    static correction alone is several times further off."""
    st, modes = structure_and_modes
    x = np.array([12.3])
    N = st.rail_interpolation(x).matrix(st.n_free)
    F = residual_flexibility(st, modes, x)[0]
    G = residual_mass_flexibility(st, modes, x)[0]
    Kr = np.linalg.inv(F)
    Mr = Kr @ G @ Kr
    w = 2 * np.pi * f_hz
    exact = N @ spl.spsolve((st.K - w * w * st.M).tocsc(), N.T.toarray())
    nphi = N @ modes.phi
    modal = (nphi / (modes.omega**2 - w * w)) @ nphi.T
    pade = modal + np.linalg.inv(Kr - w * w * Mr)
    static = modal + F
    for c in (0, 1):  # lateral and vertical of the left rail
        err = abs(pade[c, c] / exact[c, c] - 1)
        assert err < pade_tol
        assert abs(static[c, c] / exact[c, c] - 1) > 4 * err


@pytest.fixture(scope="module")
def order_two_system(two_spans):
    from vbipem.coupling.system import build_system

    # no run-in: the identity holds on any approach, and a shorter one keeps the band small
    over = {"analysis.n_modes": 40, "analysis.residual_order": 2, "analysis.run_in_s": 0.0}
    return build_system(two_spans.with_overrides(over))


def _contact_rows(system, t):
    """Γ N (3 N_w × n_free) of every wheelset at time t, as a dense array."""
    st = system.structure
    nm = st.rail_interpolation(system.wheel_positions(t)).matrix(st.n_free).toarray()
    return np.vstack([system.gamma @ nm[4 * w : 4 * w + 4] for w in range(system.n_wheelsets)])


@pytest.mark.slow
def test_the_second_residual_vector_is_the_rayleigh_ritz_projection(two_spans):
    """The order-2 blocks that :mod:`vbipem.coupling.residual_coordinates` assembles from the band
    and the modal rows equal the Rayleigh–Ritz matrices of M, C, K on the explicit vectors [ψ₁ K_r,
    (ψ₂ − ψ₁ K_r D) σ], ψ₁ = R Aᵀ, ψ₂ = R C ψ₁, R = K⁻¹ − Φ Ω⁻² Φᵀ (sparse solves); the second
    vectors leave the contact points still. (The coupling distance is raised to 30 m so that every
    wheelset pair of the car is kept, as the explicit vectors keep it.)"""
    from vbipem.coupling import residual_coordinates as res
    from vbipem.coupling.system import build_system

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(res, "RESIDUAL_COUPLING_M", 30.0)
        case = two_spans.with_overrides({"analysis.n_modes": 40, "analysis.residual_order": 2})
        sys_ = build_system(case)
        t = 0.8
        W, Wd, _ = sys_.contact_rows(t, sys_.modes.phi)
        Ks, Cs, Ms, Czq = res.residual_matrices(sys_, t, W, Wd)[:4]
    assert sys_.residual_order == 2 and sys_.n_z == 6 * sys_.n_wheelsets
    st, phi, om = sys_.structure, sys_.modes.phi, sys_.modes.omega
    lu = spl.splu(st.K.tocsc())

    def R(x):
        return lu.solve(x) - phi @ ((phi.T @ x) / om[:, None] ** 2)

    A = _contact_rows(sys_, t)
    psi1 = R(A.T)
    psi2 = R(np.asarray(st.C @ psi1))
    F, D = A @ psi1, psi1.T @ (st.C @ psi1)
    Kr = np.linalg.inv(F)
    r = F.shape[0]
    k22 = psi2.T @ (st.K @ psi2) - D @ Kr @ D
    sig = np.sqrt(np.diag(Kr) / np.diag(k22))
    B = np.hstack([psi1 @ Kr, (psi2 - psi1 @ Kr @ D) * sig])
    np.testing.assert_allclose(A @ B[:, r:], 0.0, atol=1e-8 * np.abs(A @ B[:, :r]).max())
    for got, X in ((Ks, st.K), (Ms, st.M), (Cs, st.C)):
        want = B.T @ (X @ B)
        scale = np.abs(np.diag(want))
        err = np.abs(got - want) / np.sqrt(np.outer(scale, scale))
        assert err.max() < 1e-7
    want = B.T @ (st.C @ phi)
    err = np.abs(Czq - want) / np.abs(want).max()
    assert err.max() < 1e-7


@pytest.mark.parametrize(
    "f_hz, tol",
    [
        pytest.param(25.0, 1e-3, marks=pytest.mark.slow),
        (50.0, 2e-3),
        pytest.param(75.0, 5e-3, marks=pytest.mark.slow),
    ],
)
def test_the_second_residual_vector_makes_the_damped_receptance_exact(order_two_system, f_hz, tol):
    """The damped receptance under every wheel of the coupled structure blocks,
    W_s (K_s + iω C_s − ω² M_s)⁻¹ W_sᵀ, against the full model's A (K + iωC − ω²M)⁻¹ Aᵀ
    (sparse solve): with the damping's Krylov direction within ``tol``; the single static
    residual vector is at least five times further off (the fasteners' c ω/k ≈ 0.5 at
    50 Hz, docs/validation.md)."""
    import dataclasses

    from vbipem.coupling.residual_coordinates import structure_blocks
    from vbipem.structure.residual_band import residual_band

    sys2 = order_two_system
    band1 = residual_band(sys2.structure, sys2.modes, sys2.residual.width, order=1)
    sys1 = dataclasses.replace(sys2, residual=band1, residual_order=1)
    st, t = sys2.structure, 0.8
    w = 2 * np.pi * f_hz
    A = _contact_rows(sys2, t)
    Z = (st.K + 1j * w * st.C - w * w * st.M).tocsc()
    exact = np.diag(A @ spl.spsolve(Z, A.T.astype(complex)))
    errs = []
    for s in (sys1, sys2):
        W, Wd, Wdd = s.contact_rows(t, s.modes.phi)
        b = structure_blocks(s, t, W, Wd, Wdd, convective=False)  # a train at rest
        H = b.W @ np.linalg.solve(b.K + 1j * w * b.C - w * w * b.M, b.W.T)
        errs.append(np.abs(np.abs(np.diag(H)) / np.abs(exact) - 1).max())
    assert errs[1] < tol
    assert errs[0] > 5 * errs[1]


@pytest.mark.parametrize("x_m", [12.3, -20.0])
def test_a_third_residual_vector_changes_the_damped_receptance_little(structure_and_modes, x_m):
    """Explicit Rayleigh–Ritz on [Φ, ψ₁, …, ψ_k], ψ_{k+1} = R C ψ_k, for the four contact
    points of a wheelset on the bridge (12.3 m) and on the approach (−20 m): the damped
    driving-point receptance against the full model's N (K + iωC − ω²M)⁻¹ Nᵀ at 50 and
    75 Hz. One vector is percents off; two are within 0.4 %, and a third moves them by
    less than 0.3 %: the Krylov sequence has converged at the default order."""
    st, modes = structure_and_modes
    K, M, C = st.K.tocsc(), st.M.tocsc(), st.C.tocsc()
    lu = spl.splu(K)
    phi, om = modes.phi, modes.omega

    def R(x):
        return lu.solve(x) - phi @ ((phi.T @ x) / om[:, None] ** 2)

    N = st.rail_interpolation(np.array([x_m])).matrix(st.n_free).toarray()
    psi = [R(N.T)]
    for _ in range(2):
        psi.append(R(np.asarray(C @ psi[-1])))
    for f_hz in (50.0, 75.0):
        w = 2 * np.pi * f_hz
        exact = N @ spl.spsolve((K + 1j * w * C - w * w * M).tocsc(), N.T.astype(complex))
        err = []
        for k in (1, 2, 3):
            T = np.hstack([phi, *psi[:k]])
            Z = T.T @ (K @ T) + 1j * w * (T.T @ (C @ T)) - w * w * (T.T @ (M @ T))
            H = N @ T @ np.linalg.solve(Z, T.T @ N.T)
            err.append(np.abs(np.abs(np.diag(H)) / np.abs(np.diag(exact)) - 1)[:2].max())
        assert err[0] > 0.015
        assert err[1] < 0.004
        assert abs(err[2] - err[1]) < 0.003


def _store(Y, k, y):
    Y[k] = y


def _wheel_sds(case):
    r = vbipem.run_pem(case)
    keys = ("wheel_vertical_force", "wheel_lateral_force", "bridge_vertical_acceleration")
    return {k: float(r[k].max()) for k in keys} | {"n_modes": r.attrs["n_modes"]}


def _mode_count_case(two_spans):
    return two_spans.with_overrides(
        {
            "analysis.sources": ["track"],
            "analysis.n_frequencies": 16,
            "analysis.t_end_s": 0.5,
            "analysis.run_in_s": 0.5,
        }
    )


def test_wheel_forces_do_not_depend_on_the_mode_count(two_spans):
    """From 40 bridge modes to all of them below the rails' lowest mode (55 here, D-49) the
    residual model's wheel-force SDs and the bridge's vertical acceleration move by less
    than 1 % (a basis that took the girder-like modes above the cut-on moved the vertical
    force by 2.6 and the bridge by 3.9 points in docs/validation.md)."""
    case = _mode_count_case(two_spans)
    res = [
        _wheel_sds(case.with_overrides({"analysis.rail_model": "residual", "analysis.n_modes": n}))
        for n in (40, 100)
    ]
    # 100 asked: the basis stops at the 55 below the rails' lowest mode
    assert res[0].pop("n_modes") == 40 and res[1].pop("n_modes") == 55
    for key in res[0]:
        assert res[1][key] == pytest.approx(res[0][key], rel=1e-2), key


@pytest.mark.slow
def test_the_modal_rails_wheel_forces_are_a_property_of_the_truncation(two_spans):
    """The paper's modal rail moves its vertical force by more than 20 % from 40 to 400
    modes, when its basis takes in the rails' own modes: its forces depend on the mode
    count, which the residual rail's do not (the test above)."""
    case = _mode_count_case(two_spans)
    modal = [
        _wheel_sds(case.with_overrides({"analysis.rail_model": "modal", "analysis.n_modes": n}))
        for n in (40, 400)
    ]
    assert abs(modal[1]["wheel_vertical_force"] / modal[0]["wheel_vertical_force"] - 1) > 0.2


def test_static_correction_does_not_apply_to_the_residual_rail(paper_case):
    with pytest.raises(CaseError, match="static_correction") as err:
        paper_case.with_overrides(
            {"analysis.rail_model": "residual", "analysis.contact": "static_correction"}
        )
    assert err.value.key.endswith("contact")


def test_auto_residual_order_follows_the_fasteners_loss_factor_at_the_bands_top(paper_case):
    """``analysis.residual_order = "auto"`` (the default, decisions.md D-50): two vectors
    where the fasteners' loss factor c ω/k at the track band's top, ω = 2π V/λ_min, exceeds
    0.7. On the paper's track the lateral fastener (c/k = 6e4/3e7 s; vertically 1.5e-3 s)
    crosses it at V = 0.7 λ_min k/(2π c) = 61.84 m/s = 222.6 km/h with λ_min = 1.11 m: one
    vector for the paper case at 210 km/h, two from 223 km/h; undamped fasteners never need
    the damping's direction; an explicit order is kept."""
    from vbipem.coupling.residual_coordinates import residual_order

    def order(**sets):
        return residual_order(paper_case.with_overrides(sets))

    v_cross = 0.7 * 1.11 * 3.0e7 / (2 * np.pi * 6.0e4) * 3.6
    assert v_cross == pytest.approx(222.6, abs=0.05)
    assert paper_case.analysis.residual_order == "auto" and order() == 1
    assert order(**{"train.speed_kmh": v_cross - 0.1}) == 1
    assert order(**{"train.speed_kmh": v_cross + 0.1}) == 2
    assert order(**{"train.speed_kmh": 420.0, "analysis.residual_order": 1}) == 1
    assert order(**{"train.speed_kmh": 110.0, "analysis.residual_order": 2}) == 2
    undamped = {
        "track.fastener_lateral_damping_ns_m": 0.0,
        "track.fastener_vertical_damping_ns_m": 0.0,
    }
    assert order(**{"train.speed_kmh": 420.0, **undamped}) == 1
    # vertically c/k = 1.5e-3 s alone crosses 0.7 at 0.7 λ_min/(2π 1.5e-3 s) = 296.7 km/h
    lateral_undamped = {"track.fastener_lateral_damping_ns_m": 0.0}
    assert order(**{"train.speed_kmh": 296.0, **lateral_undamped}) == 1
    assert order(**{"train.speed_kmh": 298.0, **lateral_undamped}) == 2


@pytest.mark.parametrize(
    "sets",
    [
        ['analysis.contact="paper"', "analysis.residual_order=2"],
        ['analysis.rail_model="modal"', "analysis.residual_order=2"],
        ["analysis.residual_order=3"],
        ['analysis.residual_order="2"'],
        ['analysis.residual_order="bogus"'],
    ],
)
def test_a_residual_order_that_does_not_apply_is_refused(tmp_path, sets):
    """A second residual vector on the modal rail (the paper's contact, or rail_model modal),
    or an order that is not 1, 2 or "auto": exit 2, the key named, no traceback, nothing
    written."""
    args = [a for s in sets for a in ("--set", s)]
    r = cli("run", *args, "--out", str(tmp_path / "r.nc"), cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert "analysis.residual_order" in r.stderr and "Traceback" not in r.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_wheel_forces_match_the_full_finite_element_model(two_spans):
    """One motor car at 210 km/h over two spans, one irregularity sample, elastic contact:
    the residual model (40 bridge modes, dt = 1 ms) against the full finite-element model
    in physical coordinates (:func:`tests.crosscheck.full_fe.simulate_full`, dt = 0.5 ms): the RMS
    of the vertical wheel force within 2 %, of the car body's vertical acceleration within
    0.5 %. The paper's modal rail (500 modes) is more than 5 % off the same reference."""
    from tests.crosscheck.full_fe import simulate_full

    from vbipem.solvers.columns.engine import Engine, time_grid
    from vbipem.solvers.drivers.mcm import sample_block
    from vbipem.solvers.integration.modal_trapezoid import prepared_system

    base = two_spans.with_overrides(
        {
            "analysis.sources": ["track"],
            "analysis.contact": "hertz_linear",
            "analysis.t_end_s": 1.0,
            "analysis.run_in_s": 0.5,
        }
    )

    def rms(a):
        return float(np.sqrt(np.mean(np.abs(a) ** 2, axis=0)).max())

    ref_case = base.with_overrides({"analysis.dt_s": 5e-4, "analysis.n_modes": 10})
    ref_sys = prepared_system(ref_case)
    blk = sample_block(ref_case, ref_sys, time_grid(ref_sys), [np.random.default_rng(5)])
    full = simulate_full(ref_sys, blk)
    ref = {
        "wheel_vertical_force": rms(full.wheel_vertical_force),
        "car_vertical_acceleration": rms(full.car_vertical_acceleration),
    }
    got = {}
    for rail, n in (("residual", 40), ("modal", 500)):
        case = base.with_overrides(
            {"analysis.dt_s": 1e-3, "analysis.rail_model": rail, "analysis.n_modes": n}
        )
        s = prepared_system(case)
        times = time_grid(s)
        Y = np.zeros((times.size, 0, 1))
        eng = Engine(s, [sample_block(case, s, times, [np.random.default_rng(5)])])
        Y = np.zeros((times.size, eng.layout.size, 1))
        eng.run(times, partial(_store, Y))
        L = eng.layout.slices
        got[rail] = {k: rms(Y[:, L[k], 0]) for k in ref}
    assert got["residual"]["wheel_vertical_force"] == pytest.approx(
        ref["wheel_vertical_force"], rel=0.02
    )
    assert got["residual"]["car_vertical_acceleration"] == pytest.approx(
        ref["car_vertical_acceleration"], rel=0.005
    )
    assert abs(got["modal"]["wheel_vertical_force"] / ref["wheel_vertical_force"] - 1) > 0.05


def test_the_papers_contact_is_perfect_contact_on_the_modal_rail(two_spans):
    """``analysis.contact = "paper"`` runs the paper's method whatever ``rail_model`` says:
    the same system and the same SDs as the modal rail under perfect contact."""
    base = two_spans.with_overrides(
        {
            "analysis.sources": ["track"],
            "analysis.n_frequencies": 6,
            "analysis.t_end_s": 0.1,
            "analysis.run_in_s": 0.0,
            "analysis.n_modes": 40,
        }
    )
    paper = base.with_overrides({"analysis.contact": "paper"})
    assert paper.analysis.rail_model == "residual"
    a = vbipem.run_pem(paper)
    b = vbipem.run_pem(base.with_overrides({"analysis.rail_model": "modal"}))
    assert a.attrs["rail_model"] == "modal" and a.attrs["n_residual"] == 0
    for k in ("wheel_vertical_force", "bridge_vertical_acceleration"):
        np.testing.assert_allclose(a[k].values, b[k].values, rtol=1e-12, atol=0)


@pytest.mark.slow
def test_pem_sds_match_the_full_finite_element_model():
    """PEM through both models, one motor car at 210 km/h over two spans, the track source
    (24 frequencies per component), elastic contact with the same lateral spring in both
    (decisions.md D-40): the SDs of the residual rail (40 bridge modes, dt = 2 ms) against
    the full finite-element model driven by the same pseudo-excitation columns (dt = 0.5 ms,
    Σ |ỹ|² over the columns, its bridge accelerations through the same 30 Hz low-pass;
    :mod:`tests.crosscheck.pem_full_fe`). Largest SD over time and elements: with one
    residual vector and the prewarped track input (D-48), as by default, and with two per
    wheelset DOF (D-45) every output within 2 % (wheel vertical and lateral forces, offload
    factor, car bodies, bridge), the second vector closer in the lateral force and the
    offload factor; the same with every bridge mode below the rails' lowest mode (D-49);
    the bridge's vertical acceleration, with the residual shapes' girder motion, within 1 %;
    without the prewarp the lateral force is more than 2 % off at this time step, and the
    vertical force and the bridge's vertical acceleration further off than with it. The
    basis with the mode clusters above the rails' cut-on and every wheelset pair coupled
    agrees with the default's within 0.5 %; the one that took only their girder-like members
    with the 6 m coupling has the vertical force more than 1.5 % higher."""
    from tests.crosscheck.pem_full_fe import base_case, reference_sds, uncapped_sds, vbipem_sds

    base = base_case(210.0)
    ref = reference_sds(base)
    one = vbipem_sds(base, dt_s=2e-3)
    two = vbipem_sds(base, dt_s=2e-3, residual_order=2)
    every = vbipem_sds(base, dt_s=2e-3, n_modes=250)
    plain = vbipem_sds(base, dt_s=2e-3, frequency_prewarp=False)
    assert set(one) == set(two) == set(every) == set(ref)
    for k, want in ref.items():
        for got in (one, two, every):
            assert got[k] == pytest.approx(want, rel=0.02), k
    for got in (one, two, every):
        assert got["bridge_vertical_acceleration"] == pytest.approx(
            ref["bridge_vertical_acceleration"], rel=0.01
        )
    for k in ("wheel_lateral_force", "offload_factor"):
        assert abs(two[k] / ref[k] - 1) < abs(one[k] / ref[k] - 1), k
    assert abs(plain["wheel_lateral_force"] / ref["wheel_lateral_force"] - 1) > 0.02
    # D-49: the basis taking the mode clusters above the cut-on (rail share ≤ 0.95) with every
    # wheelset pair coupled agrees with the basis stopped below it; the basis that took only
    # their girder-like members, with the short-range coupling, has the vertical force high
    check = uncapped_sds(base, 0.95, 250, 30.0)
    before = uncapped_sds(base, 0.5, 72, 6.0)
    for k, want in every.items():
        assert check[k] == pytest.approx(want, rel=5e-3), k
    vert = "wheel_vertical_force"
    assert before[vert] / every[vert] - 1 > 0.015
    for k in ("wheel_vertical_force", "bridge_vertical_acceleration"):
        assert abs(plain[k] / ref[k] - 1) > abs(one[k] / ref[k] - 1) + 0.005, k


@pytest.mark.slow
def test_at_300_kmh_the_default_takes_two_vectors_and_matches_the_full_model():
    """The same comparison as above at 300 km/h, where the track band reaches 75 Hz and the
    lateral fasteners' c ω/k 0.94 there: the default (``residual_order = "auto"``, two
    vectors here, decisions.md D-50) is within 2 % of the full finite-element model for
    every output and within 1 % for the bridge's vertical acceleration; a single vector
    leaves the lateral force more than 2 % low."""
    from tests.crosscheck.pem_full_fe import base_case, reference_sds, vbipem_sds

    base = base_case(300.0)
    ref = reference_sds(base)
    default = vbipem_sds(base, dt_s=2e-3)
    one = vbipem_sds(base, dt_s=2e-3, residual_order=1)
    for k, want in ref.items():
        assert default[k] == pytest.approx(want, rel=0.02), k
    assert default["bridge_vertical_acceleration"] == pytest.approx(
        ref["bridge_vertical_acceleration"], rel=0.01
    )
    assert one["wheel_lateral_force"] / ref["wheel_lateral_force"] - 1 < -0.02


@pytest.fixture(scope="module")
def all_pairs_system(two_spans):
    """The two-span system (40 bridge modes) with its residual band as wide as a 30 m
    coupling distance needs: the explicit shapes below keep every wheelset pair, so the
    tests compare with the coupling distance raised to 30 m (set again while they run)."""
    from vbipem.coupling import residual_coordinates as res
    from vbipem.coupling.system import build_system

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(res, "RESIDUAL_COUPLING_M", 30.0)
        # rail nodes at the fasteners only: the identity holds on any mesh, and the 30 m band
        # is built over half the rail nodes
        over = {"analysis.n_modes": 40, "track.rail_elements_per_spacing": 1}
        return build_system(two_spans.with_overrides(over))


def test_the_moving_shapes_terms_are_those_of_the_explicit_shapes(all_pairs_system):
    """The terms of the residual shapes' motion (decisions.md D-47) that
    :func:`vbipem.coupling.residual_coordinates.convective_terms` takes from the band, against the
    explicit shapes ψ(t) = R Aᵀ (A R Aᵀ)⁻¹ (R = K⁻¹ − Φ Ω⁻² Φᵀ, sparse solves) and their rate
    by a central difference in time: 2 ψᵀMψ̇ on ż, ψᵀCψ̇ − ψ̇ᵀMψ̇ on z, Φᵀ C ψ̇ in the
    modal rows. (Coupling distance raised to 30 m, as the explicit shapes keep every pair.)"""
    from vbipem.coupling import residual_coordinates as res

    sys_ = all_pairs_system
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(res, "RESIDUAL_COUPLING_M", 30.0)
        t = 0.8
        W, Wd, _ = sys_.contact_rows(t, sys_.modes.phi)
        got = res.residual_matrices(sys_, t, W, Wd)
    st, phi, om = sys_.structure, sys_.modes.phi, sys_.modes.omega
    lu = st.k_factor()

    def psi(tt):
        A = _contact_rows(sys_, tt)
        RA = lu.solve(A.T) - phi @ ((phi.T @ A.T) / om[:, None] ** 2)
        return RA @ np.linalg.inv(A @ RA)

    h = 2e-6  # s: the wheels move 0.1 mm, inside their rail elements
    p0 = psi(t)
    pd = (psi(t + h) - psi(t - h)) / (2 * h)
    M, C = st.M, st.C
    want_c = 2.0 * p0.T @ (M @ pd)
    want_k = p0.T @ (C @ pd) - pd.T @ (M @ pd)
    want_q = phi.T @ (C @ pd)
    for g, w in ((got.C_conv, want_c), (got.K_conv, want_k), (got.K_qz, want_q)):
        assert np.abs(w).max() > 0
        np.testing.assert_allclose(g, w, atol=1e-5 * np.abs(w).max())
    # and they are small next to the residual coordinates' own blocks, as (V / c_cr)² says
    assert np.abs(np.diag(want_k)).max() < 0.05 * np.abs(np.diag(got.K)).min()


def test_bridge_modes_stop_below_the_structures_lowest_rail_mode(structure_and_modes, caplog):
    """Asked for more bridge modes than lie below the lowest rail mode (rail share > 0.5), the
    basis is every mode below it (the full spectrum's lowest modes, none left out) and says
    so; asked for fewer, the lowest ones (decisions.md D-49)."""
    st, _ = structure_and_modes
    spectrum = modal_basis(st, 120)
    rail = rail_energy_fraction(st, spectrum) > 0.5
    first = int(np.argmax(rail))
    assert rail.any() and 40 < first < 100
    with caplog.at_level("INFO", logger="vbipem.structure.residual_band"):
        capped = bridge_modes(st, 250)
    # said at INFO: stopping there is the design, nothing for the user to change (D-62)
    assert "lowest rail mode" in caplog.text
    np.testing.assert_allclose(capped.frequency_hz, spectrum.frequency_hz[:first], rtol=1e-8)
    few = bridge_modes(st, 30)
    np.testing.assert_allclose(few.frequency_hz, spectrum.frequency_hz[:30], rtol=1e-8)


def test_the_residual_output_rows_are_those_of_the_explicit_shapes(all_pairs_system):
    """The bridge outputs' rows of the residual coordinates (decisions.md D-49) against the
    explicit shapes ψ(t) = R Aᵀ K_r (R = K⁻¹ − Φ Ω⁻² Φᵀ by sparse solves, A = Γ N of the
    wheels at t): P = O ψ, and its rates with K_r held (central differences of O R A(t)ᵀ K_r
    in time). Coupling distance raised to 30 m, as the explicit shapes keep every pair."""
    from vbipem.coupling import residual_coordinates as res

    sys_ = all_pairs_system
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(res, "RESIDUAL_COUPLING_M", 30.0)
        t = 0.8
        P, Pd, Pdd = res.output_rows(sys_, t, res.structure_blocks_at(sys_, t))
        Kr = res.residual_matrices(sys_, t, *sys_.contact_rows(t, sys_.modes.phi)[:2]).K
    st, phi, om = sys_.structure, sys_.modes.phi, sys_.modes.omega
    lu = st.k_factor()
    O = np.vstack([st.deck_rows("y").toarray(), st.deck_rows("z").toarray()])

    def out_rows(tt):
        A = _contact_rows(sys_, tt)
        RA = lu.solve(A.T) - phi @ ((phi.T @ A.T) / om[:, None] ** 2)
        return O @ RA

    h = 2e-6  # s: the wheels move 0.1 mm, inside their rail elements
    lo, mid, hi = out_rows(t - h) @ Kr, out_rows(t) @ Kr, out_rows(t + h) @ Kr
    # the explicit shapes' contact rows are the residual coordinates: A ψ = I
    A = _contact_rows(sys_, t)
    RA = lu.solve(A.T) - phi @ ((phi.T @ A.T) / om[:, None] ** 2)
    np.testing.assert_allclose(A @ RA @ Kr, np.eye(Kr.shape[0]), atol=1e-6)
    for got, want in ((P, mid), (Pd, (hi - lo) / (2 * h)), (Pdd, (hi - 2 * mid + lo) / h**2)):
        assert np.abs(want).max() > 0
        np.testing.assert_allclose(got, want, atol=2e-3 * np.abs(want).max())

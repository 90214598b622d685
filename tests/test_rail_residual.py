"""The residual rail model (``analysis.rail_model = "residual"``, decisions.md D-39): the
bridge's modes plus one moving residual coordinate per wheelset DOF carrying the rail's
static flexibility and mass that the modes miss."""

from __future__ import annotations

from functools import partial

import numpy as np
import pytest
import scipy.sparse.linalg as spl

import vbipem
from vbipem.errors import CaseError
from vbipem.structure import (
    build_structure,
    modal_basis,
    residual_flexibility,
    residual_mass_flexibility,
)
from vbipem.structure.residual import bridge_modes, rail_energy_fraction, residual_band


@pytest.fixture(scope="module")
def two_spans(paper_case):
    return paper_case.with_overrides({"bridge.n_spans": 2, "train.cars": ["motor"]})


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


def _store(Y, k, y):
    Y[k] = y


def _wheel_sds(case):
    r = vbipem.run_pem(case)
    return {k: float(r[k].max()) for k in ("wheel_vertical_force", "wheel_lateral_force")}


def test_wheel_forces_do_not_depend_on_the_mode_count(two_spans):
    """Doubling the bridge modes (40 → 80) moves the wheel-force SDs of the residual model
    by less than 0.5 %; the paper's modal rail moves them by more than 20 % from 40 to 400
    modes, when its basis takes in the rails' own modes (its forces are a property of the
    truncation)."""
    case = two_spans.with_overrides(
        {
            "analysis.sources": ["track"],
            "analysis.n_frequencies": 16,
            "analysis.t_end_s": 0.5,
            "analysis.run_in_s": 0.5,
        }
    )
    res = [
        _wheel_sds(case.with_overrides({"analysis.rail_model": "residual", "analysis.n_modes": n}))
        for n in (40, 80)
    ]
    modal = [
        _wheel_sds(case.with_overrides({"analysis.rail_model": "modal", "analysis.n_modes": n}))
        for n in (40, 400)
    ]
    for key in res[0]:
        assert res[1][key] == pytest.approx(res[0][key], rel=5e-3)
    assert abs(modal[1]["wheel_vertical_force"] / modal[0]["wheel_vertical_force"] - 1) > 0.2


def test_static_correction_does_not_apply_to_the_residual_rail(paper_case):
    with pytest.raises(CaseError, match="static_correction") as err:
        paper_case.with_overrides(
            {"analysis.rail_model": "residual", "analysis.contact": "static_correction"}
        )
    assert err.value.key.endswith("contact")


@pytest.mark.slow
def test_wheel_forces_match_the_full_finite_element_model(two_spans):
    """One motor car at 210 km/h over two spans, one irregularity sample, elastic contact:
    the residual model (40 bridge modes, dt = 1 ms) against the full finite-element model
    in physical coordinates (:func:`vbipem.solvers.full_fe.simulate_full`, dt = 0.5 ms): the RMS
    of the vertical wheel force within 2 %, of the car body's vertical acceleration within
    0.5 %. The paper's modal rail (500 modes) is more than 5 % off the same reference."""
    from vbipem.solvers.engine import Engine, time_grid
    from vbipem.solvers.full_fe import simulate_full
    from vbipem.solvers.mcm import sample_block
    from vbipem.solvers.step import build_system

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
    ref_sys = build_system(ref_case)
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
        s = build_system(case)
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
def test_pem_sds_match_the_full_finite_element_model(two_spans):
    """PEM through both models, one motor car at 210 km/h over two spans, the track source
    (24 frequencies per component), elastic contact (decisions.md D-40): the SDs of the
    residual rail (40 bridge modes, dt = 1 ms) against the full finite-element model driven
    by the same pseudo-excitation columns (dt = 0.5 ms, Σ |ỹ|² over the columns, its bridge
    accelerations through the same 30 Hz low-pass). Largest SD over time and elements within
    2 % for the wheel vertical force, the offload factor, the car bodies and the bridge's
    vertical acceleration. (The lateral wheel force and the bridge's lateral acceleration are
    4–5 % low, docs/validation.md: not asserted.)"""
    import scipy.signal as ss

    from vbipem.solvers.full_fe import simulate_full
    from vbipem.solvers.pem import pem_blocks
    from vbipem.solvers.step import build_system

    base = two_spans.with_overrides(
        {
            "analysis.sources": ["track"],
            "analysis.contact": "hertz_linear",
            "analysis.t_end_s": 1.0,
            "analysis.run_in_s": 0.5,
            "analysis.n_frequencies": 24,
        }
    )
    ref_case = base.with_overrides({"analysis.dt_s": 5e-4, "analysis.n_modes": 10})
    ref_sys = build_system(ref_case)
    sos = ss.butter(4, 30.0, fs=1 / 5e-4, output="sos")
    names = (
        "wheel_vertical_force",
        "car_vertical_acceleration",
        "car_lateral_acceleration",
        "bridge_vertical_acceleration",
        "wheel_left_load",
        "wheel_right_load",
    )
    var: dict[str, np.ndarray] = {}
    for block in pem_blocks(ref_case, ref_sys)[0]:
        full = simulate_full(ref_sys, block)
        for k in names:
            y = np.asarray(getattr(full, k))
            if k.startswith("bridge"):
                y = ss.sosfilt(sos, y, axis=0)
            var[k] = var.get(k, 0.0) + (np.abs(y) ** 2).sum(axis=-1)
    ds = vbipem.run_pem(
        base.with_overrides({"analysis.dt_s": 1e-3, "analysis.n_modes": 40}), progress=False
    )
    pbar = ds["static_wheel_load"].values
    ref = {k: float(np.sqrt(var[k]).max()) for k in names[:4]}
    loads = np.sqrt(np.maximum(var["wheel_left_load"], var["wheel_right_load"]))
    ref["offload_factor"] = float((loads / pbar[None, :]).max())
    for k, want in ref.items():
        assert float(ds[k].max()) == pytest.approx(want, rel=0.02), k

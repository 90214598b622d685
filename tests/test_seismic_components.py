"""Seismic components: vertical ground motion and lateral +
vertical together, independent or correlated (``seismic.direction``, ``vertical_ratio``,
``component_correlation``). Reduced case, seismic source only, a few seconds per test."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from vbipem.config import CaseError
from vbipem.coupling.system import build_system
from vbipem.excitation import make_coherency_model
from vbipem.solvers.blocks.source_blocks import (
    component_factor,
    frequency_grid,
    make_seismic_block,
    seismic_spectrum,
    vertical_spectrum,
)
from vbipem.solvers.columns.engine import Engine
from vbipem.solvers.drivers.mcm import mcm_driver, sample_rngs, seismic_histories
from vbipem.solvers.drivers.pem import pem_driver

LATERAL = [
    "bridge_lateral_acceleration",
    "bridge_lateral_displacement",
    "car_lateral_acceleration",
    "wheel_lateral_force",
]
VERTICAL = [
    "bridge_vertical_acceleration",
    "bridge_vertical_displacement",
    "car_vertical_acceleration",
    "wheel_vertical_force",
]
#: the wheel loads 0.5 F_z ± M_x / G see both components (roll from lateral, F_z from vertical)
MIXED = ["wheel_left_load", "wheel_right_load"]
N_SAMPLES = 300


@pytest.fixture(scope="module")
def tiny_case(small_case):
    """Two spans, one motor car, 30 modes, 12 frequencies, 3 s at 10 ms: seismic only. On the
    modal rail: the components' rules do not depend on how the rail under the wheels is
    modelled, and it saves the residual band's build and per-step matrices."""
    return small_case.with_overrides(
        {
            "analysis.rail_model": "modal",
            "analysis.n_modes": 30,
            "analysis.n_frequencies": 12,
            "analysis.dt_s": 0.01,
            "analysis.t_end_s": 3.0,
            "analysis.sources": ["seismic"],
            "seismic.v_app_m_s": 300.0,
        }
    )


@pytest.fixture(scope="module")
def tiny_system(tiny_case):
    return build_system(tiny_case, with_seismic=True)


def _variances(ds):
    """Every ``<output>_variance`` (summed over the sources) of a PEM result."""
    return {k[: -len("_variance")]: ds[k].values.sum(axis=0) for k in ds if k.endswith("_variance")}


@pytest.fixture(scope="module")
def pem_runs(tiny_case, tiny_system):
    """PEM results by direction / correlation, on one prebuilt system."""

    def run(**kw):
        over = {f"seismic.{k}": v for k, v in kw.items()}
        return pem_driver(tiny_case.with_overrides(over), system=tiny_system)

    return {
        "default": pem_driver(tiny_case, system=tiny_system),
        "lateral": run(direction="lateral"),
        "vertical": run(direction="vertical"),
        "both_0": run(direction="lateral+vertical"),
        "both_+1": run(direction="lateral+vertical", component_correlation=1.0),
        "both_-1": run(direction="lateral+vertical", component_correlation=-1.0),
        "both_0.5": run(direction="lateral+vertical", component_correlation=0.5),
    }


def test_case_keys_validated(tiny_case):
    for key, bad in (
        ("direction", "longitudinal"),
        ("component_correlation", 1.5),
        ("vertical_ratio", -0.1),
        ("vertical_zeta_g", 0.0),
    ):
        with pytest.raises(CaseError, match=f"seismic.{key}"):
            tiny_case.with_overrides({f"seismic.{key}": bad})
    assert tiny_case.seismic.direction == "lateral"
    assert tiny_case.seismic.vertical_ratio == 0.65
    assert tiny_case.seismic.component_correlation == 0.0


def test_lateral_is_the_paper_input(tiny_case, tiny_system, pem_runs):
    """(a) ``direction = "lateral"`` is the default and the previous input: the support y DOFs,
    n_b rows, the pseudo-vectors of the coherency model unchanged, the same SDs."""
    x = tiny_system.structure.x_supports
    blk = make_seismic_block(tiny_case, x, 12)
    nb = x.size
    assert blk.directions == (1,) and blk.p.shape == (nb, 12)
    s = tiny_case.seismic
    omega, w = frequency_grid(*s.band_rad_s, 12)
    model = make_coherency_model(s.coherency, v_app=s.v_app_m_s)
    pv = model.pseudo_vectors(omega, x, 2 * seismic_spectrum(tiny_case).psd(omega) * w)
    np.testing.assert_array_equal(blk.p, pv[:, :, 0].T)  # bit-identical amplitudes
    eng = Engine(tiny_system, [blk])
    np.testing.assert_array_equal(eng.ground_cols, np.arange(nb) * 3 + 1)
    a, b = _variances(pem_runs["default"]), _variances(pem_runs["lateral"])
    for k in a:  # run-to-run BLAS round-off only
        np.testing.assert_allclose(b[k], a[k], rtol=0, atol=1e-10 * float(np.abs(a[k]).max()))


def test_vertical_excites_only_vertical_outputs(pem_runs):
    """(b) On the symmetric model vertical ground motion leaves the lateral outputs at zero
    and lateral ground motion the vertical ones (relative to the exciting direction's SD)."""
    lat, ver = _variances(pem_runs["lateral"]), _variances(pem_runs["vertical"])
    assert np.sqrt(ver["bridge_vertical_acceleration"]).max() > 1e-3  # m/s², clearly excited
    for name in LATERAL:
        assert np.sqrt(lat[name]).max() > 0
        assert np.sqrt(ver[name]).max() <= 1e-10 * np.sqrt(lat[name]).max(), name
    for name in VERTICAL:
        assert np.sqrt(ver[name]).max() > 0
        assert np.sqrt(lat[name]).max() <= 1e-10 * np.sqrt(ver[name]).max(), name


def test_independent_components_add(pem_runs):
    """(c) ρ = 0: Var_total = Var_lateral + Var_vertical for every output (one source)."""
    ds = pem_runs["both_0"]
    assert list(ds["source"].values) == ["seismic"]
    tot, lat, ver = (_variances(pem_runs[k]) for k in ("both_0", "lateral", "vertical"))
    for k in tot:
        scale = float(np.abs(tot[k]).max())
        np.testing.assert_allclose(tot[k], lat[k] + ver[k], rtol=0, atol=1e-9 * scale, err_msg=k)


def test_correlated_components_linear_in_rho(pem_runs):
    """(d) Var(ρ) = Var_h + Var_v + 2ρ Cov_hv: linear in ρ, the slope from ρ = ±1. The wheel
    loads see both components, so their cross term is not negligible."""
    v0, vp, vm, vh = (_variances(pem_runs[k]) for k in ("both_0", "both_+1", "both_-1", "both_0.5"))
    for k in v0:
        pred = v0[k] + 0.5 * (vp[k] - vm[k]) / 2.0
        scale = float(np.abs(vp[k]).max() + np.abs(vm[k]).max())
        np.testing.assert_allclose(vh[k], pred, rtol=0, atol=1e-9 * scale, err_msg=k)
    for k in MIXED:
        cross = 0.5 * np.abs(vp[k] - vm[k]).max()
        assert cross > 0.05 * np.abs(v0[k]).max(), k


def test_vertical_ratio_scales_vertical_sds(tiny_case, tiny_system):
    """(f) vertical-only SDs are proportional to ``seismic.vertical_ratio`` (S_v = r² S_h)."""
    a = pem_driver(
        tiny_case.with_overrides({"seismic.direction": "vertical", "seismic.vertical_ratio": 0.5}),
        system=tiny_system,
    )
    b = pem_driver(
        tiny_case.with_overrides({"seismic.direction": "vertical", "seismic.vertical_ratio": 1.0}),
        system=tiny_system,
    )
    for name in [*VERTICAL, "wheel_left_load"]:
        va, vb = a[f"{name}_variance"].values, b[f"{name}_variance"].values
        np.testing.assert_allclose(va, 0.25 * vb, rtol=0, atol=1e-10 * float(vb.max()))
    # S_v = r² S_h with the same filter; separate filter keys change the shape
    omega = np.linspace(1.0, 300.0, 7)
    sh = seismic_spectrum(tiny_case).psd(omega)
    sv = vertical_spectrum(tiny_case).psd(omega)
    np.testing.assert_allclose(sv, 0.65**2 * sh, rtol=1e-12)
    other = tiny_case.with_overrides({"seismic.vertical_omega_g_rad_s": 40.0})
    assert vertical_spectrum(other).omega_g == 40.0


def test_component_factor(tiny_case):
    c = tiny_case.with_overrides({"seismic.direction": "lateral+vertical"})
    for rho, shape in ((0.0, (2, 2)), (0.3, (2, 2)), (1.0, (2, 1)), (-1.0, (2, 1))):
        f = component_factor(c.with_overrides({"seismic.component_correlation": rho}))
        assert f.shape == shape
        np.testing.assert_allclose(f @ f.T, [[1.0, rho], [rho, 1.0]], atol=1e-15)
    assert component_factor(tiny_case).shape == (1, 1)


def test_mcm_component_cross_covariance(tiny_case, tiny_system):
    """The sampled lateral and vertical support accelerations in the strong phase have
    Var_h = 2∫S_h, Var_v = r² Var_h and Cov_hv = ρ r Var_h (same spectral shape)."""
    rho, r = 0.5, 0.65
    case = tiny_case.with_overrides(
        {"seismic.direction": "lateral+vertical", "seismic.component_correlation": rho}
    )
    xs = tiny_system.structure.x_supports
    t = np.arange(0.0, 6.0, 0.01)
    n = 400
    _, _, acc = seismic_histories(case, xs, t, sample_rngs(11, n), n_terms=500)
    nb = xs.size
    assert acc.shape == (2 * nb, t.size, n)
    cp = seismic_spectrum(case)
    var_h = 2 * quad(lambda w: float(cp.psd(w)), *case.seismic.band_rad_s, limit=200)[0]
    strong = (t > 1.0) & (t < 5.0)
    ah, av = acc[0, strong], acc[nb, strong]
    tol = 4 * np.sqrt(2 / n)
    assert np.mean(ah**2) == pytest.approx(var_h, rel=tol)
    assert np.mean(av**2) == pytest.approx(r**2 * var_h, rel=tol)
    assert np.mean(ah * av) == pytest.approx(rho * r * var_h, abs=tol * r * var_h)


def test_pem_equals_mcm_correlated_components(tiny_case, tiny_system):
    """(e) lateral + vertical, ρ = 0.5: PEM and MCM agree within 4 standard errors of the
    sample SD (1/√(2N), N = 300) plus 3 % for the PEM frequency quadrature (48 log intervals),
    at the time where PEM peaks, for outputs of either and of both components."""
    case = tiny_case.with_overrides(
        {
            "seismic.direction": "lateral+vertical",
            "seismic.component_correlation": 0.5,
            "analysis.n_frequencies": 48,
            "analysis.samples": N_SAMPLES,
            "analysis.seed": 5,
        }
    )
    p = pem_driver(case, system=tiny_system)
    m = mcm_driver(case, system=tiny_system, n_terms=1000)
    tol = 4 / np.sqrt(2 * N_SAMPLES) + 0.03
    names = [
        "bridge_lateral_acceleration",
        "bridge_vertical_acceleration",
        "car_lateral_acceleration",
        "car_vertical_acceleration",
        "wheel_lateral_force",
        "wheel_vertical_force",
        "offload_factor",  # from the wheel loads: sees both components
    ]
    for v in names:
        sp = p[v].values
        k, j = np.unravel_index(np.argmax(sp), sp.shape)
        ratio = m[v].values[k, j] / sp[k, j]
        assert abs(ratio - 1) < tol, (v, ratio)


def test_independent_components_add_incoherent(tiny_case, tiny_system):
    """(c) with several coherency vectors per frequency (Harichandran–Vanmarcke): the column
    layout (ω, vector k, set c) keeps additivity of independent components exactly."""
    base = tiny_case.with_overrides(
        {"seismic.coherency": "harichandran_vanmarcke_1986", "analysis.n_frequencies": 8}
    )
    runs = {
        d: _variances(pem_driver(base.with_overrides({"seismic.direction": d}), system=tiny_system))
        for d in ("lateral", "vertical", "lateral+vertical")
    }
    blk = make_seismic_block(
        base.with_overrides({"seismic.direction": "lateral+vertical"}),
        tiny_system.structure.x_supports,
        8,
    )
    assert blk.m > 2 * 8  # more than one vector per frequency
    for k, tot in runs["lateral+vertical"].items():
        np.testing.assert_allclose(
            tot,
            runs["lateral"][k] + runs["vertical"][k],
            rtol=0,
            atol=1e-9 * float(np.abs(tot).max()),
            err_msg=k,
        )

"""A long rail on discrete fasteners under a static wheel load, against the beam on an elastic
foundation (Hetényi), and the rail interpolation used by the wheel–rail coupling."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from vbipem.config import load_case
from vbipem.structure import build_structure

P = 1.0e5  # wheel load, N


def _track_case(spacing: float = 0.6, k_scale: float = 1.0):  # type: ignore[no-untyped-def]
    """Paper rail and fasteners over one span with 30 m approaches (rail 84 m long), no train.

    ``k_scale`` multiplies the fastener stiffnesses (to keep k_f/s fixed as s changes)."""
    base = load_case("paper")
    tr = base.track
    return base.with_overrides(
        {
            "bridge.n_spans": 1,
            "train.cars": [],
            "track.left_approach_m": 30.0,
            "track.right_approach_m": 30.0,
            "track.fastener_spacing_m": spacing,
            "track.fastener_vertical_stiffness_n_m": tr.fastener_vertical_stiffness_n_m * k_scale,
            "track.fastener_lateral_stiffness_n_m": tr.fastener_lateral_stiffness_n_m * k_scale,
        }
    )


def _hetenyi(case, plane: str, x: np.ndarray):  # type: ignore[no-untyped-def]
    """Infinite Euler beam on a Winkler foundation of modulus k under a point load P at x = 0:
    w(x) = Pβ/(2k) e^{−β|x|}(cos β|x| + sin β|x|), β = (k/(4EI))^{1/4}
    (Hetényi, Beams on Elastic Foundation, 1946, §10, Eq. 10a). Discrete fasteners of
    stiffness k_f at spacing s are smeared to k = k_f/s."""
    tr = case.track
    kf = tr.fastener_vertical_stiffness_n_m if plane == "z" else tr.fastener_lateral_stiffness_n_m
    inertia = tr.rail_vertical_inertia_m4 if plane == "z" else tr.rail_lateral_inertia_m4
    k = kf / tr.fastener_spacing_m
    beta = (k / (4 * tr.rail_elastic_modulus_pa * inertia)) ** 0.25
    ax = np.abs(x)
    w = P * beta / (2 * k) * np.exp(-beta * ax) * (np.cos(beta * ax) + np.sin(beta * ax))
    return w, P * beta / (2 * k), beta, kf


def _solve(case, plane: str, x0: float, sub: int = 1):  # type: ignore[no-untyped-def]
    st = build_structure(case, "track", rail_subdivisions=sub)
    d = 1 if plane == "z" else 0
    A = st.rail_interpolation([x0]).matrix(st.n_free)
    f = np.asarray(A[d].toarray()).ravel() * P  # F_b = Nᵀ P (Eq. 26), rail 0
    u = spla.splu(st.K.tocsc()).solve(f)
    return st, u, float((A[d] @ u)[0]), d


# Tolerances. The model is a beam on DISCRETE springs; Hetényi's is a continuous foundation.
# Timoshenko's criterion (Timoshenko 1927, "Method of analysis of statical and dynamical
# stresses in rail", Proc. 2nd Int. Congr. Appl. Mech., Zürich) says the two agree closely for
# βs ≤ π/4. Paper rail: βs = 0.80 vertically (at the limit) and 1.12 laterally (beyond it), so
# the discrete answer deviates by a few tenths of a per cent vertically and 1–3 % laterally.
# The FE nodal values are exact for the discrete model (Hermite elements, loads at nodes or
# consistent nodal loads), so the deviation is the discreteness alone; test_converges_to_hetenyi
# shows it vanishes as s → 0 at fixed k = k_f/s.
TOL = {"z": 0.005, "y": 0.02}  # of the peak deflection Pβ/(2k), nodal values and forces
TOL_UNDER = {"z": 0.01, "y": 0.035}  # deflection under the load, any position


@pytest.mark.parametrize("plane", ["z", "y"])
@pytest.mark.parametrize("where", ["on_fastener", "between"])
def test_rail_on_fasteners_matches_hetenyi(plane: str, where: str) -> None:
    """Rail deflection at every fastener and fastener forces vs the beam on elastic foundation;
    fastener forces sum to the load exactly (static equilibrium)."""
    case = _track_case()
    x0 = 12.3 if where == "on_fastener" else 12.0  # fasteners at (k + ½)·0.6 m
    st, u, _, d = _solve(case, plane, x0)
    w_fe = u[st.rail_dof_table[0, st.fastener_node, d, 0]]
    w_h, w0, _, kf = _hetenyi(case, plane, st.fastener_x - x0)
    assert np.max(np.abs(w_fe - w_h)) < TOL[plane] * w0
    forces = kf * w_fe  # seats fixed on the rigid base
    np.testing.assert_allclose(forces.sum(), P, rtol=1e-9)
    # continuous foundation: the load taken over one spacing is k·s·w(x_k) = k_f·w(x_k)
    assert np.max(np.abs(forces - kf * w_h)) < TOL[plane] * kf * w0
    # the other rail is not loaded
    np.testing.assert_allclose(u[st.rail_dof_table[1, :, d, 0]], 0.0, atol=1e-12 * w0)


@pytest.mark.parametrize("plane", ["z", "y"])
def test_deflection_under_the_wheel(plane: str) -> None:
    """Deflection under the load read through rail_interpolation. On a fastener it is nodal;
    midway between fasteners a rail node there (``rail_subdivisions=2``) gives the exact
    discrete-support value. With one element per spacing the cubic interpolation misses the
    element's own bending under the load, ≈ P s³/(192 EI) (clamped–clamped beam, Timoshenko &
    Gere Table G-2): 2.2 % of the peak vertically, 5.8 % laterally (decisions: D-structure-3)."""
    case = _track_case()
    _, w0, _, _ = _hetenyi(case, plane, np.zeros(1))
    for x0, sub in ((12.3, 1), (12.0, 2), (12.0, 4)):
        *_, w_under, _ = _solve(case, plane, x0, sub)
        assert abs(w_under / w0 - 1) < TOL_UNDER[plane], (x0, sub, w_under / w0)
    tr = case.track
    inertia = tr.rail_vertical_inertia_m4 if plane == "z" else tr.rail_lateral_inertia_m4
    local = P * tr.fastener_spacing_m**3 / (192 * tr.rail_elastic_modulus_pa * inertia)
    *_, w1, _ = _solve(case, plane, 12.0, 1)
    *_, w2, _ = _solve(case, plane, 12.0, 2)
    np.testing.assert_allclose(w2 - w1, local, rtol=0.05)


def test_converges_to_hetenyi_as_spacing_shrinks() -> None:
    """At fixed foundation modulus k = k_f/s the discrete-support solution tends to Hetényi's
    as s → 0; fit the log–log slope of the largest nodal deviation (observed ≈ 4)."""
    spacings = np.array([0.6, 0.3, 0.15])
    errs = []
    for s in spacings:
        case = _track_case(s, k_scale=s / 0.6)
        x0 = (20 + 0.5) * s  # on a fastener
        st, u, _, d = _solve(case, "z", x0)
        w_fe = u[st.rail_dof_table[0, st.fastener_node, d, 0]]
        w_h, w0, _, _ = _hetenyi(case, "z", st.fastener_x - x0)
        errs.append(np.max(np.abs(w_fe - w_h)) / w0)
    slope = np.polyfit(np.log(spacings), np.log(errs), 1)[0]
    assert slope > 3.0, slope


def test_rail_interpolation_reproduces_cubic_fields() -> None:
    """Nodal values of cubics (v = p(x), θz = p'(x); w = q(x), θy = −q'(x)) interpolate to
    p, p', p'' and q, q', q'' exactly at any x (cubic Hermite basis spans P3)."""
    st = build_structure(_track_case(), "track")
    rng = np.random.default_rng(7)
    p = np.polynomial.Polynomial([0.1, -0.02, 3e-3, -4e-5])
    q = np.polynomial.Polynomial([-0.2, 0.05, -1e-3, 2e-5])
    u = np.zeros(st.n_free)
    xr = st.rail_x
    for r in (0, 1):
        u[st.rail_dof_table[r, :, 0, 0]] = p(xr) * (r + 1)
        u[st.rail_dof_table[r, :, 0, 1]] = p.deriv()(xr) * (r + 1)
        u[st.rail_dof_table[r, :, 1, 0]] = q(xr) * (r + 1)
        u[st.rail_dof_table[r, :, 1, 1]] = -q.deriv()(xr) * (r + 1)
    x = rng.uniform(xr[0], xr[-1], 200)
    it = st.rail_interpolation(x)
    assert it.dofs.shape == (200, 2, 2, 4)
    for der in range(3):
        val = it.evaluate(u, der)
        for r in (0, 1):
            np.testing.assert_allclose(
                val[:, r, 0], p.deriv(der)(x) * (r + 1), rtol=1e-9, atol=1e-12
            )
            np.testing.assert_allclose(
                val[:, r, 1], q.deriv(der)(x) * (r + 1), rtol=1e-9, atol=1e-12
            )
    # the sparse form agrees with evaluate
    np.testing.assert_allclose(
        (it.matrix(st.n_free, 1) @ u).reshape(200, 2, 2), it.evaluate(u, 1), rtol=1e-12, atol=1e-15
    )


def test_rail_interpolation_derivatives_match_finite_differences() -> None:
    """N_x, N_xx equal central differences of the interpolated field for a non-cubic field."""
    st = build_structure(_track_case(), "track")
    u = np.random.default_rng(3).normal(size=st.n_free) * 1e-3
    x = np.linspace(3.1, 40.0, 37) + 0.013  # away from nodes (the field is C1 only)
    h = 1e-5
    it0 = st.rail_interpolation(x)
    d1 = (st.rail_interpolation(x + h).evaluate(u) - st.rail_interpolation(x - h).evaluate(u)) / (
        2 * h
    )
    np.testing.assert_allclose(it0.evaluate(u, 1), d1, rtol=1e-6, atol=1e-9)
    d2 = (
        st.rail_interpolation(x + h).evaluate(u, 1) - st.rail_interpolation(x - h).evaluate(u, 1)
    ) / (2 * h)
    np.testing.assert_allclose(it0.evaluate(u, 2), d2, rtol=1e-6, atol=1e-6)


def test_rail_interpolation_rejects_positions_off_the_rail() -> None:
    st = build_structure(_track_case(), "track")
    with pytest.raises(ValueError, match="-31"):
        st.rail_interpolation([0.0, -31.0])
    with pytest.raises(ValueError, match="55"):
        st.rail_interpolation([55.0])

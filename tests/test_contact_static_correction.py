"""The static correction of the wheel–rail contact (decisions.md D-18): with the residual
flexibility F_res = N(K⁻¹ − ΦΩ⁻²Φᵀ)Nᵀ the coupled operator reproduces the full finite-element
static deflection of the rails under the wheels with few modes, where perfect contact on the
truncated modal rail is far too stiff (the structure section of validation.md)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from vbipem.coupling.system import build_system, gamma_matrix


def _static_wheel_displacement(system, t):
    """Solve K(t) X = F for the train's static contact loads (its weight on the rails)."""
    _, _, K, (W, _, _) = system.matrices_at(t)
    F = np.zeros(system.n)
    loads = np.asarray(system.train.F_static_w, dtype=float).reshape(-1)
    o = system.q_offset
    if system.contact == "static_correction":
        F[system.n_v : o] = -loads  # as the engine's self-weight block does
    else:
        F[o:] = -W.T @ loads
    X = np.linalg.solve(K, F)
    if system.contact == "static_correction":
        return X[system.n_v : o]
    return W @ X[o:]


def _full_fe(system, t):
    """Reference: the full structure's static solve K⁻¹ Nᵀ Γᵀ (−F) at the contact points,
    with the vehicle's static loads (flexibility of the suspension irrelevant in statics)."""
    st = system.structure
    it = st.rail_interpolation(system.wheel_positions(t))
    nmat = it.matrix(st.n_free)  # (4 n_w, n_free)
    g = gamma_matrix(system.gauge)
    nw = system.n_wheelsets
    big_g = np.kron(np.eye(nw), g)  # (3 n_w, 4 n_w)
    loads = np.asarray(system.train.F_static_w, dtype=float).reshape(-1)
    f = nmat.T @ (big_g.T @ (-loads))
    u = spla.spsolve(st.K.tocsc(), f)
    return big_g @ (nmat @ u)


@pytest.fixture(scope="module")
def cases(small_case):
    c = small_case.with_overrides(
        {"analysis.n_modes": 40, "analysis.sources": ["track"], "analysis.rail_model": "modal"}
    )
    return (
        build_system(c.with_overrides({"analysis.contact": "perfect"})),
        build_system(c.with_overrides({"analysis.contact": "static_correction"})),
    )


@pytest.mark.parametrize("t", [0.0, 0.4, 0.8])
def test_static_rail_deflection_under_wheels(cases, t):
    perfect, corrected = cases
    ref = _full_fe(perfect, t)
    z = slice(1, None, 3)  # vertical wheelset displacement
    err_c = (
        np.max(np.abs(_static_wheel_displacement(corrected, t)[z] - ref[z])) / np.abs(ref[z]).max()
    )
    err_p = (
        np.max(np.abs(_static_wheel_displacement(perfect, t)[z] - ref[z])) / np.abs(ref[z]).max()
    )
    # neglected residual coupling between the two wheelsets of a bogie (2.5 m apart) is a few %
    assert err_c < 0.06
    assert err_p > 0.3

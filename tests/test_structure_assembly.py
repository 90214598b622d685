"""Assembly of the track–bridge structure: matrix properties, bearings, rail seats on the
girder, quasi-static influence R (Eq. 36), Rayleigh damping, residual flexibility."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from vbipem.config import load_case
from vbipem.structure import (
    PART_GIRDER,
    PART_PIER,
    PART_RAIL,
    build_structure,
    modal_basis,
    modal_matrices,
    modes_table,
    quasi_static_influence,
    residual_flexibility,
    residual_mass_flexibility,
)
from vbipem.structure.eigen import one_blas_thread as _one_blas_thread
from vbipem.structure.modal import count_modes_below


def _case(n_spans: int = 2, approach: float = 12.0, **extra):  # type: ignore[no-untyped-def]
    over = {
        "bridge.n_spans": n_spans,
        "bridge.elements_per_span": 8,
        "train.cars": [],
        "track.left_approach_m": approach,
        "track.right_approach_m": approach,
        **extra,
    }
    return load_case("paper").with_overrides(over)


@pytest.fixture(scope="module")
def three_span():  # type: ignore[no-untyped-def]
    return build_structure(_case(3), "structure")


def test_matrices_symmetric_and_positive_definite(three_span) -> None:  # type: ignore[no-untyped-def]
    """K, M, C symmetric (Maxwell–Betti; consistent mass; Rayleigh + dashpots); M and K
    positive definite on the free DOFs (every DOF has inertia; supports remove all rigid
    motion)."""
    st = three_span
    for a in (st.K, st.M, st.C):
        assert abs(a - a.T).max() <= 1e-12 * abs(a).max()
    small = build_structure(_case(2, approach=3.0), "structure")
    with _one_blas_thread():
        for a in (small.K, small.M):
            sla.cholesky(a.toarray())  # raises if not positive definite
    # ground blocks symmetric too (reactions)
    for a in (st.K_gg, st.M_gg):
        assert abs(a - a.T).max() <= 1e-12 * max(abs(a).max(), 1.0)
    assert st.K_fg.shape == (st.n_free, 3 * 4)


def test_dof_bookkeeping(three_span) -> None:  # type: ignore[no-untyped-def]
    """Counts of free DOFs per part and the bearing eliminations of docs/conventions.md,
    "Track and bridge structure"."""
    st = three_span
    case = _case(3)
    ne = case.bridge.elements_per_span
    npe = case.bridge.pier.elements
    n_rail_nodes = st.rail_x.size
    assert st.rail_dofs.size == 2 * 4 * n_rail_nodes
    # girders: 6 per node, minus 4 tied at each left end and 3 at each right end
    assert st.girder_dofs.size == 3 * (6 * (ne + 1) - 7)
    # piers: base fixed, npe nodes of 6 each above it
    assert st.pier_dofs.size == 2 * 6 * npe
    assert st.n_free == st.rail_dofs.size + st.girder_dofs.size + st.pier_dofs.size
    np.testing.assert_array_equal(st.x_supports, [0.0, 24.0, 48.0, 72.0])
    # left girder end keeps θy, θz only; right end keeps x, θy, θz
    for span in range(3):
        end_l = (st.dof_part == PART_GIRDER) & (st.dof_member == span) & (st.dof_node == 0)
        end_r = (st.dof_part == PART_GIRDER) & (st.dof_member == span) & (st.dof_node == ne)
        assert sorted(st.dof_direction[end_l]) == [4, 5]
        assert sorted(st.dof_direction[end_r]) == [0, 4, 5]
    # no fastener on a joint; fasteners on (k + 1/2)·s
    s = case.track.fastener_spacing_m
    k = st.fastener_x / s - 0.5
    np.testing.assert_allclose(k, np.round(k), atol=1e-9)
    assert np.all(np.abs(st.fastener_x[:, None] - st.x_supports[None, :]) > 1e-3)
    assert st.ground_col(2, "y") == 4
    assert set(np.unique(st.dof_part)) == {PART_RAIL, PART_GIRDER, PART_PIER}


@pytest.mark.parametrize("approach_ground", ["abutment", "fixed"])
def test_uniform_support_motion_is_rigid(approach_ground: str) -> None:
    """R = −K_ff⁻¹ K_fg (Eq. 36): a uniform unit displacement of all supports in x, y or z
    moves the whole structure rigidly (translation 1 in that direction, every other DOF 0;
    Clough & Penzien, Dynamics of Structures, §26-2: the quasi-static response to equal
    support motions is a rigid-body translation). With fixed approach ground the rails on the
    approaches are held: only x stays rigid, and the bridge, held back a little by the rails,
    moves rigidly to 1e-4."""
    case = _case(3, **{"track.approach_ground": approach_ground})
    st = build_structure(case, "structure")
    R = quasi_static_influence(st)
    assert R.shape == (st.n_free, 12)
    for d in range(3):
        ug = np.zeros(st.n_ground)
        ug[d::3] = 1.0
        uf = R @ ug
        expected = (st.dof_direction == d).astype(float)
        if approach_ground == "abutment" or d == 0:
            np.testing.assert_allclose(uf, expected, rtol=0, atol=1e-9)
        else:
            bridge = st.bridge_dofs
            np.testing.assert_allclose(uf[bridge], expected[bridge], atol=1e-4)
            far = (st.dof_part == PART_RAIL) & (st.dof_xyz[:, 0] < -10.0)
            assert np.all(np.abs(uf[far]) < 0.05)


def test_rigid_body_motion_of_bridge_part() -> None:
    """Same rigid-body check on the bridge alone (girders, piers, bearings)."""
    st = build_structure(_case(4), "bridge")
    R = quasi_static_influence(st)
    for d in range(3):
        ug = np.zeros(st.n_ground)
        ug[d::3] = 1.0
        np.testing.assert_allclose(R @ ug, (st.dof_direction == d).astype(float), atol=1e-9)


def test_rail_seats_are_rigidly_linked_to_the_girder() -> None:
    """Fasteners act on u_rail − u_seat with u_seat = u_g(x) + θ(x) × r, r = (0, y_r, h_r):
    seat_y = v_g − h_r θx, seat_z = w_g + y_r θx (docs/conventions.md, "Track and bridge
    structure"). The spring energy ½k(u_r − Σ a_j u_j)² gives K[rail, j] = −k a_j: check the
    coupling of one girder node's θx (linear hat function N) and w (Hermite N₁, N₃) to every
    rail seat, exactly."""
    case = _case(1, approach=6.0)
    st = build_structure(case, "structure")
    tr = case.track
    h = case.bridge.span_m / case.bridge.elements_per_span
    node = 3
    xn = node * h
    sel = (st.dof_part == PART_GIRDER) & (st.dof_node == node)
    j_rx = int(np.flatnonzero(sel & (st.dof_direction == 3))[0])
    j_z = int(np.flatnonzero(sel & (st.dof_direction == 2))[0])
    K = st.K.tocsc()
    hat = np.clip(1 - np.abs(st.fastener_x - xn) / h, 0, None)
    xi = np.abs(st.fastener_x - xn) / h
    herm = np.where(xi < 1, 1 - 3 * xi**2 + 2 * xi**3, 0.0)
    for r in (0, 1):
        rv = st.rail_dof_table[r, st.fastener_node, 0, 0]
        rw = st.rail_dof_table[r, st.fastener_node, 1, 0]
        y_r = st.rail_y[r]
        col = K[:, j_rx].toarray().ravel()
        np.testing.assert_allclose(
            col[rv],
            tr.fastener_lateral_stiffness_n_m * tr.rail_height_m * hat,
            rtol=1e-12,
            atol=1e-3,
        )
        np.testing.assert_allclose(
            col[rw], -tr.fastener_vertical_stiffness_n_m * y_r * hat, rtol=1e-12, atol=1e-3
        )
        col = K[:, j_z].toarray().ravel()
        np.testing.assert_allclose(
            col[rw], -tr.fastener_vertical_stiffness_n_m * herm, rtol=1e-12, atol=1e-3
        )


def test_uniform_torque_twists_girder_and_moves_rail_seats() -> None:
    """A uniform torque t on a span with torsion held at both bearings twists it as
    θ(x) = t x (L − x)/(2GJ) (GJθ'' = −t; Timoshenko & Goodier, Theory of Elasticity, §104),
    and the rails ride on the twisted seats: w_L = +G/2·θ, w_R = −G/2·θ, v = −h_r·θ. The seats
    see θx interpolated linearly between girder nodes (the chord of the parabola, on average
    h²θ''/12 below it), so the rails follow to 1 %."""
    case = _case(1, approach=20.0)
    st = build_structure(case, "structure")
    g = case.bridge.girder
    L = case.bridge.span_m
    ne = case.bridge.elements_per_span
    h = L / ne
    t = 1.0e5  # N m / m
    x_nodes = np.arange(1, ne) * h
    rows, _ = st.girder_rows(x_nodes, "rx")
    f = np.asarray(rows.sum(axis=0)).ravel() * t * h  # consistent loads of linear θx
    u = spla.splu(st.K.tocsc()).solve(f)
    gj = g.elastic_modulus_pa / (2 * (1 + case.bridge.poisson_ratio)) * g.torsion_m4
    x = np.array([9.0, 12.0, 15.0])
    th_exact = t * x * (L - x) / (2 * gj)
    th, _ = st.girder_rows(x, "rx")
    np.testing.assert_allclose(th @ u, th_exact, rtol=1e-4)
    rails = st.rail_interpolation(x).evaluate(u)  # (3, rail, dir)
    half_g = case.track.gauge_m / 2
    hr = case.track.rail_height_m
    np.testing.assert_allclose(rails[:, 0, 1], half_g * th_exact, rtol=1e-2)
    np.testing.assert_allclose(rails[:, 1, 1], -half_g * th_exact, rtol=1e-2)
    np.testing.assert_allclose(rails[:, :, 0], -hr * th_exact[:, None] * [1, 1], rtol=1e-2)


@pytest.mark.parametrize("direction", ["y", "z"])
def test_girder_bending_carries_rails(direction: str) -> None:
    """A central point load P on a span: midspan deflection PL³/(48EI) (Timoshenko & Gere,
    Table G-2) and both rails above follow the girder (fastener stretch ≪ girder deflection)."""
    case = _case(1, approach=20.0)
    st = build_structure(case, "structure")
    g = case.bridge.girder
    inertia = g.vertical_inertia_m4 if direction == "z" else g.lateral_inertia_m4
    rows = st.midspan_rows(direction)
    P = 1.0e6
    u = spla.splu(st.K.tocsc()).solve(np.asarray(rows.toarray()).ravel() * P)
    exact = P * case.bridge.span_m**3 / (48 * g.elastic_modulus_pa * inertia)
    np.testing.assert_allclose(rows @ u, [exact], rtol=1e-3)
    d = "yz".index(direction)
    np.testing.assert_allclose(st.rail_interpolation([12.0]).evaluate(u)[0, :, d], exact, rtol=1e-3)


def test_rayleigh_damping_two_percent_at_first_two_bridge_modes() -> None:
    """Rayleigh C = a₀M + a₁K on the bridge: ζ = ½(a₀/ω + a₁ω) equals the target at ω₁, ω₂
    (Clough & Penzien Eq. 12-38), and Φᵀ C Φ is diagonal for the bridge alone."""
    case = _case(3)
    st = build_structure(case, "bridge")
    modes = modal_basis(st, 6)
    mm = modal_matrices(st, modes)
    zeta = np.diag(mm.c) / (2 * modes.omega)
    np.testing.assert_allclose(zeta[:2], case.bridge.damping_ratio, rtol=1e-8)
    np.testing.assert_allclose(mm.m, 1.0, rtol=1e-10)
    np.testing.assert_allclose(mm.k, modes.omega**2, rtol=1e-8)
    off = mm.c - np.diag(np.diag(mm.c))
    assert np.abs(off).max() < 1e-8 * np.abs(mm.c).max()
    # the structure uses the same coefficients; its rails get no Rayleigh damping
    full = build_structure(case, "structure")
    assert full.rayleigh == pytest.approx(st.rayleigh)


def test_fastener_dashpots_are_discrete_damping() -> None:
    """Track alone: C holds only the fastener dashpots, C = (c_f/k_f)·K_fasteners, so a rail
    motion that stretches no fastener is undamped and the modal C is not diagonal."""
    case = _case(1, **{"track.rail_elements_per_spacing": 1})  # a rail node at every fastener
    st = build_structure(case, "track")
    tr = case.track
    assert st.rayleigh == (0.0, 0.0)
    # uniform vertical rail translation stretches every vertical fastener: C u = c_f per node
    u = np.zeros(st.n_free)
    u[st.rail_dof_table[:, :, 1, 0].ravel()] = 1.0
    fz = st.C @ u
    np.testing.assert_allclose(fz[st.rail_dof_table[:, :, 1, 0]], tr.fastener_vertical_damping_ns_m)
    modes = modal_basis(st, 30)
    c = modal_matrices(st, modes).c
    assert np.abs(c - np.diag(np.diag(c))).max() > 1e-6 * np.abs(c).max()


def test_residual_flexibility_closes_the_static_gap() -> None:
    """N K⁻¹ Nᵀ = N Φ Ω⁻² Φᵀ Nᵀ + F_res for any number of modes (static correction); with
    all modes F_res = 0; F_res is symmetric positive semi-definite; the coupled form's
    diagonal blocks equal the per-position blocks."""
    case = _case(1, approach=6.0)
    st = build_structure(case, "structure")
    x = np.array([-3.05, 5.0, 12.0, 12.3, 20.77])
    it = st.rail_interpolation(x)
    Nm = it.matrix(st.n_free).toarray()
    exact = Nm @ np.linalg.solve(st.K.toarray(), Nm.T)
    for n in (20, 200):
        modes = modal_basis(st, n)
        fres = residual_flexibility(st, modes, x)
        p = Nm @ modes.phi
        modal = (p / modes.omega**2) @ p.T
        for i in range(x.size):
            blk = slice(4 * i, 4 * i + 4)
            np.testing.assert_allclose(
                modal[blk, blk] + fres[i], exact[blk, blk], rtol=1e-8, atol=1e-14
            )
            assert np.linalg.eigvalsh(fres[i]).min() > -1e-12 * np.abs(exact[blk, blk]).max()
        coupled = residual_flexibility(st, modes, x, coupled=True)
        for i in range(x.size):
            np.testing.assert_allclose(coupled[i, :, i, :], fres[i], rtol=1e-9, atol=1e-16)
    modes = modal_basis(st, st.n_free, method="dense")
    np.testing.assert_allclose(residual_flexibility(st, modes, x), 0.0, atol=1e-9 * exact.max())


def test_residual_mass_term_improves_the_receptance() -> None:
    """H(ω) = NΦ(Ω² − ω²)⁻¹ΦᵀNᵀ + F_res + ω²G_res + O(ω⁴) (expansion of the omitted modes'
    receptance in ω²/ω_j²; the mode-acceleration / static-correction family, Craig & Kurdila,
    Fundamentals of Structural Dynamics, 2nd ed., §14.3). Below the first omitted mode the
    two-term correction beats the static one, and G_res vanishes with all modes."""
    st = build_structure(_case(1, approach=6.0), "structure")
    x = np.array([5.0, 12.0])
    Nm = st.rail_interpolation(x).matrix(st.n_free).toarray()
    K, M = st.K.toarray(), st.M.toarray()
    modes = modal_basis(st, 60)
    F = residual_flexibility(st, modes, x)
    G = residual_mass_flexibility(st, modes, x)
    Gc = residual_mass_flexibility(st, modes, x, coupled=True)
    p = Nm @ modes.phi
    w = 0.5 * modes.omega[-1]
    H = Nm @ np.linalg.solve(K - w**2 * M, Nm.T)
    Hm = (p / (modes.omega**2 - w**2)) @ p.T
    for i in range(x.size):
        blk = slice(4 * i, 4 * i + 4)
        e1 = np.abs(Hm[blk, blk] + F[i] - H[blk, blk]).max()
        e2 = np.abs(Hm[blk, blk] + F[i] + w**2 * G[i] - H[blk, blk]).max()
        assert e2 < 0.3 * e1
        np.testing.assert_allclose(Gc[i, :, i, :], G[i], rtol=1e-9, atol=1e-20)
    exact_g = Nm @ np.linalg.solve(K, M @ np.linalg.solve(K, Nm.T))
    np.testing.assert_allclose(
        G[1] + ((p / modes.omega**4) @ p.T)[4:, 4:], exact_g[4:, 4:], rtol=1e-7, atol=1e-22
    )
    allm = modal_basis(st, st.n_free, method="dense")
    assert np.abs(residual_mass_flexibility(st, allm, x)).max() < 1e-7 * np.abs(exact_g).max()


def test_sparse_and_dense_eigensolvers_agree() -> None:
    """Spectrum slicing (shift-invert ARPACK + inertia counts) and LAPACK give the same
    modes, including through the dense rail cut-on cluster."""
    st = build_structure(_case(2, approach=15.0), "structure")
    n = 140
    a = modal_basis(st, n, method="sparse")
    b = modal_basis(st, n, method="dense")
    np.testing.assert_allclose(a.omega, b.omega, rtol=1e-9)
    np.testing.assert_allclose(a.phi.T @ (st.M @ a.phi), np.eye(n), atol=1e-8)
    assert a.frequency_hz[-1] > 140.0  # reaches into the rail cluster


def test_uniform_chain_sliced_modes_without_fallback(caplog: pytest.LogCaptureFixture) -> None:
    """A uniform fixed–fixed chain of n masses m and springs k has ω_j² = (2k/m)(1 −
    cos(jπ/(n + 1))), the eigenvalues of the second-difference matrix (Strang, *Computational
    Science and Engineering*, 2007, §1.5). Every interior row has K_ii/M_ii = 2k/m, the value
    the slicing's first bounds are formed from, where K − σM has exact zero pivots: the
    inertia counts must step past them, not give up on the slicing."""
    from vbipem.structure.eigen import lowest_eigenpairs

    n, k, m = 1500, 3.0e7, 250.0
    K = sp.diags([-k * np.ones(n - 1), 2.0 * k * np.ones(n), -k * np.ones(n - 1)], [-1, 0, 1])
    M = sp.identity(n) * m
    with caplog.at_level("WARNING", logger="vbipem.structure.eigen"):
        lam, phi = lowest_eigenpairs(K.tocsc(), M.tocsc(), 6, method="sparse")
    assert not [r for r in caplog.records if "slicing failed" in r.getMessage()]
    j = np.arange(1, 7)
    np.testing.assert_allclose(lam, 2.0 * k / m * (1.0 - np.cos(j * np.pi / (n + 1))), rtol=1e-9)
    np.testing.assert_allclose(phi.T @ (M @ phi), np.eye(6), atol=1e-9)


def test_modes_table_parts() -> None:
    """Track modes are rail modes; structure modes start with the bridge."""
    case = _case(2)
    track = modes_table(case, "track", 5)
    assert {r["character"] for r in track} == {"rail"}
    assert 140.0 < track[0]["frequency_hz"] < 150.0  # √(k_f/(s m))/2π ≈ 144.5 Hz lateral cut-on
    struct = modes_table(case, "structure", 5)
    assert struct[0]["character"] != "rail"
    assert all(
        set(r["energy"]) == {"rail", "pier", "longitudinal", "lateral", "vertical", "torsional"}
        for r in struct
    )
    with pytest.raises(ValueError, match="part"):
        modes_table(case, "girder", 3)


def test_bearing_offset_keeps_rigid_body_motion() -> None:
    """With a bearing offset e the rigid links still transmit uniform support motion."""
    st = build_structure(_case(3, **{"bridge.bearing_offset_m": 1.2}), "structure")
    R = quasi_static_influence(st)
    for d in range(3):
        ug = np.zeros(st.n_ground)
        ug[d::3] = 1.0
        np.testing.assert_allclose(R @ ug, (st.dof_direction == d).astype(float), atol=1e-9)


@pytest.mark.slow
def test_paper_structure_500_modes_sliced_equals_dense() -> None:
    """Paper structure (7,902 DOFs), 500 modes: spectrum slicing gives LAPACK's eigenvalues
    (through the ≈ 300-mode lateral rail cluster at 144–145 Hz) and an M-orthonormal basis.
    Slow: the dense reference takes ~2 min on the 2-core machine."""
    st = build_structure(load_case("paper"), "structure")
    a = modal_basis(st, 500, method="sparse")
    b = modal_basis(st, 500, method="dense")
    np.testing.assert_allclose(a.omega, b.omega, rtol=1e-9)
    np.testing.assert_allclose(a.phi.T @ (st.M @ a.phi), np.eye(500), atol=1e-8)


def test_sparse_modes_do_not_depend_on_earlier_arpack_calls(three_span) -> None:  # type: ignore[no-untyped-def]
    """ARPACK draws its starting vector from an internal generator whose state advances with
    every call; a fixed start vector makes the modes of a structure the same whatever ran
    before in the process (in-process sweeps must equal fresh pool workers bit for bit)."""
    first = modal_basis(three_span, 30, method="sparse")
    # advance ARPACK's internal state with unrelated calls without a start vector
    K = sp.random(60, 60, density=0.2, random_state=1)
    spla.eigsh((K + K.T + 20 * sp.eye(60)).tocsc(), k=4)
    again = modal_basis(three_span, 30, method="sparse")
    np.testing.assert_array_equal(first.omega, again.omega)
    np.testing.assert_array_equal(first.phi, again.phi)


def test_frequency_cutoff_keeps_exactly_the_modes_below_it() -> None:
    """``max_frequency_hz`` (D-28): the Sylvester inertia count (the negative pivots of
    K − ω_c² M, Bathe, *Finite Element Procedures*, §11.4.3) equals the number of dense
    generalized eigenvalues below ω_c², and the basis is those modes, whatever the count
    limit above it. Cut-offs placed midway between two consecutive dense frequencies."""
    st = build_structure(_case(2, approach=3.0), "structure")
    with _one_blas_thread():
        lam = sla.eigh(st.K.toarray(), st.M.toarray(), eigvals_only=True)
    f = np.sqrt(lam) / (2 * np.pi)
    for k in (5, 40, 120):
        fc = 0.5 * (f[k - 1] + f[k])
        assert count_modes_below(st, fc) == k
        modes = modal_basis(st, 400, max_frequency_hz=fc)
        assert modes.n_modes == k
        np.testing.assert_allclose(modes.frequency_hz, f[:k], rtol=1e-8)
    with pytest.raises(ValueError, match=r"analysis.max_mode_frequency_hz = .* keeps 120 modes"):
        modal_basis(st, 100, max_frequency_hz=0.5 * (f[119] + f[120]))
    with pytest.raises(ValueError, match="no mode below"):
        modal_basis(st, 100, max_frequency_hz=0.5 * f[0])


def test_frequency_cutoff_reaches_the_coupled_system() -> None:
    """The case key sets the modal basis of the coupled system; a longer approach then adds
    rail modes instead of pushing the top modes out (D-25): every mode below the cut-off is
    kept for both lengths, so the count grows with the length."""
    from vbipem.coupling.system import build_system

    counts = []
    for approach in (12.0, 30.0):
        case = _case(
            2,
            approach=approach,
            **{"analysis.max_mode_frequency_hz": 150.0, "analysis.rail_model": "modal"},
        )
        system = build_system(case)
        st = build_structure(case, "structure")
        assert system.n_q == count_modes_below(st, 150.0)
        assert float(np.sqrt(system.Kq.diagonal().max()) / (2 * np.pi)) < 150.0
        counts.append(system.n_q)
    assert counts[1] > counts[0]

"""The approach–abutment joint by the rail's own mechanics (solvers.blocks.approach_ground,
decisions.md D-190): the static influence g of one fastener's base displacement on the rail, against
Hetényi's closed form and against direct finite-element solves written here; the correction c = Σ_j
g(x − x_j) D_j at the wheels with its time derivatives along the path; its independence of the rail
mesh; and the full structure (rails on fasteners on the girder and on the approach ground, each
approach fastener a ground input of its own) under a harmonic travelling wave."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from vbipem.kinematics import RAIL_KERNEL_TOLERANCE, Kinematics, rail_kernel_reach_m
from vbipem.solvers.blocks.approach_ground import (
    ApproachGround,
    case_kernel,
    rail_constants,
    rail_kernel,
)
from vbipem.structure import build_structure

EI_LATERAL = 2.0e11 * 5.24e-6  # N m², the paper's rail in its horizontal plane
K_PER_LENGTH = 3.0e7 / 0.6  # N/m², the paper's lateral fasteners per metre of one rail


def _hetenyi(x, beta):
    """Rail displacement per unit base displacement per unit length of a continuous Winkler
    foundation: (β/2) e^{−β|x|}(cos βx + sin β|x|) (Hetényi, Beams on Elastic Foundation,
    1946, §10: the point-load deflection P β/(2k) e^{−β|x|}(cos βx + sin β|x|) with
    P = k·1·dx)."""
    a = np.abs(x)
    return 0.5 * beta * np.exp(-beta * a) * (np.cos(beta * x) + np.sin(beta * a))


def _strip(x_f, base, ei, k_f, sub):
    """Direct static solve of a free–free rail strip on springs at the fasteners ``x_f``
    (uniform, ``sub`` cubic Euler–Bernoulli elements each), the springs' seats displaced by
    ``base``; returns w(x) by Hermite interpolation (exact: no load between nodes)."""
    s = x_f[1] - x_f[0]
    h = s / sub
    n_el = (x_f.size - 1) * sub
    xn = x_f[0] + h * np.arange(n_el + 1)
    c = ei / h**3
    kel = c * np.array(
        [[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
         [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]]
    )  # fmt: skip
    big = sp.lil_matrix((2 * xn.size, 2 * xn.size))
    for e in range(n_el):
        idx = [2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3]
        for a in range(4):
            for b in range(4):
                big[idx[a], idx[b]] += kel[a, b]
    f = np.zeros(2 * xn.size)
    for j in range(x_f.size):
        big[2 * j * sub, 2 * j * sub] += k_f
        f[2 * j * sub] = k_f * base[j]
    u = spla.spsolve(big.tocsc(), f)

    def w(x):
        e = np.clip(((x - xn[0]) // h).astype(int), 0, n_el - 1)
        t = (x - xn[e]) / h
        return (
            (1 - 3 * t**2 + 2 * t**3) * u[2 * e]
            + h * (t - 2 * t**2 + t**3) * u[2 * e + 1]
            + (3 * t**2 - 2 * t**3) * u[2 * e + 2]
            + h * (t**3 - t**2) * u[2 * e + 3]
        )

    return w


def test_kernel_tends_to_hetenyi_as_the_spacing_shrinks():
    """At fixed fastener stiffness per length, g(s)/spacing → Hetényi's kernel; the discrete
    foundation differs from the continuous one by O((βs)⁴): each halving of the spacing cuts
    the largest difference about 16-fold (the paper's 0.6 m lateral: 1.7 %)."""
    beta = (K_PER_LENGTH / (4 * EI_LATERAL)) ** 0.25
    x = np.linspace(-12.0, 12.0, 4801)
    ref = _hetenyi(x, beta)
    errs = []
    for s in (0.6, 0.3, 0.15, 0.075):
        ker = rail_kernel(s, K_PER_LENGTH * s, EI_LATERAL, (14.0, 16.0))
        errs.append(np.max(np.abs(ker(x)[0] / s - ref)) / np.max(ref))
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios > 13.0) & (ratios < 24.0)), (errs, ratios)
    assert 0.005 < errs[0] < 0.05 and errs[-1] < 1e-5, errs


def test_kernel_against_a_direct_strip_solve_and_its_own_invariants(paper_case):
    """One fastener's base raised by 1 m in a 40 m strip solved here (3 elements a spacing):
    g matches it up to r₀ and, over the taper to R, within the envelope's ε there. A rigid
    translation of all the seats moves the rail rigidly (Σ_j g(x − x_j) = 1,
    Σ_j g'(x − x_j) = 0) and a linear base raises it without bending
    (Σ_j g(x − x_j)(x − x_j) = 0), within the window's tolerance ε = 10⁻⁵; g is zero beyond
    R."""
    k_f, ei = rail_constants(paper_case, 2)
    s = paper_case.track.fastener_spacing_m
    ker = case_kernel(paper_case, 2)
    r0, reach = rail_kernel_reach_m(paper_case, 2)
    assert ker.reach == pytest.approx(reach) and ker.r0 == pytest.approx(r0)
    x_f = s * np.arange(-34, 35)
    base = (np.abs(x_f) < 1e-9).astype(float)
    w = _strip(x_f, base, ei, k_f, sub=3)
    x = np.linspace(-reach, reach, 3001)
    g = ker(x)[0]
    core = np.abs(x) <= r0
    assert np.max(np.abs(g - w(x))[core]) < 1e-7 * np.max(g)
    assert np.max(np.abs(g - w(x))) < 2 * RAIL_KERNEL_TOLERANCE * np.max(g)
    for x0 in (0.0, 0.17, 0.3):
        sep = x0 - s * np.arange(-60, 61)
        g0, g1, _ = ker(sep)
        assert np.sum(g0) == pytest.approx(1.0, abs=3 * RAIL_KERNEL_TOLERANCE)
        tol = 3 * RAIL_KERNEL_TOLERANCE
        assert abs(np.sum(g1)) < tol and abs(np.sum(g0 * sep)) < tol * reach
    assert np.all(ker(np.array([-reach - 0.01, reach + 0.01]))[0] == 0.0)


def test_the_kernel_does_not_depend_on_the_rail_mesh(paper_case):
    """Between fasteners the static rail carries no load, so its deflection is cubic and the
    Hermite elements are exact: 1, 2 and 4 elements a spacing give one g, g', g'' (the
    correction's mesh convergence; the coupled joint pulse's is in docs/validation.md)."""
    x = np.linspace(-10.0, 10.0, 2001)
    for d in (1, 2):
        ref = case_kernel(paper_case, d, 1)(x)
        for sub in (2, 4):
            got = case_kernel(paper_case, d, sub)(x)
            for a, b in zip(got, ref, strict=True):
                assert np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(b)), (d, sub)


class _PolyGround:
    """A ground block whose abutment motion is u_a(τ) = A τ + B τ²/2 (rows 0 and 1: the
    first and last abutment, the same motion) for the correction's own algebra."""

    A, B = 0.02, 0.3

    def motion(self, tau):
        tau = np.asarray(tau, dtype=float)
        return self.A * tau + 0.5 * self.B * tau**2, self.A + self.B * tau, self.B + 0 * tau

    def ground_at(self, times, rows):
        d, v, a = self.motion(times)
        return d[:, None], v[:, None], a[:, None]

    def at(self, t):
        d, v, a = self.motion(np.array([t, t]))
        return d[:, None], v[:, None], a[:, None]


def _correction(ag, block, t):
    n_w = ag.kinematics.n_wheelsets
    r3 = tuple(np.zeros((3 * n_w, 1)) for _ in range(3))
    state = ag.state(t)
    if state is not None:
        ag.add_to(t, block, block.at(t), r3, state)
    return r3, state


@pytest.mark.parametrize("sigma", [1.0, -1.0])
def test_the_correction_is_the_rails_answer_to_the_approach_seats(paper_case, sigma):
    """Wheelsets from 30 m before to 20 m after the first abutment (bridge 1 km long): the
    correction at each is the rail's static displacement, in a strip solved here, under the
    approach seats' extra displacements D_j = u_a(t − Δ_j) − u_a(t) (a ramp with curvature
    across the joint, zero under the bridge); its rates are those of the path (central
    differences in t: the wheelset moves and the ground with it); deep in the approach it is
    D(x) itself (the weights sum to 1); beyond the reach on the bridge nothing."""
    v, v_app, s = 50.0, 100.0, 0.6
    x0 = np.linspace(-30.0, 20.0, 41) + 0.013
    kin = Kinematics(speed_m_s=v, x_w0=x0)
    ker = case_kernel(paper_case, 1)
    ag = ApproachGround(
        kinematics=kin, x_first=0.0, x_last=1000.0, sigma=sigma, v_app=v_app, n_b=2,
        directions=(1,), kernels=(ker,), spacing=s, x_origin=0.5 * s,
    )  # fmt: skip
    block = _PolyGround()
    t = 0.4
    (r, rd, rdd), state = _correction(ag, block, t)
    c = r[0::3, 0]
    x = kin.positions(t)
    x_f = 0.5 * s + s * np.arange(-120, 80)
    delta = sigma * x_f / v_app
    d_f = np.where(x_f < 0.0, block.motion(t - delta)[0] - block.motion(t)[0], 0.0)
    strip = _strip(x_f, d_f, *rail_constants(paper_case, 1)[::-1], sub=2)
    # strip(x_f, base, ei, k_f): rail_constants gives (k_f, ei)
    scale = np.max(np.abs(d_f[(x_f > -30) & (x_f < 0)]))
    assert np.max(np.abs(c - strip(x))) < 1e-6 * scale
    # deep in the approach: the local ground less the abutment's
    deep = x < -ag.reach - 1.0
    d_x = block.motion(t - sigma * x[deep] / v_app)[0] - block.motion(t)[0]
    assert np.allclose(c[deep], d_x, rtol=0.0, atol=1e-3 * scale)
    assert np.all(c[x > ag.reach + s] == 0.0)
    assert state is not None and np.all(x[state.wheels] < ag.reach + s)
    h = 1e-4
    cp = _correction(ag, block, t + h)[0][0][0::3, 0]
    cm = _correction(ag, block, t - h)[0][0][0::3, 0]
    rd_scale = np.max(np.abs(rd[0::3, 0]))
    assert np.max(np.abs(rd[0::3, 0] - (cp - cm) / (2 * h))) < 1e-5 * rd_scale
    rdd_fd = (cp - 2 * c + cm) / h**2
    assert np.max(np.abs(rdd[0::3, 0] - rdd_fd)) < 1e-3 * np.max(np.abs(rdd[0::3, 0]))
    assert np.all(r[1::3] == 0.0) and np.all(r[2::3] == 0.0)  # lateral only


@pytest.fixture(scope="module")
def joint_structure(paper_case):
    """One 24 m span with 30 m approaches: rails on fasteners on the girder (on its bearings)
    and on the ground."""
    case = paper_case.with_overrides(
        {
            "bridge.n_spans": 1,
            "bridge.elements_per_span": 16,
            "track.rail_elements_per_spacing": 2,
            "track.left_approach_m": 30.0,
            "track.right_approach_m": 30.0,
            "train.cars": [],
        }
    )
    return case, build_structure(case)


@pytest.mark.parametrize("freq", [1.0, 5.0, 10.0])
def test_against_the_full_structure_with_each_approach_fastener_its_own_input(
    joint_structure, freq
):
    """A harmonic wave e^{iω(t − x/V_app)} (V_app = 100 m/s, lateral) under the full
    structure in which every fastener of the left approach has its own ground input (spring
    and dashpot, k_f + iωc_f, on its own seat), solved in the frequency domain with the
    structure's M, C, K: the rail's motion from the seats' extra displacement
    D_j = e^{−iωΔ_j} − 1 over the abutment's, at points from 15 m before the joint to 15 m
    onto the bridge, against Σ_j g(x − x_j) D_j. What the kernel leaves out: the dashpots
    and the rail's inertia on the rail's bending (≈ ωc_f/k_f and ω²m s/k_f of the bending
    part: 1 % and 2·10⁻⁴ at 1 Hz, 6 % and 5·10⁻³ at 10 Hz) and the girder's give under the
    rail near its bearing. The transition it describes, c − D·[x < 0], is matched within
    1.5 ωc_f/k_f + 1 % of its own size, and c within 1 % of its largest value."""
    case, st = joint_structure
    tr = case.track
    k_f, c_f = tr.fastener_lateral_stiffness_n_m, tr.fastener_lateral_damping_ns_m
    om = 2 * math.pi * freq
    v_app = 100.0
    left = np.flatnonzero(st.fastener_x < 0.0)
    x_j = st.fastener_x[left]
    d_j = np.exp(-1j * om * x_j / v_app) - 1.0
    f = np.zeros(st.n_free, complex)
    for rail in (0, 1):
        dof = st.rail_dof_table[rail, st.fastener_node[left], 0, 0]
        f[dof] += (k_f + 1j * om * c_f) * d_j
    z = (st.K - om**2 * st.M + 1j * om * st.C).tocsc()
    u = spla.spsolve(z, f)
    x = np.linspace(-15.0, 15.0, 301) + 0.011
    full = st.rail_interpolation(x).evaluate(u)  # (n_x, 2, 2): rail, direction
    full_y = full[:, :, 0]
    ker = case_kernel(case, 1)
    sep = x[:, None] - x_j[None, :]
    c = ker(sep)[0] @ d_j
    base = np.where(x < 0.0, np.exp(-1j * om * x / v_app) - 1.0, 0.0)
    trans = np.max(np.abs(c - base))
    for rail in (0, 1):
        err = np.max(np.abs(full_y[:, rail] - c))
        assert err <= (1.5 * om * c_f / k_f + 0.01) * trans, (freq, rail, err / trans)
        assert err <= 0.01 * np.max(np.abs(c)), (freq, rail, err / np.max(np.abs(c)))


def test_the_joint_adds_no_pulse_above_the_bridges_own(paper_case):
    """One motor car crossing the first abutment at 210 km/h under a wave with it at
    V_app = 100 m/s (seismic source only, reduced model): the rear bogie's wheelsets, at their
    crossing (±0.05 s), take a lateral-force SD below the one the front wheelset takes on the
    bridge over the same run. A transition that the rail does not choose (the ground's motion
    blended over π/β on the approach side alone) makes 3.2–3.3 kN there on this case,
    2.4–2.5 times the bridge's 1.3 kN (docs/validation.md, "The approach–abutment joint")."""
    import vbipem

    case = paper_case.with_overrides(
        {
            "bridge.n_spans": 2,
            "bridge.elements_per_span": 4,
            "track.rail_elements_per_spacing": 1,
            "train.cars": ["motor"],
            "train.front_position_m": -20.0,
            "analysis.n_modes": 20,
            "analysis.n_frequencies": 30,
            "analysis.dt_s": 0.005,
            "analysis.run_in_s": 0.0,
            "analysis.t_end_s": 0.85,
            "analysis.sources": ["seismic"],
            "seismic.v_app_m_s": 100.0,
        }
    )
    ds = vbipem.run_pem(case, progress=False)
    t = ds.time.values
    f = ds["wheel_lateral_force"].transpose("time", ...).values
    v = case.train.speed_m_s
    offsets = case.wheelset_offsets_m()
    x_front = case.train.front_position_m + v * t
    bridge = float(np.max(f[(x_front > 3.0) & (x_front < 45.0), 0]))
    for j in (2, 3):
        t_cross = -(case.train.front_position_m + offsets[j]) / v
        at_joint = float(np.max(f[np.abs(t - t_cross) <= 0.05, j]))
        assert 0.2 * bridge < at_joint < bridge, (j, at_joint, bridge)


def _full_fe_seismic(case, model, own_seats: bool):
    """Direct time history (average-acceleration Newmark, sparse LU each step) of the train
    on the full finite-element structure (no modes, no residual vectors, no W matrices:
    :mod:`tests.crosscheck.full_fe`'s contact and coupling) under the seismic
    pseudo-excitation of PEM's own columns, lateral, in absolute coordinates:
    M ü + C u̇ + K u = −(M_fg ü_g + C_fg u̇_g + K_fg u_g) + contact; with ``own_seats`` every
    approach fastener's seat moves at its own arrival time (k_f D_j + c_f Ḋ_j on the rail
    beyond the structure's tie to the abutment). Returns times and the wheelsets' lateral
    contact force SD (n_t, n_w), N."""
    import tests.crosscheck.full_fe as full

    from vbipem.solvers.columns.engine import time_grid
    from vbipem.solvers.drivers.pem import pem_blocks

    system = model.system
    blk = pem_blocks(case, system)[1][0]
    st = system.structure
    times = time_grid(system)
    h = float(times[1] - times[0])
    nv, nr, nf = system.n_v, 3 * system.n_wheelsets, st.n_free
    n = nv + nr + nf
    c1, c2 = 2.0 / h, 4.0 / (h * h)
    mass, damp, k0 = full.physical_matrices(system)
    nb = st.x_supports.size
    gcols = np.arange(nb) * 3 + 1
    kfg, cfg, mfg = (g.tocsc()[:, gcols] for g in (st.K_fg, st.C_fg, st.M_fg))
    k_f = case.track.fastener_lateral_stiffness_n_m
    c_f = case.track.fastener_lateral_damping_ns_m
    off = ~st.fastener_on_bridge
    fx = st.fastener_x[off]
    right = fx > st.x_supports[-1]
    abut = np.where(right, nb - 1, 0).astype(np.intp)
    delta = (fx - np.where(right, st.x_supports[-1], st.x_supports[0])) / case.seismic.v_app_m_s
    seat_dofs = [st.rail_dof_table[r, st.fastener_node[off], 0, 0] for r in (0, 1)]
    x = np.zeros((n, blk.m), complex)
    v, a = np.zeros_like(x), np.zeros_like(x)
    force = np.zeros((times.size, system.n_wheelsets, blk.m), complex)
    su, sw = slice(nv + nr, n), slice(nv, nv + nr)
    for k in range(1, times.size):
        t = float(times[k])
        nc = full._contact_rows(system, t)
        kc = sp.csr_matrix(full._contact_stiffness(system, t, full.LATERAL_CONTACT_N_M))
        kcn = kc @ nc
        ug, vg, ag = blk.ground_inputs(t)
        fs = -(kfg @ ug + cfg @ vg + mfg @ ag)
        if own_seats:
            d, dv, _ = blk.ground_at(t - delta, abut)
            for dofs in seat_dofs:
                np.add.at(fs, dofs, k_f * (d - ug[abut]) + c_f * (dv - vg[abut]))
        rhs = np.zeros((n, blk.m), complex)
        rhs[su] = fs
        rhs += mass @ (c2 * x + 2.0 * c1 * v + a) + damp @ (c1 * x + v)
        op = (k0 + full._coupling(nv, nr, nf, kc, kcn, nc) + c1 * damp + c2 * mass).tocsc()
        xn = full._solve_complex(op, rhs)
        vn = c1 * (xn - x) - v
        a = c2 * (xn - x) - 2.0 * c1 * v - a
        x, v = xn, vn
        force[k] = -(kc @ (x[sw] - nc @ x[su]))[0::3]
    return times, np.sqrt(np.sum(np.abs(force) ** 2, axis=2))


@pytest.mark.slow
def test_the_joint_against_the_full_model_with_each_approach_seat_its_own_input(paper_case):
    """One motor car crossing the first abutment (V_app = 100 m/s with the train, seismic,
    lateral): vbipem's wheel lateral-force SD (residual rail, 60 modes, the rail's kernel at
    the joint) against a direct time history of the full finite-element structure in which
    every approach fastener's seat is a ground input of its own, on the same 16 PEM
    columns and time grid. The largest SD along the approach (10 to 1 m before the joint)
    and over the joint (±3 m) agree within 6 % (vbipem runs 3–5 % low at the joint and
    2.9 % low 10 m onto the bridge: the coupled model's own difference from the full model;
    step by step the ratio swings by up to ±9 % at the SD's local minima, the wheel between
    fasteners); the full model with the approach seats
    tied to the abutment instead gives 3–4 times the largest SD on the approach, so the check
    sees the approach ground."""
    import vbipem

    case = paper_case.with_overrides(
        {
            "bridge.n_spans": 2,
            "bridge.elements_per_span": 8,
            "track.rail_elements_per_spacing": 1,
            "train.cars": ["motor"],
            "train.front_position_m": -20.0,
            "analysis.n_modes": 60,
            "analysis.n_frequencies": 16,
            "analysis.dt_s": 0.004,
            "analysis.run_in_s": 0.0,
            "analysis.t_end_s": 0.9,
            "analysis.sources": ["seismic"],
            "seismic.v_app_m_s": 100.0,
        }
    )
    model = vbipem.build_model(case)
    ds = model.run_pem(case, progress=False)
    t, own = _full_fe_seismic(case, model, own_seats=True)
    _, tied = _full_fe_seismic(case, model, own_seats=False)
    vb = ds["wheel_lateral_force"].transpose("time", ...).values
    np.testing.assert_allclose(ds.time.values, t)
    v = case.train.speed_m_s
    for j, off in enumerate(case.wheelset_offsets_m()):
        x = case.train.front_position_m + off + v * t
        approach = (x > -10.0) & (x < -1.0)
        joint = np.abs(x) <= 3.0
        for part in (approach, joint):
            ratio = np.max(vb[part, j]) / np.max(own[part, j])
            assert ratio == pytest.approx(1.0, abs=0.06), (j, ratio)
        assert np.max(tied[approach, j]) > 2.0 * np.max(own[approach, j]), j

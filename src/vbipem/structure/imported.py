"""An imported bridge model with the track on it: rails, fasteners, supports (docs/imported.md).

:func:`build_imported_structure` turns a :class:`~vbipem.structure.imported_model.BridgeModel`
into the same :class:`~vbipem.structure.assembled.Structure` as the native builder:

1. Layout (:func:`imported_layout`): the track's x is the model's X shifted so that the first
   deck node is at x = 0; the deck line is the chain of ``deck_nodes`` (consecutive nodes at
   one x: a joint, the deck elements are the pairs at distinct x); the supports are the
   distinct x of the ground nodes (ground nodes within 1 mm of one x are one support: they
   move together), the first under the deck's left end, the last under its right end.
2. Supports and constraints as a master–slave map u_raw = P [u_f; u_g] (:func:`bridge_map`):
   a ground node's restrained translations are the ground translations of its support, its
   restrained rotations zero; other restrained DOFs zero; a constrained DOF the combination
   of its masters; the rest free.
3. The rails and fasteners of the native builder on top (:mod:`vbipem.structure.elements`):
   a fastener seat over the deck follows the deck line rigidly,
   u_seat = u_d(x) + θ(x) × (0, ±G/2, h_r), u_d and θ interpolated on the deck element under
   x (cubic Hermite in bending, linear in x and torsion) from its two nodes' raw DOFs,
   h_r = ``bridge.imported.rail_height_m``; seats over the approaches as the native builder.
4. Damping: Rayleigh calibrated on the bridge alone as the native builder, or the modal
   ratios of ``bridge.imported.damping`` on the bridge's lowest modes.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from vbipem.errors import CaseError
from vbipem.structure.assembled import Structure
from vbipem.structure.constraints import partition
from vbipem.structure.damping import calibrate_rayleigh
from vbipem.structure.eigen import lowest_eigenpairs
from vbipem.structure.elements import fastener_matrices, rail_matrices
from vbipem.structure.imported_layout import ImportedLayout, excited_directions, imported_layout
from vbipem.structure.imported_model import BridgeModel, read_bridge_model
from vbipem.structure.mesh import PART_GIRDER, PART_PIER, Mesh, Part, _Dofs, _rail_nodes

if TYPE_CHECKING:
    from vbipem.config import Case

__all__ = [
    "bridge_map",
    "build_imported_structure",
]

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: plausible SI bridges: mass per deck length (kg/m) and lowest frequency (Hz), D-217
MASS_PER_LENGTH_KG_M = (100.0, 1.0e6)
LOWEST_FREQUENCY_HZ = (0.02, 200.0)

_KEY = "bridge.imported"


# ---- supports and constraints ---------------------------------------------------------------


def bridge_map(
    bm: BridgeModel, lay: ImportedLayout, *, per_node: bool = False
) -> tuple[sp.csr_matrix, IntArray]:
    """P (n_raw × (n_free + 3 N_b)) with u_raw = P [u_f; u_g], and the raw DOF of each free
    DOF (see the module description; rows of DOFs with neither stiffness nor mass, e.g. the
    rotations of a node only bars meet, are left out of the free DOFs).

    With ``per_node`` the ground columns are instead every restrained DOF of every ground
    node, in node and DOF order (the DOFs the matrix files of :func:`export_matrices` keep).
    """
    n = bm.n_raw
    n_g = 3 * lay.x_supports.size
    ground_col = -np.ones(n, dtype=np.int64)
    restrained = bm.fixed.copy()
    k = 0
    for i, s in sorted(lay.support_of.items()):
        dofs = bm.node_dofs(int(bm.node_tags[i]))
        if bm.restrain_ground_nodes:
            for r in dofs.values():
                restrained[r] = True
        for d in range(6 if per_node else 3):
            if d in dofs and restrained[dofs[d]]:
                ground_col[dofs[d]] = k if per_node else 3 * s + d
                k += 1
    if per_node:
        n_g = k
    slave = np.zeros(n, dtype=bool)
    for r in bm.ties:
        slave[r] = True
    both = np.flatnonzero(slave & restrained)
    if both.size:
        r = int(both[0])
        raise CaseError(
            f"{_KEY}: node {int(bm.node_tags[bm.dof_node[r]])} DOF {int(bm.dof_dir[r]) + 1} is "
            "both fixed and constrained to another node",
            key=f"{_KEY}.script" if bm.kind == "opensees" else f"{_KEY}.dofs",
        )
    active = np.asarray(abs(bm.K).sum(axis=1)).ravel() + np.asarray(abs(bm.M).sum(axis=1)).ravel()
    used = active > 0
    for r, ts in bm.ties.items():  # a constrained DOF's stiffness acts on its masters
        if used[r]:
            for m, _ in ts:
                used[m] = True
    free_raw = np.flatnonzero(~slave & ~restrained & used)
    n_free = free_raw.size
    col = -np.ones(n, dtype=np.int64)
    col[free_raw] = np.arange(n_free)
    col[ground_col >= 0] = n_free + ground_col[ground_col >= 0]
    rows: list[int] = []
    cols: list[int] = []
    vals: list[float] = []
    ok = np.flatnonzero(col >= 0)
    rows += ok.tolist()
    cols += col[ok].tolist()
    vals += [1.0] * ok.size
    memo: dict[int, dict[int, float]] = {}
    for r in bm.ties:
        for c, v in _resolve(r, bm.ties, col, memo, ()).items():
            rows.append(r)
            cols.append(c)
            vals.append(v)
    P = sp.csr_matrix((vals, (rows, cols)), shape=(n, n_free + n_g))
    return P, free_raw


def _resolve(
    r: int,
    ties: dict[int, list[tuple[int, float]]],
    col: IntArray,
    memo: dict[int, dict[int, float]],
    path: tuple[int, ...],
) -> dict[int, float]:
    """The reduced columns and coefficients of raw DOF r (through chains of constraints)."""
    if r in memo:
        return memo[r]
    if r not in ties:
        return {int(col[r]): 1.0} if col[r] >= 0 else {}
    if r in path:
        raise CaseError(f"{_KEY}: the model's constraints form a loop", key=f"{_KEY}.script")
    out: dict[int, float] = {}
    for m, coef in ties[r]:
        for c, v in _resolve(m, ties, col, memo, (*path, r)).items():
            out[c] = out.get(c, 0.0) + coef * v
    memo[r] = out
    return out


# ---- the checks of the matrices ---------------------------------------------------------------


def _check_matrices(bm: BridgeModel) -> None:
    for name, A in (("stiffness", bm.K), ("mass", bm.M)):
        key = f"{_KEY}.{'script' if bm.kind == 'opensees' else name}"
        what = bm.files.get("script" if bm.kind == "opensees" else name, "")
        if not np.all(np.isfinite(A.data)):
            raise CaseError(f"{key} = {what!r}: the {name} matrix holds NaN or inf", key=key)
        scale = float(abs(A).max()) if A.nnz else 0.0
        asym = float(abs(A - A.T).max()) if A.nnz else 0.0
        if asym > 1e-8 * scale:
            raise CaseError(
                f"{key} = {what!r}: the {name} matrix is not symmetric "
                f"(|A − Aᵀ| up to {asym:.3g}, {asym / scale:.2g} of its largest entry)",
                key=key,
            )
    if np.any(bm.M.diagonal() < 0):
        key = f"{_KEY}.{'script' if bm.kind == 'opensees' else 'mass'}"
        raise CaseError(f"{key}: the mass matrix has a negative diagonal entry", key=key)


def _bridge_blocks(
    bm: BridgeModel, P: sp.csr_matrix, n_free: int
) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """K and M of the bridge alone on its free DOFs (supports fixed)."""
    return partition(bm.K, P, n_free)[0], partition(bm.M, P, n_free)[0]


def _check_modes(
    bm: BridgeModel, K: sp.csr_matrix, M: sp.csr_matrix, length: float
) -> tuple[FloatArray, FloatArray]:
    """The bridge's lowest two eigenpairs, with the checks they allow: positive definite on
    the free DOFs, SI units (mass per deck length, lowest frequency)."""
    key = f"{_KEY}.{'script' if bm.kind == 'opensees' else 'stiffness'}"
    total = float(M.sum())
    per_m = total / max(length, 1e-9)
    lo, hi = MASS_PER_LENGTH_KG_M
    if not lo <= per_m <= hi:
        raise CaseError(
            f"{key}: the bridge's mass is {per_m:.3g} kg per metre of deck, outside "
            f"{lo:g} … {hi:g} kg/m: are the model's units SI (kg, m, s, N)?",
            key=key,
        )
    try:
        lam, phi = lowest_eigenpairs(K, M, 2)
    except Exception as exc:  # a singular K or M: ARPACK's or the factorisation's error
        raise CaseError(
            f"{key}: the bridge's stiffness on its free DOFs is singular or not positive "
            f"definite (a mechanism, or a DOF without stiffness): {exc}",
            key=key,
        ) from None
    if not np.all(np.isfinite(lam)) or lam[0] <= 0:
        raise CaseError(
            f"{key}: the stiffness on the free DOFs is not positive definite (lowest "
            f"eigenvalue {lam[0]:.3g}): a mechanism or an unrestrained bridge",
            key=key,
        )
    f1 = math.sqrt(lam[0]) / (2 * math.pi)
    flo, fhi = LOWEST_FREQUENCY_HZ
    if not flo <= f1 <= fhi:
        raise CaseError(
            f"{key}: the bridge's lowest frequency is {f1:.3g} Hz, outside {flo:g} … {fhi:g} "
            "Hz: are the model's units SI (kg, m, s, N)?",
            key=key,
        )
    return lam, phi


# ---- assembly -------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Bridge:
    """The imported bridge resolved for assembly."""

    model: BridgeModel
    layout: ImportedLayout
    P: sp.csr_matrix
    free_raw: IntArray


_BRIDGES: dict[tuple[Any, ...], _Bridge] = {}


def _bridge(case: Case) -> _Bridge:
    br = case.bridge
    imp = br.imported
    assert imp is not None
    bm = read_bridge_model(br.model, imp)
    key = (
        id(bm),
        imp.model_dump_json(),
        tuple(br.spans),
        case.track.fastener_spacing_m,
        tuple(excited_directions(case)),
    )
    if key in _BRIDGES:
        return _BRIDGES[key]
    _check_matrices(bm)
    lay = imported_layout(bm, imp, case)
    P, free_raw = bridge_map(bm, lay)
    out = _Bridge(bm, lay, P, free_raw)
    _BRIDGES[key] = out
    return out


def build_imported_structure(case: Case, part: Part, rail_subdivisions: int) -> Structure:
    """The structure of a case whose bridge is imported (``bridge.model`` "opensees" or
    "matrices"): ``part`` "structure" (rails + fasteners + bridge) or "bridge" (the bridge
    alone on fixed supports).

    Raises
    ------
    CaseError
        Bad model files or layout (the message names the file, key or node tag).
    """
    b = _bridge(case)
    bm, lay = b.model, b.layout
    n_free_b = b.free_raw.size
    K_b, M_b = _bridge_blocks(bm, b.P, n_free_b)
    lam, _ = _check_modes(bm, K_b, M_b, lay.length)
    dofs = _Dofs()
    mesh = _track_mesh(case, b, dofs, part == "structure", rail_subdivisions)
    with_rails = part == "structure"
    n_rail, n_raw, nb = dofs.n, mesh.n_raw, lay.x_supports.size
    n_struct = mesh.n_struct
    fast_x = mesh.fastener_x
    # u_raw = P [u_f; u_g]: rails free, the bridge through its own map
    n_f = n_rail + n_free_b
    P_b = b.P.tocoo()
    rows = np.concatenate([np.arange(n_rail), n_rail + P_b.row, n_struct + np.arange(3 * nb)])
    cols_b = np.where(P_b.col < n_free_b, n_rail + P_b.col, n_f + (P_b.col - n_free_b))
    cols = np.concatenate([np.arange(n_rail), cols_b, n_f + np.arange(3 * nb)])
    vals = np.concatenate([np.ones(n_rail), P_b.data, np.ones(3 * nb)])
    P = sp.csr_matrix((vals, (rows, cols)), shape=(n_raw, n_f + 3 * nb))
    k_bridge = _embed(bm.K, n_rail, n_raw)
    m_bridge = _embed(bm.M, n_rail, n_raw)
    k_raw, m_raw = k_bridge, m_bridge
    c_fast = sp.csr_matrix((n_raw, n_raw))
    on_bridge = np.zeros(fast_x.size, dtype=bool)
    if with_rails:
        k_rail, m_rail = rail_matrices(case, mesh)
        k_fast, c_fast, on_bridge = fastener_matrices(case, mesh)
        k_raw = (k_bridge + k_rail + k_fast).tocsr()
        m_raw = (m_bridge + m_rail).tocsr()
    K, K_fg, K_gg = partition(k_raw, P, n_f)
    M, M_fg, M_gg = partition(m_raw, P, n_f)
    a0, a1, c_modal = _damping(case, K_b, M_b)
    # modal ratios: (a0, a1) only the frequency rule's estimate, the damping is c_modal
    r0, r1 = (a0, a1) if c_modal is None else (0.0, 0.0)
    c_raw = (r0 * m_bridge + r1 * k_bridge + c_fast).tocsr()
    C, C_fg, C_gg = partition(c_raw, P, n_f)
    if c_modal is not None:
        C = (C + _embed(c_modal, n_rail, n_f)).tocsr()
    return _structure(
        case,
        part,
        b,
        mesh,
        P,
        n_rail,
        dofs,
        (K, K_fg, K_gg, M, M_fg, M_gg, C, C_fg, C_gg),
        on_bridge,
        (a0, a1),
        lam,
    )


def _track_mesh(
    case: Case, b: _Bridge, dofs: _Dofs, with_rails: bool, rail_subdivisions: int
) -> Mesh:
    """The rails' nodes and raw DOFs (numbered first, in ``dofs``) and the deck elements as
    the native mesh's girder lines, one two-node line per deck element, on the raw DOFs
    [rails, bridge, 3 per support]: what the native rail and fastener assembly reads."""
    bm, lay = b.model, b.layout
    imp = case.bridge.imported
    assert imp is not None
    tr = case.track
    rail_y = np.array([0.5 * tr.gauge_m, -0.5 * tr.gauge_m])
    joints = np.concatenate([[0.0], _joint_x(lay), [lay.length]])
    if with_rails:
        rail_x, fast_x, fast_node, rail_raw = _rail_nodes(
            case, dofs, rail_y, rail_subdivisions, joints
        )
    else:
        rail_x, fast_x = np.zeros(0), np.zeros(0)
        fast_node = np.zeros(0, dtype=np.int64)
        rail_raw = np.zeros((2, 0, 4), dtype=np.int64)
    n_rail = dofs.n
    n_b = bm.n_raw
    n_struct = n_rail + n_b
    nb = lay.x_supports.size
    n_raw = n_struct + 3 * nb
    deck_raw = np.array(
        [[bm.node_dofs(int(bm.node_tags[i]))[d] for d in range(6)] for i in lay.deck],
        dtype=np.int64,
    )
    el_raw = n_rail + deck_raw[lay.elements]  # (n_el, 2, 6)
    breaks = lay.breaks
    node_x = lay.deck_x[lay.elements]  # (n_el, 2)
    ground_raw = np.zeros((node_x.shape[0] + 1, 3), dtype=np.int64)
    ground_raw[0] = n_struct + np.arange(3)
    ground_raw[-1] = n_struct + 3 * (nb - 1) + np.arange(3)
    mesh = Mesh(
        part="structure" if with_rails else "bridge",
        span_m=math.nan,
        x_supports=breaks,
        rail_x=rail_x,
        fastener_x=fast_x,
        fastener_node=fast_node,
        rail_y=rail_y,
        rail_height=float(tr.rail_height_m if imp.rail_height_m is None else imp.rail_height_m),
        rail_raw=rail_raw,
        girder_node_x=node_x,
        girder_xyz=np.zeros((*node_x.shape, 3)),
        pier_xyz=np.zeros((0, 2, 3)),
        girder_raw=el_raw,
        pier_raw=np.zeros((0, 2, 6), dtype=np.int64),
        ground_raw=ground_raw,
        continuous_joints=(),
        fixed_supports=(),
        unit_of_span=(),
        n_struct=n_struct,
        n_raw=n_raw,
        dof_part=np.zeros(0, dtype=np.int64),
        dof_direction=np.zeros(0, dtype=np.int64),
        dof_member=np.zeros(0, dtype=np.int64),
        dof_node=np.zeros(0, dtype=np.int64),
        dof_xyz=np.zeros((0, 3)),
    )
    return mesh


def _joint_x(lay: ImportedLayout) -> FloatArray:
    """x of the deck's joints (two deck nodes at one x), inside the deck."""
    same = np.flatnonzero(np.isclose(np.diff(lay.deck_x), 0.0, atol=1e-9, rtol=0.0))
    return np.asarray(lay.deck_x[same], dtype=float)


def _embed(a: sp.spmatrix, offset: int, n: int) -> sp.csr_matrix:
    """``a`` placed at rows and columns offset … offset + len(a) of an n × n matrix."""
    c = sp.coo_matrix(a)
    return sp.csr_matrix((c.data, (c.row + offset, c.col + offset)), shape=(n, n))


def _damping(
    case: Case, K_b: sp.csr_matrix, M_b: sp.csr_matrix
) -> tuple[float, float, sp.csr_matrix | None]:
    """Rayleigh (a₀, a₁) on the bridge elements, or the modal damping matrix of the given
    ratios on the free bridge DOFs, C = Σ 2 ζ_i ω_i (M φ_i)(M φ_i)ᵀ (φ mass-normalised)."""
    imp = case.bridge.imported
    assert imp is not None
    if imp.damping == "rayleigh":
        a0, a1 = calibrate_rayleigh(K_b, M_b, case.bridge.damping_ratio)
        return a0, a1, None
    ratios = np.asarray(imp.damping, dtype=float)
    n = K_b.shape[0]
    if n > MODAL_DAMPING_MAX_DOFS:
        raise CaseError(
            f"{_KEY}.damping: modal ratios need at most {MODAL_DAMPING_MAX_DOFS} free bridge "
            f'DOFs (their damping matrix is full), the bridge has {n}: use "rayleigh"',
            key=f"{_KEY}.damping",
        )
    lam, phi = lowest_eigenpairs(K_b, M_b, ratios.size)
    phi = phi / np.sqrt(np.einsum("ij,ij->j", phi, M_b @ phi))
    mphi = M_b @ phi
    c = (mphi * (2.0 * ratios * np.sqrt(lam))) @ mphi.T
    # the frequency rule's lightest damping: the Rayleigh pair through the first two ratios
    w = np.sqrt(lam[:2]) if lam.size > 1 else np.sqrt(np.r_[lam, 4 * lam])
    z = ratios[:2] if ratios.size > 1 else np.r_[ratios, ratios]
    a1 = 2.0 * (z[1] * w[1] - z[0] * w[0]) / (w[1] ** 2 - w[0] ** 2)
    a0 = 2.0 * z[0] * w[0] - a1 * w[0] ** 2
    return float(max(a0, 0.0)), float(max(a1, 0.0)), sp.csr_matrix(c)


#: the largest bridge (free DOFs) for modal damping ratios (a full n × n damping matrix)
MODAL_DAMPING_MAX_DOFS = 6000


def _structure(
    case: Case,
    part: Part,
    b: _Bridge,
    mesh: Mesh,
    P: sp.csr_matrix,
    n_rail: int,
    dofs: _Dofs,
    blocks: tuple[sp.csr_matrix, ...],
    on_bridge: NDArray[np.bool_],
    rayleigh: tuple[float, float],
    lam: FloatArray,
) -> Structure:
    bm, lay = b.model, b.layout
    K, K_fg, K_gg, M, M_fg, M_gg, C, C_fg, C_gg = blocks
    n_f = K.shape[0]
    r_part, r_dir, r_mem, r_node, r_xyz = dofs.arrays()
    fr = b.free_raw
    node = bm.dof_node[fr]
    b_part = np.full(fr.size, PART_GIRDER, dtype=np.int64)
    b_member = np.zeros(fr.size, dtype=np.int64)
    for p, top in enumerate(lay.pier_top):
        on = node == top
        b_part[on] = PART_PIER
        b_member[on] = p
    xyz = bm.node_xyz[node] - np.array([lay.x0, 0.0, 0.0])
    spans = np.diff(lay.x_supports)
    span_m = float(spans[0]) if np.allclose(spans, spans[0], rtol=0, atol=1e-9) else math.nan
    pier_xyz = _pier_xyz(bm, lay)
    st = Structure(
        part=part,
        n_free=n_f,
        n_ground=3 * lay.x_supports.size,
        M=M,
        K=K,
        C=C,
        M_fg=M_fg,
        K_fg=K_fg,
        C_fg=C_fg,
        M_gg=M_gg,
        K_gg=K_gg,
        C_gg=C_gg,
        x_supports=lay.x_supports,
        rail_x=mesh.rail_x,
        fastener_x=mesh.fastener_x,
        fastener_node=mesh.fastener_node,
        rail_y=mesh.rail_y,
        rail_height=mesh.rail_height,
        girder_node_x=mesh.girder_node_x,
        fastener_on_bridge=on_bridge,
        rail_dof_table=_rail_table(mesh),
        dof_part=np.concatenate([r_part, b_part]),
        dof_direction=np.concatenate([r_dir, bm.dof_dir[fr]]),
        dof_member=np.concatenate([r_mem, b_member]),
        dof_node=np.concatenate([r_node, node]),
        dof_xyz=np.concatenate([r_xyz, xyz]) if n_rail else xyz,
        rayleigh=rayleigh,
        span_m=span_m,
        pier_xyz=pier_xyz,
        continuous_joints=(),
        # the drawing's bearing marks: one per span (the model's own bearings are its own)
        fixed_supports=tuple(range(1, lay.x_supports.size)),
        output_point_x=np.asarray(case.outputs.bridge_points_m, dtype=float),
        _P=P,
        _girder_raw=mesh.girder_raw,
        deck_breaks_x=mesh.x_supports,
        pier_top_raw=_pier_top_raw(bm, lay, n_rail),
        source=_source_attrs(bm, n_f - n_rail, lam),
    )
    log.info(
        "imported structure (%s): %d free DOFs (%d rail, %d bridge), %d ground DOFs",
        part,
        n_f,
        n_rail,
        n_f - n_rail,
        st.n_ground,
    )
    return st


def _rail_table(mesh: Mesh) -> IntArray:
    """Free DOF of [rail, node, direction (y, z), (displacement, rotation)]: the rails'
    raw DOFs are the first free DOFs."""
    tab = np.full((2, mesh.rail_x.size, 2, 2), -1, dtype=np.int64)
    if mesh.rail_x.size:
        tab[:, :, 0, :] = mesh.rail_raw[:, :, 0:2]
        tab[:, :, 1, :] = mesh.rail_raw[:, :, 2:4]
    return tab


def _pier_top_raw(bm: BridgeModel, lay: ImportedLayout, n_rail: int) -> IntArray:
    """Raw DOFs (n_piers, 6) of the pier tops in the structure's raw numbering (−1: none)."""
    top = np.array(
        [[bm.node_dofs(int(bm.node_tags[t])).get(d, -1) for d in range(6)] for t in lay.pier_top],
        dtype=np.int64,
    ).reshape(-1, 6)
    return np.where(top >= 0, top + n_rail, -1)


def _pier_xyz(bm: BridgeModel, lay: ImportedLayout) -> FloatArray:
    """(n_piers, 2, 3): the base (support x, the lowest ground node's z there) and the top."""
    n_in = lay.pier_top.size
    out = np.zeros((n_in, 2, 3))
    for p, top in enumerate(lay.pier_top):
        at = [i for i, s in lay.support_of.items() if s == p + 1]
        z0 = float(np.min(bm.node_xyz[at, 2])) if at else float(bm.node_xyz[top, 2])
        out[p, 0] = (lay.x_supports[p + 1], 0.0, z0)
        out[p, 1] = bm.node_xyz[top] - np.array([lay.x0, 0.0, 0.0])
    return out


def _source_attrs(bm: BridgeModel, n_free_b: int, lam: FloatArray) -> dict[str, Any]:
    """The global attributes of a result file that say where the structure came from."""
    attrs: dict[str, Any] = {"structure_source": bm.kind}
    for k, v in bm.files.items():
        attrs[f"structure_{k}"] = v
    attrs["structure_model_dofs"] = bm.n_raw
    attrs["structure_bridge_free_dofs"] = n_free_b
    attrs["structure_nodes"] = int(bm.node_tags.size)
    attrs["structure_lowest_frequency_hz"] = float(np.sqrt(lam[0]) / (2 * np.pi))
    return attrs

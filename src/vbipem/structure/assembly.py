"""Assembly of the track–bridge structure of a case (paper §2.3 "Track and bridge", Eq. 25).

:func:`build_structure` puts the pieces together, each in its own module:

1. the mesh and raw DOF numbering of rails, girders, piers and ground points
   (:mod:`vbipem.structure.mesh`);
2. the element matrices of girders, piers, rails and fasteners on the raw DOFs
   (:mod:`vbipem.structure.elements`);
3. the support conditions, bearings and pier bases, as a master–slave map u_raw =
   P [u_f; u_g] and the partition of Pᵀ A P into free and ground blocks
   (:mod:`vbipem.structure.constraints`);
4. the damping: Rayleigh on the bridge elements, calibrated on the bridge alone, plus the
   fastener dashpots (:mod:`vbipem.structure.damping`);

and returns the :class:`~vbipem.structure.assembled.Structure`.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from vbipem.structure.assembled import Structure
from vbipem.structure.constraints import constraint_map, partition
from vbipem.structure.damping import calibrate_rayleigh, damping_matrix
from vbipem.structure.elements import bridge_matrices, fastener_matrices, rail_matrices
from vbipem.structure.mesh import PART_RAIL, Mesh, Part, build_mesh

if TYPE_CHECKING:
    from vbipem.config import Case

__all__ = ["build_structure"]

log = logging.getLogger(__name__)
#: the stages of the model build, for the progress display (:mod:`vbipem.progress`)
stage = logging.getLogger("vbipem.stages")

IntArray = NDArray[np.int64]


def build_structure(
    case: Case, part: Part = "structure", *, rail_subdivisions: int | None = None
) -> Structure:
    """Assemble the track–bridge structure of a case (Eq. 25).

    Parameters
    ----------
    case : vbipem.config.Case
        The case; uses ``case.bridge``, ``case.track`` and ``case.approach_lengths_m()``.
    part : {"structure", "bridge", "track"}
        Rails + fasteners + bridge; the bridge (girders, piers, bearings) on fixed
        supports; the rails on fasteners on a rigid, fixed base.
    rail_subdivisions : int, optional
        Rail elements per fastener spacing (default ``track.rail_elements_per_spacing``, 1:
        rail nodes at the fasteners only); more resolve the rail's bending between
        fasteners under a wheel (docs/validation.md).

    Returns
    -------
    Structure
        Sparse M, K, C on the free DOFs, free–ground couplings and DOF bookkeeping (on an
        imported bridge, ``bridge.model``: docs/imported.md).

    Raises
    ------
    ValueError
        If ``part`` is not one of the three or ``rail_subdivisions`` < 1 (CaseError: a bad
        imported model)."""
    if rail_subdivisions is None:
        rail_subdivisions = case.track.rail_elements_per_spacing
    if case.bridge.model != "native" and part in ("structure", "bridge"):  # the user's model
        return _imported(case, part, rail_subdivisions)
    t0 = time.perf_counter()
    n_spans = case.bridge.span_count
    stage.info("mesh: %d span(s) and the approaches: assembling the structure", n_spans)
    mesh = build_mesh(case, part, rail_subdivisions=rail_subdivisions)
    raw = _raw_matrices(case, mesh)
    P, free_raw = constraint_map(mesh, case.bridge.bearing_offset_m)
    n_free = free_raw.size
    K, K_fg, K_gg = partition(raw.k, P, n_free)
    M, M_fg, M_gg = partition(raw.m, P, n_free)
    a0, a1 = _bridge_rayleigh(case, mesh, raw, P, free_raw, (K, M) if part == "bridge" else None)
    c_raw = damping_matrix(a0, a1, raw.m_bridge, raw.k_bridge, raw.c_discrete)
    C, C_fg, C_gg = partition(c_raw, P, n_free)
    st = Structure(
        part=part,
        n_free=n_free,
        n_ground=mesh.ground_raw.size,
        M=M,
        K=K,
        C=C,
        M_fg=M_fg,
        K_fg=K_fg,
        C_fg=C_fg,
        M_gg=M_gg,
        K_gg=K_gg,
        C_gg=C_gg,
        x_supports=mesh.x_supports,
        rail_x=mesh.rail_x,
        fastener_x=mesh.fastener_x,
        fastener_node=mesh.fastener_node,
        rail_y=mesh.rail_y,
        rail_height=mesh.rail_height,
        girder_node_x=mesh.girder_node_x,
        fastener_on_bridge=raw.on_bridge,
        rail_dof_table=_rail_dof_table(mesh, free_raw),
        dof_part=mesh.dof_part[free_raw],
        dof_direction=mesh.dof_direction[free_raw],
        dof_member=mesh.dof_member[free_raw],
        dof_node=mesh.dof_node[free_raw],
        dof_xyz=mesh.dof_xyz[free_raw],
        rayleigh=(a0, a1),
        span_m=mesh.span_m,
        **_bridge_layout(mesh, case),
        _P=P,
        _girder_raw=mesh.girder_raw,
    )
    _log_sizes(st, t0)
    return st


def _imported(case: Case, part: Part, rail_subdivisions: int) -> Structure:
    """The structure on an imported bridge (:mod:`vbipem.structure.imported`)."""
    from vbipem.config.imported import check_imported
    from vbipem.structure.imported import build_imported_structure

    check_imported(case.bridge.model, case.bridge.imported)
    return build_imported_structure(case, part, rail_subdivisions)


def _bridge_layout(mesh: Mesh, case: Case) -> dict[str, Any]:
    """The bridge layout the structure keeps from its mesh: pier nodes, girder units; and
    the deck output points of the case (``outputs.bridge_points_m``)."""
    return {
        "output_point_x": np.asarray(case.outputs.bridge_points_m, dtype=float),
        "pier_xyz": mesh.pier_xyz,
        "continuous_joints": mesh.continuous_joints,
        "fixed_supports": mesh.fixed_supports,
    }


@dataclass(frozen=True, eq=False)
class _RawMatrices:
    """The matrices on the raw DOFs: all elements (k, m), the bridge elements alone, the
    fastener dashpots, and which fasteners sit on the bridge."""

    k: sp.csr_matrix
    m: sp.csr_matrix
    k_bridge: sp.csr_matrix
    m_bridge: sp.csr_matrix
    c_discrete: sp.csr_matrix
    on_bridge: NDArray[np.bool_]


def _raw_matrices(case: Case, mesh: Mesh) -> _RawMatrices:
    """K = K_bridge + K_rail + K_fastener, M = M_bridge + M_rail (summed in this order)."""
    n_raw = mesh.n_raw
    k_bridge, m_bridge = bridge_matrices(case, mesh)
    blocks_k = [k_bridge] if mesh.with_bridge else []
    blocks_m = [m_bridge] if mesh.with_bridge else []
    c_fast = sp.csr_matrix((n_raw, n_raw))
    on_bridge = np.zeros(mesh.fastener_x.size, dtype=bool)
    if mesh.with_rails:
        k_rail, m_rail = rail_matrices(case, mesh)
        k_fast, c_fast, on_bridge = fastener_matrices(case, mesh)
        blocks_k += [k_rail, k_fast]
        blocks_m.append(m_rail)
    return _RawMatrices(
        _sum(blocks_k, n_raw), _sum(blocks_m, n_raw), k_bridge, m_bridge, c_fast, on_bridge
    )


def _log_sizes(st: Structure, t0: float) -> None:
    """Log the structure's sizes, and as the mesh stage (begun at ``t0``, perf_counter)."""
    log.info(
        "structure (%s): %d free DOFs (%d rail, %d girder, %d pier), %d ground DOFs",
        st.part,
        st.n_free,
        st.rail_dofs.size,
        st.girder_dofs.size,
        st.pier_dofs.size,
        st.n_ground,
    )
    stage.info(
        "mesh%s: %d free DOFs (%d rail, %d girder, %d pier), in %.1f s",
        "" if st.part == "structure" else f" ({st.part})",
        *(st.n_free, st.rail_dofs.size, st.girder_dofs.size, st.pier_dofs.size),
        time.perf_counter() - t0,
    )


def _sum(blocks: list[sp.csr_matrix], n: int) -> sp.csr_matrix:
    """Σ blocks, in order, as one CSR matrix of shape (n, n)."""
    out = sp.csr_matrix((n, n))
    for b in blocks:
        out = out + b
    return out.tocsr()


def _bridge_rayleigh(
    case: Case,
    mesh: Mesh,
    raw: _RawMatrices,
    P: sp.csr_matrix,
    free_raw: IntArray,
    bridge: tuple[sp.csr_matrix, sp.csr_matrix] | None = None,
) -> tuple[float, float]:
    """Rayleigh coefficients calibrated on the bridge alone (girders, piers, bearings on
    fixed supports): its K and M are the bridge elements' on the free bridge DOFs, the
    rows and columns of the rails left out (0, 0 without a bridge); ``bridge``: those K, M
    where the structure is the bridge alone."""
    if bridge is not None:
        return calibrate_rayleigh(bridge[0], bridge[1], case.bridge.damping_ratio)
    if not mesh.with_bridge:
        return 0.0, 0.0
    n_free = free_raw.size
    sel = np.flatnonzero(mesh.dof_part[free_raw] != PART_RAIL)
    k_b = partition(_sum([raw.k_bridge], mesh.n_raw), P, n_free)[0][sel][:, sel]
    m_b = partition(_sum([raw.m_bridge], mesh.n_raw), P, n_free)[0][sel][:, sel]
    return calibrate_rayleigh(k_b, m_b, case.bridge.damping_ratio)


def _rail_dof_table(mesh: Mesh, free_raw: IntArray) -> IntArray:
    """Free DOF of [rail, node, direction (y, z), (displacement, rotation)], −1 if none."""
    raw_to_free = -np.ones(mesh.n_raw, dtype=np.int64)
    raw_to_free[free_raw] = np.arange(free_raw.size)
    tab = np.full((2, mesh.rail_x.size, 2, 2), -1, dtype=np.int64)
    if mesh.with_rails:
        # (disp, rot) per direction: y -> (v, θz) = raw cols 0, 1; z -> (w, θy) = raw cols 2, 3
        tab[:, :, 0, :] = raw_to_free[mesh.rail_raw[:, :, 0:2]]
        tab[:, :, 1, :] = raw_to_free[mesh.rail_raw[:, :, 2:4]]
    return tab

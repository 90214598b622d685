"""The track–bridge structure: beam elements, assembly, modal reduction (paper §2.3, Eqs. 25–29).

Public entry points::

    st = build_structure(case, part="structure")   # sparse M, K, C on the free DOFs
    modes = modal_basis(st, 250)                    # the lowest 250: Φ, ω (Eqs. 27-28)
    R = quasi_static_influence(st)                  # Eq. 36
    it = st.rail_interpolation(x)                   # Hermite N, N_x, N_xx (Eqs. 26, 30)

Modules, in the order of the mathematics (each imports only modules listed before it):

* ``hermite``, ``beam``: cubic Hermite shape functions; 3D beam element matrices;
* ``mesh``: nodes, parts, supports, fastener positions, the raw DOF numbering;
* ``interpolation``: rail and girder fields between the nodes (Eqs. 26, 30);
* ``elements``: girder, pier, rail and fastener matrices on the raw DOFs;
* ``constraints``: bearings and pier bases, u_raw = P [u_f; u_g] and the blocks of Pᵀ A P;
* ``eigen``: the lowest eigenpairs of K φ = λ M φ (dense, ARPACK, spectrum slicing);
* ``damping``: Rayleigh calibration on the bridge alone, C = a₀ M_b + a₁ K_b + C_f;
* ``model``: :class:`Structure`, the assembled structure on its free DOFs;
* ``assembly``: :func:`build_structure`;
* ``modal``: modes, modal matrices, R (Eq. 36), residual flexibility;
* ``report``: :func:`modes_table` and the kinetic-energy shares behind it.
"""

from vbipem.structure.assembled import Structure
from vbipem.structure.assembly import build_structure
from vbipem.structure.beam import BeamElements, assemble
from vbipem.structure.eigen import lowest_eigenpairs
from vbipem.structure.hermite import hermite_shape, locate
from vbipem.structure.interpolation import RailInterpolation
from vbipem.structure.mesh import DIRECTIONS, PART_GIRDER, PART_PIER, PART_RAIL
from vbipem.structure.modal import (
    ModalMatrices,
    Modes,
    count_modes_below,
    modal_basis,
    modal_matrices,
    quasi_static_influence,
    residual_flexibility,
    residual_mass_flexibility,
)
from vbipem.structure.report import CHARACTERS, energy_shares, modes_table

__all__ = [
    "CHARACTERS",
    "DIRECTIONS",
    "PART_GIRDER",
    "PART_PIER",
    "PART_RAIL",
    "BeamElements",
    "ModalMatrices",
    "Modes",
    "RailInterpolation",
    "Structure",
    "assemble",
    "build_structure",
    "count_modes_below",
    "energy_shares",
    "hermite_shape",
    "locate",
    "lowest_eigenpairs",
    "modal_basis",
    "modal_matrices",
    "modes_table",
    "quasi_static_influence",
    "residual_flexibility",
    "residual_mass_flexibility",
]

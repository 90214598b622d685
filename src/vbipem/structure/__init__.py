"""The track–bridge structure: beam elements, assembly, modal reduction (paper §2.3, Eqs. 25–29).

Public entry points::

    st = build_structure(case, part="structure")   # sparse M, K, C on the free DOFs
    modes = modal_basis(st, case.analysis.n_modes)  # Φ, ω (Eqs. 27-28)
    R = quasi_static_influence(st)                  # Eq. 36
    it = st.rail_interpolation(x)                   # Hermite N, N_x, N_xx (Eqs. 26, 30)
"""

from vbipem.structure.assembly import (
    DIRECTIONS,
    PART_GIRDER,
    PART_PIER,
    PART_RAIL,
    RailInterpolation,
    Structure,
    build_structure,
)
from vbipem.structure.beam import BeamElements, assemble
from vbipem.structure.hermite import hermite_shape, locate
from vbipem.structure.modal import (
    CHARACTERS,
    ModalMatrices,
    Modes,
    energy_shares,
    modal_basis,
    modal_matrices,
    modes_table,
    quasi_static_influence,
    residual_flexibility,
    residual_mass_flexibility,
)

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
    "energy_shares",
    "hermite_shape",
    "locate",
    "modal_basis",
    "modal_matrices",
    "modes_table",
    "quasi_static_influence",
    "residual_flexibility",
    "residual_mass_flexibility",
]

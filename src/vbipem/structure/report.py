"""The modes report: natural frequencies and the character of each mode (``vbipem modes``).

The character of a mode is the group of DOFs holding the largest share of its kinetic
energy (:func:`energy_shares`): the rails, the piers, or the girders by direction.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from vbipem.structure.assembled import Structure
from vbipem.structure.assembly import build_structure
from vbipem.structure.mesh import PART_GIRDER, PART_PIER, PART_RAIL, PARTS
from vbipem.structure.modal import Modes, modal_basis

if TYPE_CHECKING:
    from vbipem.config import Case

__all__ = ["CHARACTERS", "energy_shares", "modes_table"]

FloatArray = NDArray[np.float64]

CHARACTERS = ("rail", "pier", "longitudinal", "lateral", "vertical", "torsional")
"""Mode characters reported by :func:`modes_table`, in the order of :func:`energy_shares`."""


def energy_shares(structure: Structure, modes: Modes) -> FloatArray:
    """Kinetic-energy distribution of each mode over :data:`CHARACTERS`.

    The kinetic energy of a mass-normalised mode, ½ φᵀ M φ ω² ∝ Σ_i φ_i (M φ)_i, is split
    by DOF: rail (all rail DOFs), pier (all pier DOFs), and the girder DOFs by direction:
    longitudinal (x), lateral (y, θz), vertical (z, θy), torsional (θx).

    Returns
    -------
    ndarray, shape (n_modes, 6)
        Shares (sum 1 per mode), columns in the order of :data:`CHARACTERS`.
    """
    phi = modes.phi
    e = phi * np.asarray(structure.M @ phi)  # (n_free, n_modes)
    part = structure.dof_part
    d = structure.dof_direction
    girder = part == PART_GIRDER
    groups = [
        part == PART_RAIL,
        part == PART_PIER,
        girder & (d == 0),
        girder & ((d == 1) | (d == 5)),
        girder & ((d == 2) | (d == 4)),
        girder & (d == 3),
    ]
    g = np.stack([m.astype(float) for m in groups], axis=1)  # (n_free, 6)
    shares = np.asarray(e.T @ g)
    tot = shares.sum(axis=1, keepdims=True)
    return np.asarray(shares / np.where(tot == 0, 1.0, tot))


def modes_table(case: Case, part: str = "bridge", n: int = 20) -> list[dict[str, Any]]:
    """Natural frequencies and character of the lowest modes (``vbipem modes``).

    Parameters
    ----------
    case : vbipem.config.Case
        The case.
    part : {"bridge", "track", "structure"}
        What to analyse (see :func:`vbipem.structure.build_structure`).
    n : int
        Number of modes (capped at the number of free DOFs).

    Returns
    -------
    list of dict
        One per mode, ascending: ``mode`` (1-based), ``frequency_hz`` (Hz), ``omega_rad_s``
        (rad/s), ``character`` (one of :data:`CHARACTERS`: the largest kinetic-energy
        share) and ``energy`` (dict of all six shares, 1).

    Raises
    ------
    ValueError
        If ``part`` is not one of the three.
    """
    if part not in PARTS:
        raise ValueError(f"part {part!r}: must be 'bridge', 'track' or 'structure'")
    st = build_structure(case, part)
    modes = modal_basis(st, min(n, st.n_free))
    shares = energy_shares(st, modes)
    return [
        {
            "mode": i + 1,
            "frequency_hz": float(modes.frequency_hz[i]),
            "omega_rad_s": float(modes.omega[i]),
            "character": CHARACTERS[int(np.argmax(shares[i]))],
            "energy": {c: round(float(v), 4) for c, v in zip(CHARACTERS, shares[i], strict=True)},
        }
        for i in range(modes.n_modes)
    ]

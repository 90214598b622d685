"""The seismic components of a case and the ground directions they drive (decisions.md D-339:
y = 1, z = 2 within a support's three DOFs)."""

from __future__ import annotations

from vbipem.config import Case

DIRECTIONS = {"x": 0, "y": 1, "z": 2}

#: ground direction of each seismic component (decisions.md D-339: y = 1, z = 2)
COMPONENT_DIRECTION = {"lateral": "y", "vertical": "z"}


def seismic_components(case: Case) -> tuple[str, ...]:
    """The seismic components of ``seismic.direction``, in ground-input order.

    Parameters
    ----------
    case : Case
        The case; ``seismic.direction`` is ``"lateral"``, ``"vertical"`` or
        ``"lateral+vertical"``.

    Returns
    -------
    tuple of str
        ``("lateral",)``, ``("vertical",)`` or ``("lateral", "vertical")``.
    """
    return tuple(case.seismic.direction.split("+"))


def seismic_directions(case: Case) -> tuple[int, ...]:
    """Ground DOF offsets (x 0, y 1, z 2 within a support's three) of the seismic components."""
    return tuple(DIRECTIONS[COMPONENT_DIRECTION[c]] for c in seismic_components(case))

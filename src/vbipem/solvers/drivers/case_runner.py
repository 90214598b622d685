"""One case by its method: the single dispatch that the Python API and sweeps share."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from vbipem.config import Case

if TYPE_CHECKING:
    import xarray as xr

    from vbipem.coupling.system import CoupledSystem


def case_driver(
    case: Case,
    progress: Callable[[int, int], None] | None = None,
    system: CoupledSystem | None = None,
) -> xr.Dataset:
    """Run ``case`` by ``analysis.method``: PEM (:func:`vbipem.solvers.drivers.pem.pem_driver`) or
    MCM (:func:`vbipem.solvers.drivers.mcm.mcm_driver`, ``analysis.samples`` and ``analysis.seed``),
    on ``system`` where given (built from a case of the same model, decisions.md D-34)."""
    if case.analysis.method == "mcm":
        from vbipem.solvers.drivers.mcm import mcm_driver

        return mcm_driver(case, system=system, progress=progress)
    from vbipem.solvers.drivers.pem import pem_driver

    return pem_driver(case, system=system, progress=progress)

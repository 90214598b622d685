"""A model built once from a case: its coupled system and kinematics, run for many cases.

The structure, its modal basis, the train and the constant part of Eq. 32's operator depend
only on the model keys of a case; the random inputs (track irregularity, seismic intensity,
apparent velocity …), the method, the time step and the time window do not (decisions.md
D-34, :data:`vbipem.coupling.system.MODEL_FREE_KEYS`). A :class:`SolverModel` keeps what was built
so that each further run costs only its time stepping; a case that implies another model is
refused (:func:`vbipem.coupling.system.require_same_model`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from vbipem.config import Case
from vbipem.coupling.system import CoupledSystem, require_same_model
from vbipem.kinematics import Kinematics
from vbipem.solvers.integration.modal_trapezoid import prepared_system

if TYPE_CHECKING:
    from collections.abc import Callable, Mapping

    import xarray as xr

__all__ = ["SolverModel", "build_solver_model"]


class SolverModel:
    """The case a model was built from and its prepared coupled system (D-34).

    Parameters
    ----------
    case
        The case the model was built from (the default case of its runs).
    system
        Its coupled system, with the time step's constants for ``case.analysis.dt_s``
        (:func:`vbipem.solvers.integration.modal_trapezoid.prepared_system`).
    """

    def __init__(self, case: Case, system: CoupledSystem) -> None:
        require_same_model(system, case)
        self._case = case
        self._system = system

    @property
    def case(self) -> Case:
        """The case the model was built from."""
        return self._case

    @property
    def system(self) -> CoupledSystem:
        """The coupled system (Eq. 32) every run of the model shares."""
        return self._system

    @property
    def kinematics(self) -> Kinematics:
        """Speed, wheelset start positions and window of the model's case (the train's and
        the system's one object)."""
        return self._system.kinematics

    def case_for(
        self, case: Case | None = None, overrides: Mapping[str, object] | None = None
    ) -> Case:
        """The case a run takes: ``case`` (default the model's) with ``overrides``, checked
        against the model.

        Raises
        ------
        CaseError
            Where it implies another model, naming the first key that differs (e.g.
            ``bridge.n_spans``), or needs the seismic influence matrix of a model built
            without the seismic source (``analysis.sources``).
        """
        run = self._case if case is None else case
        if overrides:
            run = run.with_overrides(dict(overrides))
        require_same_model(self._system, run)
        return run

    def run(
        self, case: Case | None = None, progress: Callable[[int, int], None] | None = None
    ) -> xr.Dataset:
        """Run ``case`` (default the model's) by its ``analysis.method`` on the model's system
        (:func:`vbipem.solvers.drivers.case_runner.case_driver`); the result equals a run of
        ``case`` built afresh."""
        from vbipem.solvers.drivers.case_runner import case_driver

        return case_driver(self.case_for(case), progress=progress, system=self._system)


def build_solver_model(case: Case) -> SolverModel:
    """Build the model of ``case`` once: structure, modes, train and the operator's constant
    part (:func:`vbipem.solvers.integration.modal_trapezoid.prepared_system`). Seismic runs need a
    model built from a case with the seismic source (its quasi-static influence matrix)."""
    return SolverModel(case, prepared_system(case))

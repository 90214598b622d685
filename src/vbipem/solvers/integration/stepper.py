"""The one time-stepping loop: every formulation of the step runs through :func:`run_steps`.

A formulation (:class:`Formulation`) is the state of one integration and four parts of a
step: the step's operator at time t (:meth:`~Formulation.operator`: what depends on the time
only, not on the columns), the load of the current state (:meth:`~Formulation.load`), the
solve, which returns the step's outputs where they are wanted (:meth:`~Formulation.solve`),
and the state's update (:meth:`~Formulation.advance`). The formulations:

- :class:`vbipem.solvers.integration.modal_trapezoid.ModalTrapezoid`: the damping-free trapezoidal
  step of the modal rail under perfect contact (decisions.md D-30);
- :class:`vbipem.solvers.integration.residual_trapezoid.ResidualTrapezoid`: the same step of the
  residual rail (D-30, D-39);
- :class:`vbipem.solvers.integration.newmark.GeneralNewmark`: Newmark's rule on any M, C, K, F (the
  contact models with wheelset DOFs, a structure without a train, the raw state).

The loop owns what they share: the run-in (steps before the output window, whose outputs
are not formed: ``reduce`` sees step k − k0 of the window), the per-step operator shared by
forked workers that integrate other columns over the same steps (:class:`SharedSteps`,
:mod:`vbipem.solvers.integration.shared_operator`), the progress ticks and the BLAS thread count of
the run (:func:`vbipem.forked.blas_threads`). A new formulation (another contact, substructures, a
record-driven history) is one class with these four methods, not another loop.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Generic, Protocol, TypeVar

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from vbipem.solvers.integration.shared_operator import OperatorRing

__all__ = ["Formulation", "SharedSteps", "StepGrid", "run_steps"]

Op = TypeVar("Op")
Op_co = TypeVar("Op_co", covariant=True)
Arrays = Mapping[str, NDArray[np.float64]]


class Formulation(Protocol[Op]):
    """One integration's state and the parts of its step (module docstring)."""

    def start(self) -> None:
        """The state at the first step's start (at rest, or in static equilibrium)."""
        ...

    def initial_outputs(self) -> Any:
        """The outputs of the starting state (the window's first point without a run-in)."""
        ...

    def operator(self, k: int, t: float) -> Op:
        """Step k's operator at its time t: what does not depend on the columns."""
        ...

    def load(self, op: Op, k: int, t: float) -> None:
        """Step k's load of the current state and the excitation at t."""
        ...

    def solve(self, op: Op, outputs: bool) -> Any:
        """The step's solution, and its outputs where ``outputs`` (else None)."""
        ...

    def advance(self) -> None:
        """The state's update to the end of the step."""
        ...


@dataclass(frozen=True)
class StepGrid:
    """Steps 1 … n_steps of Δt from t0 − k0 Δt; step k is at t0 + (k − k0) Δt, and the
    output window starts at step k0 (t0)."""

    t0: float
    dt: float
    n_steps: int
    k0: int = 0

    def time(self, k: int) -> float:
        return self.t0 + (k - self.k0) * self.dt


@dataclass(frozen=True)
class SharedSteps(Generic[Op]):
    """This process as worker ``worker`` of forked workers that share the per-step operators
    in ``ring``; ``pack`` gives an operator's arrays (the ring's layout), ``unpack`` the
    operator of a slot's arrays."""

    ring: OperatorRing
    worker: int
    pack: Callable[[Op], Arrays]
    unpack: Callable[[Arrays], Op]


def run_steps(
    form: Formulation[Op],
    grid: StepGrid,
    reduce: Callable[[int, Any], None],
    tick: Callable[[int], None] | None = None,
    share: SharedSteps[Op] | None = None,
    threads: int | None = 1,
) -> None:
    """Integrate ``form`` over ``grid``: ``reduce(k, Y)`` receives the outputs of window step
    k = 0 … n_steps − k0 (the run-in's are not formed), ``tick(k)`` follows every step
    integrated (k = 1 … n_steps). ``share``: the operators come from the workers' ring;
    ``threads``: BLAS threads of the loop (None: as the process has them)."""
    with threadpool_limits(limits=threads, user_api="blas"):
        _loop(form, grid, reduce, tick, share)


def _loop(
    form: Formulation[Op],
    grid: StepGrid,
    reduce: Callable[[int, Any], None],
    tick: Callable[[int], None] | None,
    share: SharedSteps[Op] | None,
) -> None:
    k0 = grid.k0
    form.start()
    if k0 == 0:
        reduce(0, form.initial_outputs())
    member = None
    if share is not None:
        pack = share.pack
        member = share.ring.member(
            share.worker, grid.n_steps, lambda j: dict(pack(form.operator(j, grid.time(j))))
        )
    for k in range(1, grid.n_steps + 1):
        t = grid.time(k)
        op = share.unpack(member.get(k)) if member and share else form.operator(k, t)
        form.load(op, k, t)
        Y = form.solve(op, outputs=k >= k0)
        if k >= k0:
            reduce(k - k0, Y)
        form.advance()
        if member is not None:
            member.done(k)
        if tick is not None:
            tick(k)

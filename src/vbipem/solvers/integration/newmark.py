"""One time integrator for many right-hand sides at once.

Newmark's method (average acceleration by default: γ = 1/2, β = 1/4, unconditionally stable,
second order) for the linear time-varying system

    M(t) ẍ + C(t) ẋ + K(t) x = F(t),      x, F of shape (n, m)

where the m columns are independent right-hand sides (PEM frequencies × sources, or MCM
samples) that share the operator. Each step factorises the effective matrix once and solves
for the whole block (BLAS-3). Complex blocks are handled as real blocks of twice the width
(the operator is real), so no complex matrix products are formed. The rule is a formulation
(:class:`GeneralNewmark`) of the one stepping loop,
:func:`vbipem.solvers.integration.stepper.run_steps`.

The effective matrix is inverted explicitly (LAPACK getrf + getri) and applied by one matrix
product: on the 2-core machine OpenBLAS's triangular solves with many right-hand sides run at
about a third of its matrix-product rate, so inverse + product is 1.8× faster than LU + solve
for the paper case (n = 590, 1,600 real columns; docs/performance.md). A system may also
give ``mc_product(k, u, w) = M u + C w`` exploiting its structure (the coupled system's M
and C are a constant part plus wheel-local terms), which replaces two dense products.

This is the general path. For perfect contact with a train on the structure the engine runs
the same average-acceleration step in a damping-free form instead
(:class:`vbipem.solvers.integration.modal_trapezoid.ModalTrapezoid`, decisions.md D-30), which needs
no product with the dense damping matrix.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from vbipem.linalg import complex_view
from vbipem.solvers.integration.stepper import StepGrid, run_steps

log = logging.getLogger(__name__)

Array = NDArray[np.float64]
Block = NDArray[np.float64] | NDArray[np.complex128]


class StepSystem(Protocol):
    """What the integrator needs from a system at time step k (t_k = k·dt)."""

    def matrices(self, k: int) -> tuple[Array, Array, Array]:
        """Dense M, C, K at step k, each (n, n), real."""
        ...

    def forcing(self, k: int) -> Block:
        """Right-hand sides F at step k, (n, m), real or complex."""
        ...


def prewarped_frequency(omega: Any, dt: float) -> Any:
    """ω_t = (2/Δt) arctan(ωΔt/2): the frequency at which to drive the average-acceleration
    rule so that its steady response is the continuous system's at ω (decisions.md D-48).

    The rule is the trapezoidal rule on (x, ẋ), whose steady response to a sampled harmonic
    e^{iω_t t_k} is the continuous response at ω̂ = (2/Δt) tan(ω_tΔt/2) (the bilinear
    transform, exact for a time-invariant system); with ω_t as here ω̂ = ω. ω_t < π/Δt for
    every ω, and ω_t → ω as ωΔt → 0."""
    return 2.0 / dt * np.arctan(0.5 * dt * np.asarray(omega, dtype=np.float64))


def _inverse(a: Array) -> Array:
    return np.asarray(sla.inv(a, check_finite=False))


@dataclass(frozen=True)
class NewmarkParams:
    """Newmark parameters; the defaults are the average-acceleration rule."""

    gamma: float = 0.5
    beta: float = 0.25


def _real(z: Block) -> Array:
    """View a C-contiguous complex (n, m) block as a real (n, 2m) block (no copy)."""
    if np.iscomplexobj(z):
        return np.ascontiguousarray(z).view(np.float64)
    return np.asarray(z, dtype=np.float64)


def integrate(
    system: StepSystem,
    n_steps: int,
    dt: float,
    observe: Callable[[int, Block, Block, Block], None],
    params: NewmarkParams | None = None,
    constant_operator: bool = False,
    progress: Callable[[int], None] | None = None,
    static_start: NDArray[np.bool_] | None = None,
    mc_product: McProduct | None = None,
) -> None:
    """Advance all columns from rest (x = ẋ = 0 at t = 0) over ``n_steps`` steps, or from
    static equilibrium x = K⁻¹ F (ẋ = ẍ = 0) for the real columns of ``static_start``:
    :class:`GeneralNewmark` through the one stepping loop
    (:func:`vbipem.solvers.integration.stepper.run_steps`) on one BLAS thread.

    Parameters
    ----------
    system
        Provides ``matrices(k)`` and ``forcing(k)`` (see :class:`StepSystem`).
    n_steps
        Number of steps; states are reported at k = 0 … n_steps.
    dt
        Time step, s.
    observe
        Called as ``observe(k, x, v, a)`` after every step (and at k = 0) with the
        displacement, velocity and acceleration blocks (n, m). The blocks are overwritten by
        the next step: copy what must be kept.
    params
        Newmark γ, β (default average acceleration).
    constant_operator
        If true, ``matrices`` is called once and the effective matrix factorised once.
    progress
        Optional callback receiving the number of steps done.
    mc_product
        Optional ``mc_product(k, u, w) = M u + C w`` exploiting the system's structure.
    """
    form = GeneralNewmark(system, dt, params, constant_operator, static_start, mc_product)

    def reduce(k: int, xva: tuple[Block, Block, Block]) -> None:
        observe(k, *xva)

    run_steps(form, StepGrid(0.0, dt, n_steps), reduce, progress)


#: M u + C w at step k for real blocks u, w (n × m)
McProduct = Callable[[int, Array, Array], Array]


@dataclass(frozen=True)
class NewmarkOperator:
    """One step's effective-matrix inverse (K + a0 M + a1 C)⁻¹ and the M, C of its load."""

    inv: Array
    M: Array
    C: Array


class GeneralNewmark:
    """Newmark's rule on the M, C, K and F of a :class:`StepSystem`: a formulation of
    :func:`vbipem.solvers.integration.stepper.run_steps`. The step's outputs are the new state's
    blocks (x, ẋ, ẍ), overwritten by the next step."""

    def __init__(
        self,
        system: StepSystem,
        dt: float,
        params: NewmarkParams | None = None,
        constant_operator: bool = False,
        static_start: NDArray[np.bool_] | None = None,
        mc_product: McProduct | None = None,
    ) -> None:
        p = params or NewmarkParams()
        g, b = p.gamma, p.beta
        self.a0 = 1.0 / (b * dt * dt)
        self.a1 = g / (b * dt)
        self.a2 = 1.0 / (b * dt)
        self.a3 = 1.0 / (2.0 * b) - 1.0
        self.a4 = g / b - 1.0
        self.a5 = dt * (g / (2.0 * b) - 1.0)
        self.a6 = dt * (1.0 - g)
        self.a7 = dt * g
        self.system = system
        self.constant = constant_operator
        self.static_start = static_start
        self.product = mc_product

    def _back(self, z: Any) -> Block:
        out: Block = complex_view(z, self.cplx)
        return out

    def _state(self) -> tuple[Block, Block, Block]:
        return self._back(self.x), self._back(self.v), self._back(self.acc)

    def start(self) -> None:
        """At rest (ẍ from M ẍ = F), or in static equilibrium for ``static_start``."""
        mat, cmat, kmat = self.system.matrices(0)
        f0 = self.system.forcing(0)
        self.cplx = cplx = bool(np.iscomplexobj(f0))
        n, m = f0.shape
        self.x = x = np.zeros((n, 2 * m if cplx else m))
        self.v = np.zeros_like(x)
        self.acc = np.linalg.solve(mat, _real(f0)) if np.any(f0) else np.zeros_like(x)
        st = self.static_start
        if st is not None and np.any(st):
            x[:, st] = np.linalg.solve(kmat, _real(f0)[:, st])
            self.acc[:, st] = 0.0
        # a constant operator is inverted once, a changing one every step
        self._constant_op = (
            NewmarkOperator(_inverse(kmat + self.a0 * mat + self.a1 * cmat), mat, cmat)
            if self.constant
            else None
        )

    def initial_outputs(self) -> tuple[Block, Block, Block]:
        return self._state()

    def operator(self, k: int, t: float) -> NewmarkOperator:
        if self._constant_op is not None:
            return self._constant_op
        mat, cmat, kmat = self.system.matrices(k)
        return NewmarkOperator(_inverse(kmat + self.a0 * mat + self.a1 * cmat), mat, cmat)

    def load(self, op: NewmarkOperator, k: int, t: float) -> None:
        """F + M u + C w with u = a0 x + a2 ẋ + a3 ẍ, w = a1 x + a4 ẋ + a5 ẍ."""
        x, v, acc = self.x, self.v, self.acc
        rhs = _real(self.system.forcing(k)).copy()
        u = self.a0 * x + self.a2 * v
        u += self.a3 * acc
        w = self.a1 * x + self.a4 * v
        if self.a5 != 0.0:
            w += self.a5 * acc
        if self.product is not None:
            rhs += self.product(k, u, w)
        else:
            rhs += op.M @ u
            rhs += op.C @ w
        self.rhs, self.u = rhs, u

    def solve(self, op: NewmarkOperator, outputs: bool) -> tuple[Block, Block, Block] | None:
        """x_new = A⁻¹ rhs and the new state (ẍ, ẋ from it); the new state's blocks where
        ``outputs``."""
        x_new = op.inv @ self.rhs
        # a_new = a0 (x_new − x) − a2 v − a3 a and v_new = v + a6 a + a7 a_new, reusing u
        acc_new = np.subtract(x_new, self.x, out=self.u)
        acc_new *= self.a0
        acc_new -= self.a2 * self.v
        acc_new -= self.a3 * self.acc
        self.v += self.a6 * self.acc
        self.v += self.a7 * acc_new
        self.x, self.acc = x_new, acc_new
        return self._state() if outputs else None

    def advance(self) -> None:
        """Nothing: :meth:`solve` updated the state (its outputs are of the new state)."""

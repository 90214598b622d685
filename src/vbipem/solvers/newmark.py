"""One time integrator for many right-hand sides at once.

Newmark's method (average acceleration by default: γ = 1/2, β = 1/4, unconditionally stable,
second order) for the linear time-varying system

    M(t) ẍ + C(t) ẋ + K(t) x = F(t),      x, F of shape (n, m)

where the m columns are independent right-hand sides (PEM frequencies × sources, or MCM
samples) that share the operator. Each step factorises the effective matrix once and solves
for the whole block (BLAS-3). Complex blocks are handled as real blocks of twice the width
(the operator is real), so no complex matrix products are formed.

The effective matrix is inverted explicitly (LAPACK getrf + getri) and applied by one matrix
product: on the 2-core machine OpenBLAS's triangular solves with many right-hand sides run at
about a third of its matrix-product rate, so inverse + product is 1.8× faster than LU + solve
for the paper case (n = 590, 1,600 real columns; docs/performance.md). A system may also
provide ``mc_product(k, u, w) = M u + C w`` exploiting its structure (the coupled system's M
and C are a constant part plus wheel-local terms), which replaces two dense products.

This is the general path. For perfect contact with a train on the structure the engine runs
the same average-acceleration step in a damping-free form instead
(:func:`vbipem.solvers.step.run_trapezoid`, decisions.md D-30), which needs no product with
the dense damping matrix.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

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


def _back(z: Any, like_complex: bool) -> Block:
    return z.view(np.complex128) if like_complex else z


def integrate(
    system: StepSystem,
    n_steps: int,
    dt: float,
    observe: Callable[[int, Block, Block, Block], None],
    params: NewmarkParams | None = None,
    constant_operator: bool = False,
    progress: Callable[[int], None] | None = None,
    static_start: NDArray[np.bool_] | None = None,
) -> None:
    """Advance all columns from rest (x = ẋ = 0 at t = 0) over ``n_steps`` steps, or from
    static equilibrium x = K⁻¹ F (ẋ = ẍ = 0) for the real columns of ``static_start``.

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
    """
    f0 = system.forcing(0)
    n, m = f0.shape
    # one BLAS thread: measured faster on the 2-core machine even for the paper case (n = 590,
    # 1,600 real columns: 15 s vs 23 s for 100 steps); small blocks collapse under load
    threads = 1 if n * n * m < BLAS_THREADS_MIN_WORK else None
    with threadpool_limits(limits=threads, user_api="blas"):
        _integrate(system, n_steps, dt, observe, params, constant_operator, progress, static_start)


#: n² m above which multi-threaded BLAS is used in the step; infinite = always one thread,
#: the measured optimum on the 2-core machine (docs/performance.md)
BLAS_THREADS_MIN_WORK = float("inf")


def _integrate(
    system: StepSystem,
    n_steps: int,
    dt: float,
    observe: Callable[[int, Block, Block, Block], None],
    params: NewmarkParams | None,
    constant_operator: bool,
    progress: Callable[[int], None] | None,
    static_start: NDArray[np.bool_] | None = None,
) -> None:
    p = params or NewmarkParams()
    g, b = p.gamma, p.beta
    a0 = 1.0 / (b * dt * dt)
    a1 = g / (b * dt)
    a2 = 1.0 / (b * dt)
    a3 = 1.0 / (2.0 * b) - 1.0
    a4 = g / b - 1.0
    a5 = dt * (g / (2.0 * b) - 1.0)
    a6 = dt * (1.0 - g)
    a7 = dt * g

    mat, cmat, kmat = system.matrices(0)
    f0 = system.forcing(0)
    cplx = bool(np.iscomplexobj(f0))
    n, m = f0.shape
    x = np.zeros((n, 2 * m if cplx else m))
    v = np.zeros_like(x)
    acc = np.linalg.solve(mat, _real(f0)) if np.any(f0) else np.zeros_like(x)
    if static_start is not None and np.any(static_start):
        x[:, static_start] = np.linalg.solve(kmat, _real(f0)[:, static_start])
        acc[:, static_start] = 0.0
    observe(0, _back(x, cplx), _back(v, cplx), _back(acc, cplx))

    # a constant operator is inverted once, a changing one every step (below)
    inv = _inverse(kmat + a0 * mat + a1 * cmat) if constant_operator else np.empty((0, 0))
    product = getattr(system, "mc_product", None)
    for k in range(1, n_steps + 1):
        if not constant_operator:
            mat, cmat, kmat = system.matrices(k)
            inv = _inverse(kmat + a0 * mat + a1 * cmat)
        rhs = _real(system.forcing(k)).copy()
        u = a0 * x + a2 * v
        u += a3 * acc
        w = a1 * x + a4 * v
        if a5 != 0.0:
            w += a5 * acc
        if product is not None:
            rhs += product(k, u, w)
        else:
            rhs += mat @ u
            rhs += cmat @ w
        x_new = inv @ rhs
        # a_new = a0 (x_new − x) − a2 v − a3 a and v_new = v + a6 a + a7 a_new, reusing u
        acc_new = np.subtract(x_new, x, out=u)
        acc_new *= a0
        acc_new -= a2 * v
        acc_new -= a3 * acc
        v += a6 * acc
        v += a7 * acc_new
        x = x_new
        acc = acc_new
        observe(k, _back(x, cplx), _back(v, cplx), _back(acc, cplx))
        if progress is not None:
            progress(k)

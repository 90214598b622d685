"""What the engine hands the formulations of the step at one time: the blocks' excitation
(:class:`Excitation`) and, for the general path, Eq. 32's matrices and load with it
(:class:`StepInputs`). Frozen: a formulation reads them, never rebinds them (the arrays of
an excitation formed with ``reuse`` are the engine's buffers, rewritten by its next call)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["Block", "Excitation", "StepInputs"]

Array = NDArray[np.float64]
#: a block of columns: real (MCM samples) or complex (PEM pseudo-excitations), (rows, m)
Block = NDArray[np.float64] | NDArray[np.complex128]


@dataclass(frozen=True)
class Excitation:
    """The blocks' inputs at one time (:meth:`vbipem.solvers.columns.engine.Engine.excitation`).

    r, rd, rdd: the effective irregularity r_e, ṙ_e, r̈_e at the wheelsets (3 N_w × m, m;
    m/s; m/s²), also stacked as ``r3`` (3 × 3 N_w × m); ug, ugd, ugdd: the support motions
    (n_g × m; m, m/s, m/s²); fg: the modal seismic load on the seismic columns (n_q × their
    number, N) and fq the same on all m columns where every column is seismic, else None;
    loads: the carried wheel loads (3 N_w × m, N) or None; rd_conv: ṙ_e less the rails' own
    velocity (contact "creep", D-205) or None."""

    r: Block
    rd: Block
    rdd: Block
    r3: Block
    ug: Block
    ugd: Block
    ugdd: Block
    fq: Block | None
    fg: Block | None
    loads: Block | None
    rd_conv: Block | None


@dataclass(frozen=True)
class StepInputs:
    """Eq. 32 at one step (:meth:`vbipem.solvers.columns.engine.Engine.inputs`): M, C, K (n × n),
    the contact rows W, Ẇ, Ẅ (3 N_w × n_s), the load F (n × m), the residual contact
    stiffness ``kres`` (wheelsets kept as DOFs) or None, and the excitation they came from."""

    ex: Excitation
    M: Array
    C: Array
    K: Array
    W: Array
    Wd: Array
    Wdd: Array
    F: Block
    kres: Array | None

"""The residual rail's structure blocks at a run's current time, and the bridge outputs'
rows of its residual coordinates (decisions.md D-39, D-49): state of one run, made by its
engine (:class:`vbipem.solvers.columns.engine.Engine`), not kept on the shared coupled system.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from vbipem.coupling.residual_coordinates import StructureBlocks, output_rows, structure_blocks_at
from vbipem.coupling.system import CoupledSystem

Array = NDArray[np.float64]


class StepStructure:
    """The structure blocks of the last time asked (:meth:`blocks`), which a step's operator
    and its outputs share, and the residual coordinates' rows of the engine's bridge output
    rows ``Oyz`` (:meth:`output_rows`): ``n_out_y`` absolute rows per direction, of which the
    first ``n_spans`` are the midspans, then ``n_out_rel`` relative-displacement rows."""

    def __init__(self, system: CoupledSystem, n_out_y: int, n_spans: int, n_out_rel: int) -> None:
        self.sys = system
        self.n_out_y, self.n_spans, self.n_out_rel = n_out_y, n_spans, n_out_rel
        self._at: tuple[float, StructureBlocks] | None = None

    def blocks(self, t: float) -> StructureBlocks:
        """The structure blocks of time t
        (:func:`~vbipem.coupling.residual_coordinates.structure_blocks_at`), built once per
        time."""
        if self._at is None or self._at[0] != t:
            self._at = (t, structure_blocks_at(self.sys, t))
        return self._at[1]

    def output_rows(
        self, t: float, blocks: StructureBlocks | None = None
    ) -> tuple[Array, Array, Array]:
        """P, Ṗ, P̈ of :func:`vbipem.coupling.residual_coordinates.output_rows` at time t on
        the rows of ``Oyz``, from the structure blocks of t (``blocks``, or :meth:`blocks`)."""
        blk = self.blocks(t) if blocks is None else blocks
        P, Pd, Pdd = output_rows(self.sys, t, blk)
        # the relative rows of Oyz: the midspan's residual motion, the girder ends' and
        # pier tops' left out (decisions.md D-67)
        ny, ns = self.n_out_y, self.n_spans
        n_pier_rows = self.n_out_rel - 2 * ns

        def rows(X: Array) -> Array:
            zeros = np.zeros((n_pier_rows, X.shape[1]), X.dtype)
            return np.vstack([X, X[:ns], X[ny : ny + ns], zeros])

        return rows(P), rows(Pd), rows(Pdd)

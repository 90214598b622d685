"""Output rows of the relative displacements (docs/result-files.md, decisions.md D-67, D-68).

The absolute displacement of a point of the bridge holds the rigid-body motion of the ground
under it, and so everything that sets the ground displacement: the baseline correction of the
consistent ground motion, or the stationary displacement spectrum of Eqs. 43–44. The
differences below do not:

* a span midpoint's displacement relative to its supports: the girder centroid at the
  midpoint minus the mean of the girder centroid at the span's two ends (the girder ends on
  the bearings, D-67);
* a pier's drift: its top node's displacement minus the ground translation of its support
  (the pier base is fixed to it, D-68).

Each is a fixed linear combination of the free DOFs u_f and the ground DOFs u_g,
u = free @ u_f + ground @ u_g; the solvers evaluate the rows on the modal and the quasi-static
parts as they do the absolute ones.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from vbipem.structure.assembled import Structure

__all__ = ["pier_drift_rows", "relative_midspan_rows", "relative_row_count", "relative_rows"]


def relative_row_count(n_spans: int) -> int:
    """How many relative rows a bridge of ``n_spans`` spans has: the midpoints' y and z, the
    piers' (one under every inner support) y and x."""
    return 2 * n_spans + 2 * max(n_spans - 1, 0)


def relative_midspan_rows(st: Structure, direction: str) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """``(free, ground)`` rows (n_spans × n_free, n_spans × n_ground) of the girder-centroid
    displacement at each span midpoint minus the mean of that of the span's two girder ends,
    in ``direction`` ``"y"`` or ``"z"``, m.

    At a joint the girder rows belong to the span on the right; in y and z the two girder
    ends there are tied alike to the pier top (constraints: u_y = u_y,s − e θx_s,
    u_z = u_z,s), so the row is that of the span on the left as well.
    """
    if direction not in ("y", "z"):
        raise ValueError(f"direction {direction!r}: must be 'y' or 'z'")
    ns = st.n_spans
    mid_f, mid_g = st.girder_rows(st.span_midpoints, direction)
    ends_f, ends_g = st.girder_rows(st.x_supports, direction)
    # mean of the ends of span s: supports s and s + 1
    avg = sp.csr_matrix(
        (
            np.full(2 * ns, 0.5),
            (np.repeat(np.arange(ns), 2), np.add.outer(np.arange(ns), [0, 1]).ravel()),
        ),
        shape=(ns, ns + 1),
    )
    return (mid_f - avg @ ends_f).tocsr(), (mid_g - avg @ ends_g).tocsr()


def pier_drift_rows(st: Structure, direction: str) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """``(free, ground)`` rows (n_piers × n_free, n_piers × n_ground) of each pier's top
    displacement minus the ground translation of its support (pier p under support p + 1,
    1-based p), in ``direction`` ``"x"`` (longitudinal) or ``"y"`` (lateral), m."""
    if direction not in ("x", "y"):
        raise ValueError(f"direction {direction!r}: must be 'x' or 'y'")
    n_piers = max(st.n_spans - 1, 0)
    free, ground = st.pier_top_rows(direction)
    rows = np.arange(n_piers)
    gcols = [st.ground_col(p + 2, direction) for p in range(n_piers)]
    ground = (
        ground - sp.csr_matrix((np.ones(n_piers), (rows, gcols)), shape=(n_piers, st.n_ground))
    ).tocsr()
    return free, ground


def relative_rows(st: Structure) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """``(free, ground)`` rows of all relative outputs, stacked in the engine's order: the
    midpoints' y, then z, the piers' drift y, then x (:func:`relative_row_count` rows)."""
    parts = [
        relative_midspan_rows(st, "y"),
        relative_midspan_rows(st, "z"),
        pier_drift_rows(st, "y"),
        pier_drift_rows(st, "x"),
    ]
    return sp.vstack([f for f, _ in parts]).tocsr(), sp.vstack([g for _, g in parts]).tocsr()

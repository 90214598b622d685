"""An imported bridge written as the files of ``bridge.model = "matrices"``
(docs/imported.md, "Matrix files")."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from vbipem.structure.imported import _bridge, bridge_map

if TYPE_CHECKING:
    from vbipem.config import Case

__all__ = ["export_matrices"]


def export_matrices(case: Case, folder: str | Path) -> dict[str, Path]:
    """Write an imported bridge as the files of ``bridge.model = "matrices"``.

    M and K on the bridge's free DOFs and every restrained DOF of its ground nodes, the
    model's other constraints applied (``stiffness.mtx``, ``mass.mtx``, Matrix Market), with
    the DOF table ``dofs.csv`` (node, dof, x, y, z in the model's coordinates): read back with
    the same deck and ground nodes they give the same structure.

    Returns
    -------
    dict
        ``{"mass": …, "stiffness": …, "dofs": …}``, the paths written.
    """
    import scipy.io

    b = _bridge(case)
    bm, lay = b.model, b.layout
    Q, free_raw = bridge_map(bm, lay, per_node=True)
    ground_raw = np.array(  # as bridge_map numbers them: ground node, then DOF
        [
            r
            for i in sorted(lay.support_of)
            for d, r in sorted(bm.node_dofs(int(bm.node_tags[i])).items())
            if bm.fixed[r] or bm.restrain_ground_nodes
        ],
        dtype=np.int64,
    )
    kept = np.concatenate([free_raw, ground_raw])
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    paths = {k: out / f"{k}.mtx" for k in ("mass", "stiffness")}
    for name, A in (("stiffness", bm.K), ("mass", bm.M)):
        red = sp.coo_matrix((Q.T @ A @ Q).tocsr())
        scipy.io.mmwrite(str(paths[name]), red, precision=17, symmetry="general")
    lines = ["node,dof,x,y,z"]
    for r in kept:
        i = int(bm.dof_node[r])
        x, y, z = (float(v) for v in bm.node_xyz[i])
        lines.append(f"{int(bm.node_tags[i])},{int(bm.dof_dir[r]) + 1},{x!r},{y!r},{z!r}")
    paths["dofs"] = out / "dofs.csv"
    paths["dofs"].write_text("\n".join(lines) + "\n", encoding="utf-8")
    # the constrained DOFs of the deck and pier-top nodes, on the DOFs kept
    col_of = {int(c): int(r) for c, r in enumerate(kept)}
    ties = ["node,dof,x,y,z,master_node,master_dof,coefficient"]
    nodes = {int(i) for i in lay.deck} | {int(i) for i in lay.pier_top}
    for r in sorted(bm.ties):
        i = int(bm.dof_node[r])
        if i not in nodes:
            continue
        row = Q[r].tocoo()
        x, y, z = (float(v) for v in bm.node_xyz[i])
        for c, v in zip(row.col, row.data, strict=True):
            m = col_of[int(c)]
            mi = int(bm.dof_node[m])
            ties.append(
                f"{int(bm.node_tags[i])},{int(bm.dof_dir[r]) + 1},{x!r},{y!r},{z!r},"
                f"{int(bm.node_tags[mi])},{int(bm.dof_dir[m]) + 1},{float(v)!r}"
            )
    paths["ties"] = out / "ties.csv"
    paths["ties"].write_text("\n".join(ties) + "\n", encoding="utf-8")
    return paths

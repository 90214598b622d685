"""Run an OpenSeesPy script in its own process and write its structural matrices to a file.

``python -m vbipem.structure.opensees_worker SCRIPT OUT.npz`` runs the user's script (as
``__main__``, its folder first on ``sys.path``), records the multi-point constraints it
declares, and then reads from the OpenSees domain:

* the nodes (tag, coordinates, number of DOFs);
* the single-point constraints (``fix``) and the multi-point ones (``equalDOF``,
  ``rigidLink``, ``rigidDiaphragm``), as declared;
* the element stiffness K and mass M (element consistent/lumped mass plus nodal ``mass``)
  on all node DOFs, before any constraint: the *raw* matrices.

The matrices are read by probing (docs/decisions.md D-211): the script's constraints and
load patterns are removed, every node DOF is imposed a displacement (a static step on a
single dummy equation makes the elements take it), and the nodal resisting forces
(``reactions``) are K u; with zero displacement and imposed accelerations,
``reactions('-dynamic')`` gives M a. The nodes are coloured so that no two nodes of a colour
share an element or a neighbour (a distance-2 colouring of the node graph), and one probe
per colour and DOF direction gives every column of that colour at once: the number of
probes is 6 × the number of colours (a handful for a bridge), not the number of DOFs.

Messages for vbipem go to stderr on a line starting with ``VBIPEM-ERROR:``; everything else
the script or OpenSees prints is left as it is (the caller captures it).
"""

from __future__ import annotations

import runpy
import sys
import traceback
from pathlib import Path
from typing import Any

import numpy as np

#: exit codes the caller reads
EXIT_NO_OPENSEES = 3
EXIT_SCRIPT_EXIT = 4
EXIT_SCRIPT_RAISED = 5
EXIT_MODEL = 6
MARK = "VBIPEM-ERROR:"

MP_KINDS = ("equalDOF", "rigidLink-beam", "rigidLink-bar", "rigidDiaphragm")

#: tags for the probe's own objects, far above what a model uses
_BIG = 2_147_000_000


def _fail(code: int, message: str) -> None:
    print(f"{MARK} {message}", file=sys.stderr, flush=True)
    raise SystemExit(code)


def _record_constraints(ops: Any) -> list[tuple[str, int, int, tuple[int, ...], int]]:
    """Wrap the multi-point constraint commands so that each call is recorded as
    ``(kind, retained, constrained, dofs, perpendicular direction)`` before OpenSees runs it."""
    log: list[tuple[str, int, int, tuple[int, ...], int]] = []
    equal_dof, rigid_link, rigid_diaphragm = ops.equalDOF, ops.rigidLink, ops.rigidDiaphragm

    def equalDOF(r: int, c: int, *dofs: int) -> Any:
        log.append(("equalDOF", int(r), int(c), tuple(int(d) for d in dofs), 0))
        return equal_dof(r, c, *dofs)

    def rigidLink(kind: str, r: int, c: int) -> Any:
        log.append((f"rigidLink-{kind}", int(r), int(c), (), 0))
        return rigid_link(kind, r, c)

    def rigidDiaphragm(perp: int, r: int, *cs: int) -> Any:
        log.extend(("rigidDiaphragm", int(r), int(c), (), int(perp)) for c in cs)
        return rigid_diaphragm(perp, r, *cs)

    ops.equalDOF, ops.rigidLink, ops.rigidDiaphragm = equalDOF, rigidLink, rigidDiaphragm
    return log


def _colours(tags: list[int], elements: list[list[int]]) -> dict[int, int]:
    """Greedy distance-2 colouring of the node graph (nodes joined by a shared element)."""
    nbr: dict[int, set[int]] = {t: {t} for t in tags}
    for nodes in elements:
        for a in nodes:
            nbr[a].update(nodes)
    colour: dict[int, int] = {}
    for t in sorted(tags, key=lambda t: -len(nbr[t])):
        used = {colour[b] for a in nbr[t] for b in nbr[a] if b in colour}
        c = 0
        while c in used:
            c += 1
        colour[t] = c
    return colour


class _Prober:
    """Imposes nodal displacements or accelerations and reads the nodal resisting forces."""

    def __init__(self, ops: Any, tags: list[int], ndf: dict[int, int]) -> None:
        self.ops, self.tags, self.ndf = ops, tags, ndf
        top = max(tags)
        self.dummy = (top + 1, top + 2)
        ops.node(self.dummy[0], 0.0, 0.0, 0.0)
        ops.node(self.dummy[1], 0.0, 0.0, 0.0)
        nd = int(ops.getNDF(self.dummy[0])[0])
        ops.fix(self.dummy[0], *([1] * nd))
        ops.fix(self.dummy[1], 0, *([1] * (nd - 1)))
        ops.uniaxialMaterial("Elastic", _BIG, 1.0)
        ops.element("zeroLength", _BIG, *self.dummy, "-mat", _BIG, "-dir", 1)
        ops.timeSeries("Constant", _BIG)
        ops.constraints("Transformation")
        ops.numberer("Plain")
        ops.system("FullGeneral")
        ops.test("NormUnbalance", 1e300, 1)
        ops.algorithm("Linear")
        ops.integrator("LoadControl", 0.0)
        ops.analysis("Static")
        for t in tags:
            for d in range(ndf[t]):
                ops.setNodeVel(t, d + 1, 0.0, "-commit")
                ops.setNodeAccel(t, d + 1, 0.0, "-commit")

    def displacement(self, values: dict[tuple[int, int], float]) -> dict[int, list[float]]:
        """Resisting forces K u at every node for the displacements ``values`` (node, dof)."""
        ops = self.ops
        ops.pattern("Plain", _BIG, _BIG)
        for t in self.tags:
            for d in range(self.ndf[t]):
                ops.sp(t, d + 1, values.get((t, d), 0.0))
        if ops.analyze(1) != 0:
            _fail(EXIT_MODEL, "OpenSees could not impose the probe displacements")
        ops.reactions()
        out = {t: list(ops.nodeReaction(t)) for t in self.tags}
        ops.remove("loadPattern", _BIG)
        return out

    def acceleration(self, values: dict[tuple[int, int], float]) -> dict[int, list[float]]:
        """Inertial forces M a at every node for the accelerations ``values`` (displacement
        zero)."""
        ops = self.ops
        for (t, d), v in values.items():
            ops.setNodeAccel(t, d + 1, v)
        ops.reactions("-dynamic")
        out = {t: list(ops.nodeReaction(t)) for t in self.tags}
        for t, d in values:
            ops.setNodeAccel(t, d + 1, 0.0)
        return out


def _matrices(
    ops: Any, tags: list[int], ndf: dict[int, int], offset: dict[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """COO triplets (row, col, value) of the raw K and M, probed colour by colour."""
    elements = [list(ops.eleNodes(e)) for e in ops.getEleTags()]
    colour = _colours(tags, elements)
    nbr: dict[int, set[int]] = {t: {t} for t in tags}
    for nodes in elements:
        for a in nodes:
            nbr[a].update(nodes)
    owner: dict[tuple[int, int], int] = {}  # (node, colour) -> the node of that colour nearby
    for t in tags:
        for b in nbr[t]:
            owner[(t, colour[b])] = b
    prober = _Prober(ops, tags, ndf)
    n_col = max(colour.values()) + 1
    out = []
    for kind in ("k", "m"):
        if kind == "m":
            prober.displacement({})  # the elements back at zero displacement
        trip: list[tuple[int, int, float]] = []
        for c in range(n_col):
            members = [t for t in tags if colour[t] == c]
            for d in range(max(ndf[t] for t in members)):
                vals = {(t, d): 1.0 for t in members if ndf[t] > d}
                forces = prober.displacement(vals) if kind == "k" else prober.acceleration(vals)
                for t, f in forces.items():
                    src = owner.get((t, c))
                    if src is None or ndf[src] <= d:
                        continue
                    col = offset[src] + d
                    trip.extend((offset[t] + e, col, v) for e, v in enumerate(f) if v != 0.0)
        out.append(np.array(trip, dtype=float).reshape(-1, 3))
    return out[0], out[1]


def _read_model(ops: Any, mps: list[tuple[str, int, int, tuple[int, ...], int]]) -> dict[str, Any]:
    tags = [int(t) for t in ops.getNodeTags()]
    if not tags:
        _fail(EXIT_MODEL, "the script defines no nodes")
    ndm = {t: int(ops.getNDM(t)[0]) for t in tags}
    if any(v != 3 for v in ndm.values()):
        bad = next(t for t in tags if ndm[t] != 3)
        _fail(EXIT_MODEL, f"node {bad} is in a {ndm[bad]}D model: vbipem needs -ndm 3")
    ndf = {t: int(ops.getNDF(t)[0]) for t in tags}
    offset: dict[int, int] = {}
    n = 0
    for t in tags:
        offset[t] = n
        n += ndf[t]
    xyz = np.array([ops.nodeCoord(t) for t in tags], dtype=float)
    fixes = [(int(t), int(d)) for t in ops.getFixedNodes() for d in ops.getFixedDOFs(t)]
    twice = sorted({c for _, _, c, _, _ in mps if sum(m[2] == c for m in mps) > 1})
    if twice:
        _fail(
            EXIT_MODEL,
            f"node {twice[0]} is the constrained node of two multi-point constraints "
            "(OpenSees' Transformation handler takes one per node)",
        )
    n_mp = len(set(ops.getConstrainedNodes()))
    if n_mp != len(mps):
        _fail(
            EXIT_MODEL,
            f"the model has {n_mp} multi-point constraints, {len(mps)} of them declared "
            "by equalDOF, rigidLink or rigidDiaphragm (the only ones vbipem reads)",
        )
    for p in list(ops.getPatterns()):
        ops.remove("loadPattern", p)
    for t, d in fixes:
        ops.remove("sp", t, d)
    for c in sorted({c for _, _, c, _, _ in mps}):
        ops.remove("mp", c)
    ops.wipeAnalysis()
    k, m = _matrices(ops, tags, ndf, offset)
    mp_arr = np.array(
        [
            [MP_KINDS.index(kind), r, c, perp, *(list(dofs) + [0] * (6 - len(dofs)))]
            for kind, r, c, dofs, perp in mps
        ],
        dtype=np.int64,
    ).reshape(-1, 10)
    return {
        "tags": np.array(tags, dtype=np.int64),
        "xyz": xyz,
        "ndf": np.array([ndf[t] for t in tags], dtype=np.int64),
        "k": k,
        "m": m,
        "fixes": np.array(fixes, dtype=np.int64).reshape(-1, 2),
        "mp": mp_arr,
    }


def main(argv: list[str]) -> int:
    """Run the script ``argv[0]`` and write its model to ``argv[1]`` (an .npz)."""
    script, out = Path(argv[0]), Path(argv[1])
    try:
        import openseespy.opensees as ops
    except ImportError:
        _fail(
            EXIT_NO_OPENSEES,
            "openseespy is not installed: pip install 'vbipem[opensees]'",
        )
    mps = _record_constraints(ops)
    sys.path.insert(0, str(script.resolve().parent))
    sys.argv = [str(script)]
    try:
        runpy.run_path(str(script), run_name="__main__")
    except SystemExit as exc:
        _fail(EXIT_SCRIPT_EXIT, f"the script called exit() (code {exc.code!r})")
    except BaseException as exc:  # the script's own error, reported by its last line
        tb = traceback.extract_tb(exc.__traceback__)
        where = next((f for f in reversed(tb) if Path(f.filename) == script), None)
        line = f" (line {where.lineno})" if where is not None else ""
        last = traceback.format_exception_only(exc)[-1].strip()
        _fail(EXIT_SCRIPT_RAISED, f"the script raised{line}: {last}")
    model = _read_model(ops, mps)
    np.savez(out, **model)
    ops.wipe()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

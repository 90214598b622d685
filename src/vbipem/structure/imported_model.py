"""The engineer's own bridge model, read from an OpenSeesPy script or from matrix files.

:func:`read_bridge_model` returns a :class:`BridgeModel`: the bridge's stiffness and mass on
its *raw* DOFs (every DOF of every node, before supports and constraints) with the DOF map
(node tag, direction, coordinates) and the model's constraints:

* ``bridge.model = "opensees"``: the script runs in its own process
  (:mod:`vbipem.structure.opensees_worker`, a time limit ``bridge.imported.timeout_s``); the
  raw matrices are probed from the OpenSees domain, the ``fix`` and ``equalDOF`` /
  ``rigidLink`` / ``rigidDiaphragm`` constraints are those the script declared;
* ``bridge.model = "matrices"``: M and K (Matrix Market, NumPy ``.npz`` or Harwell–Boeing)
  on the DOFs of a CSV table ``node, dof, x, y, z``; every DOF of a ground node in the table
  is restrained (its translations follow the ground, its rotations are held), every other
  DOF is free, and the files hold no other constraint (an exporter applies them).

The multi-point constraints follow OpenSees' kinematics: ``equalDOF`` u_c = u_r on the listed
DOFs; ``rigidLink beam`` u_c = u_r + θ_r × (x_c − x_r), θ_c = θ_r; ``rigidLink bar`` the
translations equal; ``rigidDiaphragm`` the in-plane rigid-body motion of the plane normal to
its axis.
"""

from __future__ import annotations

import hashlib
import logging
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from vbipem.errors import CaseError

if TYPE_CHECKING:
    from vbipem.config.imported import ImportedParams

__all__ = ["BridgeModel", "read_bridge_model", "sha256_of"]

log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

DOF_NAMES = ("ux", "uy", "uz", "rx", "ry", "rz")
DOF_WORDS = (
    "longitudinal translation (ux)",
    "lateral translation (uy)",
    "vertical translation (uz)",
    "rotation about x (rx)",
    "rotation about y (ry)",
    "rotation about z (rz)",
)


@dataclass(eq=False)
class BridgeModel:
    """A bridge model on its raw DOFs (every node DOF, before supports and constraints).

    Attributes
    ----------
    kind : {"opensees", "matrices"}
    files : dict of str to str
        The files read (``script``, or ``mass``, ``stiffness``, ``dofs``) and their SHA-256.
    node_tags : ndarray of int, shape (n_nodes,)
    node_xyz : ndarray, shape (n_nodes, 3)
        Node coordinates as in the model, m.
    dof_node : ndarray of int, shape (n_raw,)
        Index into ``node_tags`` of each raw DOF.
    dof_dir : ndarray of int, shape (n_raw,)
        Direction 0 … 5 (ux uy uz rx ry rz) of each raw DOF.
    K, M : scipy.sparse.csr_matrix, shape (n_raw, n_raw)
        Stiffness and mass on the raw DOFs, SI.
    fixed : ndarray of bool, shape (n_raw,)
        Restrained by a single-point constraint (``fix``); in the matrices route the DOFs of
        the ground nodes.
    ties : dict of int to list of (int, float)
        Multi-point constraints: raw DOF → [(master raw DOF, coefficient)].
    """

    kind: str
    files: dict[str, str]
    node_tags: IntArray
    node_xyz: FloatArray
    dof_node: IntArray
    dof_dir: IntArray
    K: sp.csr_matrix
    M: sp.csr_matrix
    fixed: NDArray[np.bool_]
    ties: dict[int, list[tuple[int, float]]] = field(default_factory=dict)
    restrain_ground_nodes: bool = False

    @property
    def n_raw(self) -> int:
        """Number of raw DOFs."""
        return int(self.dof_node.size)

    def node_index(self, tag: int) -> int | None:
        """Index of node ``tag`` in ``node_tags`` (None if absent)."""
        idx = self._index().get(int(tag))
        return idx

    def _index(self) -> dict[int, int]:
        if not hasattr(self, "_tag_index"):
            self._tag_index = {int(t): i for i, t in enumerate(self.node_tags)}
        return self._tag_index

    def node_dofs(self, tag: int) -> dict[int, int]:
        """Direction → raw DOF of node ``tag``."""
        i = self.node_index(tag)
        if i is None:
            return {}
        if not hasattr(self, "_node_dofs"):
            table: dict[int, dict[int, int]] = {}
            for r, (n, d) in enumerate(zip(self.dof_node, self.dof_dir, strict=True)):
                table.setdefault(int(n), {})[int(d)] = r
            self._node_dofs = table
        return self._node_dofs.get(i, {})


def sha256_of(path: Path) -> str:
    """SHA-256 of a file's bytes, hex."""
    h = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


_CACHE: dict[tuple[Any, ...], BridgeModel] = {}


def _existing(key: str, value: str | None) -> Path:
    if value is None:
        raise CaseError(f"bridge.imported.{key} is not given", key=f"bridge.imported.{key}")
    path = Path(value)
    if not path.is_file():
        raise CaseError(
            f"bridge.imported.{key} = {value!r}: no such file", key=f"bridge.imported.{key}"
        )
    return path


def read_bridge_model(model: str, imp: ImportedParams) -> BridgeModel:
    """The bridge model of ``bridge.model`` = "opensees" or "matrices" (cached per file
    contents within the process).

    Raises
    ------
    CaseError
        A missing file, a script that fails, unreadable or inconsistent matrices (the
        message names the file or key).
    """
    if model == "opensees":
        script = _existing("script", imp.script)
        files = {"script": str(script.resolve())}
    else:
        names = ("mass", "stiffness", "dofs") + (("ties",) if imp.ties is not None else ())
        files = {k: str(_existing(k, getattr(imp, k)).resolve()) for k in names}
    digests = {k: sha256_of(Path(p)) for k, p in files.items()}
    key = (model, tuple(sorted(files.items())), tuple(sorted(digests.items())))
    if key in _CACHE:
        return _CACHE[key]
    meta = {**files, **{f"{k}_sha256": v for k, v in digests.items()}}
    if model == "opensees":
        bm = _from_opensees(Path(files["script"]), imp.timeout_s, meta)
    else:
        bm = _from_matrices({k: Path(v) for k, v in files.items()}, meta)
    _CACHE[key] = bm
    return bm


# ---- OpenSeesPy -------------------------------------------------------------------------------


def _from_opensees(script: Path, timeout: float, meta: dict[str, str]) -> BridgeModel:
    """Run the script in a child process and read back the model it defines."""
    key = "bridge.imported.script"
    with tempfile.TemporaryDirectory(prefix="vbipem-opensees-") as tmp:
        out = Path(tmp) / "model.npz"
        cmd = [sys.executable, "-m", "vbipem.structure.opensees_worker", str(script), str(out)]
        env = dict(os.environ)
        src = str(Path(__file__).resolve().parents[2])
        env["PYTHONPATH"] = os.pathsep.join([src, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
        log.info("running the OpenSeesPy script %s (limit %.0f s)", script, timeout)
        try:
            proc = subprocess.run(
                cmd,
                capture_output=True,
                text=True,
                timeout=timeout,
                cwd=script.parent,
                env=env,
                check=False,
            )
        except subprocess.TimeoutExpired:
            raise CaseError(
                f"{key} = {str(script)!r}: the script ran past bridge.imported.timeout_s = "
                f"{timeout:g} s and was stopped",
                key=key,
            ) from None
        for line in proc.stdout.splitlines()[-20:]:
            log.debug("opensees: %s", line)
        if proc.returncode != 0 or not out.is_file():
            raise CaseError(f"{key} = {str(script)!r}: {_failure(proc)}", key=key)
        data = dict(np.load(out))
    return _opensees_model(data, meta)


def _failure(proc: subprocess.CompletedProcess[str]) -> str:
    """What went wrong in the child, one line."""
    from vbipem.structure.opensees_worker import MARK

    lines = [ln.strip() for ln in proc.stderr.splitlines() if ln.strip()]
    own = [ln for ln in lines if ln.startswith(MARK)]
    if own:
        return own[-1][len(MARK) :].strip()
    last = lines[-1] if lines else "no message"
    return f"the script's process ended with exit code {proc.returncode} ({last})"


def _opensees_model(data: dict[str, Any], meta: dict[str, str]) -> BridgeModel:
    from vbipem.structure.opensees_worker import MP_KINDS

    tags = data["tags"].astype(np.int64)
    ndf = data["ndf"].astype(np.int64)
    xyz = data["xyz"].astype(float)
    dof_node = np.repeat(np.arange(tags.size), ndf)
    dof_dir = np.concatenate([np.arange(n) for n in ndf]).astype(np.int64)
    n = int(ndf.sum())
    offset = np.concatenate([[0], np.cumsum(ndf)[:-1]]).astype(np.int64)
    index = {int(t): i for i, t in enumerate(tags)}

    def coo(trip: FloatArray) -> sp.csr_matrix:
        r, c, v = trip[:, 0].astype(np.int64), trip[:, 1].astype(np.int64), trip[:, 2]
        return sp.csr_matrix((v, (r, c)), shape=(n, n))

    K, M = coo(data["k"]), coo(data["m"])
    fixed = np.zeros(n, dtype=bool)
    for t, d in data["fixes"]:
        i = index[int(t)]
        fixed[offset[i] + int(d) - 1] = True
    ties: dict[int, list[tuple[int, float]]] = {}
    for row in data["mp"]:
        kind = MP_KINDS[int(row[0])]
        r, c = index[int(row[1])], index[int(row[2])]
        _tie(ties, kind, r, c, [int(d) for d in row[4:] if d > 0], int(row[3]), xyz, ndf, offset)
    return BridgeModel(
        kind="opensees",
        files=meta,
        node_tags=tags,
        node_xyz=xyz,
        dof_node=dof_node,
        dof_dir=dof_dir,
        K=K,
        M=M,
        fixed=fixed,
        ties=ties,
    )


def _tie(
    ties: dict[int, list[tuple[int, float]]],
    kind: str,
    r: int,
    c: int,
    dofs: list[int],
    perp: int,
    xyz: FloatArray,
    ndf: IntArray,
    offset: IntArray,
) -> None:
    """Add the terms u_c = Σ coef · u_r of one multi-point constraint (OpenSees' kinematics)."""
    dx, dy, dz = xyz[c] - xyz[r]
    ur, uc = int(offset[r]), int(offset[c])
    terms: dict[int, list[tuple[int, float]]] = {}
    if kind == "equalDOF":
        for d in dofs:
            terms[d - 1] = [(d - 1, 1.0)]
    elif kind == "rigidLink-bar":
        for d in range(3):
            terms[d] = [(d, 1.0)]
    elif kind == "rigidLink-beam":
        # u_c = u_r + θ_r × d: (θy dz − θz dy, θz dx − θx dz, θx dy − θy dx)
        terms = {
            0: [(0, 1.0), (4, dz), (5, -dy)],
            1: [(1, 1.0), (5, dx), (3, -dz)],
            2: [(2, 1.0), (3, dy), (4, -dx)],
            3: [(3, 1.0)],
            4: [(4, 1.0)],
            5: [(5, 1.0)],
        }
        if ndf[r] < 6 or ndf[c] < 6:
            terms = {d: [(d, 1.0)] for d in range(3)} if dx == dy == dz == 0.0 else terms
    else:  # rigidDiaphragm: the rigid in-plane motion of the plane normal to axis perp
        if perp == 3:
            terms = {0: [(0, 1.0), (5, -dy)], 1: [(1, 1.0), (5, dx)], 5: [(5, 1.0)]}
        elif perp == 2:
            terms = {0: [(0, 1.0), (4, dz)], 2: [(2, 1.0), (4, -dx)], 4: [(4, 1.0)]}
        else:
            terms = {1: [(1, 1.0), (3, -dz)], 2: [(2, 1.0), (3, dy)], 3: [(3, 1.0)]}
    for d, ts in terms.items():
        if d >= ndf[c]:
            continue
        ties[uc + d] = [(ur + m, coef) for m, coef in ts if m < ndf[r] and coef != 0.0]


# ---- matrix files ----------------------------------------------------------------------------


def _read_matrix(path: Path, key: str) -> sp.csr_matrix:
    """A square sparse matrix from .mtx, .npz (scipy.sparse or a dense array) or
    Harwell–Boeing."""
    suffix = path.suffix.lower()
    try:
        if suffix == ".mtx":
            import scipy.io

            a = scipy.io.mmread(str(path))
        elif suffix == ".npz":
            try:
                a = sp.load_npz(str(path))
            except (ValueError, KeyError):
                with np.load(path) as z:
                    names = list(z.keys())
                    if len(names) != 1:
                        raise ValueError(
                            f"an .npz of a dense matrix must hold one array, found {names}"
                        ) from None
                    a = z[names[0]]
        elif suffix in (".hb", ".rsa", ".rua", ".hbmat", ".psa", ".csa"):
            import scipy.io

            a = scipy.io.hb_read(str(path))
        else:
            raise ValueError(
                f"unknown format {suffix!r} (.mtx, .npz or Harwell–Boeing .hb/.rsa/.rua)"
            )
    except (OSError, ValueError, TypeError) as exc:
        raise CaseError(
            f"bridge.imported.{key} = {str(path)!r} cannot be read: {exc}",
            key=f"bridge.imported.{key}",
        ) from None
    m = sp.csr_matrix(a, dtype=float)
    if m.shape[0] != m.shape[1]:
        raise CaseError(
            f"bridge.imported.{key} = {str(path)!r}: the matrix is {m.shape[0]} × {m.shape[1]}, "
            "not square",
            key=f"bridge.imported.{key}",
        )
    return m


def _read_dof_table(path: Path) -> tuple[IntArray, IntArray, FloatArray]:
    """(node tag, direction 0 … 5, xyz) per row of the DOF table CSV."""
    key = "bridge.imported.dofs"
    rows: list[tuple[int, int, float, float, float]] = []
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise CaseError(f"{key} = {str(path)!r} cannot be read: {exc}", key=key) from None
    for no, line in enumerate(lines, start=1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        cells = [c.strip() for c in text.split(",")]
        if no == 1 and cells and cells[0].lower() == "node":
            continue
        try:
            if len(cells) != 5:
                raise ValueError(f"{len(cells)} columns, expected node, dof, x, y, z")
            node, dof = int(cells[0]), int(cells[1])
            x, y, z = (float(c) for c in cells[2:])
            if not 1 <= dof <= 6:
                raise ValueError(f"dof {dof} is not 1 … 6 (ux uy uz rx ry rz)")
            if not all(np.isfinite((x, y, z))):
                raise ValueError("a coordinate is not finite")
        except ValueError as exc:
            raise CaseError(f"{key} = {str(path)!r}, line {no}: {exc}", key=key) from None
        rows.append((node, dof - 1, x, y, z))
    if not rows:
        raise CaseError(f"{key} = {str(path)!r} has no rows", key=key)
    arr = np.array(rows, dtype=float)
    pairs = {(int(a), int(b)) for a, b in arr[:, :2]}
    if len(pairs) != len(rows):
        raise CaseError(f"{key} = {str(path)!r}: a (node, dof) pair is listed twice", key=key)
    return arr[:, 0].astype(np.int64), arr[:, 1].astype(np.int64), arr[:, 2:]


def _from_matrices(paths: dict[str, Path], meta: dict[str, str]) -> BridgeModel:
    K = _read_matrix(paths["stiffness"], "stiffness")
    M = _read_matrix(paths["mass"], "mass")
    if K.shape != M.shape:
        raise CaseError(
            f"bridge.imported.mass is {M.shape[0]} × {M.shape[1]}, bridge.imported.stiffness "
            f"{K.shape[0]} × {K.shape[1]}: the sizes differ",
            key="bridge.imported.mass",
        )
    node, direction, xyz = _read_dof_table(paths["dofs"])
    if node.size != K.shape[0]:
        raise CaseError(
            f"bridge.imported.dofs = {str(paths['dofs'])!r} lists {node.size} DOFs, the "
            f"matrices have {K.shape[0]}",
            key="bridge.imported.dofs",
        )
    tags, first = np.unique(node, return_index=True)
    order = np.argsort(first)
    tags = tags[order]
    node_xyz = xyz[first[order]]
    index = {int(t): i for i, t in enumerate(tags)}
    dof_node = np.array([index[int(t)] for t in node], dtype=np.int64)
    for i in range(node.size):
        if not np.allclose(xyz[i], node_xyz[dof_node[i]], atol=1e-9, rtol=0):
            raise CaseError(
                f"bridge.imported.dofs: node {int(node[i])} has two different coordinates",
                key="bridge.imported.dofs",
            )
    bm = BridgeModel(
        kind="matrices",
        files=meta,
        node_tags=tags.astype(np.int64),
        node_xyz=node_xyz,
        dof_node=dof_node,
        dof_dir=direction,
        K=K,
        M=M,
        fixed=np.zeros(node.size, dtype=bool),
        restrain_ground_nodes=True,
    )
    return _with_ties(bm, paths["ties"]) if "ties" in paths else bm


def _with_ties(bm: BridgeModel, path: Path) -> BridgeModel:
    """The model with the constraint equations of a ties CSV: each tied DOF a new raw DOF
    (no stiffness or mass of its own) equal to Σ coefficient × its masters."""
    key = "bridge.imported.ties"
    tags = [int(t) for t in bm.node_tags]
    xyz = [tuple(float(v) for v in p) for p in bm.node_xyz]
    index = {t: i for i, t in enumerate(tags)}
    dof_node, dof_dir = bm.dof_node.tolist(), bm.dof_dir.tolist()
    raw = {(tags[n], d): r for r, (n, d) in enumerate(zip(dof_node, dof_dir, strict=True))}
    table = raw.copy()
    pending: list[tuple[int, tuple[int, int], float, int]] = []
    text = path.read_text(encoding="utf-8").splitlines()
    for no, line in enumerate(text, start=1):
        cells = [c.strip() for c in line.split("#", 1)[0].split(",")]
        if cells == [""] or (no == 1 and cells[0].lower() == "node"):
            continue
        try:
            if len(cells) != 8:
                raise ValueError(
                    f"{len(cells)} columns, expected node, dof, x, y, z, master_node, "
                    "master_dof, coefficient"
                )
            node, dof = int(cells[0]), int(cells[1]) - 1
            p = tuple(float(c) for c in cells[2:5])
            master = (int(cells[5]), int(cells[6]) - 1)
            coef = float(cells[7])
            if (node, dof) in table:
                raise ValueError(f"node {node} DOF {dof + 1} is a DOF of the matrices")
            if master not in table:
                raise ValueError(
                    f"master node {master[0]} DOF {master[1] + 1} is not in the DOF table"
                )
        except ValueError as exc:
            raise CaseError(f"{key} = {str(path)!r}, line {no}: {exc}", key=key) from None
        if node not in index:
            index[node] = len(tags)
            tags.append(node)
            xyz.append(p)
        if (node, dof) not in raw:
            raw[(node, dof)] = len(dof_node)
            dof_node.append(index[node])
            dof_dir.append(dof)
        pending.append((raw[(node, dof)], master, coef, no))
    ties: dict[int, list[tuple[int, float]]] = {}
    for r, master, coef, _ in pending:
        ties.setdefault(r, []).append((table[master], coef))
    n = len(dof_node)
    pad = n - bm.n_raw
    grow = sp.block_diag  # the tied DOFs carry no stiffness or mass of their own
    return BridgeModel(
        kind=bm.kind,
        files=bm.files,
        node_tags=np.array(tags, dtype=np.int64),
        node_xyz=np.array(xyz, dtype=float),
        dof_node=np.array(dof_node, dtype=np.int64),
        dof_dir=np.array(dof_dir, dtype=np.int64),
        K=grow([bm.K, sp.csr_matrix((pad, pad))]).tocsr(),
        M=grow([bm.M, sp.csr_matrix((pad, pad))]).tocsr(),
        fixed=np.zeros(n, dtype=bool),
        ties=ties,
        restrain_ground_nodes=True,
    )

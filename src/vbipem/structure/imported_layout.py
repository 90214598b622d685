"""The deck line, supports and pier tops of an imported bridge model, checked against the
case (docs/imported.md; the model itself: :mod:`vbipem.structure.imported_model`).

* The track's x is the model's X shifted so that the first deck node is at x = 0.
* The deck line is the chain of ``bridge.imported.deck_nodes``; two consecutive nodes at one
  x are a joint; the deck elements are the consecutive pairs at distinct x, each one element
  of the model, at most :data:`MAX_DECK_ELEMENT_SPACINGS` fastener spacings long.
* The supports are the distinct x of the ground nodes (within :data:`SUPPORT_TOL_M`: one
  support, moving together), the first under the deck's left end, the last under its right
  end, the spans between them those of ``bridge.spans_m``.

Every error names the model's own node tags.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from vbipem.errors import CaseError
from vbipem.structure.imported_model import DOF_WORDS, BridgeModel

if TYPE_CHECKING:
    from vbipem.config import Case
    from vbipem.config.imported import ImportedParams

__all__ = [
    "MAX_DECK_ELEMENT_SPACINGS",
    "SUPPORT_TOL_M",
    "ImportedLayout",
    "excited_directions",
    "imported_layout",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: ground nodes whose x differ by less than this are one support, m
SUPPORT_TOL_M = 1e-3
#: the longest deck element, in fastener spacings (docs/decisions.md D-216)
MAX_DECK_ELEMENT_SPACINGS = 16.0

_KEY = "bridge.imported"


@dataclass(frozen=True, eq=False)
class ImportedLayout:
    """Where the imported bridge's deck line, supports and piers are.

    Attributes
    ----------
    x0 : float
        The model's X of the first deck node (track x = X − x0), m.
    deck : ndarray of int, shape (n_deck,)
        Node index (into ``BridgeModel.node_tags``) of each deck node, in order.
    deck_x : ndarray, shape (n_deck,)
        Track x of each deck node, m.
    elements : ndarray of int, shape (n_el, 2)
        Deck elements: positions in ``deck`` of their two nodes (distinct x).
    x_supports : ndarray, shape (N_b,)
        Track x of the supports, m.
    support_of : dict of int to int
        Ground node index → its support (0-based).
    pier_top : ndarray of int, shape (N_b − 2,)
        Node index of the pier top at each inner support.
    """

    x0: float
    deck: IntArray
    deck_x: FloatArray
    elements: IntArray
    x_supports: FloatArray
    support_of: dict[int, int]
    pier_top: IntArray

    @property
    def length(self) -> float:
        """Length of the deck line, m."""
        return float(self.deck_x[-1])

    @property
    def breaks(self) -> FloatArray:
        """x of the deck elements' left ends, then the deck's right end, m."""
        return np.append(self.deck_x[self.elements[:, 0]], self.deck_x[-1])


def _node(bm: BridgeModel, tag: int, key: str) -> int:
    i = bm.node_index(tag)
    if i is None:
        raise CaseError(f"{_KEY}.{key}: node {tag} is not in the model", key=f"{_KEY}.{key}")
    return i


def imported_layout(bm: BridgeModel, imp: ImportedParams, case: Case) -> ImportedLayout:
    """The deck line, supports and pier tops of an imported model, checked against the case.

    Raises
    ------
    CaseError
        Naming the model's node tags: unknown nodes, a deck line out of order or with a
        deck node lacking a DOF, deck elements too long or not joined, ground nodes no
        element connects, supports not under the deck's ends or not as ``bridge.spans_m``.
    """
    assert imp.deck_nodes is not None and imp.ground_nodes is not None
    deck = np.array([_node(bm, t, "deck_nodes") for t in imp.deck_nodes], dtype=np.int64)
    x0 = float(bm.node_xyz[deck[0], 0])
    deck_x = bm.node_xyz[deck, 0] - x0
    _check_deck(bm, imp, deck, deck_x, case)
    same = np.isclose(np.diff(deck_x), 0.0, atol=1e-9, rtol=0.0)
    elements = np.array([(i, i + 1) for i in range(deck.size - 1) if not same[i]], dtype=np.int64)
    _check_deck_elements(bm, imp, deck, deck_x, elements, case)
    ground = [_node(bm, t, "ground_nodes") for t in imp.ground_nodes]
    _check_ground(bm, imp, ground, case)
    gx = bm.node_xyz[ground, 0] - x0
    order = np.argsort(gx, kind="stable")
    sup_x: list[float] = []
    support_of: dict[int, int] = {}
    for k in order:
        if not sup_x or gx[k] - sup_x[-1] > SUPPORT_TOL_M:
            sup_x.append(float(gx[k]))
        support_of[ground[k]] = len(sup_x) - 1
    x_sup = np.array(sup_x)
    _check_supports(x_sup, float(deck_x[-1]), case)
    x_sup[0], x_sup[-1] = 0.0, float(deck_x[-1])
    pier_top = _pier_tops(bm, imp, deck, x_sup, x0, set(ground))
    return ImportedLayout(x0, deck, deck_x, elements, x_sup, support_of, pier_top)


def _check_deck(
    bm: BridgeModel, imp: ImportedParams, deck: IntArray, deck_x: FloatArray, case: Case
) -> None:
    tags = imp.deck_nodes
    assert tags is not None
    for k, i in enumerate(deck):
        dofs = bm.node_dofs(int(bm.node_tags[i]))
        for d in range(6):
            if d not in dofs:
                raise CaseError(
                    f"{_KEY}.deck_nodes: deck node {tags[k]} has no {DOF_WORDS[d]} (a deck "
                    "node needs the 6 DOFs of a 3D beam node)",
                    key=f"{_KEY}.deck_nodes",
                )
    dx = np.diff(deck_x)
    back = np.flatnonzero(dx < -1e-9)
    if back.size:
        k = int(back[0])
        raise CaseError(
            f"{_KEY}.deck_nodes: not in order along x: deck node {tags[k + 1]} (x = "
            f"{deck_x[k + 1]:.6g} m) follows deck node {tags[k]} (x = {deck_x[k]:.6g} m)",
            key=f"{_KEY}.deck_nodes",
        )
    same = np.isclose(dx, 0.0, atol=1e-9, rtol=0.0)
    if same[0] or same[-1] or np.any(same[1:] & same[:-1]):
        j = int(np.flatnonzero(same)[0])
        raise CaseError(
            f"{_KEY}.deck_nodes: deck node {tags[j + 1]} shares its x with deck node "
            f"{tags[j]}: only two nodes may share an x (a joint), and not at the deck's ends",
            key=f"{_KEY}.deck_nodes",
        )


def _check_deck_elements(
    bm: BridgeModel,
    imp: ImportedParams,
    deck: IntArray,
    deck_x: FloatArray,
    elements: IntArray,
    case: Case,
) -> None:
    tags = imp.deck_nodes
    assert tags is not None
    spacing = case.track.fastener_spacing_m
    limit = MAX_DECK_ELEMENT_SPACINGS * spacing
    K = bm.K.tocsr()
    for a, b in elements:
        length = deck_x[b] - deck_x[a]
        if length > limit:
            raise CaseError(
                f"{_KEY}.deck_nodes: deck nodes {tags[a]} and {tags[b]} are {length:.4g} m "
                f"apart, more than {MAX_DECK_ELEMENT_SPACINGS:g} fastener spacings "
                f"({limit:.4g} m): add deck nodes between them",
                key=f"{_KEY}.deck_nodes",
            )
        ra = list(bm.node_dofs(int(bm.node_tags[deck[a]])).values())
        rb = list(bm.node_dofs(int(bm.node_tags[deck[b]])).values())
        if K[ra][:, rb].count_nonzero() == 0:
            raise CaseError(
                f"{_KEY}.deck_nodes: deck nodes {tags[a]} and {tags[b]} are not joined by an "
                "element (the deck line runs along one element between consecutive deck "
                "nodes)",
                key=f"{_KEY}.deck_nodes",
            )


def _check_ground(bm: BridgeModel, imp: ImportedParams, ground: list[int], case: Case) -> None:
    tags = imp.ground_nodes
    assert tags is not None
    K = bm.K.tocsr()
    excited = excited_directions(case)
    for k, i in enumerate(ground):
        dofs = bm.node_dofs(int(bm.node_tags[i]))
        rows = list(dofs.values())
        sub = K[rows]
        linked = any(bm.ties.get(r) for r in rows) or any(
            r in {m for ts in bm.ties.values() for m, _ in ts} for r in rows
        )
        if sub.count_nonzero() == 0 and not linked:
            raise CaseError(
                f"{_KEY}.ground_nodes: ground node {tags[k]}: no element connects to it",
                key=f"{_KEY}.ground_nodes",
            )
        restrained = (
            set(range(3)) & set(dofs)
            if bm.restrain_ground_nodes
            else {d for d in range(3) if d in dofs and bm.fixed[dofs[d]]}
        )
        missing = [d for d in excited if d not in restrained]
        if excited and len(missing) == len(excited):
            raise CaseError(
                f"{_KEY}.ground_nodes: ground node {tags[k]} is not fixed in "
                f"{' or '.join('xyz'[d] for d in excited)}, the translations the case "
                f"excites (seismic.direction = {case.seismic.direction!r})",
                key=f"{_KEY}.ground_nodes",
            )


def excited_directions(case: Case) -> list[int]:
    """Ground translations the case's earthquake excites (empty without the seismic source)."""
    if "seismic" not in case.analysis.sources:
        return []
    return {"lateral": [1], "vertical": [2], "lateral+vertical": [1, 2]}.get(
        str(case.seismic.direction), [1]
    )


def _check_supports(x_sup: FloatArray, length: float, case: Case) -> None:
    key = "bridge.spans_m"
    if abs(x_sup[0]) > 0.01 or abs(x_sup[-1] - length) > 0.01 or x_sup.size < 2:
        raise CaseError(
            f"{_KEY}.ground_nodes: the supports lie at x = {np.round(x_sup, 3).tolist()} m, "
            f"the deck line runs over 0 … {length:.6g} m: the first and last support must be "
            "under the deck's ends",
            key=f"{_KEY}.ground_nodes",
        )
    spans = np.diff(x_sup)
    given = np.asarray(case.bridge.spans, dtype=float)
    if given.size != spans.size or np.max(np.abs(given - spans)) > 0.01:
        raise CaseError(
            f"{key}: the case's spans {np.round(given, 3).tolist()} m differ from the imported "
            f"model's {np.round(spans, 3).tolist()} m (between its ground nodes): set "
            f"bridge.spans_m = {np.round(spans, 3).tolist()}",
            key=key,
        )


def _pier_tops(
    bm: BridgeModel,
    imp: ImportedParams,
    deck: IntArray,
    x_sup: FloatArray,
    x0: float,
    ground: set[int],
) -> IntArray:
    """The pier-top node at each inner support: as given, else the highest node off the
    deck line and not a ground node within 1 mm of the support's x (the deck node there if
    none)."""
    n_in = x_sup.size - 2
    if imp.pier_top_nodes is not None:
        if len(imp.pier_top_nodes) != n_in:
            raise CaseError(
                f"{_KEY}.pier_top_nodes has {len(imp.pier_top_nodes)} nodes, the model has "
                f"{n_in} inner supports",
                key=f"{_KEY}.pier_top_nodes",
            )
        return np.array([_node(bm, t, "pier_top_nodes") for t in imp.pier_top_nodes])
    x = bm.node_xyz[:, 0] - x0
    off = np.ones(bm.node_tags.size, dtype=bool)
    off[deck] = False
    off[list(ground)] = False
    has_y = np.zeros(bm.node_tags.size, dtype=bool)
    has_y[bm.dof_node[bm.dof_dir == 1]] = True
    out = np.zeros(n_in, dtype=np.int64)
    for j in range(n_in):
        near = np.flatnonzero(off & has_y & (np.abs(x - x_sup[j + 1]) <= SUPPORT_TOL_M))
        if near.size:
            out[j] = near[np.argmax(bm.node_xyz[near, 2])]
        else:
            on_deck = deck[np.abs(x[deck] - x_sup[j + 1]) <= SUPPORT_TOL_M]
            out[j] = on_deck[0] if on_deck.size else deck[np.argmin(np.abs(x[deck] - x_sup[j + 1]))]
    return out

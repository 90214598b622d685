"""Cost of an imported bridge against the native build of the same structure.

Run from the repository root::

    python benchmarks/bench_imported.py [--spans 16] [--elements 200] [--modes 100]

The paper's bridge made long and finely meshed (``--spans`` × 24 m spans, ``--elements``
girder elements per span: 16 × 200 gives a bridge model of about 20,000 DOFs) is built
twice in one process: natively from the case keys, and from its OpenSeesPy script
(examples/paper_bridge_opensees.py with the sizes set). Each route is timed from the case
to the structure with rails and fasteners and its lowest ``--modes`` modes; the import's
time includes running the script in its own process and probing its matrices. Prints the
two times and their ratio (docs/performance.md, "Imported bridges"), and the largest
relative difference of the frequencies (the two are one structure).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from vbipem.config import load_case
from vbipem.structure import build_structure, modal_basis

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from tests._imported import paper_import_keys, paper_script  # noqa: E402


def _route(case, n_modes: int) -> tuple[float, float, np.ndarray, int]:
    """(build s, modes s, frequencies, free DOFs) of the structure of ``case``."""
    t0 = time.perf_counter()
    st = build_structure(case, "structure")
    t1 = time.perf_counter()
    modes = modal_basis(st, n_modes)
    t2 = time.perf_counter()
    return t1 - t0, t2 - t1, np.asarray(modes.frequency_hz), st.n_free


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--spans", type=int, default=16)
    ap.add_argument("--elements", type=int, default=200)
    ap.add_argument("--modes", type=int, default=100)
    a = ap.parse_args()
    native = load_case("paper").with_overrides(
        {"bridge.n_spans": a.spans, "bridge.elements_per_span": a.elements}
    )
    with tempfile.TemporaryDirectory() as tmp:
        script = paper_script(Path(tmp), a.spans, ELEMENTS_PER_SPAN=a.elements)
        imported = native.with_overrides(paper_import_keys(script, a.spans, a.elements))
        bn, mn, fn, nf = _route(native, a.modes)
        bi, mi, fi, nfi = _route(imported, a.modes)
    n_bridge = nf - build_structure(native, "track").n_free
    print(f"cores: {os.cpu_count()}, structure free DOFs: {nf} (bridge {n_bridge}), {nfi}")
    print("| route | build (s) | modes (s) | total (s) |")
    print("|---|---|---|---|")
    print(f"| native | {bn:.2f} | {mn:.2f} | {bn + mn:.2f} |")
    print(f"| OpenSeesPy import | {bi:.2f} | {mi:.2f} | {bi + mi:.2f} |")
    print(f"ratio import / native: {(bi + mi) / (bn + mn):.2f}")
    print(f"largest relative frequency difference: {np.max(np.abs(fi / fn - 1)):.2e}")


if __name__ == "__main__":
    main()

"""What the automatic frequency selection's pilot estimate is worth (performance.md, "What the
pilot's estimate is worth"): every band of every source integrated once at level 2 (the
pilot's grid trisected once more), with the nested coarser sums as groups of the same
integration, so that the pilot (level 1), its coarse grid (level 0) and, where n0 is a
multiple of 3, level −1 are compared with level 2 in the selection's norm.

    python scripts/pilot_errors.py [--speed 210] [--set key=json ...] [--json out.json]

Prints per source the nodes of each level, the error of levels −1, 0 and 1 against level 2,
the pilot's estimate (its change from level 0, what ``analysis.n_frequencies = "auto"``
uses), and level 2's own geometric estimate (its change times the ratio of its last two
changes), which says how far level 2 can serve as the reference.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from typing import Any

import numpy as np

import vbipem
from vbipem.forked import resolve_workers
from vbipem.response.outputs import OUTPUTS, output_layout
from vbipem.solvers.columns.accumulate import accumulate_split
from vbipem.solvers.columns.engine import time_grid
from vbipem.solvers.drivers.deterministic import self_weight_block
from vbipem.solvers.integration.modal_trapezoid import prepared_system
from vbipem.solvers.sizing.auto_frequencies import counted, cut_bands, sources_of

#: (every k-th level-2 interval, offset, weight in units of the level-2 weight) per level
LEVELS = {"L2": (1, 0, 1.0), "L1": (3, 1, 3.0), "L0": (9, 4, 9.0), "L-1": (27, 13, 27.0)}


def level_blocks(sources: list[Any]) -> tuple[list[Any], list[Any], list[int]]:
    """One block per source with every band at level 2, the group weights of each band's
    nested sums (``LEVELS``), and each band's source."""
    n_bands = sum(len(s.bands) for s in sources)
    ng = len(LEVELS)
    blocks, groups, owner = [], [], []
    k = 0
    for i, src in enumerate(sources):
        s_all, w_all, g_all = [], [], []
        for band in src.bands:
            n = 9 * band.n0
            h = band.width / n
            idx = np.arange(n)
            s = band.s0 + (idx + 0.5) * h
            g = np.zeros((n, ng * n_bands))
            for q, (every, offset, weight) in enumerate(LEVELS.values()):
                if every == 27 and band.n0 % 3:
                    continue  # no level −1 in this band
                g[idx % every == offset, ng * k + q] = weight
            s_all.append(s)
            w_all.append(h * src.fmap.derivative(s))
            g_all.append(g)
            owner.append(i)
            k += 1
        s = np.concatenate(s_all)
        block = src.make(src.fmap.omega(s), np.concatenate(w_all))
        groups.append(np.repeat(np.concatenate(g_all), block.m // s.size, axis=0))
        blocks.append(block)
    return blocks, groups, owner


def table(sums: Any, sources: list[Any], units: list[str]) -> dict[str, dict[str, Any]]:
    """Per source: nodes and errors per level against level 2, in the selection's norm."""
    tot = np.sqrt(np.maximum(sums[:, 0].sum(axis=0), 0.0))
    smax = counted(tot.max(axis=0), units)
    scale = np.divide(1.0, smax, out=np.zeros_like(smax), where=smax > 0.0)

    def norm(a: Any, b: Any) -> float:
        return float(np.max(np.abs(np.sqrt(np.maximum(a, 0)) - np.sqrt(np.maximum(b, 0))) * scale))

    out: dict[str, dict[str, Any]] = {}
    for i, src in enumerate(sources):
        lv = dict(zip(LEVELS, sums[i], strict=True))
        n0 = sum(b.n0 for b in src.bands)
        row: dict[str, Any] = {"nodes": {"L0": n0, "L1": 3 * n0, "L2": 9 * n0}}
        row["error_vs_L2"] = {k: norm(lv[k], lv["L2"]) for k in ("L0", "L1")}
        row["pilot_estimate"] = norm(lv["L1"], lv["L0"])
        if all(b.n0 % 3 == 0 for b in src.bands):
            row["nodes"]["L-1"] = n0 // 3
            row["error_vs_L2"]["L-1"] = norm(lv["L-1"], lv["L2"])
        change, previous = norm(lv["L2"], lv["L1"]), row["pilot_estimate"]
        row["L2_geometric_estimate"] = change * min(1.0, change / previous) if previous else 0.0
        out[src.name] = row
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--speed", type=float, default=210.0)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    logging.getLogger("vbipem.solvers.columns.accumulate").setLevel(logging.WARNING)
    over: dict[str, Any] = {"train.speed_kmh": args.speed, "analysis.n_frequencies": "auto"}
    for s in args.sets:
        key, value = s.split("=", 1)
        over[key] = json.loads(value)
    case = vbipem.load_case("paper").with_overrides(over)
    system = prepared_system(case)
    sources = sources_of(case, system)
    times = time_grid(system)
    layout = output_layout(
        case.bridge.n_spans, len(system.train.body_vertical_v_index), system.n_wheelsets
    )
    units = [""] * layout.size
    for name, sl in layout.slices.items():
        units[sl] = [OUTPUTS[name][1]] * (sl.stop - sl.start)
    cut_bands(sources, times.size, layout.size)
    blocks, groups, owner = level_blocks(sources)
    t0 = time.perf_counter()
    acc, _ = accumulate_split(
        system,
        blocks,
        groups,
        self_weight_block(case, system),
        times,
        layout.size,
        resolve_workers(case.analysis.workers),
        None,
        np.float32,
    )
    wall = time.perf_counter() - t0
    per_band = acc.reshape(len(owner), len(LEVELS), times.size, layout.size).astype(np.float64)
    own = np.asarray(owner)
    sums = np.stack([per_band[own == i].sum(axis=0) for i in range(len(sources))])
    result = {"case": over, "columns": int(sum(b.m for b in blocks)), "wall_s": round(wall, 1)}
    result["sources"] = table(sums, sources, units)
    print(json.dumps(result, indent=1))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(result, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

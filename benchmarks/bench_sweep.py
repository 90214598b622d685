"""The speed study's 32 points (110–420 km/h step 10) sequentially and on the process pool:
wall times and the parallel efficiency T_seq / (N · T_pool), measured in one run.

    python benchmarks/bench_sweep.py [--workers 2] [--full] [--json benchmarks/out/sweep.json]

By default a reduced case (2 spans, 1 car, 60 modes, 24 frequencies, dt = 5 ms) keeps it to
minutes; ``--full`` runs the paper case at default settings (hours on 2 cores).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

from _report import report

from vbipem.config import load_case
from vbipem.studies.sweep import run_sweep

VARY = ["train.speed_kmh=110:420:10"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--json", default="benchmarks/out/sweep.json")
    args = ap.parse_args(argv)
    # one process per point in both (an in-process sweep would otherwise split each point
    # over the cores, and the pool is to be compared with points run one after another)
    case = load_case("paper").with_overrides({"analysis.workers": 1})
    if not args.full:
        case = case.with_overrides(
            {
                "bridge.n_spans": 2,
                "train.cars": ["motor"],
                "analysis.n_modes": 60,
                "analysis.n_frequencies": 24,
                "analysis.dt_s": 0.005,
            }
        )
    tmp = Path(tempfile.mkdtemp(prefix="vbipem-bench-sweep-"))
    try:
        t0 = time.perf_counter()
        run_sweep(case, VARY, tmp / "seq")
        t_seq = time.perf_counter() - t0
        t0 = time.perf_counter()
        run_sweep(case, VARY, tmp / "pool", scheduler=f"pool:{args.workers}")
        t_pool = time.perf_counter() - t0
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    res = {
        "case": "paper" if args.full else "reduced (2 spans, 1 car, 60 modes, 24 freq, 5 ms)",
        "points": 32,
        "sequential_s": t_seq,
        "pool_s": t_pool,
        "workers": args.workers,
        "speedup": t_seq / t_pool,
        "parallel_efficiency": t_seq / (args.workers * t_pool),
    }
    report(res, args.json, width=22)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The consistent ground motion of the seismic PEM columns (D-37) per time step, in its two
layouts, alternating on the same arguments (so that both share the machine's load).

    python benchmarks/bench_ground_motion.py [--case paper] [--columns 324] [--steps 200]
                                             [--end 7.0]
                                             [--json benchmarks/out/ground_motion.json]

- the row layout the engine uses (one local time per support, one ω per column:
  ``excitation._baseline._consistent_rows``, each support by the piece of the modulation it
  is in, one exponential per entry);
- the elementwise closed forms on the same arguments (every piece formed for every entry and
  the decay selected afterwards; β, γ once per column in both).

The case gives the supports (its mesh), their arrival lags and the modulation; the times
run from the run-in's start to ``--end`` s (the paper case's window ends at 6.6 s);
``--columns`` log-spaced frequencies over the seismic band (324: the paper case's
selection). Prints the median time per step (ms) of each and the largest relative
difference of their results.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _report import report

import vbipem
from vbipem.excitation.seismic import arrival_phase, modulated_motion, pseudo_ground_motion
from vbipem.solvers.blocks.source_blocks import make_seismic_block
from vbipem.structure.mesh import build_mesh


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--case", default="paper")
    ap.add_argument("--columns", type=int, default=324)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--end", type=float, default=7.0)
    ap.add_argument("--json", default="benchmarks/out/ground_motion.json")
    args = ap.parse_args(argv)
    case = vbipem.load_case(args.case)
    block = make_seismic_block(case, build_mesh(case).x_supports, args.columns)
    om, p, lags = block.omega, block.p, block.lags
    phase = arrival_phase(p, om, lags, block.start)
    times = np.linspace(-case.analysis.run_in_s, args.end, args.steps)
    knots = (block.tb, block.tc, block.c)
    ms: dict[str, list[float]] = {"row layout": [], "elementwise": []}
    worst = 0.0
    for t in times:
        t0 = time.perf_counter()
        rows = pseudo_ground_motion(p, om, t, lags, block.start, *knots, "consistent", phase)
        ms["row layout"].append(1e3 * (time.perf_counter() - t0))
        t0 = time.perf_counter()
        # the same arguments with a third axis, which the row layout does not take: the
        # elementwise closed forms, β and γ once per column as in the row layout
        local = (t - block.start - lags)[:, None, None]
        full = modulated_motion(local, om[None, :], *knots, "consistent")
        full = tuple(x[:, 0, :] for x in full)
        full = tuple(phase * x for x in full)
        ms["elementwise"].append(1e3 * (time.perf_counter() - t0))
        scale = max(float(np.abs(x).max()) for x in full) or 1.0
        diffs = [float(np.abs(a - b).max()) / scale for a, b in zip(rows, full, strict=True)]
        worst = max(worst, *diffs)
    res = {
        "case": case.name,
        "supports_rows": int(p.shape[0]),
        "columns": int(p.shape[1]),
        "steps": int(times.size),
        **{f"{k}_ms_median": float(np.median(v)) for k, v in ms.items()},
        "ratio_elementwise_to_rows": float(np.median(ms["elementwise"]))
        / float(np.median(ms["row layout"])),
        "max_relative_difference": worst,
    }
    report(res, args.json, width=28)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

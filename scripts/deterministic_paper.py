"""One deterministic run of the paper case: one irregularity sample and one ground-motion
sample together with the train's weight, through the PEM/MCM engine (docs/validation.md,
"The paper case").

    python scripts/deterministic_paper.py [--seed 1] [--out docs/figures/deterministic_paper]

Writes a figure of the time histories and prints their extremes.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from vbipem.config import load_case, parse_set_option
from vbipem.coupling.system import build_system
from vbipem.solvers.deterministic import simulate
from vbipem.solvers.engine import time_grid
from vbipem.solvers.mcm import sample_block, sample_rngs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--out", default="docs/figures/deterministic_paper")
    args = ap.parse_args(argv)
    case = load_case("paper")
    if args.sets:
        case = case.with_overrides(dict(parse_set_option(s) for s in args.sets))
    system = build_system(case)
    times = time_grid(system)
    blk = sample_block(case, system, times, sample_rngs(args.seed, 1))
    track = next(b for b in blk.blocks if hasattr(b, "wheel_inputs"))
    ground = next(b for b in blk.blocks if hasattr(b, "ground_inputs"))
    ds = simulate(case, track=track, ground=ground, self_weight=True, system=system, times=times)
    t = ds["time"].values
    fig = Figure(figsize=(10, 9), layout="constrained")
    axes = fig.subplots(3, 2)
    panels = [
        ("bridge_lateral_acceleration", "span", 6, "span 6 midpoint lateral acc. (m s$^{-2}$)"),
        ("bridge_vertical_displacement", "span", 6, "span 6 midpoint vertical disp. (m)"),
        ("car_lateral_acceleration", "car", 1, "car 1 lateral acc. (m s$^{-2}$)"),
        ("car_vertical_acceleration", "car", 1, "car 1 vertical acc. (m s$^{-2}$)"),
        ("wheel_lateral_force", "wheelset", 1, "wheelset 1 lateral force (N)"),
        ("wheel_left_load", "wheelset", 1, "wheelset 1 left wheel load (N)"),
    ]
    for ax, (v, dim, el, lab) in zip(axes.ravel(), panels, strict=True):
        y = ds[v].sel({dim: el}).isel(run=0).values
        ax.plot(t, y, lw=0.8)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
        print(f"{v:30s} {dim} {el}: min {y.min(): .4g}  max {y.max(): .4g}")
    fig.suptitle(f"paper case, one sample (seed {args.seed}): seismic VI + FRA 6 + weight")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out.with_suffix(".png"), dpi=120)
    finite = all(np.all(np.isfinite(ds[v].values)) for v in ds.data_vars)
    print("all outputs finite:", finite)
    return 0 if finite else 1


if __name__ == "__main__":
    sys.exit(main())

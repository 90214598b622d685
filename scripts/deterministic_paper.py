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

import vbipem
from vbipem.config import parse_set_option


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--out", default="docs/figures/deterministic_paper")
    args = ap.parse_args(argv)
    case = vbipem.load_case("paper")
    if args.sets:
        case = case.with_overrides(dict(parse_set_option(s) for s in args.sets))
    # the first sample of an MCM run with this seed, both sources, with the train's weight
    ds = vbipem.simulate_sample(case, seed=args.seed, self_weight=True)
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
        y = ds[v].sel({dim: el}).values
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

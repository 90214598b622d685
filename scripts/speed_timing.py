"""Wall time of the paper-case speed study: process pool against sequential (docs/performance.md).

    python scripts/speed_timing.py --pool DIR --sequential DIR [--pool-wall-s S ...]

``--pool`` is the folder of ``vbipem sweep --vary train.speed_kmh=110:420:10 --scheduler
pool:2``; ``--sequential`` a folder of the same sweep (a subset of the speeds) run with
``--scheduler inprocess`` on an otherwise idle machine. Every result file records its own
``wall_time_s`` (the point's build and integration, as the worker saw it) and its number of
time steps, so:

- each speed's sequential time is fitted by t = a + b · n_steps on the measured subset (the
  cost of a point is its build plus a fixed cost per step; the steps ∝ 1 / speed), and the
  fit summed over all the pool's speeds gives the sequential wall time of the whole study;
- ``--pool-wall-s`` are the measured wall times of the pool invocation(s) (a killed and
  resumed sweep has several; their sum is the pool's wall time for the points they made);
- the parallel efficiency is sequential / (2 × pool).

Prints a Markdown table and writes ``--json`` if given.
"""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from pathlib import Path

import numpy as np
import xarray as xr


def _points(folder: Path) -> dict[float, tuple[int, float]]:
    """speed (km/h) → (integrated steps, wall_time_s) for every result file in ``folder``."""
    out: dict[float, tuple[int, float]] = {}
    for f in folder.glob("speed_kmh=*.nc"):
        with xr.open_dataset(f) as ds:
            analysis = tomllib.loads(ds.attrs["case_toml"]).get("analysis", {})
            run_in = round(float(analysis.get("run_in_s", 0.0)) / float(ds.attrs["dt_s"]))
            n = ds.sizes["time"] - 1 + run_in
            out[float(ds.attrs["speed_kmh"])] = (n, float(ds.attrs["wall_time_s"]))
    return dict(sorted(out.items()))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pool", type=Path, required=True)
    p.add_argument("--sequential", type=Path, required=True)
    p.add_argument("--pool-wall-s", type=float, nargs="+", required=True)
    p.add_argument("--json", type=Path)
    a = p.parse_args(argv)
    pool = _points(a.pool)
    seq = _points(a.sequential)
    if len(seq) < 2:
        p.error(f"--sequential {a.sequential}: needs at least 2 result files, found {len(seq)}")
    n_s = np.array([v[0] for v in seq.values()], float)
    t_s = np.array([v[1] for v in seq.values()], float)
    b, c = np.polyfit(n_s, t_s, 1)
    resid = t_s - (c + b * n_s)
    n_all = np.array([v[0] for v in pool.values()], float)
    t_seq_all = float(np.sum(c + b * n_all))
    t_pool = float(sum(a.pool_wall_s))
    speed_up = t_seq_all / t_pool
    eff = speed_up / 2.0
    rows = []
    print("| speed (km/h) | steps | pool worker (s) | sequential (s) | pool / sequential |")
    print("|---|---|---|---|---|")
    for v, (n, tp) in pool.items():
        ts = seq.get(v, (n, float("nan")))[1]
        rows.append({"speed_kmh": v, "steps": n, "pool_s": tp, "sequential_s": ts})
        ratio = f"{tp / ts:.2f}" if np.isfinite(ts) else ""
        ts_txt = f"{ts:.0f}" if np.isfinite(ts) else ""
        if np.isfinite(ts) or v in (min(pool), max(pool)):
            print(f"| {v:g} | {n} | {tp:.0f} | {ts_txt} | {ratio} |")
    summary = {
        "n_points": len(pool),
        "fit_s": {"per_point": c, "per_step": b, "max_abs_residual": float(np.abs(resid).max())},
        "sequential_s_fitted": t_seq_all,
        "pool_worker_sum_s": float(sum(v[1] for v in pool.values())),
        "pool_wall_s": t_pool,
        "speed_up": speed_up,
        "efficiency": eff,
        "points": rows,
    }
    print()
    print(
        f"fit on {len(seq)} sequential points: t = {c:.1f} s + {b * 1e3:.2f} ms × steps "
        f"(largest residual {np.abs(resid).max():.1f} s)"
    )
    print(
        f"{len(pool)} points: sequential {t_seq_all / 3600:.2f} h (fitted), pool "
        f"{t_pool / 3600:.2f} h (measured), speed-up {speed_up:.2f}, "
        f"efficiency {eff:.2f}"
    )
    if a.json:
        a.json.write_text(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

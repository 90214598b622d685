"""Cost of one PEM run against the number of spans, at the default modal band: wall time,
build, time per step and peak memory, each span count in its own process, one after the
other, with the dry-run's estimate of the same case beside it.

    python benchmarks/bench_viaduct.py [--spans 10 30] [--json benchmarks/out/viaduct.json]
                                       [--set key=value ...]

The case: the paper preset with a two-car train (motor, trailer), both sources, a seismic
wave at V_app = 500 m/s, the analysis window t = 0 … 1 s with no run-in, 100 frequencies per
source, one worker, and the default basis (every bridge mode below 124 Hz, D-260). Fitted:
time ∝ spans^p and memory ∝ spans^p between the first and the last span count.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from pathlib import Path

BASE = [
    'train.cars=["motor","trailer"]',
    'analysis.sources=["seismic","track"]',
    "seismic.v_app_m_s=500.0",
    "analysis.t_end_s=1.0",
    "analysis.run_in_s=0.0",
    "analysis.n_frequencies=100",
    "analysis.workers=1",
]

CHILD = """
import json, resource, sys, time
import vbipem
from vbipem.config import load_case, parse_set_option
from vbipem.solvers.sizing.run_estimate import estimate_run
case = load_case("paper").with_overrides(dict(parse_set_option(s) for s in sys.argv[1:]))
t0 = time.perf_counter()
est = estimate_run(case)
t_est = time.perf_counter() - t0
t0 = time.perf_counter()
ds = vbipem.run_pem(case)
wall = time.perf_counter() - t0
steps = ds.sizes["time"] - 1
build = float(ds.attrs["build_time_s"])
print(json.dumps({
    "wall_s": wall, "build_s": build, "steps": steps,
    "step_s": (float(ds.attrs["wall_time_s"]) - build) / max(steps, 1),
    "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    "n_modes": int(ds.attrs["n_modes"]), "n_columns": int(ds.attrs["n_columns"]),
    "estimate": est.as_dict(), "estimate_s": t_est,
}))
"""


def run_one(n: int, extra: list[str]) -> dict[str, object]:
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    args = [*BASE, f"bridge.n_spans={n}", *extra]
    out = subprocess.run(
        [sys.executable, "-c", CHILD, *args], capture_output=True, text=True, env=env, check=True
    )
    row: dict[str, object] = json.loads(out.stdout.strip().splitlines()[-1])
    row["spans"] = n
    return row


def exponent(rows: list[dict[str, object]], key: str) -> float:
    a, b = rows[0], rows[-1]
    return math.log(float(b[key]) / float(a[key])) / math.log(int(b["spans"]) / int(a["spans"]))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--spans", type=int, nargs="+", default=[10, 30])
    p.add_argument("--set", dest="extra", action="append", default=[])
    p.add_argument("--json", type=Path)
    args = p.parse_args()
    print(f"load before: {os.getloadavg()[0]:.2f}")
    rows = []
    for n in args.spans:
        row = run_one(n, args.extra)
        rows.append(row)
        est = row["estimate"]
        assert isinstance(est, dict)
        print(
            f"{n:4d} spans: {row['n_modes']} modes, {row['n_columns']} columns, "
            f"{row['steps']} steps: wall {row['wall_s']:.1f} s (build {row['build_s']:.1f} s, "
            f"{1e3 * float(row['step_s']):.1f} ms/step), peak {row['peak_rss_mib']:.0f} MiB; "
            f"estimated {est['total_s']:.1f} s (build {est['build_s']:.1f} s, "
            f"{1e3 * est['step_s']:.1f} ms/step), {est['memory_bytes'] / 2**20:.0f} MiB, "
            f"in {row['estimate_s']:.1f} s",
            flush=True,
        )
    print(f"load after: {os.getloadavg()[0]:.2f}")
    if len(rows) > 1:
        for key in ("wall_s", "build_s", "step_s", "peak_rss_mib"):
            print(f"{key} ∝ spans^{exponent(rows, key):.2f}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()

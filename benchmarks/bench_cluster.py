"""One case's PEM columns on one process, on two forked workers (sharing the per-step
operator) and on a local Dask cluster of two single-thread worker processes
(``analysis.scheduler``, each worker its own per-step operators), one after the other; and the
cost of shipping the built system to a worker against building it there.

    python benchmarks/bench_cluster.py [--spans 10] [--json benchmarks/out/cluster.json]

The case is bench_viaduct.py's (two cars, both sources, V_app = 500 m/s, 1 s, no run-in,
100 frequencies per source). Efficiency = T(1) / (2 T(2)) of the whole run and of its time
stepping (the build runs in the calling process either way).
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import time
from pathlib import Path

from bench_viaduct import BASE

import vbipem
from vbipem.config import parse_set_option


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--spans", type=int, default=10)
    p.add_argument("--json", type=Path)
    args = p.parse_args()
    from distributed import LocalCluster

    from vbipem.solvers.columns.dask_columns import close_all, shippable
    from vbipem.solvers.integration.modal_trapezoid import prepared_system as build_system

    case = vbipem.load_case("paper").with_overrides(
        dict(parse_set_option(s) for s in [*BASE, f"bridge.n_spans={args.spans}"])
    )
    print(f"load before: {os.getloadavg()[0]:.2f}", flush=True)
    rows: dict[str, dict[str, float]] = {}
    t0 = time.perf_counter()
    system = build_system(case)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    blob = pickle.dumps(shippable(system), protocol=pickle.HIGHEST_PROTOCOL)
    t_pickle = time.perf_counter() - t0
    rows["ship"] = {"build_s": t_build, "pickle_s": t_pickle, "pickle_mib": len(blob) / 2**20}
    print(f"system: built in {t_build:.1f} s; pickled {len(blob) / 2**20:.1f} MiB in "
          f"{t_pickle:.2f} s", flush=True)  # fmt: skip
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        runs = {
            "one process": {"analysis.workers": 1},
            "two forked workers": {"analysis.workers": 2},
            "Dask, two workers": {"analysis.scheduler": f"dask:{cluster.scheduler_address}"},
        }
        for name, over in runs.items():
            ds = vbipem.run_pem(case.with_overrides(over))
            wall, build = float(ds.attrs["wall_time_s"]), float(ds.attrs["build_time_s"])
            rows[name] = {"wall_s": wall, "build_s": build, "steps_s": wall - build}
            print(f"{name}: wall {wall:.1f} s (build {build:.1f} s, steps {wall - build:.1f} s)",
                  flush=True)  # fmt: skip
        close_all()
    one = rows["one process"]
    for name in ("two forked workers", "Dask, two workers"):
        r = rows[name]
        r["efficiency"] = one["wall_s"] / (2 * r["wall_s"])
        r["steps_efficiency"] = one["steps_s"] / (2 * r["steps_s"])
        print(f"{name}: efficiency {r['efficiency']:.2f} whole, {r['steps_efficiency']:.2f} "
              "time stepping")  # fmt: skip
    print(f"load after: {os.getloadavg()[0]:.2f}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()

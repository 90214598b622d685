"""Automatic frequency selection against fixed grids (validation.md "Frequencies chosen to a
tolerance"): for one case, the ``auto`` run and fixed-grid runs on the same model, the
largest SD difference of every output in the selection's norm, the columns and wall times.

    python scripts/frequency_selection.py --bridge-alone --spans 10 --v-app 100 \
        --fixed 200 1600 --json results/frequency_selection/b10_v100.json
    python scripts/frequency_selection.py --speed 210 --fixed 200 800 --json ...

With ``--bridge-alone`` the case is the paper bridge without a train (100 modes, seismic
source); otherwise the paper case with both sources. ``--reference`` (default: the largest
``--fixed``) is the grid the others are compared with.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path
from typing import Any

import vbipem
from vbipem.compare import differences
from vbipem.solvers.sizing.auto_frequencies import NEGLIGIBLE


def difference(ds: Any, ref: Any) -> dict[str, float]:
    """Per output: max over time and element of |σ − σ_ref| / max_t σ_ref over the elements
    the norm of analysis.frequency_tolerance counts (vbipem.compare.differences)."""
    return {d.variable: d.max_rel for d in differences(ds, ref, negligible=NEGLIGIBLE)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--bridge-alone", action="store_true")
    ap.add_argument("--spans", type=int, default=10)
    ap.add_argument("--v-app", type=float, default=float("inf"))
    ap.add_argument("--speed", type=float, default=210.0)
    ap.add_argument("--fixed", type=int, nargs="*", default=[200])
    ap.add_argument("--reference", type=int, default=None)
    ap.add_argument("--tolerance", type=float, default=0.01)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--json", default=None)
    ap.add_argument("--keep", default=None, help="folder for every run's netCDF result (<grid>.nc)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    logging.getLogger("vbipem.solvers.columns.accumulate").setLevel(logging.WARNING)
    over: dict[str, Any] = {
        "seismic.v_app_m_s": args.v_app,
        "bridge.n_spans": args.spans,
        "analysis.frequency_tolerance": args.tolerance,
    }
    if args.bridge_alone:
        over.update({"train.cars": [], "analysis.n_modes": 100, "analysis.sources": ["seismic"]})
    else:
        over["train.speed_kmh"] = args.speed
    for s in args.sets:
        key, value = s.split("=", 1)
        over[key] = json.loads(value)
    base = vbipem.load_case("paper").with_overrides(over)
    model = vbipem.build_model(base)
    runs: dict[str, Any] = {}
    rows: dict[str, dict[str, Any]] = {}
    for n in ["auto", *args.fixed]:
        t0 = time.perf_counter()
        ds = model.run_pem(base.with_overrides({"analysis.n_frequencies": n}), progress=False)
        wall = time.perf_counter() - t0
        runs[str(n)] = ds
        if args.keep:
            from vbipem.io import write_dataset

            Path(args.keep).mkdir(parents=True, exist_ok=True)
            write_dataset(ds, Path(args.keep) / f"{n}.nc", overwrite=True)
        row: dict[str, Any] = {"wall_s": round(wall, 1), "columns": int(ds.attrs["n_columns"])}
        for k, v in ds.attrs.items():
            if k.startswith(("n_frequencies_", "frequency_")) or k == "columns_per_pass":
                row[k] = v.tolist() if hasattr(v, "tolist") else v
        rows[str(n)] = row
        print(json.dumps({str(n): row}), flush=True)
    ref_n = str(args.reference if args.reference is not None else max(args.fixed))
    for n, ds in runs.items():
        if n != ref_n:
            rows[n]["difference_to_" + ref_n] = difference(ds, runs[ref_n])
            worst = max(rows[n]["difference_to_" + ref_n].values())
            rows[n]["worst_difference"] = worst
            print(f"{n}: worst difference to {ref_n}: {worst:.4f}", flush=True)
    result = {"case": over, "reference": ref_n, "runs": rows}
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

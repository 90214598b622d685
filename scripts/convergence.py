"""Convergence of the paper case's PEM outputs with the frequency grid, the time step and
the number of modes (issue: PEM engine). Each study varies one setting around a base and
reports the max-over-time SD of a bridge, a car and a wheelset output.

    python scripts/convergence.py --study freq|dt|modes [--values ...] [--set k=v ...]
                                  [--json results/convergence_<study>.json]
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path

from vbipem.config import load_case, parse_set_option
from vbipem.coupling.system import build_system
from vbipem.solvers.pem import run_pem

KEYS = {"freq": "analysis.n_frequencies", "dt": "analysis.dt_s", "modes": "analysis.n_modes"}
DEFAULTS = {"freq": [50, 100, 200, 400], "dt": [0.004, 0.002, 0.001], "modes": [150, 300, 500, 800]}
OUT = [
    ("bridge_lateral_acceleration", {"span": 6}),
    ("bridge_vertical_acceleration", {"span": 6}),
    ("bridge_lateral_displacement", {"span": 6}),
    ("car_lateral_acceleration", {"car": 5}),
    ("car_vertical_acceleration", {"car": 5}),
    ("wheel_lateral_force", {"wheelset": 18}),
    ("wheel_vertical_force", {"wheelset": 18}),
    ("offload_factor", {"wheelset": 18}),
]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--study", required=True, choices=sorted(KEYS))
    ap.add_argument("--values", nargs="+", type=float)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    base = load_case("paper")
    if args.sets:
        base = base.with_overrides(dict(parse_set_option(s) for s in args.sets))
    key = KEYS[args.study]
    values = args.values or DEFAULTS[args.study]
    rows = []
    system = None
    for val in values:
        v = int(val) if args.study != "dt" else float(val)
        case = base.with_overrides({key: v})
        if args.study != "modes" and system is not None:
            sys_ = system
        else:
            sys_ = build_system(case)
            system = sys_
        t0 = time.perf_counter()
        ds = run_pem(case, system=sys_)
        row = {key: v, "wall_s": time.perf_counter() - t0}
        for name, sel in OUT:
            row[f"{name}{next(iter(sel.values()))}"] = float(ds[name].sel(sel).max())
        rows.append(row)
        print(json.dumps(row), flush=True)
    out = Path(args.json or f"results/convergence_{args.study}.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"base": base.to_toml(), "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

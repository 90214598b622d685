"""Convergence of the paper case's PEM outputs with the frequency grid, the time step, the
number of modes, the run-in length and the girder mesh (docs/validation.md). Each study
varies one setting around a base and reports the max-over-time SD of a bridge, a car and a
wheelset output (the element, or the last one in a reduced case) and the worst over all
elements.

    python scripts/convergence.py --study freq|dt|modes|runin|mesh [--values ...] [--set k=v ...]
                                  [--json results/convergence_<study>.json]
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path

import vbipem
from vbipem.config import parse_set_option

KEYS = {
    "freq": "analysis.n_frequencies",
    "dt": "analysis.dt_s",
    "modes": "analysis.n_modes",
    "runin": "analysis.run_in_s",
    "mesh": "bridge.elements_per_span",
}
DEFAULTS = {
    "freq": [50, 100, 200, 400],
    "dt": [0.004, 0.002, 0.001],
    "modes": [150, 300, 500, 800],
    "runin": [0.0, 0.5, 1.0, 2.0, 3.0, 4.0],
    "mesh": [8, 16, 24, 40],
}
# studies whose value changes the structure or the train's approach: rebuild the system
REBUILD = {"modes", "runin", "mesh"}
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
    ap.add_argument(
        "--after", type=float, default=0.0, help="also report the max over t >= AFTER (s)"
    )
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    base = vbipem.load_case("paper")
    if args.sets:
        base = base.with_overrides(dict(parse_set_option(s) for s in args.sets))
    key = KEYS[args.study]
    values = args.values or DEFAULTS[args.study]
    rows = []
    model = None
    for val in values:
        v = float(val) if args.study in ("dt", "runin") else int(val)
        case = base.with_overrides({key: v})
        if args.study in REBUILD or model is None:
            model = vbipem.build_model(case)
        t0 = time.perf_counter()
        ds = model.run_pem(case)
        row = {key: v, "wall_s": time.perf_counter() - t0}
        sizes = {"span": ds.sizes["span"], "car": ds.sizes["car"], "wheelset": ds.sizes["wheelset"]}
        late = ds.time >= args.after
        for name, sel in OUT:
            dim, el = next(iter(sel.items()))
            el = min(el, sizes[dim])
            da = ds[name].sel({dim: el})
            row[f"{name}{el}"] = float(da.max())
            if args.after > 0:
                row[f"{name}{el}_after"] = float(da.where(late).max())
            # the worst element of the output (max over time and elements)
            row[f"{name}_all"] = float(ds[name].max())
        rows.append(row)
        print(json.dumps(row), flush=True)
    out = Path(args.json or f"results/convergence_{args.study}.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"base": base.to_toml(), "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

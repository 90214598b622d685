"""The paper case by PEM on the default residual rail, and with two residual vectors per
wheelset DOF, against the paper's method (modal rail, 500 modes, 8 girder elements per span),
measured in one sitting: wall time and peak memory of each, one process per run, one after
the other.

    python benchmarks/bench_rail.py [--workers 2] [--repeat 1] [--own-operator]
                                    [--json benchmarks/out/rail.json]

The ratio of the wall times is the figure; the machine's load (1-minute average) is printed
before and after. With ``--own-operator`` the residual rail runs also with every worker
computing each step's operator itself (the forked workers share it by default).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

from vbipem.config import PAPER_METHOD

PAPER = "paper method (modal rail, 500 modes, 8 el/span)"
DEFAULT = "default (residual rail)"
ORDER2 = "residual rail, two residual vectors per wheelset DOF"
#: name: (share the per-step operator between the workers, case settings)
VARIANTS = {
    PAPER: (True, [f"{key}={json.dumps(value)}" for key, value in PAPER_METHOD.items()]),
    DEFAULT: (True, []),
    ORDER2: (True, ["analysis.residual_order=2"]),
}
#: with --own-operator: the residual rail's workers each computing every step's operator
OWN = {
    DEFAULT + ", each worker its own operator": (False, []),
    ORDER2 + ", each worker its own operator": (False, ["analysis.residual_order=2"]),
}

CHILD = """
import json, resource, sys, time
import vbipem
from vbipem.config import load_case, parse_set_option
from vbipem.solvers import accumulate
accumulate.SHARE_OPERATOR = sys.argv[2] == "share"
case = load_case("paper").with_overrides(
    dict(parse_set_option(s) for s in sys.argv[3:]) | {"analysis.workers": int(sys.argv[1])}
)
t0 = time.perf_counter()
ds = vbipem.run_pem(case)
wall = time.perf_counter() - t0
peak = max(resource.getrusage(r).ru_maxrss for r in (resource.RUSAGE_SELF,
                                                      resource.RUSAGE_CHILDREN))
print(json.dumps({"wall_s": wall, "peak_mib": peak / 1024, "n_modes": ds.attrs["n_modes"],
                  "n_columns": ds.attrs.get("n_columns")}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--json", type=Path, default=Path("benchmarks/out/rail.json"))
    ap.add_argument(
        "--own-operator",
        action="store_true",
        help="also the residual rail with every worker computing its own per-step operator",
    )
    args = ap.parse_args()
    out: dict[str, object] = {"load_before": os.getloadavg()[0]}
    variants = VARIANTS | (OWN if args.own_operator else {})
    for name, (share, sets) in variants.items():
        runs = []
        for _ in range(args.repeat):
            flag = "share" if share else "own"
            cmd = [sys.executable, "-c", CHILD, str(args.workers), flag, *sets]
            res = subprocess.run(cmd, check=True, capture_output=True, text=True)
            runs.append(json.loads(res.stdout.strip().splitlines()[-1]))
        out[name] = runs
        print(name, runs, flush=True)
    out["load_after"] = os.getloadavg()[0]
    walls = {n: min(r["wall_s"] for r in out[n]) for n in variants}  # type: ignore[attr-defined]
    for n in variants:
        if n != PAPER:
            out[f"ratio {n} / paper method"] = ratio = walls[n] / walls[PAPER]
            print(f"wall time ratio {n} / paper method: {ratio:.2f}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

"""The paper case by PEM on the default residual rail, and with two residual vectors per
wheelset DOF, against the paper's method (modal rail, 500 modes, 8 girder elements per span),
measured in one invocation: wall time and peak memory of each, one process per run, one after
the other.

    python benchmarks/bench_rail.py [--workers 2] [--repeat 1] [--own-operator]
                                    [--json benchmarks/out/rail.json]

The ratio of the wall times is the figure; the machine's load (1-minute average) is printed
before and after. With ``--own-operator`` the residual rail runs also with every worker
computing each step's operator itself (the forked workers share it by default); with
``--still`` the default also without the terms of the residual shapes' motion (D-47);
``--only NAME ...`` runs the paper method and the variants whose names contain a NAME.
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
#: name: (how the child runs: "share" the per-step operator between the workers, "own"
#: each worker its own, "share-still" without the shapes' motion; case settings)
VARIANTS = {
    PAPER: ("share", [f"{key}={json.dumps(value)}" for key, value in PAPER_METHOD.items()]),
    DEFAULT: ("share", []),
    ORDER2: ("share", ["analysis.residual_order=2"]),
}
#: with --own-operator: the residual rail's workers each computing every step's operator
OWN = {
    DEFAULT + ", each worker its own operator": ("own", []),
    ORDER2 + ", each worker its own operator": ("own", ["analysis.residual_order=2"]),
}
#: with --still: the default without the terms of the residual shapes' motion (D-47)
STILL = {DEFAULT + ", without the shapes' motion": ("share-still", [])}

CHILD = """
import json, resource, sys, time
import vbipem
from vbipem.config import load_case, parse_set_option
from vbipem.solvers.columns import accumulate
accumulate.SHARE_OPERATOR = sys.argv[2].startswith("share")
if sys.argv[2].endswith("still"):  # the residual shapes' motion (D-47) left out
    import functools
    from vbipem.coupling import residual_coordinates as residual
    residual.structure_blocks = functools.partial(residual.structure_blocks, convective=False)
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
    ap.add_argument(
        "--still", action="store_true", help="also the default without the shapes' motion"
    )
    ap.add_argument("--only", nargs="+", default=None, help="variant names to run (substrings)")
    args = ap.parse_args()
    out: dict[str, object] = {"load_before": os.getloadavg()[0]}
    variants = VARIANTS | (OWN if args.own_operator else {}) | (STILL if args.still else {})
    if args.only:
        keep = [n for n in variants if n == PAPER or any(o in n for o in args.only)]
        variants = {n: variants[n] for n in keep}
    for name, (flag, sets) in variants.items():
        runs = []
        for _ in range(args.repeat):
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

"""The time stepper's per-step cost, measured against another checkout of the package in the
same run: the two are run alternately, each in its own subprocess, so that both see the same
machine load.

    python benchmarks/bench_stepper.py --other cc0e90c [--this HEAD] [--rounds 3]
        [--set key=value ...] [--json benchmarks/out/stepper.json]

``--other`` and ``--this`` are commits (each checked out as a temporary git worktree, so
that editing the working tree during the run changes neither) or paths of ``src``
directories; without ``--this`` the measured side is the ``src`` of the checkout this script
belongs to. Every round runs the case on the modal rail and on the residual rail
(``analysis.rail_model``) in each checkout, one process each; the cost per step is the wall
time between the first and the last progress tick of the time window divided by the steps
between them (the build, the blocks and the result dataset left out), and the wall time of
the whole run (the build included); each side's best over the rounds is reported with the
ratios (this checkout / the other). The case is the paper case reduced to four spans and two
cars with a fixed grid of 100 frequencies per source, on one worker: paper-like operator
sizes in a run of a minute.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from _report import report

HERE = Path(__file__).resolve().parents[1]

#: the reduced paper-like case (overrides of the "paper" preset)
CASE: dict[str, Any] = {
    "bridge.n_spans": 4,
    "train.cars": ["motor", "trailer"],
    "analysis.n_frequencies": 100,
    "analysis.run_in_s": 0.0,
    "analysis.workers": 1,
}
RAILS = ("modal", "residual")

#: what one subprocess runs: a PEM run of the case, timed by its progress ticks
CHILD = r"""
import json, sys, time, warnings
warnings.simplefilter("ignore")
from vbipem import api
from vbipem.config import load_case
over = json.loads(sys.argv[1])
case = load_case("paper").with_overrides(over)
ticks = []
def progress(k, total):
    ticks.append((time.perf_counter(), k))
t0 = time.perf_counter()
api.run_pem(case, progress=progress)
wall = time.perf_counter() - t0
(ta, ka), (tb, kb) = ticks[0], ticks[-1]
print(json.dumps({"per_step_s": (tb - ta) / max(kb - ka, 1), "steps": kb, "wall_s": wall}))
"""


def _checkout(ref: str, tmp: Path, name: str, made: list[Path]) -> Path:
    """The ``src`` directory of ``ref``: a path as it is, a commit as a worktree (added to
    ``made``)."""
    if Path(ref, "vbipem").is_dir():
        return Path(ref).resolve()
    wt = tmp / name
    subprocess.run(
        ["git", "worktree", "add", "--detach", str(wt), ref],
        cwd=HERE,
        check=True,
        capture_output=True,
    )
    made.append(wt)
    return wt / "src"


def _run(src: Path, over: dict[str, Any]) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=str(src), MPLBACKEND="Agg")
    for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        env[v] = "1"
    out = subprocess.run(
        [sys.executable, "-c", CHILD, json.dumps(over)],
        env=env,
        check=True,
        capture_output=True,
        text=True,
    )
    return dict(json.loads(out.stdout.strip().splitlines()[-1]))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--other", required=True, help="a commit or the path of a src directory")
    ap.add_argument("--this", default=None, help="a commit or the path of a src directory")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--set", action="append", default=[], help="key=json value")
    ap.add_argument("--json", default="benchmarks/out/stepper.json")
    args = ap.parse_args(argv)
    over = dict(CASE)
    for kv in args.set:
        key, value = kv.split("=", 1)
        over[key] = json.loads(value)
    made: list[Path] = []
    with tempfile.TemporaryDirectory() as tmp:
        best: dict[str, float] = {}
        try:
            other = _checkout(args.other, Path(tmp), "other", made)
            this = (
                HERE / "src" if args.this is None else _checkout(args.this, Path(tmp), "this", made)
            )
            for r in range(args.rounds):
                for rail in RAILS:
                    case = {**over, "analysis.rail_model": rail}
                    for side, src in (("other", other), ("this", this)):
                        res = _run(src, case)
                        key = f"{rail}_{side}_per_step_s"
                        best[key] = min(best.get(key, float("inf")), res["per_step_s"])
                        wkey = f"{rail}_{side}_wall_s"
                        best[wkey] = min(best.get(wkey, float("inf")), res["wall_s"])
                        best[f"{rail}_steps"] = res["steps"]
                        print(
                            f"round {r + 1} {rail:8s} {side:5s} {res['per_step_s']:.5f} s/step,"
                            f" {res['wall_s']:.1f} s in all"
                        )
        finally:
            for wt in made:
                subprocess.run(
                    ["git", "worktree", "remove", "--force", str(wt)], cwd=HERE, capture_output=True
                )
    res: dict[str, Any] = {"other": args.other, "this": args.this or "src", "case": over, **best}
    for rail in RAILS:
        res[f"{rail}_ratio"] = best[f"{rail}_this_per_step_s"] / best[f"{rail}_other_per_step_s"]
        res[f"{rail}_wall_ratio"] = best[f"{rail}_this_wall_s"] / best[f"{rail}_other_wall_s"]
    report(res, args.json)


if __name__ == "__main__":
    main()

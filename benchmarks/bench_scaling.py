"""Scaling of a PEM run: wall time against frequencies, time steps, modes, cars and spans,
with fitted exponents (time ∝ parameter^p), measured in one process.

    python benchmarks/bench_scaling.py [--json benchmarks/out/scaling.json] [--quick]

A reduced paper case (3 spans, 2 cars, 150 modes, 50 frequencies per source, both sources,
0.5 s) is the base; one parameter varies at a time. The integration alone is timed for
frequencies and steps (system built once); modes, cars and spans include the build, which
is also reported. Expected: frequencies ≈ 1 (columns), steps 1, modes ≈ 2 (n² per column)
until the n³ inverse dominates, cars ≈ 1–2 (more wheelsets and more vehicle DOFs), spans
through the modes and the steps.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import vbipem

CARS = ["motor", "trailer", "motor", "motor", "trailer", "motor"]


def base_case(quick: bool) -> Any:
    return vbipem.load_case("paper").with_overrides(
        {
            "bridge.n_spans": 3,
            "train.cars": CARS[:2],
            "analysis.n_modes": 100 if quick else 150,
            "analysis.n_frequencies": 25 if quick else 50,
            "analysis.t_end_s": 0.25 if quick else 0.5,
            # the integrator on the window itself: no run-in (it would add a fixed 1 s)
            "analysis.run_in_s": 0.0,
        }
    )


def timed(case: Any, model: Any = None) -> tuple[float, float]:
    t0 = time.perf_counter()
    model = model if model is not None else vbipem.build_model(case)
    t1 = time.perf_counter()
    model.run_pem(case, progress=False)
    return time.perf_counter() - t1, t1 - t0


def exponent(x: list[float], y: list[float]) -> float:
    p = np.polyfit(np.log(x), np.log(y), 1)
    return float(p[0])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", default="benchmarks/out/scaling.json")
    ap.add_argument("--quick", action="store_true", help="smaller base, for a smoke run")
    args = ap.parse_args(argv)
    base = base_case(args.quick)
    model = vbipem.build_model(base)
    nf0, te0 = base.analysis.n_frequencies, base.analysis.t_end_s
    studies: dict[str, tuple[str, list[Any], bool]] = {
        "frequencies": ("analysis.n_frequencies", [nf0 // 2, nf0, 2 * nf0, 4 * nf0], True),
        "steps": ("analysis.t_end_s", [te0 / 2, te0, 2 * te0], True),
        "modes": ("analysis.n_modes", [75, 150, 300, 450], False),
        "cars": ("train.cars", [CARS[:1], CARS[:2], CARS[:4], CARS[:6]], False),
        "spans": ("bridge.n_spans", [2, 3, 5], False),
    }
    timed(base, model)  # warm-up: imports, first-touch allocations, BLAS initialisation
    res: dict[str, Any] = {"base": base.to_toml(), "studies": {}}
    print(f"{'study':12s} {'value':>10s} {'run s':>8s} {'build s':>8s}")
    for name, (key, values, reuse) in studies.items():
        rows = []
        for v in values:
            case = base.with_overrides({key: v})
            run_s, build_s = timed(case, model if reuse else None)
            x = len(v) if isinstance(v, list) else float(v)
            if name == "steps":
                x = round(float(v) / case.analysis.dt_s)
            rows.append({"value": x, "run_s": run_s, "build_s": build_s})
            print(f"{name:12s} {x:10g} {run_s:8.2f} {build_s:8.2f}", flush=True)
        p = exponent([r["value"] for r in rows], [r["run_s"] for r in rows])
        res["studies"][name] = {"key": key, "rows": rows, "exponent": p}
        print(f"{name:12s} exponent {p:.2f}", flush=True)
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

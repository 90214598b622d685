"""MCM against PEM on the paper case, measured in one process: time per sample and step
against PEM's time per step, and the ratio of the MCM time needed for 1 % agreement.

    python benchmarks/bench_mcm.py [--samples 1000] [--t-end 0.3] [--set k=v ...] [--json ...]

Both run the same window (default the first 0.3 s of the paper case, both sources, default
settings; ``--set`` overrides, e.g. for a reduced smoke run) on one model built once
(``vbipem.build_model``). MCM at ``--samples`` (1,000: the paper's count, blocks of 250) gives
the time per sample-step; the full-case times are these per-step rates × 3,305 steps. The sample
count for 1 % comes from the measured N^-1/2 law of the paper verification
(docs/validation.md, `scripts/verify_pem_mcm.py`: max relative difference of the span-6
lateral acceleration SD 0.098 at N = 1,000, so N_1% = 1,000 · (0.098 / 0.01)²), a property
of the estimator, not of the machine.
"""

from __future__ import annotations

import argparse
import sys
import time

from _report import report

import vbipem
from vbipem.config import parse_set_option

#: max relative PEM–MCM difference of the span-6 lateral acceleration at N = 1,000
#: (validation.md, paper verification, seismic source)
DIFF_AT_1000 = 0.098
FULL_STEPS = 3305


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--t-end", type=float, default=0.3)
    ap.add_argument("--set", dest="sets", action="append", default=[], help="case override k=v")
    ap.add_argument("--json", default="benchmarks/out/mcm.json")
    args = ap.parse_args(argv)
    # the integrator on the window itself: no run-in (it would add a fixed 1 s to both)
    case = vbipem.load_case("paper").with_overrides(
        {"analysis.t_end_s": args.t_end, "analysis.run_in_s": 0.0}
    )
    if args.sets:
        case = case.with_overrides(dict(parse_set_option(s) for s in args.sets))
    model = vbipem.build_model(case)
    t0 = time.perf_counter()
    pem = model.run_pem(progress=False)
    t_pem = time.perf_counter() - t0
    n_steps = pem.sizes["time"] - 1
    t0 = time.perf_counter()
    model.run_mcm(samples=args.samples, seed=1, block_size=250, progress=False)
    t_mcm = time.perf_counter() - t0
    n_1pct = 1000.0 * (DIFF_AT_1000 / 0.01) ** 2
    pem_full = t_pem / n_steps * FULL_STEPS
    mcm_full = t_mcm / n_steps * FULL_STEPS
    res = {
        "window_steps": n_steps,
        "pem_s": t_pem,
        "mcm_s": t_mcm,
        "samples": args.samples,
        "pem_full_case_s_estimate": pem_full,
        "mcm_full_case_s_estimate": mcm_full,
        "mcm_s_per_sample_full_case": mcm_full / args.samples,
        "samples_for_1pct": n_1pct,
        "mcm_1pct_over_pem": mcm_full / args.samples * n_1pct / pem_full,
        "mcm_1000_over_pem": mcm_full / args.samples * 1000 / pem_full,
    }
    report(res, args.json, width=28)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""PEM on the paper case: wall time per phase, peak memory and the integrator's throughput
against the machine's dense matrix-multiply rate, measured in the same process.

    python benchmarks/bench_pem.py [--set key=value ...] [--json benchmarks/out/pem.json]
    python benchmarks/bench_pem.py --grids 200 auto:auto [--json benchmarks/out/grids.json]

Prints a table and writes JSON. Ratios are the point: absolute times on shared machines vary.
``--grids`` instead runs the case once per frequency setting (``N`` a fixed grid, ``rule``
the grid rule's fixed grid, ``auto`` the automatic selection, ``:W`` with W workers,
``:auto`` with ``analysis.workers = "auto"``; without it one worker) on one built model, one
after the other in this process, and reports per source the frequencies and columns, the
wall times and their ratios to the first setting, and the largest SD difference of every
output to it and to the last setting (put the finest there: ``200 400 auto`` gives both
fixed grids' differences to the selection).
"""

from __future__ import annotations

import argparse
import logging
import os
import resource
import sys
import time
from typing import Any

import numpy as np
from _report import report
from threadpoolctl import threadpool_info, threadpool_limits

import vbipem
from vbipem.compare import differences
from vbipem.config import parse_set_option
from vbipem.forked import resolve_workers
from vbipem.solvers.sizing.auto_frequencies import NEGLIGIBLE


def best_product_time(n: int, m: int, repeats: int, threads: int | None = 1) -> float:
    """Best time (s) of a real (n × n) @ (n × m) product in this process, on ``threads`` BLAS
    threads (1: what the integrator uses, vbipem.solvers.integration.newmark), after one warm-up."""
    rng = np.random.default_rng(0)
    a = rng.standard_normal((n, n))
    b = rng.standard_normal((n, m))
    with threadpool_limits(limits=threads, user_api="blas"):
        a @ b
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            a @ b
            best = min(best, time.perf_counter() - t0)
    return float(best)


def gemm_rate(n: int, m: int, repeats: int = 5, threads: int | None = 1) -> float:
    """Sustained flop rate (flop/s) of a real (n × n) @ (n × m) product."""
    return 2.0 * n * n * m / best_product_time(n, m, repeats, threads)


def matvec_time(n: int, repeats: int = 200) -> float:
    """Best time (s) of one real (n × n) matrix times one complex vector, alone (as two real
    columns, one BLAS thread): the dense product the machine needs for a single right-hand
    side when it is not batched with others."""
    return best_product_time(n, 2, repeats)


def step_flops(system: Any, n_real_cols: int) -> float:
    """Flops of one integrator step as implemented: the damping-free trapezoidal step of
    perfect contact (solvers.integration.modal_trapezoid: ModalTrapezoid, trapezoid_operator).

    Per step: the operator T (n + r + n_o) × (n + r) from the Woodbury and Schur pieces (the
    rank-r products −U_c Q and the vehicle Schur complement), r = 3 N_w contact rows. Per
    real column: T [b; Z] (one product: y, the contact forces and the bridge rows), the
    wheel-local rows [G; H] s_q and M_w W p_q, and the excitation [e; top] (sparse, ≈ 0).
    """
    n, nq, nv = system.n, system.n_q, system.n_v
    r = 3 * system.n_wheelsets
    m = n_real_cols
    no = 2 * system.case.bridge.n_spans
    operator = 2.0 * ((nq + r) * r * (n + r) + 3 * nv * nq * r + nv * nv * nq)
    apply = 2.0 * m * (n + r + no) * (n + r)
    rows = 2.0 * m * nq * (2 * r + nv)
    return operator + apply + rows


def sd_difference(ds: Any, ref: Any) -> dict[str, float]:
    """Per output: max over time and element of |σ − σ_ref| / max_t σ_ref over the elements
    the norm of analysis.frequency_tolerance counts (vbipem.compare.differences)."""
    return {d.variable: d.max_rel for d in differences(ds, ref, negligible=NEGLIGIBLE)}


def grids(case: Any, settings: list[str], json_path: str) -> int:
    """Wall time, columns and SDs of the case per frequency setting, all in one process."""
    t0 = time.perf_counter()
    model = vbipem.build_model(case)
    res: dict[str, Any] = {"case": case.name, "build_s": time.perf_counter() - t0}
    first: Any = None
    results: list[Any] = []
    for setting in settings:
        n, _, w = setting.partition(":")
        run = case.with_overrides(
            {
                "analysis.n_frequencies": n if n in ("auto", "rule") else int(n),
                "analysis.workers": w if w == "auto" else int(w or 1),
            }
        )
        t1 = time.perf_counter()
        ds = model.run_pem(run, progress=False)
        wall = time.perf_counter() - t1
        row: dict[str, Any] = {
            "pem_s": wall,
            "columns": int(ds.attrs["n_columns"]),
            "workers": int(ds.attrs["workers"]),
        }
        for k, v in ds.attrs.items():
            if k.startswith(("n_frequencies_", "frequency_")) or k == "columns_per_pass":
                row[k] = v.tolist() if hasattr(v, "tolist") else v
        if first is None:
            first = (ds, wall)
        else:
            row["pem_s_ratio_to_" + settings[0]] = wall / first[1]
            row["sd_difference_to_" + settings[0]] = sd_difference(ds, first[0])
        res[setting] = row
        results.append(ds)
        log_row = {k: v for k, v in row.items() if not k.startswith("sd_difference")}
        logging.getLogger("bench").info("%s: %s", setting, log_row)
    for setting, ds in zip(settings[:-1], results[:-1], strict=True):
        res[setting]["sd_difference_to_" + settings[-1]] = sd_difference(ds, results[-1])
    res["load_average"] = list(os.getloadavg())
    report(res, json_path, width=34)
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--case", default="paper")
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--json", default=None)
    ap.add_argument("--grids", nargs="*", default=None)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    case = vbipem.load_case(args.case)
    over = dict(parse_set_option(s) for s in args.sets)
    if over:
        case = case.with_overrides(over)
    if args.grids:
        return grids(case, args.grids, args.json or "benchmarks/out/grids.json")
    args.json = args.json or "benchmarks/out/pem.json"
    t0 = time.perf_counter()
    model = vbipem.build_model(case)
    t_build = time.perf_counter() - t0
    system = model.system
    size = model.pem_size()
    m_complex = size.columns
    # steps integrated: the output steps plus the run-in (analysis.run_in_s) where it is run
    n_out_steps = size.steps
    n_steps = n_out_steps + size.run_in_steps
    n = system.n
    # the product rate before and after the run: the best of both is the reference (a
    # slower phase of a shared machine during one of them must not flatter the ratio)
    rate_before = gemm_rate(n, 2 * m_complex)
    # the reference product is also timed along the run, every tenth of it, so that each
    # stretch of steps is compared with the product under the same machine conditions (the
    # machine is shared: its speed drifts within one run); the checks are left out of the
    # stretches' times. With forked workers the checks would compete with them: stretches
    # are then timed without checks.
    workers = resolve_workers(case.analysis.workers)
    checks = workers == 1
    rng = np.random.default_rng(1)
    ref_a, ref_b = rng.standard_normal((n, n)), rng.standard_normal((n, 2 * m_complex))
    ref_c = np.empty((n, 2 * m_complex))
    stretches: list[dict[str, float]] = []
    last: dict[str, float] = {}

    def ref_product() -> float:
        best = np.inf
        with threadpool_limits(limits=1, user_api="blas"):
            for _ in range(3):
                t0 = time.perf_counter()
                np.matmul(ref_a, ref_b, out=ref_c)
                best = min(best, time.perf_counter() - t0)
        return float(best)

    def progress(done: int, total: int) -> None:
        now = time.perf_counter()
        every = max(total // 10, 1)
        # a stretch ends every tenth of the run (forked workers report progress in jumps)
        if last and done < last["k"] + every and done != total:
            return
        ref = ref_product() if checks else np.nan
        if last:
            steps = done - last["k"]
            stretches.append(
                {
                    "steps": steps,
                    "s_per_step": (now - last["t"]) / steps,
                    "product_s": min(ref, last["ref"]),
                }
            )
        last.update(k=done, t=time.perf_counter(), ref=ref)

    t1 = time.perf_counter()
    ds = model.run_pem(progress=progress)
    t_pem = time.perf_counter() - t1
    # the output steps alone: the stretches between the reference checks (no run-in, set-up
    # or write-up, and not the checks themselves)
    n_str = sum(x["steps"] for x in stretches)
    step_out = sum(x["steps"] * x["s_per_step"] for x in stretches) / max(n_str, 1)
    # per stretch: the step time over that of the (n × n)(n × 2m) product, i.e. per complex
    # column the step over one n × n product with it
    str_ratios = [x["s_per_step"] / x["product_s"] for x in stretches] if checks else []
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    # forked workers (analysis.workers > 1): the largest child
    peak_child_mib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    rate_after = gemm_rate(n, 2 * m_complex)
    rate = max(rate_before, rate_after)
    rate_all = gemm_rate(n, 2 * m_complex, threads=None)
    flops_step = step_flops(system, 2 * m_complex)
    achieved = flops_step / step_out
    per_col_step = step_out / m_complex
    gemm_col_step = 2.0 * n * n * 2 / rate  # one real n×n product on the 2 real columns
    matvec_col = matvec_time(n)  # the same product for one complex vector on its own
    res = {
        "case": case.name,
        "n_structural_dofs": system.structure.n_free,
        "n_modes": system.n_q,
        "n_vehicle_dofs": system.n_v,
        "n_operator": n,
        "n_columns_complex": m_complex,
        "n_steps": n_out_steps,
        "n_steps_integrated": n_steps,
        "build_s": t_build,
        "pem_s": t_pem,
        "peak_rss_mib": peak_mib,
        "peak_rss_largest_worker_mib": peak_child_mib,
        "gemm_gflops_1_thread": rate / 1e9,
        "gemm_gflops_1_thread_before_after": [rate_before / 1e9, rate_after / 1e9],
        "gemm_gflops_all_threads": rate_all / 1e9,
        "s_per_step": t_pem / n_steps,
        "s_per_output_step": step_out,
        "workers": workers,
        "model_gflop_per_step": flops_step / 1e9,
        "model_gflops_achieved": achieved / 1e9,
        "roofline_fraction": achieved / rate,
        "s_per_step_per_complex_column": per_col_step,
        "ratio_to_one_gemm_per_column": per_col_step / gemm_col_step,
        "ratio_per_stretch_same_conditions": str_ratios,
        "ratio_per_stretch_median": float(np.median(str_ratios)) if str_ratios else None,
        "matvec_s_one_complex_vector": matvec_col,
        "ratio_to_one_matvec_per_column": per_col_step / matvec_col,
        "blas": [
            {k: i.get(k) for k in ("internal_api", "num_threads", "version")}
            for i in threadpool_info()
        ],
        "max_bridge_lateral_acc_sd": float(ds["bridge_lateral_acceleration"].max()),
    }
    report(res, args.json, width=34)
    return 0


if __name__ == "__main__":
    sys.exit(main())

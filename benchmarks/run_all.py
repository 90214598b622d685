"""All benchmarks, one command: a summary table and JSON files in benchmarks/out/.

    python benchmarks/run_all.py [--full] [--opensees]

Default (≈ 10 min on 2 cores): PEM paper case over 0.3 s with 1 and 2 workers (throughput,
roofline fraction, memory), scaling exponents (reduced case), the 32-point speed sweep on a
reduced case sequentially and on the process pool, MCM at 1,000 samples against PEM on the
same window (and the MCM/PEM time ratio at 1 % accuracy). ``--full``: the whole paper-case PEM
(≈ 8 min per worker setting) instead of 0.3 s. ``--opensees``: the one-history comparison
with OpenSeesPy (≈ 15 min). Each benchmark also runs on its own (see its docstring).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

OUT = Path("benchmarks/out")


def run(args: list[str]) -> None:
    print("$", " ".join(args), flush=True)
    subprocess.run([sys.executable, *args], check=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--opensees", action="store_true")
    a = ap.parse_args(argv)
    short = [] if a.full else ["--set", "analysis.t_end_s=0.3"]
    tag = "pem" if a.full else "pem_short"
    run(
        [
            "benchmarks/bench_pem.py",
            *short,
            "--set",
            "analysis.workers=1",
            "--json",
            str(OUT / f"{tag}.json"),
        ]
    )
    run(
        [
            "benchmarks/bench_pem.py",
            *short,
            "--set",
            "analysis.workers=2",
            "--json",
            str(OUT / f"{tag}_w2.json"),
        ]
    )
    run(["benchmarks/bench_scaling.py", "--json", str(OUT / "scaling.json")])
    run(["benchmarks/bench_sweep.py", "--json", str(OUT / "sweep.json")])
    run(["benchmarks/bench_mcm.py", "--json", str(OUT / "mcm.json")])
    if a.opensees:
        run(["benchmarks/bench_opensees.py"])
    p1 = json.loads((OUT / f"{tag}.json").read_text())
    p2 = json.loads((OUT / f"{tag}_w2.json").read_text())
    sc = json.loads((OUT / "scaling.json").read_text())
    sw = json.loads((OUT / "sweep.json").read_text())
    mc = json.loads((OUT / "mcm.json").read_text())
    rows = [
        ("PEM s/step, 1 worker", f"{p1['s_per_step']:.3f}"),
        ("PEM s/step, 2 workers", f"{p2['s_per_step']:.3f}"),
        ("2-worker speed-up", f"{p1['s_per_step'] / p2['s_per_step']:.2f}"),
        ("peak memory, 1 worker (MiB)", f"{p1['peak_rss_mib']:.0f}"),
        ("gemm GFLOP/s (1 thread)", f"{p1['gemm_gflops_1_thread']:.1f}"),
        ("roofline fraction (1 worker)", f"{p1['roofline_fraction']:.2f}"),
        ("time per step·column / one n×n product", f"{p1['ratio_to_one_gemm_per_column']:.1f}"),
        *[(f"exponent: {k}", f"{v['exponent']:.2f}") for k, v in sc["studies"].items()],
        (
            "sweep 32 points: sequential / pool (s)",
            f"{sw['sequential_s']:.1f} / {sw['pool_s']:.1f}",
        ),
        ("sweep parallel efficiency", f"{sw['parallel_efficiency']:.2f}"),
        ("MCM 1,000 samples / PEM (time)", f"{mc['mcm_1000_over_pem']:.1f}"),
        ("MCM at 1 % / PEM (time)", f"{mc['mcm_1pct_over_pem']:.0f}"),
    ]
    width = max(len(r[0]) for r in rows)
    for k, v in rows:
        print(f"{k:{width}s}  {v}")
    (OUT / "summary.json").write_text(json.dumps(dict(rows), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The paper's verification (§4.1) as a recipe: lateral seismic excitation, intensity VI,
PEM against MCM with several sample counts, on the same model and integrator.

    python scripts/verify_pem_mcm.py [--samples 50 1000] [--source seismic] [--set k=v ...]
                                     [--out results/verify]

Writes the PEM and MCM result files, the Fig. 3 analogue (SD curves of the lateral
acceleration and displacement at the 6th span midpoint, or the last span if fewer), a car
and a wheelset output, the max relative differences (text + JSON), and a log-log plot of the
PEM-MCM difference against N with the N^-1/2 reference slope.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

import vbipem
from vbipem.compare import differences
from vbipem.config import parse_set_option
from vbipem.io import write_dataset
from vbipem.plots import save

OUTPUTS = [
    ("bridge_lateral_acceleration", "span"),
    ("bridge_lateral_displacement", "span"),
    ("car_lateral_acceleration", "car"),
    ("wheel_lateral_force", "wheelset"),
]


def rel_diff(p, m, var, dim, el):
    """max over time |σ_MCM − σ_PEM| / max σ_PEM."""
    a = m[var].sel({dim: el}).values
    b = p[var].sel({dim: el}).values
    return float(np.max(np.abs(a - b)) / np.max(b))


def rms_diff(p, m, var, dim, el):
    """RMS over time of (σ_MCM − σ_PEM) / max σ_PEM: the whole curve's sampling error,
    which falls as N^-1/2 without the upward bias of a maximum over 3,000 noisy points."""
    a = m[var].sel({dim: el}).values
    b = p[var].sel({dim: el}).values
    return float(np.sqrt(np.mean((a - b) ** 2)) / np.max(b))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--samples", type=int, nargs="+", default=[50, 1000])
    ap.add_argument("--source", default="seismic", choices=["seismic", "track"])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--out", default="results/verify")
    ap.add_argument("--block", type=int, default=250, help="samples per integrator block")
    ap.add_argument(
        "--workers", type=int, default=1, help="forked processes sharing the MCM blocks"
    )
    ap.add_argument("--pem", help="reuse this PEM result file instead of running PEM")
    ap.add_argument(
        "--replot",
        action="store_true",
        help="no runs: redo figures and tables from OUT/<source>/pem.nc and mcm_<N>.nc",
    )
    args = ap.parse_args(argv)
    case = vbipem.load_case("paper").with_overrides(
        {
            "analysis.sources": [args.source],
            "seismic.intensity": "VI",
            "analysis.seed": args.seed,
            # one discrete model on both routes: MCM's samples cannot be prewarped (D-48)
            "analysis.frequency_prewarp": False,
        }
    )
    if args.sets:
        case = case.with_overrides(dict(parse_set_option(s) for s in args.sets))
    out = Path(args.out) / args.source
    model = None if args.replot else vbipem.build_model(case)
    t0 = time.perf_counter()
    if args.replot:
        args.pem = str(out / "pem.nc")
    if args.pem:
        pem = xr.load_dataset(args.pem)
        t_pem = float(pem.attrs.get("wall_time_s", float("nan")))
    else:
        pem = vbipem.run_pem(case) if model is None else model.run_pem()
        t_pem = time.perf_counter() - t0
        write_dataset(pem, out / "pem.nc", overwrite=True)
    span = min(6, case.bridge.n_spans)
    n_cars = len(case.train.cars)
    elements = {"span": span, "car": min(5, max(n_cars, 1)), "wheelset": min(18, 4 * n_cars)}
    summary: dict = {"pem_s": t_pem, "source": args.source, "span": span, "runs": []}
    print(json.dumps({"pem_s": t_pem}), flush=True)
    # one run of the largest count; the first N samples give every smaller count (the same
    # samples as a separate run with N samples and the same seed)
    t1 = time.perf_counter()
    if args.replot:  # figures and tables again from the files of an earlier run
        mcms = {n: xr.load_dataset(out / f"mcm_{n}.nc") for n in args.samples}
        old = json.loads((out / "summary.json").read_text())
        summary.update({k: old[k] for k in old if k.startswith("mcm_") or k == "pem_s"})
    else:
        assert model is not None
        mcms = model.run_mcm(
            case.with_overrides({"analysis.workers": args.workers}),
            nested=args.samples,
            block_size=args.block,
        )
        t_m = time.perf_counter() - t1
        summary["mcm_s"] = t_m
        summary["mcm_samples"] = max(mcms)
        summary["mcm_workers"] = args.workers
        summary["mcm_s_per_sample_core"] = t_m * args.workers / max(mcms)
    for n, m in sorted(mcms.items()):
        if not args.replot:
            write_dataset(m, out / f"mcm_{n}.nc", overwrite=True)
        row = {"samples": n}
        for var, dim in OUTPUTS:
            if m[var].size:
                row[f"{var}[{elements[dim]}]"] = rel_diff(pem, m, var, dim, elements[dim])
                row[f"rms {var}[{elements[dim]}]"] = rms_diff(pem, m, var, dim, elements[dim])
        row["worst_over_all"] = {d.variable: d.max_rel for d in differences(m, pem)}
        summary["runs"].append(row)
        print(json.dumps(row), flush=True)
    # Fig. 3 analogue
    fig = Figure(figsize=(10, 7), layout="constrained")
    axes = fig.subplots(2, 2)
    for ax, (var, dim) in zip(axes.ravel(), OUTPUTS, strict=True):
        if pem[var].size == 0:
            continue
        el = elements[dim]
        t = pem["time"].values
        ax.plot(t, pem[var].sel({dim: el}).values, "k-", lw=2, label="PEM")
        # the paper's 50 and 1,000 samples where run, and the largest count
        shown = sorted({c for c in (50, 1000) if c in mcms} | {min(mcms), max(mcms)})
        for n in shown:
            m = mcms[n]
            ax.plot(t, m[var].sel({dim: el}).values, lw=0.9, label=f"MCM, {n} samples")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"SD of {var.replace('_', ' ')} ({pem[var].attrs['units']})")
        ax.set_title(f"{dim} {el}")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize="small")
    save(fig, out / "fig3_pem_vs_mcm")
    # convergence with N
    if len(mcms) >= 3:
        fig = Figure(figsize=(11, 4.5), layout="constrained")
        axes = fig.subplots(1, 2)
        ns = np.array(sorted(mcms))
        for ax, prefix, title in (
            (axes[0], "", "max over time |σ_MCM − σ_PEM| / max σ_PEM"),
            (axes[1], "rms ", "RMS over time (σ_MCM − σ_PEM) / max σ_PEM"),
        ):
            for var, dim in OUTPUTS:
                key = f"{prefix}{var}[{elements[dim]}]"
                d = np.array([r[key] for r in summary["runs"] if key in r])
                if d.size == ns.size:
                    ax.loglog(ns, d, "o-", label=f"{var}[{elements[dim]}]")
                    slope = np.polyfit(np.log(ns), np.log(d), 1)[0]
                    summary[f"slope_{key}"] = float(slope)
            ref = 2.0 if not prefix else 0.5
            ax.loglog(ns, ref / np.sqrt(ns), "k--", label="∝ N$^{-1/2}$")
            ax.set_xlabel("number of MCM samples N")
            ax.set_ylabel(title)
            ax.grid(alpha=0.3, which="both")
        axes[0].legend(fontsize="small")
        save(fig, out / "mcm_convergence")
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps({k: v for k, v in summary.items() if k != "runs"}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""First-passage probabilities by PEM against Monte Carlo on the reduced case.

    python scripts/first_passage_verify.py [--samples 4000] [--track-samples 0] [--seed 3]
                                           [--out docs/figures] [--json FILE]

Reduced coupled case (2 spans, 1 motor car, 30 modes, dt = 5 ms, PEM on 128 frequencies);
for the seismic source (and, with ``--track-samples N``, the track source) it computes the
PEM first-passage probability of a barrier at r·σ_max from the self-weight mean for a range
of r — Vanmarcke with Rice's non-stationary rate (the default), Vanmarcke stationary and
Poisson — and the fraction of MCM samples whose peak (random part + the same mean) exceeds
it, with 99 % Wilson intervals. Outputs: the wheelset lateral force H (two-sided, wheelset
with the largest σ), the unloading of the left wheel (one-sided, wheelset 1) and, as a
narrower-band generic output, the lateral acceleration of span 1 (two-sided).
Figure ``first_passage_verification.png`` (one row per source) and a JSON of the numbers.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import vbipem
from vbipem.response.first_passage import crossing_rate, exceedance_probability, total_moments

LEVELS = np.array([2.0, 2.25, 2.5, 2.75, 3.0, 3.25, 3.5, 3.75])
MEANS = ("wheel_left_load", "wheel_right_load", "wheel_lateral_force")
Z99 = 2.5758293035489


def wilson(k: int, n: int, z: float = Z99) -> tuple[float, float]:
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return c - h, c + h


def estimates(pem, name, j, upper, lower):
    """PEM P_f for barrier distances upper(t), lower(t) (None: one-sided), three variants."""
    t = pem["time"].values
    l0, l1, l2 = (a[:, j] for a in total_moments(pem, name))
    out = {}
    for key, method, times in (
        ("vanmarcke_nonstationary", "vanmarcke", t),
        ("vanmarcke_stationary", "vanmarcke", None),
        ("poisson_nonstationary", "poisson", t),
    ):
        out[key] = float(
            exceedance_probability(t, crossing_rate(l0, l1, l2, upper, lower, method, times))
        )
    return out


def study(source: str, samples: int, seed: int) -> dict:
    case = vbipem.load_case("paper").with_overrides(
        {
            "bridge.n_spans": 2,
            "train.cars": ["motor"],
            "analysis.n_modes": 30,
            "analysis.n_frequencies": 128,
            "analysis.dt_s": 0.005,
            "analysis.sources": [source],
            "analysis.samples": samples,
            "analysis.seed": seed,
        }
    )
    model = vbipem.build_model(case)
    t0 = time.perf_counter()
    pem = model.run_pem()
    t_pem = time.perf_counter() - t0
    mean = {n: pem[f"{n}_mean"].values for n in MEANS}
    t0 = time.perf_counter()
    mcm = model.run_mcm(peaks=True, peak_offset=mean, block_size=250)
    t_mcm = time.perf_counter() - t0
    n = mcm.sizes["sample"]
    pbar = pem["static_wheel_load"].values
    sd_h = np.sqrt(total_moments(pem, "wheel_lateral_force")[0])
    jh = int(np.argmax(sd_h.max(axis=0)))
    panels = {}
    # (a) wheelset lateral force, two-sided about the mean
    sig = float(sd_h[:, jh].max())
    qm = mean["wheel_lateral_force"][:, jh]
    rows = []
    for r in LEVELS:
        lim = r * sig
        k = int(
            np.sum(
                (mcm["wheel_lateral_force_sample_max"].values[:, jh] > lim)
                | (mcm["wheel_lateral_force_sample_min"].values[:, jh] < -lim)
            )
        )
        rows.append(
            {
                "r": float(r),
                "mcm": k / n,
                "ci": wilson(k, n),
                **estimates(pem, "wheel_lateral_force", jh, lim - qm, lim + qm),
            }
        )
    panels[f"wheelset lateral force H, wheelset {jh + 1} (two-sided)"] = rows
    # (b) unloading of the left wheel of wheelset 1, one-sided, from the self-weight mean
    j = 0
    sig = float(np.sqrt(total_moments(pem, "wheel_left_load")[0][:, j].max()))
    pm = mean["wheel_left_load"][:, j]
    rows = []
    for r in LEVELS:
        low = pbar[j] - r * sig  # total wheel load below P̄ − rσ
        k = int(np.sum(mcm["wheel_left_load_sample_min"].values[:, j] < low))
        rows.append(
            {
                "r": float(r),
                "mcm": k / n,
                "ci": wilson(k, n),
                **estimates(pem, "wheel_left_load", j, pm - low, None),
            }
        )
    panels["left-wheel unloading, wheelset 1 (one-sided)"] = rows
    # (c) bridge lateral acceleration, span 1, two-sided, zero mean
    sig = float(np.sqrt(total_moments(pem, "bridge_lateral_acceleration")[0][:, 0].max()))
    rows = []
    for r in LEVELS:
        lim = r * sig
        k = int(
            np.sum(
                (mcm["bridge_lateral_acceleration_sample_max"].values[:, 0] > lim)
                | (mcm["bridge_lateral_acceleration_sample_min"].values[:, 0] < -lim)
            )
        )
        zero = np.zeros(pem.sizes["time"])
        rows.append(
            {
                "r": float(r),
                "mcm": k / n,
                "ci": wilson(k, n),
                **estimates(pem, "bridge_lateral_acceleration", 0, lim + zero, lim + zero),
            }
        )
    panels["bridge lateral acceleration, span 1 (two-sided)"] = rows
    return {
        "source": source,
        "samples": n,
        "seed": seed,
        "t_end_s": float(pem["time"].values[-1]),
        "pem_wall_s": t_pem,
        "mcm_wall_s": t_mcm,
        "panels": panels,
    }


def figure(results: list[dict]) -> Figure:
    fig = Figure(figsize=(12, 3.6 * len(results)), layout="constrained")
    axes = np.atleast_2d(fig.subplots(len(results), 3))
    styles = {
        "vanmarcke_nonstationary": ("-", "PEM Vanmarcke, non-stationary Rice (default)"),
        "vanmarcke_stationary": ("--", "PEM Vanmarcke, stationary"),
        "poisson_nonstationary": (":", "PEM Poisson, non-stationary Rice"),
    }
    for row, res in zip(axes, results, strict=True):
        for ax, (title, rows) in zip(row, res["panels"].items(), strict=True):
            r = np.array([x["r"] for x in rows])
            for key, (ls, lab) in styles.items():
                ax.plot(r, [x[key] for x in rows], ls, color="k" if ls == "-" else "0.4", label=lab)
            mc = np.array([x["mcm"] for x in rows])
            ci = np.array([x["ci"] for x in rows])
            ok = mc > 0
            ax.errorbar(
                r[ok],
                mc[ok],
                yerr=[mc[ok] - ci[ok, 0], ci[ok, 1] - mc[ok]],
                fmt="o",
                color="C3",
                ms=4,
                capsize=2,
                label=f"MCM, {res['samples']} samples, 99 % Wilson interval",
            )
            ax.set_yscale("log")
            ax.set_ylim(3e-4, 1.0)
            ax.set_xlabel("barrier distance from the mean, r = b/σ$_{max}$ (–)")
            ax.set_ylabel("exceedance probability P$_f$ (–)")
            ax.set_title(f"{res['source']}: {title}", fontsize="small")
            ax.grid(alpha=0.3, which="both")
        row[0].legend(fontsize="x-small")
    return fig


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--samples", type=int, default=4000)
    ap.add_argument("--track-samples", type=int, default=0)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--out", default="docs/figures")
    ap.add_argument("--json", default="docs/figures/first_passage_verification.json")
    args = ap.parse_args(argv)
    results = [study("seismic", args.samples, args.seed)]
    if args.track_samples:
        results.append(study("track", args.track_samples, args.seed))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    figure(results).savefig(out / "first_passage_verification.png", dpi=150)
    jpath = Path(args.json)
    jpath.parent.mkdir(parents=True, exist_ok=True)
    jpath.write_text(json.dumps(results, indent=1))
    for res in results:
        print(
            f"{res['source']}: {res['samples']} samples, "
            f"PEM {res['pem_wall_s']:.1f} s, MCM {res['mcm_wall_s']:.1f} s"
        )
        for title, rows in res["panels"].items():
            print(" ", title)
            for x in rows:
                lo, hi = x["ci"]
                v = x["vanmarcke_nonstationary"]
                flag = "in" if lo <= v <= hi else ("above" if v > hi else "below")
                print(
                    f"    r={x['r']:.2f}  PEM V-ns {v:.4f}  V-st {x['vanmarcke_stationary']:.4f}"
                    f"  P-ns {x['poisson_nonstationary']:.4f}  MCM {x['mcm']:.4f}"
                    f" [{lo:.4f}, {hi:.4f}] {flag}"
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The seismic first-passage comparison of the test suite on either rail model.

    python scripts/first_passage_rail.py --rail residual --dt 0.005 [--samples 2000]
        [--frequencies 128 512 auto] [--json FILE]

The case of ``tests/test_first_passage.py`` (reduced coupled case: 2 spans, 1 motor car,
30 modes, the paper's ground motion, the safety limits scaled to its weak excitation: an
offload limit of 1.15 % of the static wheel load) with ``analysis.rail_model`` and
``analysis.dt_s`` as given. Per check and wheelset: the PEM probability of failure (the
stored ``*_exceedance_probability``, one per frequency setting) and the fraction of MCM
samples whose peaks (random part + the PEM self-weight mean) fail it, with the 99 % Wilson
interval; also the size of the self-weight mean's swing about the static load, the
largest SD and the mean's largest change from one step to the next.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from first_passage_verify import MEANS, wilson

import vbipem


def the_case(rail: str, dt: float, samples: int) -> Any:
    """The test suite's seismic first-passage case on ``rail`` with step ``dt``."""
    return vbipem.load_case("paper").with_overrides(
        {
            "bridge.n_spans": 2,
            "train.cars": ["motor"],
            "bridge.elements_per_span": 8,
            "track.rail_elements_per_spacing": 1,
            "analysis.run_in_s": 0.0,
            "analysis.rail_model": rail,
            "analysis.n_modes": 30,
            "analysis.n_frequencies": 128,
            "analysis.dt_s": dt,
            "analysis.sources": ["seismic"],
            "seismic.ground_motion": "paper",
            "analysis.samples": samples,
            "analysis.seed": 3,
            "safety.offload_limit": 0.0115,
            "safety.derailment_limit": 0.039,
            "safety.lateral_force_a_kn": 3.0,
            "safety.lateral_force_b": 0.0,
        }
    )


def mcm_fails(case: Any, pem: Any, mcm: Any) -> dict[str, Any]:
    """Per sample and wheelset: did the check fail at least once during the run?"""
    pbar = pem["static_wheel_load"].values
    sp = case.safety
    low = (1 - sp.offload_limit) * pbar
    qmax = mcm["wheel_lateral_force_sample_max"].values
    qmin = mcm["wheel_lateral_force_sample_min"].values
    dlim = sp.derailment_limit * pbar
    hlim = pem["lateral_force_limit"].values
    return {
        "offload": (mcm["wheel_left_load_sample_min"].values < low)
        | (mcm["wheel_right_load_sample_min"].values < low),
        "derailment": (qmax > dlim) | (qmin < -dlim),
        "lateral_force": (qmax > hlim) | (qmin < -hlim),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--rail", default="residual", choices=["modal", "residual"])
    ap.add_argument("--dt", type=float, default=0.005)
    ap.add_argument("--samples", type=int, default=2000)
    ap.add_argument("--frequencies", nargs="*", default=["128"])
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    case = the_case(args.rail, args.dt, args.samples)
    model = vbipem.build_model(case)
    pems: dict[str, Any] = {}
    for nf in args.frequencies:
        n: int | str = nf if nf == "auto" else int(nf)
        pems[nf] = model.run_pem(case.with_overrides({"analysis.n_frequencies": n}), progress=False)
    pem = pems[args.frequencies[0]]
    t0 = time.perf_counter()
    mcm = model.run_mcm(
        case,
        progress=False,
        peaks=True,
        peak_offset={n: pem[f"{n}_mean"].values for n in MEANS},
        block_size=500,
    )
    print(f"MCM: {args.samples} samples, {time.perf_counter() - t0:.1f} s")
    swing = pem["wheel_left_load_mean"].values - pem["static_wheel_load"].values
    out: dict[str, Any] = {
        "rail": args.rail,
        "dt_s": args.dt,
        "offload_barrier_n": float(case.safety.offload_limit * pem["static_wheel_load"].max()),
        "mean_swing_n": [float(swing.min()), float(swing.max())],
        "mean_step_change_n": float(np.abs(np.diff(swing, axis=0)).max()),
        "largest_sd_n": float(np.sqrt(pem["wheel_left_load_variance"].values.max())),
        "checks": {},
    }
    print({k: v for k, v in out.items() if k != "checks"})
    fails = mcm_fails(case, pem, mcm)
    ns = mcm.sizes["sample"]
    for key, f in fails.items():
        for j in range(f.shape[1]):
            lo, hi = wilson(int(f[:, j].sum()), ns)
            row = {"mcm": float(f[:, j].mean()), "wilson_99": [lo, hi]}
            row.update(
                {
                    f"pem_{nf}": float(p[f"{key}_exceedance_probability"].values[j])
                    for nf, p in pems.items()
                }
            )
            out["checks"][f"{key}_{j + 1}"] = row
            pem_s = "  ".join(f"PEM {nf}: {row[f'pem_{nf}']:.3f}" for nf in pems)
            print(f"{key:14s} wheelset {j + 1}: MCM {row['mcm']:.3f} [{lo:.3f}, {hi:.3f}]  {pem_s}")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Absolute and relative displacements of the bridge alone under both ground-motion
formulations: the consistent ground motion (baseline-corrected, the default) and the paper's
Eqs. 43–44 (``seismic.ground_motion = "paper"``), by PEM, seismic source only, intensity VI,
uniform excitation (V_app = ∞), lateral and vertical components.

    python scripts/relative_displacements.py              # 10 spans, reduced mesh (~1 min)
    python scripts/relative_displacements.py --spans 3    # three spans (seconds)

Prints a Markdown table (docs/validation.md, "Absolute and relative displacements"): per
formulation the largest SD over time of the lateral and vertical accelerations and absolute
and relative displacements at the midpoint of span ``--span`` (the last one if fewer) and of
the lateral drift of the pier under its left support, and their ratio.
"""

from __future__ import annotations

import argparse
import time

from vbipem.config import load_case
from vbipem.solvers.drivers.pem import pem_driver

#: (variable, label, unit factor, unit): what the table shows
ROWS = [
    ("bridge_lateral_acceleration", "lateral acceleration", 1.0, "m/s²"),
    ("bridge_vertical_acceleration", "vertical acceleration", 1.0, "m/s²"),
    ("bridge_lateral_displacement", "lateral displacement, absolute", 1e3, "mm"),
    ("bridge_lateral_relative_displacement", "lateral displacement, relative", 1e3, "mm"),
    ("bridge_vertical_displacement", "vertical displacement, absolute", 1e3, "mm"),
    ("bridge_vertical_relative_displacement", "vertical displacement, relative", 1e3, "mm"),
    ("pier_lateral_drift", "lateral pier drift", 1e3, "mm"),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--spans", type=int, default=10, help="bridge.n_spans (default 10)")
    parser.add_argument("--span", type=int, default=6, help="span shown (default 6)")
    parser.add_argument("--modes", type=int, default=60, help="analysis.n_modes (default 60)")
    parser.add_argument("--dt", type=float, default=0.005, help="analysis.dt_s (default 0.005)")
    args = parser.parse_args()
    base = load_case("paper").with_overrides(
        {
            "bridge.n_spans": args.spans,
            "bridge.elements_per_span": 8,
            "analysis.rail_model": "modal",
            "analysis.n_modes": args.modes,
            "analysis.dt_s": args.dt,
            "analysis.sources": ["seismic"],
            "analysis.workers": 1,
            "train.cars": [],
            "seismic.intensity": "VI",
            "seismic.v_app_m_s": float("inf"),
            "seismic.direction": "lateral+vertical",
        }
    )
    span = min(args.span, args.spans)
    pier = max(1, span - 1)  # the pier under the span's left support (support `span`)
    peaks: dict[str, dict[str, float]] = {}
    for gm in ("consistent", "paper"):
        t0 = time.perf_counter()
        ds = pem_driver(base.with_overrides({"seismic.ground_motion": gm}))
        wall = time.perf_counter() - t0
        peaks[gm] = {}
        for name, _, factor, _ in ROWS:
            sel = {"pier": pier} if name.startswith("pier_") else {"span": span}
            if name.startswith("pier_") and args.spans < 2:
                continue
            peaks[gm][name] = factor * float(ds[name].sel(sel).max("time"))
        print(f"<!-- {gm}: {wall:.1f} s, {ds.attrs['n_modes']} modes -->")
    print(
        f"| max SD over time, span {span} midpoint (pier {pier}) | consistent | Eqs. 43–44 "
        "| consistent / Eqs. 43–44 |"
    )
    print("|---|---|---|---|")
    for name, label, _, unit in ROWS:
        if name not in peaks["paper"]:
            continue
        a, b = peaks["consistent"][name], peaks["paper"][name]
        ratio = f"{a / b:.4f}" if b > 0 else "–"
        print(f"| {label} ({unit}) | {a:.4g} | {b:.4g} | {ratio} |")


if __name__ == "__main__":
    main()

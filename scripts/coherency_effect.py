"""Effect of the coherency model on the bridge response: pure wave passage (the paper) against
Harichandran–Vanmarcke (1986, SMART-1 parameters) and Luco–Wong (1986), by PEM, seismic source
only, on the paper case.

    python scripts/coherency_effect.py                  # paper case, n_frequencies = 50
    python scripts/coherency_effect.py --quick          # reduced case (a minute or less)
    python scripts/coherency_effect.py --v-app 500 --set analysis.t_end_s=2.0

Plots the SD time curve of the lateral acceleration at the midpoint of span 10 (the last span
if fewer) for each model and writes ``<out>/coherency_effect.png`` and
``<out>/coherency_effect.json`` (max SD, its time, ratio to wave passage, PEM columns and
wall time per model, and the settings used). ``--set seismic.coherency_params=...`` is not
needed: each model's parameters are set here (``MODELS``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

import vbipem
from vbipem.config import parse_set_option

#: (label, registry name, coherency_params)
MODELS: list[tuple[str, str, dict[str, Any]]] = [
    ("wave passage (paper)", "wave_passage", {}),
    (
        "Harichandran-Vanmarcke 1986 (SMART-1)",
        "harichandran_vanmarcke_1986",
        {"a": 0.736, "alpha": 0.147, "k": 5210.0, "f0": 1.09, "b": 2.78},
    ),
    (
        "Luco-Wong 1986 (gamma_c = 0.2, V_s = 500 m/s)",
        "luco_wong_1986",
        {"gamma_c": 0.2, "v_s": 500.0},
    ),
]
VARIABLE = "bridge_lateral_acceleration"

#: reduced settings of --quick (same physics, smaller model and grid)
QUICK = {
    "train.cars": ["motor"],
    "analysis.n_modes": 120,
    "analysis.n_frequencies": 32,
    "analysis.dt_s": 0.005,
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="reduced case (see QUICK)")
    ap.add_argument("--n-frequencies", type=int, default=50)
    ap.add_argument("--v-app", type=float, default=None, help="V_app, m/s (default: the case's)")
    ap.add_argument("--span", type=int, default=10, help="span whose midpoint is plotted")
    ap.add_argument("--set", dest="sets", action="append", default=[], help="key=TOML value")
    ap.add_argument("--out", default="docs/figures")
    args = ap.parse_args(argv)

    overrides: dict[str, Any] = {
        "analysis.sources": ["seismic"],
        "analysis.n_frequencies": args.n_frequencies,
    }
    if args.quick:
        overrides.update(QUICK)
    if args.v_app is not None:
        overrides["seismic.v_app_m_s"] = args.v_app
    case = vbipem.load_case("paper").with_overrides(overrides)
    if args.sets:
        case = case.with_overrides(dict(parse_set_option(s) for s in args.sets))
    span = min(args.span, case.bridge.n_spans)
    t0 = time.perf_counter()
    model = vbipem.build_model(case)
    print(f"system built in {time.perf_counter() - t0:.1f} s", flush=True)

    fig = Figure(figsize=(7.0, 4.0), layout="constrained")
    ax = fig.add_subplot()
    summary: dict[str, Any] = {
        "case": "paper" + (" --quick" if args.quick else ""),
        "overrides": dict(overrides),
        "sets": args.sets,
        "v_app_m_s": case.seismic.v_app_m_s if math.isfinite(case.seismic.v_app_m_s) else "inf",
        "eigen_tolerance": case.seismic.eigen_tolerance,
        "variable": VARIABLE,
        "span": span,
        "unit": "m/s2",
        "models": [],
    }
    ref_max: float | None = None
    for label, name, params in MODELS:
        c = case.with_overrides({"seismic.coherency": name, "seismic.coherency_params": params})
        t1 = time.perf_counter()
        ds = model.run_pem(c)
        wall = time.perf_counter() - t1
        sd = ds[VARIABLE].sel(span=span)
        t = ds["time"].values
        k = int(np.argmax(sd.values))
        peak = float(sd.values[k])
        ref_max = peak if ref_max is None else ref_max
        ax.plot(t, sd.values, label=label)
        row = {
            "label": label,
            "coherency": name,
            "coherency_params": params,
            "max_sd": peak,
            "time_of_max_s": float(t[k]),
            "ratio_to_wave_passage": peak / ref_max,
            "n_columns": int(ds.attrs["n_columns"]),
            "wall_time_s": wall,
        }
        summary["models"].append(row)
        print(json.dumps(row), flush=True)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(f"SD of lateral acceleration, span {span} midpoint (m/s²)")
    v_app = case.seismic.v_app_m_s
    v_txt = f"{v_app:g} m/s" if math.isfinite(v_app) else "∞ (uniform arrival)"
    quick = " (--quick: reduced case)" if args.quick else ""
    ax.set_title(f"Coherency models, PEM, seismic only, V_app = {v_txt}{quick}", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "coherency_effect.png", dpi=150)
    (out / "coherency_effect.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(f"wrote {out / 'coherency_effect.png'} and {out / 'coherency_effect.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

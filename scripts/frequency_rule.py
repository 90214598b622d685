"""The fixed frequency grid sized by the rule (decisions.md D-63) against a grid four times
finer, on reduced cases (validation.md "The fixed grid sized for the case").

    python scripts/frequency_rule.py --cases all --json results/frequency_rule.json
    python scripts/frequency_rule.py --cases b10-v100 c30-s110-v100-with --old

Every case is the paper case reduced so that a run takes minutes on one core: 50 bridge
modes, 4 girder elements per span, the modal rail, dt = 5 ms, a window cut at
``analysis.t_end_s``; bridge alone (``b``: seismic source) or one motor car (``c``: both
sources), 10 or 30 spans, V_app 100, 500, 1500 m/s or inf, the wave with or against the
train, 110 or 420 km/h. Per case: the rule's counts (the preset's 200 raised where the rule
asks for more), the same grids with four times the count, and with ``--old`` the former
fixed grid (200 per source, the seismic log grid). Printed per output: the largest
relative difference over elements of the largest SD over time.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import vbipem
from vbipem.response.outputs import SD_VARIABLES

REDUCED: dict[str, Any] = {
    "analysis.n_modes": 50,
    "bridge.elements_per_span": 4,
    "analysis.rail_model": "modal",
    "analysis.dt_s": 0.005,
    "analysis.workers": 1,
    "analysis.run_in_s": 0.5,
}


def case_overrides(name: str) -> dict[str, Any]:
    """``b<spans>-v<vapp>`` (bridge alone) or ``c<spans>-s<speed>-v<vapp>-<with|against>``
    (one motor car, both sources)."""
    parts = name.split("-")
    spans = int(parts[0][1:])
    over: dict[str, Any] = {**REDUCED, "bridge.n_spans": spans}
    vapp = parts[-1] if parts[0].startswith("b") else parts[2]
    over["seismic.v_app_m_s"] = math.inf if vapp == "vinf" else float(vapp[1:])
    if parts[0].startswith("b"):
        over.update({"train.cars": [], "analysis.sources": ["seismic"], "analysis.t_end_s": 8.0})
    else:
        over.update({"train.cars": ["motor"], "train.speed_kmh": float(parts[1][1:])})
        over["seismic.propagation"] = f"{parts[3]}_train"
    return over


ALL = [
    "b10-v100",
    "b10-v500",
    "b10-v1500",
    "b10-vinf",
    "b30-v100",
    "c10-s110-v100-with",
    "c10-s110-v100-against",
    "c10-s420-v100-against",
    "c10-s420-v500-with",
    "c10-s420-vinf-with",
]


def largest_sd_differences(ds: Any, ref: Any) -> dict[str, float]:
    """Per output: max over elements of |max_t σ − max_t σ_ref| / max_t σ_ref, leaving out
    elements whose reference maximum is below 10⁻⁶ of the largest of any output in the same
    unit (the bridge's vertical response to a lateral wave is round-off; D-46)."""
    unit_max: dict[str, float] = {}
    for v in SD_VARIABLES:
        if v in ref and ref[v].size:
            u = str(ref[v].attrs.get("units"))
            unit_max[u] = max(unit_max.get(u, 0.0), float(ref[v].max()))
    out: dict[str, float] = {}
    for v in SD_VARIABLES:
        if v not in ref or ref[v].size == 0:
            continue
        a = np.atleast_1d(ds[v].max("time").values)
        b = np.atleast_1d(ref[v].max("time").values)
        keep = b > 1e-6 * unit_max[str(ref[v].attrs.get("units"))]
        if keep.any():
            out[v] = float(np.max(np.abs(a[keep] - b[keep]) / b[keep]))
    return out


def run_case(name: str, old: bool) -> dict[str, Any]:
    base = vbipem.load_case("paper").with_overrides(case_overrides(name))
    t0 = time.perf_counter()
    model = vbipem.build_model(base)
    row: dict[str, Any] = {"case": name, "build_s": round(time.perf_counter() - t0, 1)}
    t0 = time.perf_counter()
    rule = model.run_pem(base, progress=False)  # the preset's n_frequencies = "rule"
    row["rule_s"] = round(time.perf_counter() - t0, 1)
    counts = {
        k[len("n_frequencies_") :]: int(v)
        for k, v in rule.attrs.items()
        if k.startswith("n_frequencies_")
    }
    row["rule_counts"] = counts
    track = [v for k, v in counts.items() if k.startswith("track")]
    fine: dict[str, Any] = {}
    for src, n in (("seismic", counts.get("seismic")), ("track", track[0] if track else None)):
        if n is not None:
            fine[src] = 4 * n
    # one fixed count for both sources: 4 × the larger rule count
    n_fine = max(fine.values())
    t0 = time.perf_counter()
    ref = model.run_pem(base.with_overrides({"analysis.n_frequencies": n_fine}), progress=False)
    row["fine_n"] = n_fine
    row["fine_s"] = round(time.perf_counter() - t0, 1)
    row["rule_vs_fine"] = largest_sd_differences(rule, ref)
    row["rule_worst"] = max(row["rule_vs_fine"].values())
    print(json.dumps(row), file=sys.stderr, flush=True)
    if old:
        from vbipem.solvers.drivers import pem
        from vbipem.solvers.sizing.frequency_rule import FixedCounts

        def old_counts(case: Any, system: Any, times: Any) -> FixedCounts:
            return FixedCounts({"track": 200, "seismic": 200}, {}, [])

        def old_seismic(case: Any, x: Any, n: int, kind: str = "log") -> Any:
            from vbipem.solvers.blocks.source_blocks import make_seismic_block

            return make_seismic_block(case, x, n, "log")

        saved = pem.fixed_counts, pem.make_seismic_block
        pem.fixed_counts, pem.make_seismic_block = old_counts, old_seismic
        try:
            t0 = time.perf_counter()
            o = model.run_pem(base, progress=False)
            row["old_s"] = round(time.perf_counter() - t0, 1)
        finally:
            pem.fixed_counts, pem.make_seismic_block = saved
        row["old_vs_fine"] = largest_sd_differences(o, ref)
        row["old_worst"] = max(row["old_vs_fine"].values())
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--cases", nargs="+", default=["all"])
    ap.add_argument("--old", action="store_true", help="also the former fixed 200 per source")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(name)s: %(message)s")
    names = ALL if args.cases == ["all"] else args.cases
    rows = []
    for name in names:
        row = run_case(name, args.old)
        rows.append(row)
        print(json.dumps(row), flush=True)
        if args.json:
            Path(args.json).parent.mkdir(parents=True, exist_ok=True)
            Path(args.json).write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

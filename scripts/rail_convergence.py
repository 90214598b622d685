"""Convergence of the paper case at the default residual rail (docs/validation.md,
"Converged wheel–rail forces"): the default against doubled bridge modes, a halved time
step, doubled girder and rail meshes, one or two residual vectors per wheelset DOF (the
order of the correction; the default's "auto" takes one or the other by the speed,
decisions.md D-50), and the paper's method (modal rail), at one speed.

    python scripts/rail_convergence.py [--speed 210] [--only default,dt,...]
                                       [--json results/rail_convergence_210.json]

Each variant is a full PEM run of both sources; the table gives the largest SD over time and
over the spans, cars or wheelsets of every output, and its change from the default.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path

import vbipem
from vbipem.config import PAPER_METHOD, load_case

OUTPUTS = (
    "bridge_lateral_acceleration",
    "bridge_vertical_acceleration",
    "bridge_lateral_displacement",
    "bridge_vertical_displacement",
    "car_lateral_acceleration",
    "car_vertical_acceleration",
    "wheel_lateral_force",
    "wheel_vertical_force",
    "offload_factor",
)


def variants(base: object) -> dict[str, dict[str, object]]:
    """The settings of every variant, relative to the paper preset at the chosen speed."""
    case = load_case("paper")
    an, br, tk = case.analysis, case.bridge, case.track
    return {
        "default": {},
        "paper method": dict(PAPER_METHOD),
        "dt / 2": {"analysis.dt_s": an.dt_s / 2},
        "frequencies x2": {"analysis.n_frequencies": 2 * an.n_frequencies},
        "girder mesh x2": {"bridge.elements_per_span": 2 * br.elements_per_span},
        "rail mesh x2": {"track.rail_elements_per_spacing": 2 * tk.rail_elements_per_spacing},
        "modes x2": {"analysis.n_modes": 2 * an.n_modes},
        "residual order 2": {"analysis.residual_order": 2},
        "residual order 1": {"analysis.residual_order": 1},
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--speed", type=float, default=210.0, help="train speed, km/h")
    ap.add_argument("--only", default="", help="comma-separated variant names")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    base = load_case("paper").with_overrides(
        {"train.speed_kmh": args.speed, "analysis.workers": args.workers}
    )
    out_path = args.json or Path(f"results/rail_convergence_{args.speed:g}.json")
    out_path.parent.mkdir(parents=True, exist_ok=True)
    done = json.loads(out_path.read_text()) if out_path.exists() else {}
    wanted = [v for v in args.only.split(",") if v] or list(variants(base))
    for name, over in variants(base).items():
        if name not in wanted:
            continue
        t0 = time.perf_counter()
        try:
            ds = vbipem.run_pem(base.with_overrides(over))
        except Exception as exc:  # a variant that cannot run is reported, the others go on
            print(name, "failed:", exc, flush=True)
            continue
        done[name] = {k: float(ds[k].max()) for k in OUTPUTS} | {
            "wall_s": time.perf_counter() - t0,
            "settings": {k: str(v) for k, v in over.items()},
        }
        out_path.write_text(json.dumps(done, indent=1))
        print(name, json.dumps(done[name]), flush=True)
    ref = done.get("default")
    if ref is None:
        return
    print("| variant | " + " | ".join(OUTPUTS) + " |")
    for name, row in done.items():
        cells = [
            f"{row[k]:.4g}" + ("" if name == "default" else f" ({row[k] / ref[k] - 1:+.2%})")
            for k in OUTPUTS
        ]
        print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()

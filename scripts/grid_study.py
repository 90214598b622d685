"""Track-source frequency grids on the paper train over a shorter bridge (validation.md
"Frequency grid of the track source"): max SD of bridge, car and wheel outputs for grid
kinds and sizes.

    python scripts/grid_study.py log:100 log:200 uniform:400 hybrid:200 ...
"""

from __future__ import annotations

import json
import sys
import time

import vbipem

CARS = ["motor", "trailer", "motor", "motor", "trailer", "motor"]


def main(argv: list[str]) -> int:
    base = vbipem.load_case("paper").with_overrides(
        {
            "bridge.n_spans": 4,
            "train.cars": CARS,
            "analysis.n_modes": 150,
            "analysis.sources": ["track"],
            "track.irregularity.components": ["vertical"],
            "analysis.dt_s": 0.004,
        }
    )
    model = vbipem.build_model(base)
    for spec in argv:
        kind, n = spec.split(":")
        case = base.with_overrides({"analysis.n_frequencies": int(n), "analysis.track_grid": kind})
        t0 = time.perf_counter()
        ds = model.run_pem(case)
        row = {"grid": kind, "n": int(n), "wall_s": round(time.perf_counter() - t0, 1)}
        row["span2_vertical_acceleration"] = float(
            ds["bridge_vertical_acceleration"].sel(span=2).max()
        )
        row["car_vertical_acceleration"] = float(ds["car_vertical_acceleration"].max())
        row["wheel_vertical_force"] = float(ds["wheel_vertical_force"].max())
        print(json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""SD time curves under lateral, vertical and combined ground motion (docs/results.md).

    python scripts/seismic_components_figure.py [--out docs/figures/seismic_components.png]

Reduced case (2 spans, 1 motor car, 60 modes, 48 frequencies, dt = 5 ms, 4 s, seismic
only, intensity VI, V_app = 300 m/s, vertical ratio 0.65): bridge span-1 lateral and
vertical acceleration, car vertical acceleration and the left wheel load of wheelset 1, for
direction = lateral, vertical, lateral+vertical with ρ = 0 and ρ = ±0.8.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from matplotlib.figure import Figure

import vbipem

PANELS = [
    ("bridge_lateral_acceleration", {"span": 1}, "m s$^{-2}$"),
    ("bridge_vertical_acceleration", {"span": 1}, "m s$^{-2}$"),
    ("car_vertical_acceleration", {"car": 1}, "m s$^{-2}$"),
    ("wheel_left_load", {"wheelset": 1}, "N"),
]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="docs/figures/seismic_components.png")
    args = ap.parse_args(argv)
    base = vbipem.load_case("paper").with_overrides(
        {
            "bridge.n_spans": 2,
            "train.cars": ["motor"],
            "analysis.n_modes": 60,
            "analysis.n_frequencies": 48,
            "analysis.dt_s": 0.005,
            "analysis.t_end_s": 4.0,
            "analysis.sources": ["seismic"],
            "seismic.v_app_m_s": 300.0,
            "seismic.direction": "lateral+vertical",
        }
    )
    model = vbipem.build_model(base)
    runs = [
        ("lateral", {"seismic.direction": "lateral"}),
        ("vertical", {"seismic.direction": "vertical"}),
        ("lateral+vertical, ρ = 0", {}),
        ("ρ = +0.8", {"seismic.component_correlation": 0.8}),
        ("ρ = −0.8", {"seismic.component_correlation": -0.8}),
    ]
    fig = Figure(figsize=(10, 7), layout="constrained")
    axes = fig.subplots(2, 2)
    for label, over in runs:
        ds = model.run_pem(base.with_overrides(over))
        for ax, (v, sel, unit) in zip(axes.ravel(), PANELS, strict=True):
            da = ds[v] if v in ds else (ds[f"{v}_variance"].sum("source") ** 0.5)
            ax.plot(ds["time"], da.sel(sel), label=label)
            ax.set_title(f"{v.replace('_', ' ')} {sel}")
            ax.set_xlabel("time (s)")
            ax.set_ylabel(f"SD ({unit})")
            ax.grid(alpha=0.3)
        print(
            label,
            {
                v: float(
                    (ds[v] if v in ds else ds[f"{v}_variance"].sum("source") ** 0.5).sel(s).max()
                )
                for v, s, _ in PANELS
            },
        )
    axes[0, 0].legend(fontsize="small")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=150)
    return 0


if __name__ == "__main__":
    sys.exit(main())

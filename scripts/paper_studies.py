"""The paper's speed and intensity studies (§4.2–4.3) from a sweep folder: figures, tables
(docs/results.md). The V_app study (§4.4, with and against the train) is
scripts/vapp_study.py.

    python scripts/paper_studies.py [--root results/studies] [--out docs/figures/studies]

Expects, under ``--root`` (made by the sweep commands in docs/results.md):

- ``speed/``: `vbipem sweep --vary train.speed_kmh=...` at defaults (both sources); the
  210 km/h point is the base of the intensity study.

The intensity study scales the base point's seismic variance by S0(I)/S0(VI) (Eq. 53;
vbipem.studies.combine, tested in tests/test_combine_sources.py).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import xarray as xr

from vbipem.plots import (
    exceedance_probabilities,
    max_profiles,
    save,
)
from vbipem.studies.combine import combine_sources, intensity_scale

KEY = [
    ("bridge_lateral_acceleration", "span"),
    ("bridge_vertical_acceleration", "span"),
    ("car_lateral_acceleration", "car"),
    ("car_vertical_acceleration", "car"),
    ("wheel_lateral_force", "wheelset"),
    ("offload_factor", "wheelset"),
]
SAFETY = ["offload", "derailment", "lateral_force"]


#: without a run-in (analysis.run_in_s = 0; the default is 1 s, D-24) the track input
#: starts abruptly at t = 0 on a train at rest: car and wheel SDs carry a start transient
#: that decays within ~0.1 s; maxima are also given after it
STEADY_FROM_S = 0.5


def maxima(ds: xr.Dataset, t_min: float = 0.0) -> dict[str, float | int]:
    """Max over time (t ≥ t_min) and elements of each key SD, with the element."""
    row: dict[str, float | int] = {}
    ds = ds.sel(time=slice(t_min, None))
    for v, dim in KEY:
        m = ds[v].max("time")
        row[v] = float(m.max())
        row[f"{v}_at_{dim}"] = int(m.idxmax(dim))
    for s in SAFETY:
        p = f"{s}_exceedance_probability"
        if p in ds:
            row[p] = float(ds[p].max())
    return row


def steady(dss: list[xr.Dataset]) -> list[xr.Dataset]:
    """The results after the start transient (t ≥ STEADY_FROM_S)."""
    return [ds.sel(time=slice(STEADY_FROM_S, None)) for ds in dss]


def table(rows: list[dict[str, object]], label: str) -> str:
    head = (
        f"| {label} | span lat. acc. (m/s²) | span vert. acc. (m/s²) | car lat. acc. (m/s²) "
        "| car vert. acc. (m/s²) | wheel lat. force (kN) | offload factor |"
    )
    lines = [head, "|" + "---|" * 7]
    for r in rows:
        cells = [str(r["value"])]
        for v, dim in KEY:
            val = float(r[v])  # type: ignore[arg-type]
            val = val / 1e3 if v == "wheel_lateral_force" else val
            cells.append(f"{val:.4g} ({dim[0]}{r[f'{v}_at_{dim}']})")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--root", default="results/studies")
    ap.add_argument("--out", default="docs/figures/studies")
    ap.add_argument(
        "--studies",
        nargs="+",
        default=["speed", "intensity"],
        choices=["speed", "intensity"],
        help="which studies to plot and tabulate (the sources at the base point always)",
    )
    args = ap.parse_args(argv)
    todo = set(args.studies)
    root, out = Path(args.root), Path(args.out)
    summary: dict[str, list[dict[str, object]]] = {}

    speed_files = sorted(
        (root / "speed").glob("speed_kmh=*.nc"), key=lambda p: float(p.stem.split("=")[1])
    )
    speed = [xr.open_dataset(f) for f in speed_files]
    labels = [f"{ds.attrs['speed_kmh']:g} km/h" for ds in speed]
    if "speed" in todo:
        save(max_profiles(speed, labels), out / "speed_max_sd")
        save(max_profiles(steady(speed), labels), out / "speed_max_sd_steady")
        save(exceedance_probabilities(speed, labels), out / "speed_exceedance")
        summary["speed"] = [{"value": ds.attrs["speed_kmh"], **maxima(ds)} for ds in speed]
        summary["speed_steady"] = [
            {"value": ds.attrs["speed_kmh"], **maxima(ds, STEADY_FROM_S)} for ds in speed
        ]
    base = next(ds for ds in speed if math.isclose(float(ds.attrs["speed_kmh"]), 210.0))
    tracks = [str(s) for s in base["source"].values if str(s).startswith("track")]

    split = [
        ("track only", combine_sources([(base, tracks, 1.0)], {})),
        ("seismic only (VI)", combine_sources([(base, ["seismic"], 1.0)], {})),
        ("both", combine_sources([(base, [*tracks, "seismic"], 1.0)], {})),
    ]
    summary["sources_at_base"] = [{"value": lab, **maxima(ds)} for lab, ds in split]
    summary["sources_at_base_steady"] = [
        {"value": lab, **maxima(ds, STEADY_FROM_S)} for lab, ds in split
    ]

    if "intensity" in todo:
        inten = []
        for i in ["0", "VI", "VII", "VIII", "IX"]:
            parts = [(base, tracks, 1.0)]
            if i != "0":
                parts.append((base, ["seismic"], intensity_scale(i)))
            inten.append(combine_sources(parts, {"intensity": i}))
        ilabels = [f"intensity {i}" for i in ["0", "VI", "VII", "VIII", "IX"]]
        save(max_profiles(inten, ilabels), out / "intensity_max_sd")
        save(max_profiles(steady(inten), ilabels), out / "intensity_max_sd_steady")
        summary["intensity_steady"] = [
            {"value": i, **maxima(ds, STEADY_FROM_S)}
            for i, ds in zip(["0", "VI", "VII", "VIII", "IX"], inten, strict=True)
        ]
        summary["intensity"] = [
            {"value": i, **maxima(ds)}
            for i, ds in zip(["0", "VI", "VII", "VIII", "IX"], inten, strict=True)
        ]

    out.mkdir(parents=True, exist_ok=True)
    old = out / "studies.json"  # keep the tables of studies not redone in this call
    merged = {**(json.loads(old.read_text()) if old.exists() else {}), **summary}
    old.write_text(json.dumps(merged, indent=1))
    titles = {
        "sources_at_base": "210 km/h, V_app = ∞",
        "sources_at_base_steady": f"same, t ≥ {STEADY_FROM_S} s",
        "speed": "speed (km/h)",
        "speed_steady": f"speed, t ≥ {STEADY_FROM_S} s",
        "intensity": "intensity",
        "intensity_steady": f"intensity, t ≥ {STEADY_FROM_S} s",
    }
    for key, title in titles.items():
        if key in summary:
            print(table(summary[key], title))
            print()
    for s in summary.get("speed", []):
        print(s["value"], {k: v for k, v in s.items() if "probability" in k})
    return 0


if __name__ == "__main__":
    sys.exit(main())

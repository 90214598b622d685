"""Compare the registered track spectra: FRA grade 6 (the paper's), German low/high
disturbance, Chinese ballastless (TB/T 3352-2014); docs/decisions.md D-300 … D-308.

    python scripts/plot_track_spectra.py [--out docs/figures/track_spectra]

Writes a log-log figure of the one-sided spatial PSD S(Ω), m²/(rad/m), against wavelength
λ = 2π/Ω, m, per component, and prints a Markdown table of RMS values (mm) over each
spectrum's own band and over the paper band (1.11–120 m).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from vbipem.excitation import (
    PAPER_WAVELENGTHS_M,
    TrackSpectrum,
    band_from_wavelengths,
    make_track_spectrum,
)

COMPONENTS = ("vertical", "alignment", "cross_level", "gauge")
SPECTRA: list[tuple[str, TrackSpectrum, tuple[float, float]]] = [
    ("FRA grade 6", make_track_spectrum("FRA", grade=6), PAPER_WAVELENGTHS_M),
    ("German low", make_track_spectrum("german_low"), (1.0, 80.0)),
    ("German high", make_track_spectrum("german_high"), (1.0, 80.0)),
    ("China ballastless", make_track_spectrum("china_ballastless"), (2.0, 200.0)),
]


def rms_table() -> str:
    """Markdown table of RMS (mm) per spectrum and component, own band and paper band."""
    head = "| spectrum | band (m) | " + " | ".join(COMPONENTS) + " |"
    lines = [head, "|" + "---|" * (len(COMPONENTS) + 2)]
    for label, sp, own in SPECTRA:
        for lam in dict.fromkeys([own, PAPER_WAVELENGTHS_M]):
            band = band_from_wavelengths(*lam)
            cells = [
                f"{math.sqrt(sp.variance(c, band)) * 1e3:.4f}" if c in sp.components else "–"
                for c in COMPONENTS
            ]
            lines.append(f"| {label} | {lam[0]:g}–{lam[1]:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def figure() -> Figure:
    lam = np.geomspace(0.5, 300.0, 600)  # wavelength, m
    omega = 2.0 * math.pi / lam  # rad/m
    fig = Figure(figsize=(11, 8), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    for ax, comp in zip(axes.ravel(), COMPONENTS, strict=True):
        for i, (label, sp, own) in enumerate(SPECTRA):
            if comp not in sp.components:
                continue
            s = sp.psd(comp, omega)
            color = f"C{i}"
            ax.loglog(lam, s, lw=0.8, alpha=0.35, color=color)
            inside = (lam >= own[0]) & (lam <= own[1])  # bold inside the spectrum's band
            ax.loglog(lam[inside], s[inside], lw=1.8, color=color, label=label)
        ax.axvspan(*PAPER_WAVELENGTHS_M, color="0.9", zorder=0)
        ax.set_title(
            comp.replace("_", "-") + (" (no DOF in the coupled model)" * (comp == "gauge"))
        )
        ax.set_xlabel("wavelength λ = 2π/Ω (m)")
        ax.set_ylabel("one-sided PSD S(Ω) (m²/(rad/m))")
        ax.grid(alpha=0.3, which="major")
        ax.legend(fontsize=8)
    fig.suptitle(
        "Track-irregularity spectra (bold: each spectrum's stated band; grey: paper band "
        "1.11–120 m)"
    )
    return fig


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="docs/figures/track_spectra")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    figure().savefig(out.with_suffix(".png"), dpi=120)
    print(rms_table())
    return 0


if __name__ == "__main__":
    sys.exit(main())

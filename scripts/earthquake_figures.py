"""Figures and numbers of docs/earthquake.md and docs/validation.md: design spectra, their
compatible PSDs, the mean response spectrum of simulated motions, and the paper's intensity
table restated as expected peak ground accelerations.

    python scripts/earthquake_figures.py [--out docs/figures] [--samples 400]

For EN 1998-1 type 1 ground B (a_gR = 0.25 g), type 2 ground D (0.10 g, γ_I = 1.2),
GB 50011 (design basic acceleration 0.20 g, frequent earthquake, site II, group 2) and a
user's table: the compatible PSD of each (``vbipem.excitation.ground_psd``), ground-motion
samples from the MCM engine's synthesis (``vbipem.solvers.drivers.mcm.seismic_histories``, one
support, seed 3, independent of the corrective pass's), their 5 %-damped response spectra
(exact piecewise-linear oscillator) and the mean against the target. Writes
``earthquake_ec8.png``, ``earthquake_gb50011.png`` (target, mean of the samples, ±10 %,
and the PSD with its fitted Clough–Penzien spectrum), ``earthquake_validation.png`` (mean /
target for all four) and prints the intensity table and the measured ratios.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import vbipem
from vbipem.excitation import (
    CloughPenzien,
    design_spectrum,
    expected_peak_acceleration,
    fit_clough_penzien,
    ground_psd,
    response_spectrum,
)
from vbipem.excitation.compatible import Envelope
from vbipem.excitation.seismic import INTENSITY_PGA_G, STANDARD_GRAVITY
from vbipem.solvers.drivers.mcm import sample_rngs, seismic_histories

CASES = {
    "EC8 type 1, ground B, a_gR = 0.25 g": {
        "seismic.spectrum": "ec8",
        "seismic.ec8.ground_type": "B",
        "seismic.ec8.ag_g": 0.25,
    },
    "EC8 type 2, ground D, a_gR = 0.10 g, γ_I = 1.2": {
        "seismic.spectrum": "ec8",
        "seismic.ec8.type": 2,
        "seismic.ec8.ground_type": "D",
        "seismic.ec8.ag_g": 0.1,
        "seismic.ec8.importance": 1.2,
    },
    "GB 50011, 0.20 g frequent, site II, group 2": {
        "seismic.spectrum": "gb50011",
        "seismic.gb50011.design_acceleration_g": 0.2,
        "seismic.gb50011.site_class": "II",
        "seismic.gb50011.group": 2,
    },
    "table (0.1, 0.5, 1, 4 s; 0.5, 0.8, 0.4, 0.05 g)": {
        "seismic.spectrum": "table",
        "seismic.table.period_s": [0.1, 0.5, 1.0, 4.0],
        "seismic.table.sa_g": [0.5, 0.8, 0.4, 0.05],
    },
}
PERIODS = np.geomspace(0.05, 4.0, 40)
DT = 0.005


def _samples(case: vbipem.Case, n: int) -> np.ndarray:
    times = np.arange(0.0, 30.0, DT)
    acc = seismic_histories(case, np.array([0.0]), times, sample_rngs(3, n))[2][0]
    return np.asarray(response_spectrum(acc, DT, PERIODS) / STANDARD_GRAVITY)


def _spectrum_figure(label: str, case: vbipem.Case, sa: np.ndarray, path: Path) -> None:
    target = design_spectrum(case.seismic).sa_g(PERIODS)
    psd = ground_psd(case)
    band = case.seismic.band_rad_s
    cp = fit_clough_penzien(design_spectrum(case.seismic), band, Envelope())
    fig = Figure(figsize=(9.0, 3.6), layout="constrained")
    ax, bx = fig.subplots(1, 2)
    ax.fill_between(PERIODS, 0.9 * target, 1.1 * target, color="0.85", label="target ±10 %")
    ax.plot(PERIODS, target, "k-", lw=1.5, label="target")
    ax.plot(PERIODS, sa.mean(axis=1), "C0--", lw=1.5, label=f"mean of {sa.shape[1]} samples")
    ax.set(xscale="log", xlabel="period T (s)", ylabel="$S_a$ (g), 5 %", title=label)
    ax.legend(fontsize=8)
    w = np.geomspace(band[0], band[1], 400)
    bx.loglog(w, psd.psd(w), "C0-", label="compatible PSD")
    bx.loglog(w, cp.psd(w), "C1:", label="fitted Clough–Penzien")
    bx.set(xlabel="ω (rad/s)", ylabel="S(ω) (m$^2$ s$^{-3}$), two-sided")
    bx.legend(fontsize=8)
    fig.savefig(path, dpi=90)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="docs/figures")
    ap.add_argument("--samples", type=int, default=400)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    paper = vbipem.load_case("paper")
    fig = Figure(figsize=(6.5, 3.4), layout="constrained")
    ax = fig.subplots()
    ax.axhspan(0.9, 1.1, color="0.9", label="±10 %")
    for i, (label, over) in enumerate(CASES.items()):
        case = paper.with_overrides({**over, "analysis.sources": ["seismic"]})
        sa = _samples(case, args.samples)
        ratio = sa.mean(axis=1) / design_spectrum(case.seismic).sa_g(PERIODS)
        sel = PERIODS >= 0.1
        print(f"{label}: mean/target over 0.1-4 s {ratio[sel].min():.3f} … {ratio[sel].max():.3f}")
        ax.plot(PERIODS, ratio, f"C{i}-", lw=1.2, label=label)
        if i in (0, 2):
            name = "earthquake_ec8.png" if i == 0 else "earthquake_gb50011.png"
            _spectrum_figure(label, case, sa, out / name)
    ax.set(xscale="log", xlabel="period T (s)", ylabel="mean $S_a$ / target")
    ax.legend(fontsize=7, loc="lower left")
    fig.savefig(out / "earthquake_validation.png", dpi=90)
    band = tuple(paper.seismic.band_rad_s)
    print("intensity | PGA of Table 1 (g) | S0 Table 1 (m2 s-3) | expected PGA (g) | S0 for pga_g")
    for name, pga in INTENSITY_PGA_G.items():
        if name == "0":
            continue
        cp = CloughPenzien.from_intensity(name)
        e = expected_peak_acceleration(cp, band) / STANDARD_GRAVITY
        s0 = cp.s0 * (pga / e) ** 2
        print(f"{name} | {pga:.2f} | {cp.s0:.4e} | {e:.4f} | {s0:.4e}")
    sigma = math.sqrt(CloughPenzien.from_intensity("VI").variance(band))
    print(
        f"VI: sigma {sigma / STANDARD_GRAVITY:.5f} g, expected-peak factor "
        f"{expected_peak_acceleration(CloughPenzien.from_intensity('VI'), band) / sigma:.3f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

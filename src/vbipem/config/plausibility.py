"""Warnings for cases that run but defeat the model, and the sources that excite anything.

The warnings are logged on the ``vbipem.config`` logger by :func:`log_plausibility_warnings`,
the one call the run path makes.
"""

from __future__ import annotations

import logging
import math

from vbipem.config.case_view import CaseView
from vbipem.config.limits import MIN_STEPS_PER_PERIOD
from vbipem.config.run_in import run_in_warning

log = logging.getLogger("vbipem.config")


def effective_sources(case: CaseView) -> list[str]:
    """The sources of ``analysis.sources`` that excite anything, in their order: "track" needs
    a train (``train.cars``), "seismic" an earthquake (``seismic.intensity`` other than "0").
    The solvers build no excitation for the others."""
    return [
        src
        for src in case.analysis.sources
        if (src != "track" or case.train.cars)
        and (src != "seismic" or case.seismic.intensity != "0")
    ]


def _active_sources(case: CaseView) -> tuple[bool, bool]:
    """(track, seismic): whether each source excites anything (:func:`effective_sources`)."""
    eff = effective_sources(case)
    return "track" in eff, "seismic" in eff


def plausibility_warnings(case: CaseView) -> list[str]:
    """Warnings for values that run but defeat the model, each naming the key and value.

    - **Time step against the excitation band.** The highest frequency a source excites is
      f = V / λ_min for the track (``train.speed_kmh`` / 3.6 over
      ``track.irregularity.wavelength_m[0]``) and ω_max / 2π for the seismic source
      (``seismic.band_rad_s[1]``). The average-acceleration (trapezoidal) integrator is
      unconditionally stable and does not damp, so its error is the period elongation
      ΔT/T ≈ (2π f dt)² / 12 (below 2 steps per period the frequency is aliased altogether).
      The rule: warn when a period of f has fewer than ``MIN_STEPS_PER_PERIOD`` = 4 steps,
      twice the Nyquist rate, where the elongation reaches ≈ 21 %. The FRA spectra fall as
      Ω⁻⁴ at short wavelengths, so the band's top carries little of the variance and a
      coarser resolution there is tolerable: the paper case (dt = 2 ms, λ_min = 1.11 m) has
      4.8 steps per period at 420 km/h, the top of its speed study, and does not warn;
      ``dt_s = 0.1`` warns for either source.
    - **An empty train with the track source.** ``train.cars = []`` while
      ``analysis.sources`` has ``"track"``: no wheelset meets the irregularity, so the track
      source contributes nothing.
    - **No earthquake and nothing else.** ``seismic.intensity = "0"`` and no other source
      excites the model (:func:`effective_sources` is empty). With the track source and a
      train beside it, intensity 0 is the paper's no-earthquake point and does not warn.
    - **A design spectrum no stationary PSD matches.** ``seismic.spectrum`` a code spectrum
      or a table whose spectrum-compatible PSD misses the target by more than 5 % somewhere
      (:func:`vbipem.excitation.compatible.compatible_psd`): the message gives the mismatch.

    Pure: returns the list and logs nothing (:func:`log_plausibility_warnings` logs).
    """
    out: list[str] = []
    a = case.analysis
    dt = a.dt_s
    track_on, seismic_on = _active_sources(case)
    if "track" in a.sources and not case.train.cars:
        out.append(
            f"train.cars=[] while analysis.sources={list(a.sources)} contains 'track': "
            "with no wheelset on the track the irregularity excites nothing and the track "
            "source contributes no variance; add cars or drop 'track' from analysis.sources"
        )
    if "seismic" in a.sources and case.seismic.intensity == "0" and not effective_sources(case):
        out.append(
            f"seismic.intensity='0' (no earthquake) and no other source of analysis.sources="
            f"{list(a.sources)} excites the model: every standard deviation is zero; set "
            "seismic.intensity, or add 'track' to analysis.sources with a train"
        )
    if seismic_on and case.seismic.spectrum != "clough_penzien":
        # the design spectrum no stationary PSD matches within the tolerance (D-122)
        from vbipem.excitation.ground import ground_psd

        out.extend(getattr(ground_psd(case), "warnings", ()))
    run_in = run_in_warning(case)
    if run_in is not None:
        out.append(run_in)
    checks: list[tuple[float, str]] = []
    if track_on:
        lam = case.track.irregularity.wavelength_m[0]
        v = case.train.speed_m_s
        checks.append(
            (
                v / lam,
                f"the track source's highest frequency V / λ_min = train.speed_kmh="
                f"{case.train.speed_kmh:g} km/h ({v:.4g} m/s) / "
                f"track.irregularity.wavelength_m[0]={lam:g} m",
            )
        )
    if seismic_on:
        w_hi = case.seismic.band_rad_s[1]
        checks.append(
            (
                w_hi / (2.0 * math.pi),
                f"the seismic source's highest frequency seismic.band_rad_s[1]={w_hi:.6g} "
                "rad/s / 2π",
            )
        )
    for f, what in checks:
        steps = 1.0 / (dt * f)
        if steps < MIN_STEPS_PER_PERIOD * (1.0 - 1e-9):
            error = (
                "below 2 the frequency is aliased"
                if steps < 2.0
                else f"the period error (2π f dt)²/12 is {(2 * math.pi * f * dt) ** 2 / 12:.0%}"
            )
            out.append(
                f"analysis.dt_s={dt:g} s gives {steps:.3g} steps per period of {what} = "
                f"{f:.4g} Hz, fewer than {MIN_STEPS_PER_PERIOD:g} ({error}): use analysis.dt_s "
                f"<= {1.0 / (MIN_STEPS_PER_PERIOD * f):.3g} s"
            )
    return out


def log_plausibility_warnings(case: CaseView) -> list[str]:
    """Log every :func:`plausibility_warnings` message on the ``vbipem.config`` logger (level
    WARNING) and return them: the one call the run path makes."""
    warnings = plausibility_warnings(case)
    for w in warnings:
        log.warning("%s", w)
    return warnings

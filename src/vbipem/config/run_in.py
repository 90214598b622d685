r"""The run-in before t = 0 (``analysis.run_in_s``): a number as given, or ``"auto"`` sized
from the train's slowest vehicle mode (decisions.md D-69, D-70).

Before t = 0 the train runs from rest with the track input tapered in over the first
:data:`RUN_IN_TAPER_S` of the run-in (the C² smootherstep), then at full input. From the
end of the taper the response is the stationary one plus a free vibration that decays with
every vehicle mode's rate σ = ζω = −Re λ: its amplitude as e^{−σt}, its variance as
e^{−2σt}. ``"auto"`` gives

.. math:: T = T_\mathrm{taper} + \frac{\ln(1/\varepsilon)}{\sigma_\mathrm{min}},

σ_min the smallest decay rate of the cars of the train with their wheelsets held (the rigid
track of the approach under perfect contact), ε = :data:`RUN_IN_SD_TOLERANCE`: at t = 0 the
start transient's SD is below ε of the stationary SD (its variance below ε²), so every
output's SD is within ε of its stationary value (the SD of a sum is at most the sum of the
SDs). The variance alone would allow ln(1/ε²)/(2σ), the same time: what it does not bound
is the cross term between the transient and the stationary response, which on a grid of
discrete frequencies decays only as e^{−σt} (docs/validation.md "Run-in").

The decay rates come from the vehicle model (the car's assembled M, C, K); the vehicle layer
registers its function here (:func:`register_decay_rate`) when it is imported, which
``import vbipem`` does, so that the case schema does not import a layer above its own.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

#: length of the track-input taper at the start of the run-in, s (the whole run-in where it
#: is shorter)
RUN_IN_TAPER_S = 1.0
#: the start transient's SD relative to the stationary SD that ``"auto"`` allows at t = 0
RUN_IN_SD_TOLERANCE = 0.01
#: the longest run-in ``"auto"`` gives, s (the largest ``analysis.run_in_s`` accepted): a
#: car with a mode this slowly damped, or undamped, is not stationary at t = 0, and the
#: plausibility check says so
RUN_IN_MAX_S = 60.0

#: the slowest decay rate σ_min = min(−Re λ) of a car type (its VehicleParams), 1/s
_DECAY_RATE: list[Callable[[Any], float]] = []


def register_decay_rate(fn: Callable[[Any], float]) -> None:
    """Set the function giving a car type's slowest decay rate σ_min, 1/s (the vehicle
    layer's, :func:`vbipem.vehicle.car.slowest_decay_rate`)."""
    _DECAY_RATE[:] = [fn]


def run_in_for_decay_rate(sigma: float) -> float:
    """The ``"auto"`` run-in for the slowest decay rate ``sigma`` (1/s), s."""
    return RUN_IN_TAPER_S + math.log(1.0 / RUN_IN_SD_TOLERANCE) / sigma


def resolve_run_in_s(case: Any) -> float:
    """The run-in of ``case``, s: ``analysis.run_in_s`` where it is a number; for ``"auto"``
    :func:`run_in_for_decay_rate` of the slowest car type of the train (0 without a train)."""
    value = case.analysis.run_in_s
    if value != "auto":
        return float(value)
    types = sorted(set(case.train.cars))
    if not types:
        return 0.0
    if not _DECAY_RATE:
        raise RuntimeError(
            'analysis.run_in_s = "auto" needs the vehicle model: import vbipem (or '
            "vbipem.vehicle) first"
        )
    sigma = slowest_decay_rate(case)
    if not (sigma > 0.0 and math.isfinite(sigma)):
        return RUN_IN_MAX_S
    return min(run_in_for_decay_rate(sigma), RUN_IN_MAX_S)


def slowest_decay_rate(case: Any) -> float:
    """σ_min over the car types of the train, 1/s (inf without a train)."""
    types = sorted(set(case.train.cars))
    return min((_DECAY_RATE[0](case.vehicles[name]) for name in types), default=math.inf)


def run_in_warning(case: Any) -> str | None:
    """The plausibility warning of an ``"auto"`` run-in cut at :data:`RUN_IN_MAX_S`: the
    train is then not in its stationary state at t = 0."""
    if case.analysis.run_in_s != "auto" or not case.train.cars:
        return None
    sigma = slowest_decay_rate(case)
    if sigma > 0.0 and run_in_for_decay_rate(sigma) <= RUN_IN_MAX_S:
        return None
    return (
        f'analysis.run_in_s = "auto": the train\'s slowest vehicle mode decays at '
        f"{sigma:.3g} 1/s, so its start transient is not below {RUN_IN_SD_TOLERANCE:.0%} "
        f"of its SD after the longest run-in ({RUN_IN_MAX_S:g} s): the car SDs near t = 0 "
        "are too low; check the car's dampers"
    )

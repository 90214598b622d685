"""Fixed PEM frequency grids sized for the case a priori (decisions.md D-63).

A PEM variance is ∫ f(ω) dω over a grid of midpoints, f(ω) = S(ω) |ỹ(ω, t)|². By Poisson
summation a midpoint rule of local step Δω errs by the content of f at the lags
u = 2πj/Δω, j ≠ 0 (its Fourier transform in ω): the grid resolves f where its *alias lag*
2π/Δω exceeds every lag f holds. The lags f holds at ω come from two places:

- the inputs' own lags: |Σ_l H_l e^{−iωτ_l}|² carries e^{−iω(τ_l − τ_m)}, lags up to the
  longest τ (track: the train's length over V, first to last wheelset; seismic: the spread
  of the supports' arrival lags, the bridge's length over V_app for a coherent wave);
- the system's memory: a mode of damping ζ at ω rings for about 1/(ζω) per e-fold, so its
  resonance's lag content decays as e^{−ζωu}.

Both are cut off by the input's duration up to the window's end (the input is zero before it
starts: the train's run-in, the wave's arrival). The rule asks at every node ω_k

    Δω_k ≤ 2π / U(ω_k),   U(ω) = min(max(LAG_NODES · τ, K_MEMORY / (ζ_min ω)), T_w),

ζ_min the lightest modal damping of the bridge's Rayleigh damping at the modes kept, T_w the
input's duration. The memory term asks a constant relative step Δω/ω ≤ 2πζ_min/K_MEMORY
(the log grid), the lag term a constant step 2π/(LAG_NODES τ) (the uniform part of the
hybrid grid, D-21): the two grids already built are the ones the rule asks for, and the
rule's count for a grid of either kind is the fewest nodes that meet it everywhere.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vbipem.config import Case
from vbipem.coupling.system import CoupledSystem
from vbipem.solvers.blocks.source_blocks import (
    frequency_grid,
    hybrid_grid,
    lag_crossover,
    seismic_lag_span_s,
    track_band_rad_s,
)

log = logging.getLogger(__name__)

Array = NDArray[np.float64]

#: e-folds of the lightest-damped mode's ring-down the relative step resolves: Δω/ω ≤
#: 2πζ/K_MEMORY. The midpoint rule's error on a resonance of half-width ζω is about
#: 2 e^{−2πζω/Δω} of its variance at the worst position (a Lorentzian's Poisson sum), so 4
#: e-folds leave ≤ 3.7 % of the resonant variance, ≤ 1.8 % of its SD, at the worst phase
#: (decisions.md D-63: the paper's 200 log points over its seismic band sit there)
K_MEMORY = 4.0
#: the alias lag 2π/Δω reaches LAG_NODES times the longest input lag τ (nodes per period
#: 2π/τ): past τ the lag content is the ring-down of the pairs farthest apart. Measured
#: (D-63) on 10 spans under a wave at 100 m/s against the train with one car: alias lags of
#: 1.2 τ, 1.3 τ and 1.4 τ leave the bridge's lateral acceleration 1.4 %, 0.45 % and 0.26 %
#: off; on the bridge alone 0.8 τ and 0.95 τ leave it 18 % and 5.4 % off
LAG_NODES = 1.3


@dataclass(frozen=True)
class SourceRule:
    """What the rule reads for one source: its band (rad/s), its longest lag τ (s), the
    lightest modal damping ζ_min (–), the input's duration T_w (s) and the grid kind
    ("log", "uniform" or "hybrid" with ``crossover`` rad/s) its fixed grid is built on."""

    source: str
    low: float
    high: float
    lag_s: float
    zeta: float
    window_s: float
    kind: str
    crossover: float

    def lag_content_s(self, omega: Array) -> Array:
        """U(ω), s: the longest lag the integrand holds at ω (module docstring)."""
        om = np.asarray(omega, dtype=np.float64)
        memory = K_MEMORY / (self.zeta * om) if self.zeta > 0.0 else np.full(om.shape, np.inf)
        u = np.maximum(LAG_NODES * self.lag_s, memory)
        return np.asarray(np.minimum(u, self.window_s), dtype=np.float64)

    def grid(self, n: int) -> tuple[Array, Array]:
        """Nodes and weights (rad/s) of the source's fixed grid of n intervals."""
        if self.kind == "hybrid" and self.crossover < self.high:
            return hybrid_grid(self.low, self.high, n, self.crossover)
        kind = "log" if self.kind == "hybrid" else self.kind  # crossover beyond the band
        return frequency_grid(self.low, self.high, n, kind)

    def worst(self, n: int) -> float:
        """max over the nodes of Δω U / 2π on n intervals: ≤ 1 where the rule is met."""
        om, w = self.grid(n)
        return float(np.max(w * self.lag_content_s(om)) / (2.0 * math.pi))

    def count(self) -> int:
        """The fewest intervals of the source's grid kind that meet the rule at every node
        (its step scales as 1/n, so one estimate and a few checks find it)."""
        probe = 256
        n = max(2, math.ceil(probe * self.worst(probe) - 1e-9))
        while n > 2 and self.worst(n - 1) <= 1.0:
            n -= 1
        while self.worst(n) > 1.0:
            n += max(1, math.ceil(n * (self.worst(n) - 1.0)))
        return n


def lightest_damping(system: CoupledSystem, high: float) -> float:
    """ζ_min: the smallest Rayleigh damping ratio a₀/(2ω) + a₁ω/2 of the bridge (the
    structure's damping) at the kept modes below ``high`` rad/s (the fasteners and the
    vehicles only add damping); 0 where the bridge is undamped, inf with no mode below."""
    a0, a1 = system.structure.rayleigh
    om = np.asarray(system.modes.omega, dtype=np.float64)
    om = om[(om > 0.0) & (om <= high)]
    if om.size == 0:
        return math.inf
    return float(np.min(a0 / (2.0 * om) + a1 * om / 2.0))


def source_rules(case: Case, system: CoupledSystem, times: Array) -> list[SourceRule]:
    """The rule's inputs for the case's fixed-grid sources: "track" (one grid for every
    irregularity component, ``analysis.track_grid``) and "seismic" (the hybrid grid on its
    support lags, log without them), as :func:`vbipem.solvers.drivers.pem.pem_blocks` builds
    them."""
    out: list[SourceRule] = []
    window = float(times[-1] - times[0]) if times.size else 0.0
    if "track" in case.analysis.sources and system.n_wheelsets:
        kin = system.kinematics.with_window(case)
        lo, hi = track_band_rad_s(case)
        x = np.asarray(kin.x_w0, dtype=np.float64)
        lag = float(np.ptp(x)) / kin.speed_m_s if x.size > 1 else 0.0
        kind = case.analysis.track_grid
        out.append(
            SourceRule(
                "track",
                lo,
                hi,
                lag,
                lightest_damping(system, hi),
                window + case.run_in_s,
                kind,
                lag_crossover(lag),
            )
        )
    if "seismic" in case.analysis.sources and case.seismic.intensity != "0":
        lo, hi = case.seismic.band_rad_s
        lag = seismic_lag_span_s(case, system.structure.x_supports)
        out.append(
            SourceRule(
                "seismic",
                lo,
                hi,
                lag,
                lightest_damping(system, hi),
                window,
                "hybrid",
                lag_crossover(lag),
            )
        )
    return out


@dataclass(frozen=True)
class FixedCounts:
    """The counts of a fixed grid: per source ("track", "seismic") the count used and the
    rule's, and the warnings for a count the case set below the rule's."""

    used: dict[str, int]
    rule: dict[str, int]
    warnings: list[str]

    def attrs(self, names: list[str]) -> dict[str, Any]:
        """The result's attributes: ``n_frequencies_<name>`` and ``frequency_rule_<name>``
        per source block (``track_alignment`` … take the track's), and the warnings
        (``warnings``, joined; the result adds them to its own)."""
        out: dict[str, Any] = {"warnings": "; ".join(self.warnings)} if self.warnings else {}
        for name in names:
            src = "seismic" if name == "seismic" else "track"
            if src in self.used:
                out[f"n_frequencies_{name}"] = int(self.used[src])
            if src in self.rule:
                out[f"frequency_rule_{name}"] = int(self.rule[src])
        return out


def fixed_counts(
    case: Case, system: CoupledSystem, times: Array, log_warnings: bool = True
) -> FixedCounts:
    """Per source, the fixed count of ``analysis.n_frequencies`` against the rule's.

    ``"rule"`` (the paper preset's setting) takes the rule's count for each source. An
    integer is the case's own and is kept; where the rule asks for more, a warning names the
    key, the count and the rule's count (logged, and returned for the result's
    ``warnings`` attribute; ``log_warnings = False`` only returns them)."""
    n = case.analysis.n_frequencies
    if n == "auto":
        raise ValueError("fixed_counts: analysis.n_frequencies is 'auto'")
    sized = n == "rule"
    nf = 0 if sized else int(n)
    used: dict[str, int] = {}
    rule: dict[str, int] = {}
    warnings: list[str] = []
    for r in source_rules(case, system, times):
        need = r.count()
        rule[r.source] = need
        used[r.source] = need if sized else nf
        what = (
            f"the {r.source} source (longest lag {r.lag_s:.3g} s, lightest modal damping "
            f"{r.zeta:.3g}, input {r.window_s:.3g} s; decisions.md D-63)"
        )
        if sized:
            log.info("analysis.n_frequencies = rule: %d for %s", need, what)
        elif need > nf:
            warnings.append(
                f"analysis.n_frequencies={nf} is below the {need} frequencies the grid rule "
                f"asks for {what}: its SDs may be off by the grid's aliasing; set "
                f'analysis.n_frequencies >= {need}, "rule" or "auto"'
            )
    if log_warnings:
        for w in warnings:
            log.warning("%s", w)
    return FixedCounts(used, rule, warnings)

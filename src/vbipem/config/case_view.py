"""What the case's own checks read of a case: its sections and derived geometry.

:class:`~vbipem.config.Case` runs the size check (:mod:`vbipem.config.size`) when it is
validated and gives the plausibility warnings (:mod:`vbipem.config.plausibility`); those
modules read a case through :class:`CaseView`, which :class:`~vbipem.config.Case` satisfies,
so that they need not import the module that imports them.
"""

from __future__ import annotations

from typing import Protocol

from vbipem.config.analysis import AnalysisParams, SeismicParams
from vbipem.config.bridge import BridgeParams
from vbipem.config.system import TrackParams, TrainParams


class CaseView(Protocol):
    """The sections of a case and the geometry derived from them that the size check and
    the plausibility warnings read (all of them :class:`~vbipem.config.Case`'s)."""

    @property
    def train(self) -> TrainParams: ...

    @property
    def track(self) -> TrackParams: ...

    @property
    def bridge(self) -> BridgeParams: ...

    @property
    def seismic(self) -> SeismicParams: ...

    @property
    def analysis(self) -> AnalysisParams: ...

    @property
    def run_in_s(self) -> float:
        """The run-in before t = 0, s (``analysis.run_in_s`` resolved)."""
        ...

    def wheelset_offsets_m(self) -> list[float]:
        """x of every wheelset relative to the front wheelset at t = 0 (<= 0), m."""
        ...

    def approach_lengths_m(self) -> tuple[float, float]:
        """Resolved left and right approach lengths, m."""
        ...

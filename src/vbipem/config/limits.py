"""Field types, physical bounds and size limits of the case, and the base of its models.

Numbers are refused as booleans or strings (``True`` is not 1.0, ``"3"`` is not 3); the
bounds are physical (a speed, a span, a time step) and the size limits keep an analysis
within a workstation (see :func:`vbipem.config.analysis_size`).
"""

from __future__ import annotations

import numbers
import re
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field

G_ACC = 9.80665
"""Standard gravity, m s-2 (docs/conventions.md, "Units and axes")."""


# ---- numbers: no booleans, no strings ---------------------------------------------------------
def _real_number(v: Any) -> Any:
    """Let only real numbers through to pydantic's float conversion (which would take ``True``
    as 1.0 and ``"3"`` as 3.0)."""
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise ValueError(f"expected a number, not {type(v).__name__}")
    return v


def _integer(v: Any) -> Any:
    """Let only integers through (``3.0``, ``True`` and ``"3"`` are refused)."""
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        raise ValueError(f"expected an integer, not {type(v).__name__}")
    return v


#: every float of the case is one of these (ints are accepted and converted)
Float = Annotated[float, BeforeValidator(_real_number)]
FiniteFloat = Annotated[Float, Field(allow_inf_nan=False)]
PositiveFloat = Annotated[Float, Field(gt=0, allow_inf_nan=False)]
NonNegFloat = Annotated[Float, Field(ge=0, allow_inf_nan=False)]
#: every integer of the case
Int = Annotated[int, BeforeValidator(_integer)]
#: booleans: true/false only (not 1, "yes")
Bool = Annotated[bool, Field(strict=True)]

Component = Literal["alignment", "vertical", "cross_level"]
Source = Literal["seismic", "track"]


def _all_components() -> list[Component]:
    return ["alignment", "vertical", "cross_level"]


def _all_sources() -> list[Source]:
    return ["seismic", "track"]


INTENSITIES = ("0", "VI", "VII", "VIII", "IX")
SOURCES = ("seismic", "track")
IRREGULARITY_COMPONENTS = ("alignment", "vertical", "cross_level")

# ---- physical bounds ---------------------------------------------------------------------------
#: km/h. The wheel–rail speed record is 574.8 km/h (2007); the linear wheel–rail contact and
#: the measured irregularity spectra mean nothing far beyond it. 1000 km/h leaves room for
#: parametric studies and keeps the "auto" approaches (v · run-in) finite.
MAX_SPEED_KMH = 1000.0
#: m. Simply supported railway spans rarely exceed 150–200 m (steel trusses); 300 m is outside
#: practice for one Euler beam per span. Below 1 m a span is not a bridge span.
MIN_SPAN_M = 1.0
MAX_SPAN_M = 300.0
#: s. 10 steps per period at 10 kHz, well above the highest structural frequency the
#: fastener-spaced rail mesh represents (rail on fasteners ≈ 0.2 kHz, pinned–pinned between
#: 0.6 m fasteners ≈ 1.4 kHz).
MIN_DT_S = 1e-5

# ---- size of the analysis (analysis_size) -----------------------------------------------------
#: integrated time steps (run-in included): 270× the paper case at 210 km/h (11,215 steps,
#: 7,910 of them the run-in), enough for it at the smallest step MIN_DT_S (2.24 million); at
#: the paper case's ≈ 0.05 s per step this is already about 40 hours.
MAX_TIME_STEPS = 3_000_000
#: step in s = ln ω of the first pass of ``analysis.n_frequencies = "auto"``: a source's
#: pilot has at least ln(ω_hi/ω_lo) / AUTO_PILOT_STEP nodes (vbipem.solvers.sizing.auto_frequencies)
AUTO_PILOT_STEP = 0.06
#: degrees of freedom of the track–bridge structure: ≈ 60× the paper case, ≈ 37 km of track at
#: the 0.6 m fastener spacing; the 500-mode basis alone is then 2 GB.
MAX_STRUCTURE_DOFS = 500_000
#: bytes the arrays that are certain to exist may take (a lower bound of the run's memory)
MAX_MEMORY_BYTES = 32 * 2**30

#: a case name is a file stem under results/
NAME_PATTERN = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9._-]{0,99}")

#: fewest time steps per period of the highest excited frequency before plausibility_warnings
#: warns (its docstring gives the reasoning)
MIN_STEPS_PER_PERIOD = 4.0


class _Model(BaseModel):
    """Base of every table of the case: unknown keys are refused, values are frozen, and
    defaults are validated like given values."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=False, validate_default=True)

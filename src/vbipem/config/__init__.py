"""The case file: a validated, fully explicit description of one analysis.

A :class:`Case` is read from TOML (a preset name such as ``"paper"`` or a file path), may be
changed with dotted overrides (``case.with_overrides({"train.speed_kmh": 300})``) and written
back to TOML. All quantities are SI; the unit is part of every key name.

Validation refuses what cannot be meant: booleans or strings for numbers, values outside
physical bounds, and analyses too large for a workstation's memory (:func:`analysis_size`).
Values that run but defeat the model (e.g. a time step that cannot resolve the excitation)
are reported by :func:`plausibility_warnings`.

Everything is importable from ``vbipem.config``; the modules, each importing only those
before it (``case`` refers to ``size`` and ``plausibility`` and they to it for types only):

- ``limits``: field types (numbers that are not booleans or strings), physical bounds, size
  limits, the base model;
- ``registry``: the track spectra and coherency models the case is checked against, looked
  up in :mod:`vbipem.excitation` at validation time;
- ``system``: the cars, train, track and bridge tables (Tables 2 and 3);
- ``analysis``: the seismic, analysis and safety tables;
- ``plausibility``: :func:`plausibility_warnings`, :func:`effective_sources`;
- ``size``: :func:`analysis_size` and the size refusal;
- ``case``: :class:`Case`, :func:`case_from_dict`;
- ``loading``: :func:`load_case`, the presets, :func:`parse_set_option`, and a case's
  overrides of its preset (:func:`case_overrides`, :func:`case_display_name`,
  :func:`case_file_stem`, :func:`described_case`);
- ``keys``: the case-key listing :func:`case_keys`, :func:`format_case_keys`.
"""

from __future__ import annotations

from vbipem.config.analysis import AnalysisParams, SafetyParams, SeismicParams
from vbipem.config.case import Case, case_from_dict
from vbipem.config.keys import case_keys, format_case_keys
from vbipem.config.limits import (
    G_ACC,
    INTENSITIES,
    IRREGULARITY_COMPONENTS,
    MAX_MEMORY_BYTES,
    MAX_SPAN_M,
    MAX_SPEED_KMH,
    MAX_STRUCTURE_DOFS,
    MAX_TIME_STEPS,
    MIN_DT_S,
    MIN_SPAN_M,
    MIN_STEPS_PER_PERIOD,
    NAME_PATTERN,
    SOURCES,
    Bool,
    Component,
    FiniteFloat,
    Float,
    Int,
    NonNegFloat,
    PositiveFloat,
    Source,
)
from vbipem.config.loading import (
    PAPER_METHOD,
    PRESETS,
    case_display_name,
    case_file_stem,
    case_overrides,
    case_preset,
    described_case,
    load_case,
    parse_set_option,
)
from vbipem.config.plausibility import (
    effective_sources,
    log,
    log_plausibility_warnings,
    plausibility_warnings,
)
from vbipem.config.size import (
    AnalysisSize,
    analysis_size,
    analysis_window_s,
)
from vbipem.config.system import (
    BridgeParams,
    GirderParams,
    IrregularityParams,
    PierParams,
    TrackParams,
    TrainParams,
    VehicleParams,
)
from vbipem.errors import CaseError

__all__ = [
    "G_ACC",
    "INTENSITIES",
    "IRREGULARITY_COMPONENTS",
    "MAX_MEMORY_BYTES",
    "MAX_SPAN_M",
    "MAX_SPEED_KMH",
    "MAX_STRUCTURE_DOFS",
    "MAX_TIME_STEPS",
    "MIN_DT_S",
    "MIN_SPAN_M",
    "MIN_STEPS_PER_PERIOD",
    "NAME_PATTERN",
    "PAPER_METHOD",
    "PRESETS",
    "SOURCES",
    "AnalysisParams",
    "AnalysisSize",
    "Bool",
    "BridgeParams",
    "Case",
    "CaseError",
    "Component",
    "FiniteFloat",
    "Float",
    "GirderParams",
    "Int",
    "IrregularityParams",
    "NonNegFloat",
    "PierParams",
    "PositiveFloat",
    "SafetyParams",
    "SeismicParams",
    "Source",
    "TrackParams",
    "TrainParams",
    "VehicleParams",
    "analysis_size",
    "analysis_window_s",
    "case_display_name",
    "case_file_stem",
    "case_from_dict",
    "case_keys",
    "case_overrides",
    "case_preset",
    "described_case",
    "effective_sources",
    "format_case_keys",
    "load_case",
    "log",
    "log_plausibility_warnings",
    "parse_set_option",
    "plausibility_warnings",
]

"""The listing behind ``vbipem case keys``, kept importable under this name: it lives in
:mod:`vbipem.config.keys`."""

from __future__ import annotations

from vbipem.config.keys import (
    NOTES,
    SIZE_NOTE,
    SUFFIX_UNITS,
    TEXT_KEY_WIDTH,
    UNIT_BY_NAME,
    case_keys,
    describe_type,
    format_case_keys,
    format_value,
    unit_of,
)

__all__ = [
    "NOTES",
    "SIZE_NOTE",
    "SUFFIX_UNITS",
    "TEXT_KEY_WIDTH",
    "UNIT_BY_NAME",
    "case_keys",
    "describe_type",
    "format_case_keys",
    "format_value",
    "unit_of",
]

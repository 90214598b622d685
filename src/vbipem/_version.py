"""The package version (read by the result files' ``vbipem_version`` attribute)."""

from __future__ import annotations

__version__ = "0.1.0"

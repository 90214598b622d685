"""Exceptions that carry what a user needs to fix their input."""

from __future__ import annotations


class VbipemError(Exception):
    """Base class of vbipem's own errors."""


class CaseError(VbipemError, ValueError):
    """Bad case input. ``key`` names the offending case key (dotted) where known."""

    def __init__(self, message: str, key: str | None = None) -> None:
        super().__init__(message)
        self.key = key


class NotAvailableError(VbipemError):
    """A capability that this version of vbipem does not provide yet."""

"""Exceptions that carry what a user needs to fix their input."""

from __future__ import annotations

from typing import Any


class VbipemError(Exception):
    """Base class of vbipem's own errors."""


class CaseError(VbipemError, ValueError):
    """Bad case input. ``key`` names the offending case key (dotted) where known."""

    def __init__(self, message: str, key: str | None = None) -> None:
        super().__init__(message)
        self.key = key


class NotAvailableError(VbipemError):
    """A capability that this version of vbipem does not provide yet."""


class WriteError(VbipemError, OSError):
    """A result could not be written: the disk or the quota is full, the file is too large
    for the file system, an I/O error. ``errno``, ``strerror`` and ``filename`` are the
    operating system's; ``note`` is an optional hint appended to the message. The message
    reads ``no space left on device writing results/r.nc``."""

    def __init__(self, errno: int, strerror: str, filename: str, note: str = "") -> None:
        super().__init__(errno, strerror, filename)
        self.note = note

    def __str__(self) -> str:
        what = str(self.strerror or "cannot write")
        text = f"{what[:1].lower()}{what[1:]} writing {self.filename}"
        return f"{text}; {self.note}" if self.note else text

    def __reduce__(self) -> tuple[Any, ...]:  # pickles whole (from pool and Dask workers)
        return (type(self), (self.errno, self.strerror, self.filename, self.note))

"""``python -m vbipem`` = the ``vbipem`` command."""

from vbipem.cli import entry

entry()

"""vbipem.coupling."""

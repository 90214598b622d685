"""vbipem.response."""

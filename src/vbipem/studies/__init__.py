"""vbipem.studies."""

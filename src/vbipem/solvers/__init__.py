"""vbipem.solvers."""

"""How large a run is: the PEM frequency grids sized a priori (``frequency_rule``) or to a stated
accuracy (``auto_frequencies``), and the estimate of a run before it is computed
(``run_estimate``, ``vbipem run --dry-run``)."""

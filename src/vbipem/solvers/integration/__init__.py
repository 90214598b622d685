"""The time stepping: the one stepping loop (``stepper``), its formulations (``modal_trapezoid``,
``residual_trapezoid``, ``newmark``), what a step is handed (``step_inputs``) and the per-step
operators shared by forked workers (``shared_operator``)."""

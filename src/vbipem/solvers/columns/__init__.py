"""The columns through the coupled system: the engine that steps the blocks and evaluates the
outputs (``engine``), the PEM column sums in one process or over forked workers (``accumulate``)
and on a Dask cluster (``dask_columns``)."""

"""The drivers: PEM (``pem``), MCM (``mcm``), deterministic histories (``deterministic``) and the
recorded-accelerogram history (``history``), one case by its method (``case_runner``) and a model
built once for many cases (``solver_model``)."""

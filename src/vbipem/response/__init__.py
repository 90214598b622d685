"""vbipem.response: the output definitions and the first-passage statistics of PEM results."""

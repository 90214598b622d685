"""Every path of the time stepping gives the stored numbers of the verified formulation.

These are regression fixtures of the verified formulation (tests/_regression.py: the cases,
what each exercises, and how the files are written; the commit they were computed with is
each file's ``source_commit`` attribute). The physics of every path is tested elsewhere
(closed forms, OpenSees, PEM against MCM: docs/validation.md); this test only fails where a
change of the code moves a result by more than round-off: every variable of the result
dataset must equal the stored one to 1e-12 of that variable's largest magnitude (the
integrators run on one BLAS thread, whose sums are reproducible to a few ulps).
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from tests._regression import CASES, RegressionCase

#: relative to each variable's largest stored magnitude
RTOL = 1e-12


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_result_equals_the_stored_fixture(case: RegressionCase) -> None:
    with xr.open_dataset(case.path) as f:
        ref = f.load()
    got = case.result()
    assert set(got.data_vars) == set(ref.data_vars)
    assert dict(got.sizes) == dict(ref.sizes)
    bad = []
    for name in [*ref.data_vars, *ref.coords]:
        a, b = np.asarray(got[name].values), np.asarray(ref[name].values)
        assert a.shape == b.shape, name
        if not np.issubdtype(b.dtype, np.number):
            assert np.array_equal(a, b), name
            continue
        scale = float(np.nanmax(np.abs(b))) if b.size else 0.0
        err = float(np.nanmax(np.abs(a - b))) if b.size else 0.0
        assert np.array_equal(np.isnan(a), np.isnan(b)), name
        if err > RTOL * scale:
            bad.append(f"{name}: {err:.3g} of {scale:.3g}")
    assert not bad, "results moved:\n" + "\n".join(bad)

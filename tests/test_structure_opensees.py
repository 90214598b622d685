"""The bridge (girders, piers, bearings; no track) against an independent OpenSeesPy model.

Two routes to one answer: vbipem's vectorised assembly with master–slave bearings versus
OpenSees (McKenna et al., OpenSees, PEER/UC Berkeley; ``elasticBeamColumn`` with consistent
mass, ``equalDOF`` bearings, ``fix`` at abutments and pier bases, LAPACK eigen analysis),
built from the case data alone (:func:`tests.crosscheck.opensees_model.bridge_frequencies_hz`).

The default tests compare vbipem with OpenSees' frequencies stored in
``tests/data/opensees_bridge_frequencies.json`` (OpenSeesPy 3.7.1, written by
``python -m tests.crosscheck.regenerate``) and need no OpenSees; the last test runs OpenSees
and checks that the stored frequencies are still what it gives.

Why the tolerances:

* Both codes are Euler–Bernoulli frames on the same mesh with consistent mass, so without a
  bearing offset they assemble the same matrices and the frequencies differ by the eigen
  solvers' round-off. A backward-stable solver gives an eigenvalue λ to ε_mach λ_max, a
  relative ε_mach λ_max/λ; a frequency to half that: with λ_max/λ_1 = 3.5·10⁷ for the paper
  bridge, 3.9e-9 per code, so the test allows 1e-8 (:data:`ROUNDOFF_RTOL`; observed max
  |f/f_ref − 1| = 1.9e-11 over the paper bridge's 20, among them a 9-fold eigenvalue). The
  stored frequencies keep 17 significant digits (JSON of float64): nothing. 1e-8 is 10⁶
  below the 1.6 % that a different mass distribution gives (OpenSees' ``-jntOffset``, which
  does not carry the consistent mass through the offset).
* With a bearing offset vbipem ties the bearing to the girder by an exact rigid arm
  (master–slave), OpenSees by a massless elastic arm 10⁴ times stiffer than the girder: the
  arm's flexibility lowers the frequencies by O(10⁻⁷) (observed 1.9e-7). The test allows
  1e-5.
* The 1 % the model is required to meet is checked as well; the tight tolerances say that it
  is met because the discretisations coincide, not by chance.
* The stored frequencies are what OpenSees gives now: the same matrices through LAPACK,
  which on another LAPACK build may move them by the solver's bound above, ε_mach
  λ_max/λ_1 between two runs (paper bridge 7.9e-9, offset bridge with λ_max/λ_1 = 4.3·10⁵
  9.5e-11): allowed 1e-8 and 1e-10 (:data:`LIVE_RTOL`; observed: identical on
  regeneration).
"""

from __future__ import annotations

import numpy as np
import pytest
from tests.crosscheck.reference import BRIDGE_CASES, load_frequencies, require_opensees

from vbipem.structure import modes_table

#: frequencies of the same matrices in two codes: twice ½ ε_mach λ_max/λ_1 (paper bridge)
ROUNDOFF_RTOL = 1e-8
#: OpenSees now against OpenSees stored: ε_mach λ_max/λ_1 of each case, rounded up
LIVE_RTOL = {"paper_bridge": 1e-8, "offset_bridge": 1e-10}


def _vbipem_hz(name: str) -> np.ndarray:
    spec = BRIDGE_CASES[name]
    return np.array([r["frequency_hz"] for r in modes_table(spec.case(), "bridge", spec.n_modes)])


def test_paper_bridge_first_20_frequencies_match_stored_opensees() -> None:
    """First 20 natural frequencies of the paper bridge (10 spans, 9 piers; the bridge part
    of ``vbipem modes``): within 1 % of OpenSees, in fact within round-off (1e-8)."""
    ours = _vbipem_hz("paper_bridge")
    ref = load_frequencies("paper_bridge")
    assert ref.size == 20
    np.testing.assert_allclose(ours, ref, rtol=1e-2)
    np.testing.assert_allclose(ours, ref, rtol=ROUNDOFF_RTOL)


def test_reduced_bridge_with_bearing_offset_matches_stored_opensees() -> None:
    """Three spans with the girder centroid 1.2 m above the bearings: vbipem's master–slave
    rigid arm (u_x = u_x,s + e θy, u_y = u_y,s − e θx) against OpenSees with explicit, nearly
    rigid, massless arms; first 12 frequencies within 1 %, in fact within 1e-5."""
    ours = _vbipem_hz("offset_bridge")
    ref = load_frequencies("offset_bridge")
    assert ref.size == 12
    np.testing.assert_allclose(ours, ref, rtol=1e-2)
    np.testing.assert_allclose(ours, ref, rtol=1e-5)


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(n, marks=pytest.mark.slow) if n == "paper_bridge" else n
        for n in sorted(BRIDGE_CASES)
    ],
)
def test_stored_bridge_frequencies_are_what_opensees_gives(name: str) -> None:
    """OpenSees run now gives the stored frequencies (the paper bridge's, about a minute on
    the 2-core machine, with the slow set)."""
    require_opensees()
    from tests.crosscheck.opensees_model import bridge_frequencies_hz

    spec = BRIDGE_CASES[name]
    np.testing.assert_allclose(
        bridge_frequencies_hz(spec.case(), spec.n_modes),
        load_frequencies(name),
        rtol=LIVE_RTOL[name],
    )

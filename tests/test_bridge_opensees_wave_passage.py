"""Bridge-only multi-support wave passage on the mixed bridge: vbipem's PEM against a route
built on an independent OpenSeesPy model (two routes to one answer).

The mixed bridge of :mod:`tests.test_bridge_opensees_mixed` (a 40 + 64 + 40 m continuous
unit held at its second support, simply supported spans of 24 and 32 m, piers of 6, 12 and
20 m, fixed and sliding bearings), no train, the lateral seismic source reaching support j
at τ_j = x_j / V_app with V_app = 500 m/s (Eq. 9), a stationary Clough–Penzien input (the
modulation g = 1 from 0.01 s on). vbipem: ``pem_driver`` (pseudo excitations Eqs. 42–44,
quasi-static decomposition Eqs. 34–40, Newmark steps, Σ|ỹ|² of Eq. 54), the SD at the end
of the analysis. OpenSees: :func:`tests.crosscheck.opensees_any_bridge.
any_bridge_lateral_wave_passage` takes the modes, modal masses, modal loads (support
reactions of each vibrating mode shape) and the quasi-static influence (a static analysis
per displaced support) from the OpenSees model built from the case keys, and the SD is
2∫|y(ω)|² S(ω) dω over the band with the modal response (Ω² − ω̂² + iω̂c)⁻¹ f (Der Kiureghian
& Neuenhofer 1992; the frequency-domain route of tests/test_pem_closed_forms.py), ω̂ the
Newmark step's frequency. The requirement is 3 % for the midspan lateral displacement and
acceleration SDs of every span; both routes use the same number of modes of the same
discrete bridge, so what remains is PEM's frequency quadrature and the decayed start
transient (docs/validation.md, "Any bridge", gives the observed values). The lag matters:
the uniform input (V_app = ∞) moves the accelerations by more than 3 %.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from tests.crosscheck.reference import require_opensees
from tests.test_bridge_opensees_mixed import MIXED_BRIDGE

from vbipem.config import load_case
from vbipem.coupling.system import build_system
from vbipem.solvers.blocks.source_blocks import seismic_spectrum
from vbipem.solvers.drivers.pem import pem_driver

V_APP = 500.0
#: no train, the lateral seismic source alone, a stationary input (tests/test_pem_closed_forms)
WAVE_PASSAGE: dict[str, Any] = {
    **MIXED_BRIDGE,
    "train.cars": [],
    "analysis.sources": ["seismic"],
    "analysis.run_in_s": 0.0,
    "analysis.bridge_acceleration_cutoff_hz": "none",
    "seismic.v_app_m_s": V_APP,
    "seismic.tb_s": 0.01,
    "seismic.tc_s": 100.0,
    "seismic.ground_motion": "paper",
}


def _compare(
    n_modes: int, n_frequencies: int, t_end_s: float, dt_s: float
) -> dict[str, np.ndarray]:
    require_opensees()
    from tests.crosscheck.opensees_any_bridge import any_bridge_lateral_wave_passage

    case = load_case("paper").with_overrides(
        {
            **WAVE_PASSAGE,
            "analysis.n_modes": n_modes,
            "analysis.n_frequencies": n_frequencies,
            "analysis.t_end_s": t_end_s,
            "analysis.dt_s": dt_s,
        }
    )
    ds = pem_driver(case, system=build_system(case, with_seismic=True))
    transfer = any_bridge_lateral_wave_passage(case, n_modes, case.analysis.dt_s)
    w = np.geomspace(*case.seismic.band_rad_s, 100_001)
    s = seismic_spectrum(case).psd(w)

    def sd(v_app: float) -> tuple[np.ndarray, np.ndarray]:
        d, a = transfer(w, v_app)
        return tuple(  # type: ignore[return-value]
            np.sqrt(2 * np.trapezoid(np.abs(y) ** 2 * s[:, None], w, axis=0)) for y in (d, a)
        )

    ref_d, ref_a = sd(V_APP)
    _, uni_a = sd(np.inf)
    return {
        "disp": ds["bridge_lateral_displacement"].values[-1] / ref_d - 1,
        "acc": ds["bridge_lateral_acceleration"].values[-1] / ref_a - 1,
        "uniform": uni_a / ref_a - 1,
    }


def _check(r: dict[str, np.ndarray]) -> None:
    assert r["disp"].size == len(MIXED_BRIDGE["bridge.spans_m"])
    assert np.max(np.abs(r["disp"])) < 0.03, r
    assert np.max(np.abs(r["acc"])) < 0.03, r
    assert np.max(np.abs(r["uniform"])) > 0.03, r


def test_mixed_bridge_wave_passage_sd_matches_opensees_reduced() -> None:
    """12 modes, 220 frequencies, 8 s in steps of 5 ms: every span's midspan lateral
    displacement and acceleration SD within 3 % of the OpenSees route."""
    _check(_compare(12, 220, 8.0, 0.005))


@pytest.mark.slow
def test_mixed_bridge_wave_passage_sd_matches_opensees() -> None:
    """40 modes, 400 frequencies, 10 s in the paper's 2 ms steps: within 3 % of the
    OpenSees route."""
    _check(_compare(40, 400, 10.0, 0.002))

"""The car body under uniform ground motion on a rigid-base approach: the consistent ground
motion (decisions.md D-37) lets its lateral acceleration SD rise to the plateau without the
overshoot of the paper's Eqs. 43–44.

Case: one motor car at 50 km/h starting 100 m before the bridge (it stays on the left
approach for the 4 s record), V_app = ∞, seismic source only, PEM on 80 frequencies. The
plateau is the mean SD over 3–4 s (the strong phase; g = 1 from t_b = 0.5 s). Measured:
paper 0.0575 m/s² plateau, maximum 0.0667 at t = 0.84 s (+16.1 %); consistent 0.0572 plateau,
maximum over the first 2 s 0.0569 (−0.5 %). The margins: consistent at most +2 % above the
plateau, paper at least +10 %.
"""

from __future__ import annotations

import numpy as np
import pytest

from vbipem.api import run_pem
from vbipem.config import Case

REDUCED = {
    "bridge.n_spans": 1,
    "bridge.elements_per_span": 4,
    "analysis.rail_model": "modal",
    "train.cars": ["motor"],
    "train.speed_kmh": 50.0,
    "train.front_position_m": -100.0,
    "analysis.n_modes": 20,
    "analysis.n_frequencies": 80,
    "analysis.dt_s": 0.005,
    "analysis.run_in_s": 0.0,
    "analysis.t_end_s": 4.0,
    "analysis.sources": ["seismic"],
    "seismic.v_app_m_s": float("inf"),
}


def car_body_sd(case: Case, kind: str) -> tuple[np.ndarray, np.ndarray]:
    ds = run_pem(case.with_overrides({**REDUCED, "seismic.ground_motion": kind}))
    sd = ds["car_lateral_acceleration"]
    return np.asarray(ds["time"]), np.asarray(sd.isel(car=0))


@pytest.mark.parametrize(
    ("kind", "low", "high"), [("consistent", None, 1.02), ("paper", 1.10, None)]
)
def test_car_body_rises_to_its_plateau_without_overshoot(
    paper_case: Case, kind: str, low: float | None, high: float | None
) -> None:
    t, sd = car_body_sd(paper_case, kind)
    plateau = float(np.mean(sd[(t >= 3.0) & (t <= 4.0)]))
    rise = t <= 2.0
    peak = float(np.max(sd[rise]))
    assert plateau > 0.0
    if high is not None:
        assert peak <= high * plateau
    if low is not None:
        assert peak >= low * plateau
        assert 0.6 <= float(t[rise][np.argmax(sd[rise])]) <= 1.1  # the overshoot follows t_b

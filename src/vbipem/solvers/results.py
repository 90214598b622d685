"""Result datasets in the schema of INTERFACE.md ("Result files")."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray

import vbipem
from vbipem.config import Case
from vbipem.coupling.system import CoupledSystem
from vbipem.response.outputs import DIRECT_SD, OUTPUTS, OutputLayout, output_layout

Array = NDArray[np.float64]


def build_dataset(
    case: Case,
    system: CoupledSystem,
    times: Array,
    sources: list[str],
    variance: Array,
    moments: Array | None,
    method: str,
    extra_attrs: dict[str, Any],
    layout: OutputLayout | None = None,
) -> xr.Dataset:
    """Assemble the result Dataset.

    Parameters
    ----------
    variance
        (n_sources, n_t, n_out) variance of every output per source (Eq. 53 sums them).
    moments
        (3, n_sources, n_t, n_out) spectral moments λ0, λ1, λ2 (PEM) or None (MCM).
    """
    nw = system.n_wheelsets
    lay = layout or output_layout(case.bridge.n_spans, len(case.train.cars), nw)
    total = variance.sum(axis=0) if sources else np.zeros((times.size, lay.size))
    sd = np.sqrt(np.maximum(total, 0.0))
    dims_of = {name: dim for name, (dim, _, _) in OUTPUTS.items()}
    coords: dict[str, Any] = {
        "time": ("time", times, {"units": "s", "long_name": "time since t = 0"}),
        "span": ("span", np.arange(1, case.bridge.n_spans + 1), {"long_name": "span number"}),
        "car": ("car", np.arange(1, len(case.train.cars) + 1), {"long_name": "car number"}),
        "wheelset": (
            "wheelset",
            np.arange(1, nw + 1),
            {"long_name": "wheelset number from the front"},
        ),
        "source": ("source", np.array(sources, dtype=object) if sources else np.array([], "U1")),
    }
    data: dict[str, Any] = {}
    for name in DIRECT_SD:
        _, units, long = OUTPUTS[name]
        data[name] = (
            ("time", dims_of[name]),
            sd[:, lay.slices[name]],
            {"units": units, "long_name": long, "statistic": "standard deviation"},
        )
    pbar = system.train.P_bar if nw else np.zeros(0)
    sl, sr = sd[:, lay.slices["wheel_left_load"]], sd[:, lay.slices["wheel_right_load"]]
    data["offload_factor"] = (
        ("time", "wheelset"),
        np.maximum(sl, sr) / pbar[None, :] if nw else np.zeros((times.size, 0)),
        {
            "units": "1",
            "long_name": "offload factor (Eq. 61, larger of the two wheels)",
            "statistic": "standard deviation",
        },
    )
    data["static_wheel_load"] = (
        ("wheelset",),
        pbar,
        {"units": "N", "long_name": "mean static wheel load P̄ of the wheelset"},
    )
    for name in (*DIRECT_SD, "wheel_left_load", "wheel_right_load"):
        _, units, long = OUTPUTS[name]
        d = dims_of[name]
        data[f"{name}_variance"] = (
            ("source", "time", d),
            variance[:, :, lay.slices[name]],
            {"units": f"({units})2", "long_name": f"variance of {long}, per source"},
        )
        if moments is not None:
            for order in (1, 2):
                data[f"{name}_lambda{order}"] = (
                    ("source", "time", d),
                    moments[order][:, :, lay.slices[name]],
                    {
                        "units": f"({units})2 (rad/s){order}",
                        "long_name": f"spectral moment lambda{order} of {long}, per source",
                    },
                )
    v_app = case.seismic.v_app_m_s
    attrs: dict[str, Any] = {
        "method": method,
        "sources": ",".join(case.analysis.sources),
        "speed_kmh": case.train.speed_kmh,
        "intensity": case.seismic.intensity,
        "v_app_m_s": v_app if not math.isinf(v_app) else np.inf,
        "dt_s": case.analysis.dt_s,
        "n_modes": system.n_q,
        "vbipem_version": vbipem.__version__,
        "case_toml": case.to_toml(),
        "seismic_formulation": case.analysis.seismic_formulation,
        "title": f"vbipem {method.upper()} standard deviations: {case.name}",
        "conventions": "CF-1.8; SI units; x along track, y lateral (left), z up",
    }
    attrs.update(extra_attrs)
    return xr.Dataset(data, coords=coords, attrs=attrs)

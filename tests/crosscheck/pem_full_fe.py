"""PEM standard deviations of vbipem against the full finite-element model driven by the same
pseudo-excitation columns (no modal truncation, sparse direct solves,
:func:`tests.crosscheck.full_fe.simulate_full`).

One motor car over two spans, the track source (24 frequencies per component), elastic
contact (Hertz vertically, decisions.md D-40), 0.5 s run-in and a 1 s window; the reference at
dt = 0.5 ms with its bridge accelerations through the same 30 Hz low-pass. The reference
needs a finite lateral contact spring (10⁹ N/m per wheelset, decisions.md D-40), which
vbipem's elastic contact does not have (it is Hertzian vertically and rigid laterally):
vbipem runs with the same spring here (:func:`same_lateral_contact`). Tested (210 km/h)
in tests/test_rail_residual.py (slow); the table of docs/validation.md is

    python -m tests.crosscheck.pem_full_fe [--speed 210] [--cache results/full_fe_210.npz]
                                           [--dts 2,1,0.5] [--modes 40,250] [--unwarped]
                                           [--basis-check]

(the reference takes about 15 minutes; ``--cache`` keeps it for the next call).
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import scipy.signal as ss

import vbipem
from vbipem.config import Case, load_case

#: outputs compared (their SD's largest value over time and elements)
OUTPUTS = (
    "wheel_vertical_force",
    "wheel_lateral_force",
    "car_vertical_acceleration",
    "car_lateral_acceleration",
    "bridge_vertical_acceleration",
    "bridge_lateral_acceleration",
)
DT_REF = 5e-4
CUTOFF_HZ = 30.0


def base_case(speed_kmh: float = 210.0) -> Case:
    """The reduced case both models run (module docstring)."""
    return load_case("paper").with_overrides(
        {
            "bridge.n_spans": 2,
            "train.cars": ["motor"],
            "train.speed_kmh": speed_kmh,
            "analysis.sources": ["track"],
            "analysis.contact": "hertz_linear",
            "analysis.t_end_s": 1.0,
            "analysis.run_in_s": 0.5,
            "analysis.n_frequencies": 24,
        }
    )


def reference_sds(base: Case) -> dict[str, float]:
    """Largest SD of every output of :data:`OUTPUTS` and of the offload factor through the
    full model (dt = 0.5 ms), Σ |ỹ|² over the PEM columns."""
    from tests.crosscheck.full_fe import simulate_full

    from vbipem.response.low_pass import low_pass_sos
    from vbipem.solvers.drivers.pem import pem_blocks
    from vbipem.solvers.integration.modal_trapezoid import prepared_system

    ref_case = base.with_overrides({"analysis.dt_s": DT_REF, "analysis.n_modes": 10})
    ref_sys = prepared_system(ref_case)
    # the pseudo-excitation runs at prewarped frequencies (D-48): the filter matched to them
    sos = low_pass_sos(CUTOFF_HZ, DT_REF, prewarped_input=ref_case.analysis.frequency_prewarp)
    names = (*OUTPUTS, "wheel_left_load", "wheel_right_load")
    var: dict[str, Any] = {}
    for block in pem_blocks(ref_case, ref_sys)[0]:
        full = simulate_full(ref_sys, block)
        for k in names:
            y = np.asarray(getattr(full, k))
            if k.startswith("bridge"):
                y = ss.sosfilt(sos, y, axis=0)
            var[k] = var.get(k, 0.0) + (np.abs(y) ** 2).sum(axis=-1)
    pbar = vbipem.run_pem(
        base.with_overrides({"analysis.t_end_s": 0.01, "analysis.n_frequencies": 2}),
        progress=False,
    )["static_wheel_load"].values
    ref = {k: float(np.sqrt(var[k]).max()) for k in OUTPUTS}
    loads = np.sqrt(np.maximum(var["wheel_left_load"], var["wheel_right_load"]))
    ref["offload_factor"] = float((loads / pbar[None, :]).max())
    return ref


@contextmanager
def same_lateral_contact() -> Iterator[None]:
    """vbipem's Hertzian contact flexibility with the reference's lateral spring in series:
    2/k at each rail's lateral contact point, which Γ (lateral row (½, 0, ½, 0)) turns into
    1/k on the wheelset's lateral DOF."""
    from tests.crosscheck.full_fe import LATERAL_CONTACT_N_M

    from vbipem.coupling.system import CoupledSystem

    hertz = CoupledSystem.hertz_flexibility

    def with_lateral(self: CoupledSystem) -> Any:
        F = hertz(self)
        F[:, 0, 0] += 2.0 / LATERAL_CONTACT_N_M
        F[:, 2, 2] += 2.0 / LATERAL_CONTACT_N_M
        return F

    CoupledSystem.hertz_flexibility = with_lateral  # type: ignore[method-assign]
    try:
        yield
    finally:
        CoupledSystem.hertz_flexibility = hertz  # type: ignore[method-assign]


def vbipem_sds(base: Case, **overrides: Any) -> dict[str, float]:
    """The same largest SDs by ``vbipem.run_pem`` (40 bridge modes, dt = 1 ms unless
    overridden), with the reference's lateral contact spring."""
    sets = {"analysis.dt_s": 1e-3, "analysis.n_modes": 40} | {
        f"analysis.{k}": v for k, v in overrides.items()
    }
    with same_lateral_contact():
        ds = vbipem.run_pem(base.with_overrides(sets), progress=False)
    return {k: float(ds[k].max()) for k in (*OUTPUTS, "offload_factor")}


def uncapped_sds(base: Case, share: float, n_modes: int, coupling_m: float) -> dict[str, float]:
    """:func:`vbipem_sds` at dt = 2 ms with the bridge basis not stopped at the rails' lowest
    mode (decisions.md D-49): the lowest ``n_modes`` modes of rail energy share ≤ ``share``
    among the structure's lowest 1,500, and wheelsets up to ``coupling_m`` apart sharing
    residual terms (the default stops the basis and couples within 6 m)."""
    import vbipem.coupling.residual_coordinates as cres
    import vbipem.coupling.system as csys
    from vbipem.structure.modal import Modes, modal_basis
    from vbipem.structure.residual_band import rail_energy_fraction

    def basis(structure: Any, n: int, max_frequency_hz: float | None = None) -> Modes:
        m = modal_basis(structure, 1500)
        idx = np.flatnonzero(rail_energy_fraction(structure, m) <= share)[:n]
        return Modes(m.omega[idx], m.phi[:, idx])

    saved = csys.bridge_modes, cres.RESIDUAL_COUPLING_M
    csys.bridge_modes, cres.RESIDUAL_COUPLING_M = basis, coupling_m  # type: ignore[assignment]
    try:
        return vbipem_sds(base, dt_s=2e-3, n_modes=n_modes)
    finally:
        csys.bridge_modes, cres.RESIDUAL_COUPLING_M = saved


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--speed", type=float, default=210.0)
    ap.add_argument("--cache", type=Path, default=None)
    ap.add_argument("--dts", default="2,1", help="vbipem's time steps, ms, comma-separated")
    ap.add_argument("--modes", default="40", help="vbipem's bridge modes, comma-separated")
    ap.add_argument(
        "--basis-check",
        action="store_true",
        help="also the bases not stopped at the rails' lowest mode (decisions.md D-49)",
    )
    ap.add_argument(
        "--unwarped",
        action="store_true",
        help="also vbipem without the prewarped track input (analysis.frequency_prewarp)",
    )
    args = ap.parse_args()
    dts = [1e-3 * float(v) for v in args.dts.split(",")]
    base = base_case(args.speed)
    if args.cache is not None and args.cache.exists():
        ref = {k: float(v) for k, v in np.load(args.cache).items()}
    else:
        ref = reference_sds(base)
        if args.cache is not None:
            args.cache.parent.mkdir(parents=True, exist_ok=True)
            np.savez(args.cache, **ref)
    keys = list(ref)
    print(f"{args.speed:g} km/h | " + " | ".join(keys))
    print("full FE, 0.5 ms | " + " | ".join(f"{ref[k]:.4g}" for k in keys))
    for n_modes in (int(v) for v in args.modes.split(",")):
        for warp in (True, False) if args.unwarped else (True,):
            for order in (1, 2):
                for dt in dts:
                    got = vbipem_sds(
                        base, residual_order=order, dt_s=dt, frequency_prewarp=warp, n_modes=n_modes
                    )
                    cells = " | ".join(f"{100 * (got[k] / ref[k] - 1):+.1f} %" for k in keys)
                    label = f"{n_modes} modes, residual order {order}, {1e3 * dt:g} ms"
                    label += "" if warp else ", not prewarped"
                    print(f"{label} | {cells}", flush=True)

    if args.basis_check:
        for label, share, n_modes, coupling in (
            ("rail share <= 0.95, 250 modes, 30 m coupling", 0.95, 250, 30.0),
            ("rail share <= 0.5, 72 modes, 6 m coupling", 0.5, 72, 6.0),
            ("rail share <= 0.5, 250 modes, 6 m coupling", 0.5, 250, 6.0),
        ):
            got = uncapped_sds(base, share, n_modes, coupling)
            cells = " | ".join(f"{100 * (got[k] / ref[k] - 1):+.1f} %" for k in keys)
            print(f"{label}, 2 ms | {cells}", flush=True)


if __name__ == "__main__":
    main()

"""The reduced cases of the OpenSeesPy cross-checks and their stored OpenSees outputs.

The outputs live in ``tests/data`` and are written by ``python -m tests.crosscheck.regenerate``
(which needs OpenSeesPy); the default tests compare vbipem against them without OpenSees.

* ``opensees_bridge_frequencies.json``: the lowest natural frequencies (Hz) of the bridge
  alone (girders, piers, bearings) for each case of :data:`BRIDGE_CASES`.
* ``opensees_multisupport_<name>.npz`` for each case of :data:`MULTISUPPORT_CASES`: the
  lateral support accelerations that drove OpenSees (``ground_acc``, (n_supports, n_t), m/s²;
  velocity and displacement are their trapezoidal integrals, :meth:`Stored.ground_motion`),
  the absolute lateral displacement and acceleration of the output span's girder midpoint
  (``opensees_disp`` m, ``opensees_acc`` m/s², (n_t,)), the Rayleigh coefficients OpenSees
  computed for the bridge (``rayleigh``, a₀ 1/s, a₁ s), the support and fastener positions
  of the OpenSees model (m), the grid (``dt`` s), and ``meta`` (JSON: the case overrides,
  seed, output span, OpenSees version and solver).

The ground motion is stored, not regenerated, so the comparison does not depend on vbipem's
sampler staying the same: it was one sample of vbipem's sampler when the data were written.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from tests.crosscheck.harness import GroundMotion, trapezoid_integrate

if TYPE_CHECKING:
    from vbipem.config import Case

Array = NDArray[np.float64]

DATA_DIR = Path(__file__).resolve().parents[1] / "data"
FREQUENCY_FILE = DATA_DIR / "opensees_bridge_frequencies.json"
REGENERATE = "python -m tests.crosscheck.regenerate"


def require_opensees() -> None:
    """Skip the calling test, with the reason, when OpenSeesPy is not installed or cannot
    load (its Linux build links the system BLAS and LAPACK: ``apt-get install libblas3
    liblapack3``; without them its import raises RuntimeError, not ImportError)."""
    import pytest

    try:
        import openseespy.opensees  # noqa: F401
    except ImportError as exc:
        pytest.skip(f"OpenSeesPy is not installed: {exc}")
    except (RuntimeError, OSError) as exc:
        pytest.skip(
            f"OpenSeesPy cannot load ({exc}): it needs BLAS and LAPACK "
            "(Debian/Ubuntu: apt-get install libblas3 liblapack3)"
        )


class StoredDataError(RuntimeError):
    """A stored reference file is missing or was written for another case definition."""


# ---- bridge frequencies ------------------------------------------------------------------------
@dataclass(frozen=True)
class BridgeCase:
    """The bridge alone, its lowest ``n_modes`` natural frequencies."""

    name: str
    overrides: dict[str, Any]
    n_modes: int

    def case(self) -> Case:
        from vbipem.config import load_case

        return load_case("paper").with_overrides(self.overrides)


BRIDGE_CASES: dict[str, BridgeCase] = {
    c.name: c
    for c in (
        # the paper bridge: 10 spans, 9 piers, the default mesh (20 elements per span)
        BridgeCase("paper_bridge", {}, 20),
        # three spans with the girder centroid 1.2 m above the bearings
        BridgeCase(
            "offset_bridge",
            {
                "bridge.n_spans": 3,
                "bridge.elements_per_span": 6,
                "bridge.pier.elements": 3,
                "bridge.bearing_offset_m": 1.2,
            },
            12,
        ),
    )
}


def load_frequencies(name: str) -> Array:
    """The stored OpenSees frequencies (Hz) of bridge case ``name``."""
    if not FREQUENCY_FILE.is_file():
        raise StoredDataError(f"{FREQUENCY_FILE} is missing: run {REGENERATE}")
    data = json.loads(FREQUENCY_FILE.read_text(encoding="utf-8"))
    spec = BRIDGE_CASES[name]
    entry = data["cases"].get(name)
    if entry is None or entry["overrides"] != spec.overrides or entry["n_modes"] != spec.n_modes:
        raise StoredDataError(
            f"{FREQUENCY_FILE.name}: case {name!r} is not stored as BRIDGE_CASES defines it: "
            f"run {REGENERATE}"
        )
    return np.asarray(entry["frequency_hz"], dtype=np.float64)


# ---- multi-support histories -------------------------------------------------------------------
#: what every multi-support case sets: no train, the seismic source, a finite apparent
#: velocity (the supports move differently), the damping term of Eq. 39
MULTISUPPORT_BASE: dict[str, Any] = {
    "train.cars": [],
    "analysis.sources": ["seismic"],
    "seismic.v_app_m_s": 500.0,
    "bridge.elements_per_span": 80,  # a girder node under every fastener (0.3 m elements)
    "analysis.seismic_damping_term": True,
    # the stored OpenSees runs: rail nodes at the fasteners, unfiltered accelerations
    "track.rail_elements_per_spacing": 1,
    "analysis.bridge_acceleration_cutoff_hz": "none",
}


@dataclass(frozen=True)
class MultiSupportCase:
    """A train-less structure under one lateral multi-support ground-motion sample.

    ``part``: ``"structure"`` (rails + fasteners + bridge) or ``"bridge"``; ``n_modes``:
    vbipem's modes, ``None`` = all (``analysis.n_modes`` = the free DOFs). OpenSees always
    has all DOFs.
    """

    name: str
    part: str
    overrides: dict[str, Any]
    n_modes: int | None
    seed: int = 3

    @property
    def all_overrides(self) -> dict[str, Any]:
        """The overrides of the paper preset: :data:`MULTISUPPORT_BASE` and the case's own."""
        return {**MULTISUPPORT_BASE, **self.overrides}

    def case(self) -> Case:
        from vbipem.config import load_case

        return load_case("paper").with_overrides(self.all_overrides)

    @property
    def path(self) -> Path:
        return DATA_DIR / f"opensees_multisupport_{self.name}.npz"


MULTISUPPORT_CASES: dict[str, MultiSupportCase] = {
    c.name: c
    for c in (
        # one span, rails on 2 × 53 fasteners, approaches moving with their abutments
        MultiSupportCase(
            "one_span_rails",
            "structure",
            {"bridge.n_spans": 1, "analysis.t_end_s": 4.0, "analysis.dt_s": 0.005},
            None,
        ),
        # two spans on a pier, the bridge alone, the default girder mesh: 118 free DOFs
        MultiSupportCase(
            "two_span_bridge",
            "bridge",
            {
                "bridge.n_spans": 2,
                "analysis.t_end_s": 4.0,
                "analysis.dt_s": 0.005,
                "analysis.n_modes": 118,
                "bridge.elements_per_span": 8,
            },
            118,
        ),
        # two spans, one pier, rails on fasteners, the default dt, 300 of 1,734 modes
        MultiSupportCase(
            "two_span_rails_truncated",
            "structure",
            {"bridge.n_spans": 2, "analysis.t_end_s": 6.0, "analysis.n_modes": 300},
            300,
        ),
    )
}


def analysis_times(case: Case) -> Array:
    """The grid t_k = k dt to ``analysis.t_end_s`` (set in every multi-support case): the
    engine's grid for a train-less case."""
    dt = case.analysis.dt_s
    t_end = case.analysis.t_end_s
    if t_end is None:
        raise ValueError("the multi-support cases set analysis.t_end_s")
    n_steps = max(1, int(np.ceil(t_end / dt - 1e-9)))
    return np.asarray(np.arange(n_steps + 1) * dt, dtype=np.float64)


def support_positions(case: Case) -> Array:
    """x of the supports (abutments and pier bases), m."""
    br = case.bridge
    return np.asarray(np.arange(br.n_spans + 1) * br.span_m, dtype=np.float64)


@dataclass(frozen=True)
class Stored:
    """The stored OpenSees run of one multi-support case (see the module docstring)."""

    dt: float
    x_supports: Array
    fastener_x: Array
    ground_acc: Array
    opensees_disp: Array
    opensees_acc: Array
    rayleigh: Array
    n_equations: int
    meta: dict[str, Any]

    @property
    def n_t(self) -> int:
        return int(self.opensees_disp.size)

    def ground_motion(self) -> GroundMotion:
        """The Newmark-consistent support motion that drove OpenSees."""
        vel, disp = trapezoid_integrate(self.ground_acc, self.dt)
        zeros = np.zeros(self.ground_acc.shape[0])
        return GroundMotion(self.dt, disp, vel, self.ground_acc, self.ground_acc, zeros)


def save_multisupport(spec: MultiSupportCase, run: dict[str, Any]) -> None:
    """Write one case's OpenSees run (the keys of :class:`Stored`) to its ``.npz``."""
    meta = {**run["meta"], "name": spec.name, "part": spec.part, "seed": spec.seed}
    meta["overrides"] = spec.all_overrides
    spec.path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(
        spec.path,
        dt=np.float64(run["dt"]),
        x_supports=run["x_supports"],
        fastener_x=run["fastener_x"],
        ground_acc=run["ground_acc"],
        opensees_disp=run["opensees_disp"],
        opensees_acc=run["opensees_acc"],
        rayleigh=np.asarray(run["rayleigh"], dtype=np.float64),
        n_equations=np.int64(run["n_equations"]),
        meta=np.array(json.dumps(meta, sort_keys=True)),
    )


def load_multisupport(name: str) -> Stored:
    """The stored OpenSees run of multi-support case ``name``."""
    spec = MULTISUPPORT_CASES[name]
    if not spec.path.is_file():
        raise StoredDataError(f"{spec.path} is missing: run {REGENERATE}")
    with np.load(spec.path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        stored = Stored(
            dt=float(z["dt"]),
            x_supports=z["x_supports"],
            fastener_x=z["fastener_x"],
            ground_acc=z["ground_acc"],
            opensees_disp=z["opensees_disp"],
            opensees_acc=z["opensees_acc"],
            rayleigh=z["rayleigh"],
            n_equations=int(z["n_equations"]),
            meta=meta,
        )
    if meta["overrides"] != spec.all_overrides or meta["part"] != spec.part:
        raise StoredDataError(
            f"{spec.path.name} was written for another definition of case {name!r}: run "
            f"{REGENERATE} --only {name}"
        )
    return stored

"""The reduced cases of the regression fixtures (tests/test_regression_fixtures.py) and the
writer of their stored results (tests/data/regression/*.nc).

Each case is a two-span, one-car reduction of the paper case that runs in a few seconds and
takes one path of the time stepping: the modal rail and the residual rail under perfect
contact (the damping-free trapezoidal step, D-30, with and without a run-in), a contact
model on the general Newmark path, PEM and MCM, the track and the seismic source, the wave
with and against the train, a run whose columns are split over forked workers sharing the
per-step operator, and one sample's time histories (the raw state, the general path).

The stored files are regression fixtures of the verified formulation: the physics of every
path is tested elsewhere against closed forms, OpenSees and PEM/MCM agreement
(docs/validation.md); these files only pin its numbers, so that a reorganisation of the code
that changes a result by more than round-off fails. Write them with
``python -m tests._regression`` (records the commit in each file's ``source_commit``), and only
from code whose physics is the verified one, never to make a test pass.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

DATA = Path(__file__).resolve().parent / "data" / "regression"

#: the reduced paper case every regression case starts from
BASE: dict[str, Any] = {
    "bridge.n_spans": 2,
    "train.cars": ["motor"],
    "bridge.elements_per_span": 8,
    "analysis.n_modes": 40,
    "analysis.n_frequencies": 12,
    "analysis.dt_s": 0.01,
    "track.rail_elements_per_spacing": 1,
    "analysis.run_in_s": 0.0,
    "analysis.workers": 1,
}


@dataclass(frozen=True)
class RegressionCase:
    """One reduced case: its overrides of :data:`BASE` and how it runs (``"pem"``,
    ``"mcm"`` or ``"sample"``: :func:`vbipem.api.simulate_sample` with the self-weight)."""

    name: str
    run: str
    overrides: Mapping[str, Any] = field(default_factory=dict)

    @property
    def path(self) -> Path:
        return DATA / f"{self.name}.nc"

    def case(self) -> Any:
        from vbipem.config import load_case

        return load_case("paper").with_overrides({**BASE, **self.overrides})

    def result(self) -> Any:
        """The case's result dataset (the attributes that vary from run to run dropped)."""
        from vbipem import api

        case = self.case()
        if self.run == "pem":
            ds = api.run_pem(case, progress=False)
        elif self.run == "mcm":
            ds = api.run_mcm(case, progress=False)
        else:
            ds = api.simulate_sample(case, sample=1, self_weight=True)
        return ds.drop_attrs(deep=False) if hasattr(ds, "drop_attrs") else ds.assign_attrs({})


MODAL = {"analysis.rail_model": "modal"}
RESIDUAL = {"analysis.rail_model": "residual"}
AGAINST = {"seismic.propagation": "against_train"}
TRACK = {"analysis.sources": ["track"]}
SEISMIC = {"analysis.sources": ["seismic"]}
MCM = {"analysis.samples": 6, "analysis.seed": 7}
RUN_IN = {"analysis.run_in_s": 0.1}
HERTZ = {"analysis.contact": "hertz_linear"}

CASES: tuple[RegressionCase, ...] = (
    RegressionCase("pem_modal_with_train", "pem", MODAL),
    RegressionCase("pem_modal_against_run_in", "pem", {**MODAL, **AGAINST, **RUN_IN}),
    RegressionCase("pem_residual_with_train", "pem", RESIDUAL),
    RegressionCase("pem_residual_against_run_in", "pem", {**RESIDUAL, **AGAINST, **RUN_IN}),
    RegressionCase("pem_residual_two_workers", "pem", {**RESIDUAL, **TRACK, "analysis.workers": 2}),
    RegressionCase("pem_hertz_seismic", "pem", {**MODAL, **SEISMIC, **HERTZ}),
    RegressionCase("pem_creep_track", "pem", {**RESIDUAL, **TRACK, "analysis.contact": "creep"}),
    RegressionCase("mcm_modal_against", "mcm", {**MODAL, **AGAINST, **MCM}),
    RegressionCase("mcm_residual_track", "mcm", {**RESIDUAL, **TRACK, **MCM}),
    RegressionCase("mcm_residual_seismic_with_train", "mcm", {**RESIDUAL, **SEISMIC, **MCM}),
    RegressionCase("sample_modal_self_weight", "sample", MODAL),
)


def _commit() -> str:
    root = Path(__file__).resolve().parents[1]
    out = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
    )
    dirty = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=no", "src"],
        cwd=root,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    return out.stdout.strip() + ("+modified" if dirty else "")


def write(names: list[str] | None = None) -> None:
    """Run the cases (all, or those named) and store their results."""
    DATA.mkdir(parents=True, exist_ok=True)
    commit = _commit()
    for c in CASES:
        if names and c.name not in names:
            continue
        ds = c.result()
        ds = ds.assign_attrs(
            source_commit=commit,
            regression_case=c.name,
            regression_run=c.run,
            overrides=json.dumps({**BASE, **c.overrides}),
        )
        # netCDF-3: no per-variable HDF5 overhead (round-off data does not compress); it
        # takes no zero-length dimension (no deck output points), netCDF-4 does
        fmt = "NETCDF4" if 0 in ds.sizes.values() else "NETCDF3_64BIT"
        ds.to_netcdf(c.path, format=fmt)
        print(f"{c.path.relative_to(DATA.parents[1])}: {c.path.stat().st_size / 1024:.0f} KiB")


if __name__ == "__main__":
    write(sys.argv[1:] or None)

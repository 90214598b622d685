"""The ``[bridge.imported]`` table: the engineer's own structural model as the bridge.

``bridge.model = "opensees"`` takes the bridge from an OpenSeesPy script, ``"matrices"`` from
mass and stiffness files with a DOF table; the deck line the track runs along, the ground
nodes where the seismic motion enters and the rails' height above the deck line are named
here (docs/imported.md). Paths are taken relative to the case file's folder where the case
comes from a file (:func:`vbipem.config.load_case`), else to the working directory.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from vbipem.config.limits import FiniteFloat, Int, _Model
from vbipem.errors import CaseError

__all__ = ["BRIDGE_MODELS", "ImportedParams", "check_imported"]

BRIDGE_MODELS = ("native", "opensees", "matrices")

ModalRatio = Annotated[FiniteFloat, Field(ge=0, lt=1)]


class ImportedParams(_Model):
    script: str | None = Field(
        default=None,
        description='OpenSeesPy script that builds the bridge (bridge.model = "opensees"): '
        "nodes, elements, masses, ground nodes fixed with fix.",
    )
    mass: str | None = Field(
        default=None,
        description='Mass matrix file (bridge.model = "matrices"): Matrix Market .mtx, '
        "NumPy .npz or Harwell-Boeing (.hb, .rsa, .rua), kg / kg m / kg m2, on the DOFs of "
        "the DOF table.",
    )
    stiffness: str | None = Field(
        default=None,
        description='Stiffness matrix file (bridge.model = "matrices"), the formats of '
        "mass, N/m / N / N m/rad.",
    )
    dofs: str | None = Field(
        default=None,
        description='DOF table (bridge.model = "matrices"): CSV with columns node, dof '
        "(1-6: ux uy uz rx ry rz), x, y, z (m), one row per matrix row.",
    )
    ties: str | None = Field(
        default=None,
        description='Constraint equations (bridge.model = "matrices", optional): CSV with '
        "columns node, dof, x, y, z, master_node, master_dof, coefficient; a DOF not in the "
        "matrices equal to the sum of coefficient × its masters' DOFs (rows of one DOF add).",
    )
    deck_nodes: Annotated[list[Int], Field(min_length=2)] | None = Field(
        default=None,
        description="Node tags of the deck line the track runs along, in order along x "
        "(two consecutive nodes may share an x: a joint between girders).",
    )
    ground_nodes: Annotated[list[Int], Field(min_length=1)] | None = Field(
        default=None,
        description="Node tags where the seismic motion enters (their x sets the arrival "
        "time); their restrained translations follow the ground.",
    )
    pier_top_nodes: list[Int] | None = Field(
        default=None,
        description="Node tag of the pier top at each inner support, left to right, for the "
        "pier outputs; default: the highest node off the deck line at that support's x.",
    )
    rail_height_m: FiniteFloat | None = Field(
        default=None,
        description="Height of the rails above the deck line (a rigid link from the deck "
        "node to the fastener seat); default track.rail_height_m.",
    )
    damping: Literal["rayleigh"] | Annotated[list[ModalRatio], Field(min_length=1)] = Field(
        default="rayleigh",
        description='"rayleigh" (bridge.damping_ratio at the bridge\'s first two modes) or '
        "the damping ratios of the bridge's lowest modes, one per mode.",
    )
    timeout_s: Annotated[FiniteFloat, Field(gt=0, le=86400)] = Field(
        default=600.0, description="Longest time the OpenSeesPy script may run, s."
    )

    @model_validator(mode="after")
    def _nodes_given(self) -> ImportedParams:
        for key in ("deck_nodes", "ground_nodes"):
            if getattr(self, key) is None:
                raise CaseError(
                    f"bridge.imported.{key} is required for an imported bridge",
                    key=f"bridge.imported.{key}",
                )
        assert self.deck_nodes is not None
        dup = {t for t in self.deck_nodes if self.deck_nodes.count(t) > 1}
        if dup:
            raise CaseError(
                f"bridge.imported.deck_nodes: node {min(dup)} is listed twice",
                key="bridge.imported.deck_nodes",
            )
        return self


def check_imported(model: str, imported: ImportedParams | None) -> None:
    """The files a bridge model needs (one-line CaseError naming the key)."""
    if model == "native":
        return
    if imported is None:
        raise CaseError(
            f"bridge.model = {model!r} needs a [bridge.imported] table", key="bridge.imported"
        )
    need = ("script",) if model == "opensees" else ("mass", "stiffness", "dofs")
    for key in need:
        if getattr(imported, key) is None:
            raise CaseError(
                f"bridge.imported.{key} is required with bridge.model = {model!r}",
                key=f"bridge.imported.{key}",
            )

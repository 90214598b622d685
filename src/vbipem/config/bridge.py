"""The bridge table of the case: spans (the uniform shorthand or per-span lengths), girder
units and their bearings, per-pier heights, and named girder and pier sections (Table 3 of
the paper for the paper's bridge)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from vbipem.config.imported import ImportedParams
from vbipem.config.limits import MAX_SPAN_M, MIN_SPAN_M, FiniteFloat, Int, PositiveFloat, _Model
from vbipem.errors import CaseError

__all__ = [
    "BASE_TYPE",
    "BridgeParams",
    "GirderParams",
    "OutputsParams",
    "PierParams",
    "unlink_span_keys",
]


class GirderParams(_Model):
    area_m2: PositiveFloat = Field(description="Cross-sectional area of the girder (Table 3).")
    density_kg_m3: PositiveFloat = Field(description="Density of the girder (Table 3).")
    elastic_modulus_pa: PositiveFloat = Field(
        description="Young's modulus of the girder (Table 3); G = E / (2 (1 + ν))."
    )
    torsion_m4: PositiveFloat = Field(
        description="Torsional moment of inertia of the girder section (Table 3)."
    )
    vertical_inertia_m4: PositiveFloat = Field(
        description="Second moment of area of the girder for vertical bending (Table 3)."
    )
    lateral_inertia_m4: PositiveFloat = Field(
        description="Second moment of area of the girder for lateral bending (Table 3)."
    )


class PierParams(_Model):
    height_m: PositiveFloat = Field(
        description="Pier height from the fixed base to the support top (Table 3)."
    )
    elements: Annotated[Int, Field(ge=1, le=100)] = Field(
        default=4, description="Beam elements per pier."
    )
    area_m2: PositiveFloat = Field(description="Cross-sectional area of a pier (Table 3).")
    density_kg_m3: PositiveFloat = Field(description="Density of the piers (Table 3).")
    elastic_modulus_pa: PositiveFloat = Field(
        description="Young's modulus of the piers (Table 3's 3.15e6 MPa read as 3.15e4 MPa)."
    )
    torsion_m4: PositiveFloat = Field(
        description="Torsional moment of inertia of the pier section (Table 3)."
    )
    longitudinal_inertia_m4: PositiveFloat = Field(
        description='Second moment of area for sway along the track (Table 3 "vertical bending").'
    )
    lateral_inertia_m4: PositiveFloat = Field(
        description='Second moment of area for sway across the track (Table 3 "lateral bending").'
    )


def _merged_types(base: object, types: object) -> object:
    """Named section types laid over the base table: a type gives only what differs."""
    if not isinstance(types, dict):
        return types
    if isinstance(base, _Model):
        base = base.model_dump(mode="python")
    if not isinstance(base, dict):
        return types
    out: dict[str, object] = {}
    for name, fields in types.items():
        if isinstance(fields, _Model):
            fields = fields.model_dump(mode="python")
        out[name] = {**base, **fields} if isinstance(fields, dict) else fields
    return out


#: the name of the base section ([bridge.girder], [bridge.pier]) in span_girder / pier_type
BASE_TYPE = "default"


class BridgeParams(_Model):
    model: Literal["native", "opensees", "matrices"] = Field(
        default="native",
        description='Where the structure comes from: "native" (built from these keys), '
        '"opensees" (an OpenSeesPy script) or "matrices" (M, K files), see [bridge.imported].',
    )
    imported: ImportedParams | None = Field(
        default=None,
        description="The imported model: files, deck line, ground nodes (docs/imported.md).",
    )
    n_spans: Annotated[Int, Field(ge=1, le=200)] | None = Field(
        default=None,
        description="Number of spans, the uniform shorthand with span_m (paper: 10); "
        "n_spans + 1 supports. With spans_m it must equal len(spans_m) or be left out.",
    )
    span_m: Annotated[FiniteFloat, Field(ge=MIN_SPAN_M, le=MAX_SPAN_M)] | None = Field(
        default=None,
        description="Length of every span, the uniform shorthand with n_spans (paper: 24 m).",
    )
    spans_m: (
        Annotated[
            list[Annotated[FiniteFloat, Field(ge=MIN_SPAN_M, le=MAX_SPAN_M)]],
            Field(min_length=1, max_length=200),
        ]
        | None
    ) = Field(
        default=None,
        description="Per-span lengths, left to right (replaces n_spans and span_m).",
    )
    units: list[Annotated[Int, Field(ge=1)]] | None = Field(
        default=None,
        description="Spans per girder unit, left to right, each unit one continuous beam over "
        "its inner supports; sum = number of spans; default: every span simply supported.",
    )
    fixed_bearing: list[Annotated[Int, Field(ge=0)]] | None = Field(
        default=None,
        description="Per unit, which of its supports (0 = its left end) holds it along x; "
        "the others slide along x; all are guided laterally and support vertically. "
        "Default: 0 (the left end) for every unit.",
    )
    pier_heights_m: list[PositiveFloat] | None = Field(
        default=None,
        description="Pier height of each inner support, left to right (n_spans − 1 values); "
        "default: the pier type's height_m.",
    )
    span_girder: list[str] | None = Field(
        default=None,
        description="Girder type of each span: a name in [bridge.girder_types] or "
        '"default" ([bridge.girder]); default: [bridge.girder] everywhere.',
    )
    pier_type: list[str] | None = Field(
        default=None,
        description="Pier type of each inner support: a name in [bridge.pier_types] or "
        '"default" ([bridge.pier]); default: [bridge.pier] everywhere.',
    )
    elements_per_span: Annotated[Int, Field(ge=2, le=200)] = Field(
        default=20, description="Girder beam elements per span (whatever its length)."
    )
    damping_ratio: Annotated[FiniteFloat, Field(ge=0, lt=1)] = Field(
        default=0.02,
        description="Rayleigh damping ratio at the first two bridge modes (paper: 0.02).",
    )
    poisson_ratio: Annotated[FiniteFloat, Field(gt=-1, lt=0.5)] = Field(
        default=0.25, description="Poisson's ratio ν of girders and piers (paper: 0.25)."
    )
    bearing_offset_m: FiniteFloat = Field(
        default=0.0, description="Height of the girder centroid above the support top."
    )
    girder: GirderParams
    pier: PierParams
    girder_types: dict[str, GirderParams] = Field(
        default_factory=dict,
        description="Named girder sections, each with the fields of [bridge.girder] (those "
        "not given are taken from it); chosen per span by span_girder.",
    )
    pier_types: dict[str, PierParams] = Field(
        default_factory=dict,
        description="Named pier sections, each with the fields of [bridge.pier] (those not "
        "given are taken from it; elements must be the same); chosen per pier by pier_type.",
    )

    @model_validator(mode="before")
    @classmethod
    def _types_over_base(cls, data: object) -> object:
        if isinstance(data, dict):
            data = dict(data)
            for key, base in (("girder_types", "girder"), ("pier_types", "pier")):
                if key in data and base in data:
                    data[key] = _merged_types(data[base], data[key])
            if data.get("spans_m") is not None and data.get("n_spans") is None:
                spans = data["spans_m"]
                if isinstance(spans, list | tuple):
                    data["n_spans"] = len(spans)
        return data

    @model_validator(mode="after")
    def _layout(self) -> BridgeParams:
        _check_layout(self)
        return self

    # ---- the resolved layout ------------------------------------------------------------------
    @property
    def spans(self) -> tuple[float, ...]:
        """Length of each span, left to right, m."""
        if self.spans_m is not None:
            return tuple(float(s) for s in self.spans_m)
        assert self.n_spans is not None and self.span_m is not None  # _check_layout
        return (float(self.span_m),) * int(self.n_spans)

    @property
    def span_count(self) -> int:
        """Number of spans."""
        return len(self.spans)

    @property
    def uniform_span_m(self) -> float | None:
        """The common span length if every span has it, else None."""
        sp = self.spans
        return sp[0] if all(s == sp[0] for s in sp) else None

    @property
    def n_piers(self) -> int:
        """Number of piers (inner supports), n_spans − 1."""
        return len(self.spans) - 1

    @property
    def unit_sizes(self) -> tuple[int, ...]:
        """Spans per girder unit, left to right."""
        return tuple(self.units) if self.units is not None else (1,) * len(self.spans)

    @property
    def unit_fixed(self) -> tuple[int, ...]:
        """Per unit, the support (0 = its left end) that holds it along x."""
        if self.fixed_bearing is not None:
            return tuple(self.fixed_bearing)
        return (0,) * len(self.unit_sizes)

    @property
    def continuous_joints(self) -> tuple[int, ...]:
        """Inner supports (1-based support numbers 2 … n_spans) over which a girder unit
        runs continuously."""
        out: list[int] = []
        first = 0
        for n in self.unit_sizes:
            out.extend(first + 1 + k + 1 for k in range(n - 1))
            first += n
        return tuple(out)

    @property
    def fixed_supports(self) -> tuple[int, ...]:
        """Per unit, the 1-based support number of its longitudinally fixed bearing."""
        out: list[int] = []
        first = 0
        for n, f in zip(self.unit_sizes, self.unit_fixed, strict=True):
            out.append(first + f + 1)
            first += n
        return tuple(out)

    def girder_of_span(self, s: int) -> GirderParams:
        """The girder section of span s (0-based)."""
        name = BASE_TYPE if self.span_girder is None else self.span_girder[s]
        return self.girder if name == BASE_TYPE else self.girder_types[name]

    def pier_of(self, p: int) -> PierParams:
        """The pier section of pier p (0-based, under support p + 2)."""
        name = BASE_TYPE if self.pier_type is None else self.pier_type[p]
        return self.pier if name == BASE_TYPE else self.pier_types[name]

    @property
    def pier_heights(self) -> tuple[float, ...]:
        """Height of each pier, left to right, m."""
        if self.pier_heights_m is not None:
            return tuple(float(h) for h in self.pier_heights_m)
        return tuple(float(self.pier_of(p).height_m) for p in range(self.n_piers))

    @property
    def length_m(self) -> float:
        """Length of the bridge between the abutments, m."""
        u = self.uniform_span_m
        if u is not None:
            return len(self.spans) * u
        return float(sum(self.spans))


def _check_layout(br: BridgeParams) -> None:
    """The cross-field rules of the bridge description (one-line CaseError naming the key)."""
    if br.spans_m is None:
        if br.n_spans is None or br.span_m is None:
            raise CaseError(
                "bridge: give bridge.spans_m, or bridge.n_spans and bridge.span_m",
                key="spans_m",
            )
    else:
        n = len(br.spans_m)
        if br.n_spans is not None and br.n_spans != n:
            raise CaseError(
                f"bridge.n_spans={br.n_spans} contradicts bridge.spans_m ({n} spans); "
                "give one of them",
                key="n_spans",
            )
        if br.span_m is not None and any(s != br.span_m for s in br.spans_m):
            raise CaseError(
                f"bridge.span_m={br.span_m} contradicts bridge.spans_m={list(br.spans_m)}; "
                "give one of them",
                key="span_m",
            )
    ns = len(br.spans)
    sizes = br.unit_sizes
    if sum(sizes) != ns:
        raise CaseError(
            f"bridge.units={list(sizes)} covers {sum(sizes)} spans, the bridge has {ns}",
            key="units",
        )
    fixed = br.unit_fixed
    if len(fixed) != len(sizes):
        raise CaseError(
            f"bridge.fixed_bearing has {len(fixed)} entries, bridge.units {len(sizes)} units",
            key="fixed_bearing",
        )
    first = 0
    for u, (n, f) in enumerate(zip(sizes, fixed, strict=True)):
        if f > n:
            raise CaseError(
                f"bridge.fixed_bearing[{u}]={f}: girder unit {u + 1} (spans {first + 1}–"
                f"{first + n}) has supports 0…{n}; without a fixed bearing it has no "
                "longitudinal restraint (a mechanism)",
                key="fixed_bearing",
            )
        first += n
    if br.pier_heights_m is not None and len(br.pier_heights_m) != ns - 1:
        raise CaseError(
            f"bridge.pier_heights_m has {len(br.pier_heights_m)} values, the bridge has "
            f"{ns - 1} piers (n_spans − 1)",
            key="pier_heights_m",
        )
    for key, names, types, n_need in (
        ("span_girder", br.span_girder, br.girder_types, ns),
        ("pier_type", br.pier_type, br.pier_types, ns - 1),
    ):
        if names is None:
            continue
        if len(names) != n_need:
            what = "spans" if key == "span_girder" else "piers"
            raise CaseError(
                f"bridge.{key} has {len(names)} names, the bridge has {n_need} {what}",
                key=key,
            )
        for i, name in enumerate(names):
            if name != BASE_TYPE and name not in types:
                table = "girder_types" if key == "span_girder" else "pier_types"
                raise CaseError(
                    f"bridge.{key}[{i}]={name!r} is not defined; defined: "
                    f"{sorted(types)} in [bridge.{table}] and {BASE_TYPE!r}",
                    key=key,
                )
    for name, p in br.pier_types.items():
        if p.elements != br.pier.elements:
            raise CaseError(
                f"bridge.pier_types.{name}.elements={p.elements} differs from "
                f"bridge.pier.elements={br.pier.elements}; every pier has the same number of "
                "elements",
                key=f"pier_types.{name}.elements",
            )


#: the uniform shorthand and the per-span list: setting one side drops the other
SPAN_SHORTHAND = ("n_spans", "span_m")


def unlink_span_keys(bridge: dict[str, object], given_values: dict[str, object]) -> None:
    """Drop the side of the span description that ``given_values`` (the bridge keys a user
    set over a base case, with their values; None counts as not set) does not name, so that
    a list laid over a shorthand (or the reverse) replaces it; both given stay, to be
    checked against each other."""
    given = {k for k, v in given_values.items() if v is not None}
    if "spans_m" in given:
        for k in set(SPAN_SHORTHAND) - given:
            bridge[k] = None
    elif given & set(SPAN_SHORTHAND) and "spans_m" not in given:
        bridge["spans_m"] = None
        if "n_spans" in given and "span_m" not in given and bridge.get("span_m") is None:
            raise CaseError(
                "bridge.n_spans without bridge.span_m on a bridge of unequal spans; give "
                "bridge.span_m too, or bridge.spans_m",
                key="bridge.span_m",
            )


class OutputsParams(_Model):
    """Outputs beyond the span midpoints, pier drifts, cars and wheelsets."""

    bridge_points_m: Annotated[list[FiniteFloat], Field(max_length=200)] = Field(
        default_factory=list,
        description="x of named deck output points (girder centroid), inside the bridge "
        "(0 < x < bridge length); each adds its lateral and vertical displacement and "
        "acceleration on the point dimension.",
    )

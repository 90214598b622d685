"""The case file: a validated, fully explicit description of one analysis.

A :class:`Case` is read from TOML (a preset name such as ``"paper"`` or a file path), may be
changed with dotted overrides (``case.with_overrides({"train.speed_kmh": 300})``) and written
back to TOML. All quantities are SI; the unit is part of every key name.

Validation refuses what cannot be meant: booleans or strings for numbers, values outside
physical bounds, and analyses too large for a workstation's memory (:func:`analysis_size`).
Values that run but defeat the model (e.g. a time step that cannot resolve the excitation)
are reported by :func:`plausibility_warnings`.
"""

from __future__ import annotations

import logging
import math
import numbers
import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import tomli_w
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from vbipem.errors import CaseError

log = logging.getLogger(__name__)

G_ACC = 9.80665
"""Standard gravity, m s-2 (conventions.md)."""


# ---- numbers: no booleans, no strings ---------------------------------------------------------
def _real_number(v: Any) -> Any:
    """Let only real numbers through to pydantic's float conversion (which would take ``True``
    as 1.0 and ``"3"`` as 3.0)."""
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise ValueError(f"expected a number, not {type(v).__name__}")
    return v


def _integer(v: Any) -> Any:
    """Let only integers through (``3.0``, ``True`` and ``"3"`` are refused)."""
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        raise ValueError(f"expected an integer, not {type(v).__name__}")
    return v


#: every float of the case is one of these (ints are accepted and converted)
Float = Annotated[float, BeforeValidator(_real_number)]
FiniteFloat = Annotated[Float, Field(allow_inf_nan=False)]
PositiveFloat = Annotated[Float, Field(gt=0, allow_inf_nan=False)]
NonNegFloat = Annotated[Float, Field(ge=0, allow_inf_nan=False)]
#: every integer of the case
Int = Annotated[int, BeforeValidator(_integer)]
#: booleans: true/false only (not 1, "yes")
Bool = Annotated[bool, Field(strict=True)]

Component = Literal["alignment", "vertical", "cross_level"]
Source = Literal["seismic", "track"]


def _all_components() -> list[Component]:
    return ["alignment", "vertical", "cross_level"]


def _all_sources() -> list[Source]:
    return ["seismic", "track"]


INTENSITIES = ("0", "VI", "VII", "VIII", "IX")
SOURCES = ("seismic", "track")
IRREGULARITY_COMPONENTS = ("alignment", "vertical", "cross_level")

# ---- physical bounds ---------------------------------------------------------------------------
#: km/h. The wheel–rail speed record is 574.8 km/h (2007); the linear wheel–rail contact and
#: the measured irregularity spectra mean nothing far beyond it. 1000 km/h leaves room for
#: parametric studies and keeps the "auto" approaches (v · run-in) finite.
MAX_SPEED_KMH = 1000.0
#: m. Simply supported railway spans rarely exceed 150–200 m (steel trusses); 300 m is outside
#: practice for one Euler beam per span. Below 1 m a span is not a bridge span.
MIN_SPAN_M = 1.0
MAX_SPAN_M = 300.0
#: s. 10 steps per period at 10 kHz, well above the highest structural frequency the
#: fastener-spaced rail mesh represents (rail on fasteners ≈ 0.2 kHz, pinned–pinned between
#: 0.6 m fasteners ≈ 1.4 kHz).
MIN_DT_S = 1e-5

# ---- size of the analysis (analysis_size) -----------------------------------------------------
#: integrated time steps (run-in included): 260× the paper case at 210 km/h (3,805 steps);
#: at the paper case's ≈ 0.05 s per step this is already about 14 hours.
MAX_TIME_STEPS = 1_000_000
#: degrees of freedom of the track–bridge structure: ≈ 60× the paper case, ≈ 37 km of track at
#: the 0.6 m fastener spacing; the 500-mode basis alone is then 2 GB.
MAX_STRUCTURE_DOFS = 500_000
#: bytes the arrays that are certain to exist may take (a lower bound of the run's memory)
MAX_MEMORY_BYTES = 32 * 2**30

#: a case name is a file stem under results/
NAME_PATTERN = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9._-]{0,99}")

#: fewest time steps per period of the highest excited frequency before plausibility_warnings
#: warns (its docstring gives the reasoning)
MIN_STEPS_PER_PERIOD = 4.0


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False, validate_default=True)


class VehicleParams(_Model):
    """One car type (Table 2). Suspension values are per spring (conventions.md)."""

    body_mass_kg: PositiveFloat = Field(description="Car-body mass M_c (Table 2).")
    bogie_mass_kg: PositiveFloat = Field(description="Mass of one bogie M_t (Table 2).")
    wheelset_mass_kg: PositiveFloat = Field(description="Mass of one wheelset M_w (Table 2).")
    body_roll_inertia_kg_m2: PositiveFloat = Field(
        description="Car-body roll moment of inertia J_θc, about x (Table 2, printed kg m⁴)."
    )
    bogie_roll_inertia_kg_m2: PositiveFloat = Field(
        description="Bogie roll moment of inertia J_θt, about x (Table 2)."
    )
    wheelset_roll_inertia_kg_m2: PositiveFloat = Field(
        description="Wheelset roll moment of inertia J_θw, about x (Table 2)."
    )
    body_pitch_inertia_kg_m2: PositiveFloat = Field(
        description="Car-body pitch moment of inertia J_φc, about y (Table 2, kept as printed)."
    )
    bogie_pitch_inertia_kg_m2: PositiveFloat = Field(
        description="Bogie pitch moment of inertia J_φt, about y (Table 2)."
    )
    body_yaw_inertia_kg_m2: PositiveFloat = Field(
        description="Car-body yaw moment of inertia J_ψc, about z (Table 2, kept as printed)."
    )
    bogie_yaw_inertia_kg_m2: PositiveFloat = Field(
        description="Bogie yaw moment of inertia J_ψt, about z (Table 2)."
    )
    primary_lateral_stiffness_n_m: PositiveFloat = Field(
        description="Primary lateral stiffness k₁ʰ per axle box, two per wheelset (Table 2)."
    )
    primary_vertical_stiffness_n_m: PositiveFloat = Field(
        description="Primary vertical stiffness k₁ᵛ per axle box, two per wheelset (Table 2)."
    )
    primary_lateral_damping_ns_m: NonNegFloat = Field(
        description="Primary lateral damping c₁ʰ per axle box (Table 2)."
    )
    primary_vertical_damping_ns_m: NonNegFloat = Field(
        description="Primary vertical damping c₁ᵛ per axle box (Table 2)."
    )
    secondary_lateral_stiffness_n_m: PositiveFloat = Field(
        description="Secondary lateral stiffness k₂ʰ per side per bogie (Table 2)."
    )
    secondary_vertical_stiffness_n_m: PositiveFloat = Field(
        description="Secondary vertical stiffness k₂ᵛ per side per bogie (Table 2)."
    )
    secondary_lateral_damping_ns_m: NonNegFloat = Field(
        description="Secondary lateral damping c₂ʰ per side per bogie (Table 2)."
    )
    secondary_vertical_damping_ns_m: NonNegFloat = Field(
        description="Secondary vertical damping c₂ᵛ per side per bogie (Table 2)."
    )
    half_bogie_spacing_m: PositiveFloat = Field(
        description="Half distance s between the bogie centres of the car (Table 2)."
    )
    half_wheelbase_m: PositiveFloat = Field(
        description="Half wheelbase d: wheelsets at ±d from their bogie centre (Table 2)."
    )
    primary_half_span_m: PositiveFloat = Field(
        description="Half lateral span a of the primary springs, at y = ±a (Table 2)."
    )
    secondary_half_span_m: PositiveFloat = Field(
        description="Half lateral span b of the secondary springs, at y = ±b (Table 2)."
    )
    body_cg_above_secondary_m: NonNegFloat = Field(
        description="Height h₁ of the car-body centre of gravity above the secondary springs "
        "(Table 2)."
    )
    secondary_above_bogie_cg_m: FiniteFloat = Field(
        description="Height h₂ of the secondary springs above the bogie centre of gravity "
        "(Table 2)."
    )
    bogie_cg_above_wheelset_m: NonNegFloat = Field(
        description="Height h₃ of the bogie centre of gravity above the wheelset centre (Table 2)."
    )

    @model_validator(mode="after")
    def _geometry(self) -> VehicleParams:
        if self.half_wheelbase_m >= self.half_bogie_spacing_m:
            raise CaseError(  # key relative to the vehicle: vehicles.<name>.half_wheelbase_m
                f"half_wheelbase_m={self.half_wheelbase_m} must be smaller than "
                f"half_bogie_spacing_m={self.half_bogie_spacing_m}",
                key="half_wheelbase_m",
            )
        return self

    @property
    def length_over_wheelsets_m(self) -> float:
        """Distance between the first and last wheelset of the car, m."""
        return 2.0 * (self.half_bogie_spacing_m + self.half_wheelbase_m)

    @property
    def total_mass_kg(self) -> float:
        """Car body + 2 bogies + 4 wheelsets, kg."""
        return self.body_mass_kg + 2 * self.bogie_mass_kg + 4 * self.wheelset_mass_kg


class TrainParams(_Model):
    cars: list[str] = Field(
        description="Car types from the front of the train, each a name in [vehicles]; "
        "[] = the track–bridge structure alone."
    )
    speed_kmh: Annotated[PositiveFloat, Field(le=MAX_SPEED_KMH)] = Field(
        description="Constant train speed V (the paper's speed study: 110–420 km/h)."
    )
    front_position_m: FiniteFloat = Field(
        default=0.0,
        description="x of the front wheelset at t = 0 from the bridge's left end; negative = "
        "on the left approach, beyond the bridge = on the right approach.",
    )
    car_spacing_m: PositiveFloat = Field(
        default=25.0,
        description="Distance between the centres of consecutive cars (not in the paper).",
    )

    @property
    def speed_m_s(self) -> float:
        return self.speed_kmh / 3.6


class IrregularityParams(_Model):
    spectrum: str = Field(
        default="FRA",
        description="Track irregularity PSD: FRA (Eqs. 20–22) or another named spectrum.",
    )
    grade: Int = Field(
        default=6,
        description="FRA track grade, 1 (worst) to 6 (best); ignored by the other spectra.",
    )
    k: PositiveFloat = Field(
        default=0.25, description="FRA factor k of Eqs. 20–22 (paper: 0.25); ignored by the others."
    )
    wavelength_m: tuple[PositiveFloat, PositiveFloat] = Field(
        default=(1.11, 120.0),
        description="Shortest and longest irregularity wavelength, [min, max] (paper: 1.11, "
        "120 m); the track source's highest frequency is V / min.",
    )
    components: list[Component] = Field(
        default_factory=_all_components,
        description="Irregularity components applied: alignment (lateral), vertical profile, "
        "cross-level (Eq. 18).",
    )

    @field_validator("spectrum")
    @classmethod
    def _known_spectrum(cls, v: str) -> str:
        from vbipem.excitation.track import TRACK_SPECTRA

        if v not in TRACK_SPECTRA:
            raise ValueError(f"unknown spectrum {v!r}; known: {sorted(TRACK_SPECTRA)}")
        return v

    @field_validator("wavelength_m")
    @classmethod
    def _ordered(cls, v: tuple[float, float]) -> tuple[float, float]:
        if not v[0] < v[1]:
            raise ValueError(f"wavelength_m must be [min, max] with min < max, got {list(v)}")
        return v

    @field_validator("components")
    @classmethod
    def _unique(cls, v: list[str]) -> list[str]:
        if len(set(v)) != len(v):
            raise ValueError(f"components repeat: {v}")
        return v

    @field_validator("components")
    @classmethod
    def _defined_by_spectrum(cls, v: list[str], info: ValidationInfo) -> list[str]:
        from vbipem.excitation.track import TRACK_SPECTRA

        name = info.data.get("spectrum")
        if name in TRACK_SPECTRA:
            known = TRACK_SPECTRA[name].components
            missing = [c for c in v if c not in known]
            if missing:
                raise ValueError(
                    f"spectrum {name!r} does not define component(s) {missing}; "
                    f"it defines {list(known)}"
                )
        return v

    @field_validator("grade")
    @classmethod
    def _grade(cls, v: int, info: ValidationInfo) -> int:
        if info.data.get("spectrum") == "FRA" and not 1 <= v <= 6:
            raise ValueError(f"FRA grade must be 1..6, got {v}")
        return v


class TrackParams(_Model):
    rail_mass_per_length_kg_m: PositiveFloat = Field(
        description="Mass per unit length of one rail (Table 3)."
    )
    rail_elastic_modulus_pa: PositiveFloat = Field(
        description="Young's modulus of the rail steel (Table 3)."
    )
    rail_vertical_inertia_m4: PositiveFloat = Field(
        description="Second moment of area of one rail, bending in the vertical plane (Table 3)."
    )
    rail_lateral_inertia_m4: PositiveFloat = Field(
        description="Second moment of area of one rail, bending in the horizontal plane (Table 3)."
    )
    fastener_spacing_m: PositiveFloat = Field(
        description="Distance between fasteners; the rail nodes sit at the fasteners (Table 3)."
    )
    fastener_lateral_stiffness_n_m: PositiveFloat = Field(
        description="Lateral stiffness of one fastener of one rail (Table 3)."
    )
    fastener_lateral_damping_ns_m: NonNegFloat = Field(
        description="Lateral damping of one fastener of one rail (Table 3)."
    )
    fastener_vertical_stiffness_n_m: PositiveFloat = Field(
        description="Vertical stiffness of one fastener of one rail (Table 3)."
    )
    fastener_vertical_damping_ns_m: NonNegFloat = Field(
        description="Vertical damping of one fastener of one rail (Table 3)."
    )
    gauge_m: PositiveFloat = Field(
        description="Distance between the wheel–rail contact points, at y = ±gauge/2 (Table 3)."
    )
    rail_height_m: FiniteFloat = Field(
        default=1.5, description="Height of the rails above the girder centroid (not in the paper)."
    )
    left_approach_m: PositiveFloat | Literal["auto"] = Field(
        default="auto",
        description="Track on subgrade left of the bridge; auto = holds the whole train at "
        "t = 0 (and its run-in) with 5 m to spare.",
    )
    right_approach_m: PositiveFloat | Literal["auto"] = Field(
        default="auto",
        description="Track on subgrade right of the bridge; auto = holds the front of the "
        "train to the end of the analysis with 5 m to spare.",
    )
    approach_ground: Literal["abutment", "fixed"] = Field(
        default="abutment",
        description="Ground under the approach fasteners: moves with the adjacent abutment, "
        "or fixed.",
    )
    irregularity: IrregularityParams = Field(default_factory=IrregularityParams)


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


class BridgeParams(_Model):
    n_spans: Annotated[Int, Field(ge=1, le=200)] = Field(
        description="Number of simply supported spans (paper: 10); n_spans + 1 supports."
    )
    span_m: Annotated[FiniteFloat, Field(ge=MIN_SPAN_M, le=MAX_SPAN_M)] = Field(
        description="Length of every span (paper: 24 m)."
    )
    elements_per_span: Annotated[Int, Field(ge=2, le=200)] = Field(
        default=8, description="Girder beam elements per span."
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

    @property
    def length_m(self) -> float:
        return self.n_spans * self.span_m


class SeismicParams(_Model):
    intensity: Literal["0", "VI", "VII", "VIII", "IX"] = Field(
        default="VI",
        description="Seismic intensity setting the PGA (Table 1: VI 0.05 g, VII 0.10 g, VIII "
        "0.20 g, IX 0.40 g); 0 = no earthquake.",
    )
    # ground-motion components (docs/_pending/components_decisions.md): "lateral" (the
    # paper), "vertical", or both ("lateral+vertical"), each on its own Clough–Penzien PSD
    direction: Literal["lateral", "vertical", "lateral+vertical"] = Field(
        default="lateral",
        description="Ground-motion components: lateral (the paper), vertical, or both, each "
        "with its own Clough–Penzien PSD.",
    )
    # r = PGA_v / PGA_h, –: the vertical PSD is the Clough–Penzien PSD of PGA r · PGA_h (Eq. 2),
    # i.e. S_v = r² S_h when the vertical filter keys below are unset (Newmark–Hall ≈ 2/3)
    vertical_ratio: NonNegFloat = Field(
        default=0.65, description="PGA ratio r = vertical / horizontal of the vertical component."
    )
    # ρ, –: correlation coefficient of the lateral and vertical components (same coherency)
    component_correlation: Annotated[FiniteFloat, Field(ge=-1, le=1)] = Field(
        default=0.0, description="Correlation coefficient ρ of the lateral and vertical components."
    )
    # Clough–Penzien filter of the vertical component; None = the horizontal value
    vertical_omega_g_rad_s: PositiveFloat | None = Field(
        default=None, description="ω_g of the vertical component; unset = omega_g_rad_s."
    )
    vertical_zeta_g: PositiveFloat | None = Field(
        default=None, description="ζ_g of the vertical component; unset = zeta_g."
    )
    vertical_omega_f_rad_s: PositiveFloat | None = Field(
        default=None, description="ω_f of the vertical component; unset = omega_f_rad_s."
    )
    vertical_zeta_f: PositiveFloat | None = Field(
        default=None, description="ζ_f of the vertical component; unset = zeta_f."
    )
    v_app_m_s: Annotated[Float, Field(gt=0)] = Field(
        default=math.inf,
        description="Apparent wave velocity V_app along the bridge; inf = uniform excitation.",
    )
    coherency: str = Field(
        default="wave_passage",
        description="Coherency model of the support motions (paper: wave_passage, Eqs. 11–16).",
    )
    # constructor parameters of the coherency model other than v_app (which is v_app_m_s),
    # e.g. {a = 0.736, k = 5210.0} for harichandran_vanmarcke_1986; a list gives one value
    # per support (der_kiureghian_1996 site_omega / site_zeta). Units: the model's docstring.
    coherency_params: dict[str, Float | list[Float]] = Field(
        default_factory=dict,
        description="Parameters of the coherency model other than v_app, a list = one value "
        "per support; units as the model documents them.",
    )
    # ε of the eigen truncation of S(ω): the dropped variance is <= ε · tr S(ω) at every ω
    # (= vbipem.excitation.coherency.DEFAULT_EIGEN_TOLERANCE; pure wave passage keeps 1 vector)
    eigen_tolerance: Annotated[FiniteFloat, Field(ge=0, lt=1)] = Field(
        default=1e-6,
        description="ε: the eigen truncation of the coherency matrix drops at most ε · tr S(ω) "
        "of the variance.",
    )
    start_s: FiniteFloat = Field(
        default=0.0, description="Time the seismic wave reaches support 1."
    )
    omega_g_rad_s: PositiveFloat = Field(
        default=25.13, description="Clough–Penzien ground frequency ω_g (Eq. 1, Table 1)."
    )
    zeta_g: PositiveFloat = Field(
        default=0.64, description="Clough–Penzien ground damping ratio ζ_g (Eq. 1, Table 1)."
    )
    omega_f_rad_s: PositiveFloat = Field(
        default=2.513, description="Clough–Penzien high-pass filter frequency ω_f (Eq. 1, Table 1)."
    )
    zeta_f: PositiveFloat = Field(
        default=0.64,
        description="Clough–Penzien high-pass filter damping ratio ζ_f (Eq. 1, Table 1).",
    )
    peak_factor: PositiveFloat = Field(
        default=3.45, description="Peak factor γ between the PGA and S0 (Eq. 2, Table 1)."
    )
    tb_s: PositiveFloat = Field(
        default=0.5, description="Modulation g(t): end t_b of the quadratic rise (Eq. 3, Table 1)."
    )
    tc_s: PositiveFloat = Field(
        default=5.5,
        description="Modulation g(t): start t_c of the exponential decay (Eq. 3, Table 1).",
    )
    c: PositiveFloat = Field(
        default=0.45,
        description="Modulation g(t): decay rate c of exp[−c (t − t_c)] (Eq. 3, Table 1).",
    )
    band_rad_s: tuple[PositiveFloat, PositiveFloat] = Field(
        default=(0.2 * math.pi, 100 * math.pi),
        description="Band [low, high] of the seismic frequency integral (paper: 0.2π, 100π).",
    )

    @field_validator("intensity", mode="before")
    @classmethod
    def _intensity_str(cls, v: Any) -> Any:
        # TOML/CLI may give 0 as an integer
        if isinstance(v, int) and not isinstance(v, bool) and v == 0:
            return "0"
        return v

    @field_validator("v_app_m_s")
    @classmethod
    def _vapp(cls, v: float) -> float:
        if math.isnan(v):
            raise ValueError("v_app_m_s must be a positive number or inf")
        return v

    @field_validator("coherency")
    @classmethod
    def _known_coherency(cls, v: str) -> str:
        from vbipem.excitation.coherency import COHERENCY_MODELS

        if v not in COHERENCY_MODELS:
            raise ValueError(f"unknown coherency model {v!r}; known: {sorted(COHERENCY_MODELS)}")
        return v

    @model_validator(mode="after")
    def _times(self) -> SeismicParams:
        # keys relative to the section: seismic.tc_s, seismic.band_rad_s
        if not self.tb_s <= self.tc_s:
            raise CaseError(f"tb_s={self.tb_s} must not exceed tc_s={self.tc_s}", key="tc_s")
        if not self.band_rad_s[0] < self.band_rad_s[1]:
            raise CaseError(
                f"band_rad_s must be [low, high] with low < high, got {list(self.band_rad_s)}",
                key="band_rad_s",
            )
        return self

    @model_validator(mode="after")
    def _coherency_params(self) -> SeismicParams:
        """Every key must be a parameter of the chosen model; the model must build."""
        from vbipem.excitation.coherency import coherency_parameters, make_coherency_model

        accepted = [p for p in coherency_parameters(self.coherency) if p != "v_app"]
        for key in self.coherency_params:
            if key == "v_app":
                raise CaseError(
                    "seismic.coherency_params.v_app: the apparent velocity is seismic.v_app_m_s",
                    key="coherency_params",
                )
            if key not in accepted:
                raise CaseError(
                    f"seismic.coherency_params.{key}: not a parameter of coherency model "
                    f"{self.coherency!r}; accepted: {accepted}",
                    key="coherency_params",
                )
        try:
            make_coherency_model(self.coherency, v_app=self.v_app_m_s, **self.coherency_params)
        except ValueError as exc:
            raise CaseError(
                f"seismic.coherency_params ({self.coherency}): {exc}", key="coherency_params"
            ) from None
        return self


class AnalysisParams(_Model):
    method: Literal["pem", "mcm"] = Field(
        default="pem",
        description="pem: pseudo-excitation method; mcm: Monte Carlo samples through the same "
        "model and integrator.",
    )
    sources: list[Source] = Field(
        default_factory=_all_sources,
        description="Random sources analysed, each kept apart in the results.",
    )
    dt_s: Annotated[Float, Field(ge=MIN_DT_S, le=0.1)] = Field(
        default=0.002, description="Time step of the average-acceleration Newmark integrator."
    )
    n_modes: Annotated[Int, Field(ge=1, le=20000)] = Field(
        default=500, description="Structure modes kept (paper: 500)."
    )
    #: Hz; if set, the structure keeps every mode below it (at most n_modes) instead of the
    #: lowest n_modes, so the basis does not change with the modelled approach length (D-28)
    max_mode_frequency_hz: PositiveFloat | None = Field(
        default=None,
        description="If set, keep every mode below this frequency (at most n_modes) instead of "
        "the lowest n_modes.",
    )
    n_frequencies: Annotated[Int, Field(ge=2, le=100000)] = Field(
        default=200, description="Frequency points per source of the PSD integral."
    )
    #: frequency grid of the track source: "hybrid" (log below a crossover set by the train
    #: length, uniform above; docs/validation.md), "log" or "uniform"; seismic is always log
    track_grid: Literal["hybrid", "log", "uniform"] = Field(
        default="hybrid",
        description="Frequency grid of the track source: hybrid (log below a crossover set by "
        "the train length, uniform above), log or uniform; seismic is always log.",
    )
    #: processes one PEM run splits its columns over (1 = in-process); each repeats the
    #: per-step operator work, so 2 workers on 2 cores give ≈ 1.7× (docs/performance.md)
    workers: Annotated[Int, Field(ge=1, le=256)] = Field(
        default=1,
        description="Processes one PEM run splits its frequency columns over (1 = in-process).",
    )
    #: seconds the train runs on the left approach before t = 0 with the track irregularity
    #: tapered in by a C² smootherstep (the weight acts from −T), so that t = 0 finds it in
    #: motion instead of at rest; outputs are kept for t ≥ 0 only; the "auto" left approach
    #: grows by v·T. 0 = start at rest. Default 1 s from the convergence study in
    #: docs/validation.md "Run-in" (decisions.md D-24).
    run_in_s: Annotated[FiniteFloat, Field(ge=0, le=60)] = Field(
        default=1.0,
        description="Time the train runs before t = 0 with the irregularity tapered in (0 = "
        "start at rest); outputs are kept for t ≥ 0.",
    )
    t_end_s: PositiveFloat | None = Field(
        default=None,
        description="End of the analysis; unset = the last wheelset leaves the bridge, or with "
        "no train the last support's modulation falls below 1 %.",
    )
    end_margin_s: NonNegFloat = Field(
        default=0.0, description="Time added to the default end of the analysis."
    )
    seismic_formulation: Literal["decomposition", "absolute"] = Field(
        default="decomposition",
        description="decomposition: quasi-static + dynamic parts (Eqs. 34–46); absolute: "
        "support displacements prescribed (cross-check).",
    )
    seismic_damping_term: Bool = Field(
        default=False, description="Keep the damping term of Eq. 39 that Eq. 40 drops."
    )
    contact: Literal["perfect", "static_correction"] = Field(
        default="perfect",
        description="Wheel–rail contact: perfect (Eqs. 30–32 on the modal rail) or "
        "static_correction (adds the rail's static flexibility the modes miss; experimental).",
    )
    samples: Annotated[Int, Field(ge=2)] = Field(
        default=1000, description="MCM: number of samples."
    )
    seed: Annotated[Int, Field(ge=0)] = Field(default=1, description="MCM: random seed.")

    @field_validator("sources")
    @classmethod
    def _sources(cls, v: list[str]) -> list[str]:
        if not v:
            raise ValueError("sources must name at least one of 'seismic', 'track'")
        if len(set(v)) != len(v):
            raise ValueError(f"sources repeat: {v}")
        return v


class SafetyParams(_Model):
    """Running-safety limits and the first-passage method (more-models.md; PEM results).

    ``offload_limit``: ΔP/P̄ of a wheel (one-sided); ``derailment_limit``: |Q/P| (two-sided);
    wheelset lateral force |H| ≤ ``lateral_force_a_kn`` + ``lateral_force_b`` · P0/kN (kN, P0
    the static axle load). ``method``: out-crossing rate ("vanmarcke" or "poisson").
    ``nonstationary``: Rice's rate with the growth of the variance and the motion of the
    barrier (off: the stationary formulas). ``self_weight_mean``: barriers measured from the
    self-weight response (one extra PEM column) instead of the static state.
    """

    offload_limit: Annotated[FiniteFloat, Field(gt=0, le=1)] = Field(
        default=0.6, description="Limit of the offload factor ΔP/P̄ of a wheel (one-sided)."
    )
    derailment_limit: PositiveFloat = Field(
        default=0.8, description="Limit of the derailment quotient |Q/P| of a wheel (two-sided)."
    )
    lateral_force_a_kn: NonNegFloat = Field(
        default=10.0,
        description="Wheelset lateral force limit |H| ≤ a + b · P0/kN: the constant a.",
    )
    lateral_force_b: NonNegFloat = Field(
        default=1.0 / 3.0,
        description="Wheelset lateral force limit |H| ≤ a + b · P0/kN: the factor b of the "
        "static axle load P0.",
    )
    method: Literal["vanmarcke", "poisson"] = Field(
        default="vanmarcke", description="Out-crossing rate of the first-passage probability."
    )
    nonstationary: Bool = Field(
        default=True,
        description="Rice's rate with the growth of the variance and the motion of the barrier "
        "(false: the stationary formulas).",
    )
    self_weight_mean: Bool = Field(
        default=True,
        description="Barriers measured from the self-weight response (one extra PEM column) "
        "instead of the static state.",
    )


class Case(_Model):
    """A fully explicit analysis case. See ``vbipem case show paper``."""

    name: str = Field(
        default="case",
        description="Case name, a file stem: the default result file is results/<name>.nc.",
    )
    description: str = Field(default="", description="Free text describing the case.")
    train: TrainParams
    vehicles: dict[str, VehicleParams]
    track: TrackParams
    bridge: BridgeParams
    seismic: SeismicParams = Field(default_factory=SeismicParams)
    analysis: AnalysisParams = Field(default_factory=AnalysisParams)
    safety: SafetyParams = Field(default_factory=SafetyParams)

    @field_validator("name")
    @classmethod
    def _safe_name(cls, v: str) -> str:
        if not NAME_PATTERN.fullmatch(v):
            raise ValueError(
                "must be a file stem: 1 to 100 letters, digits, '-', '_' or '.', "
                "not starting with '.'"
            )
        return v

    @model_validator(mode="after")
    def _cars_known(self) -> Case:
        for i, car in enumerate(self.train.cars):
            if car not in self.vehicles:
                raise CaseError(
                    f"train.cars[{i}] = {car!r} is not a vehicle type; "
                    f"defined: {sorted(self.vehicles)}",
                    key="train.cars",
                )
        if self.train.cars and self.train.car_spacing_m < max(
            self.vehicles[c].length_over_wheelsets_m for c in self.train.cars
        ):
            raise CaseError(
                f"train.car_spacing_m={self.train.car_spacing_m} is shorter than a car's "
                "wheelset span",
                key="train.car_spacing_m",
            )
        for key in ("left_approach_m", "right_approach_m"):
            val = getattr(self.track, key)
            if val != "auto" and self.train.cars:
                need = self.approach_lengths_required()[0 if key.startswith("left") else 1]
                if val < need:
                    extra = (
                        f", of which {self.train.speed_m_s * self.analysis.run_in_s:.2f} m "
                        f"for analysis.run_in_s={self.analysis.run_in_s:g}"
                        if key.startswith("left") and self.analysis.run_in_s > 0
                        else ""
                    )
                    raise CaseError(
                        f"track.{key}={val} m is too short: the train needs {need:.2f} m{extra}",
                        key=f"track.{key}",
                    )
        return self

    @model_validator(mode="after")
    def _fits(self) -> Case:
        _check_size(self)
        return self

    # ---- derived geometry -------------------------------------------------------------------
    def wheelset_offsets_m(self) -> list[float]:
        """x of every wheelset relative to the front wheelset at t = 0 (<= 0), m.

        Wheelsets are numbered from the front of the train (wheelset 1 = the leading one).
        """
        out: list[float] = []
        for i, name in enumerate(self.train.cars):
            v = self.vehicles[name]
            centre = -i * self.train.car_spacing_m
            out.extend(
                centre + sb * v.half_bogie_spacing_m + sw * v.half_wheelbase_m
                for sb in (1.0, -1.0)
                for sw in (1.0, -1.0)
            )
        if not out:
            return out
        front = out[0]
        return [x - front for x in out]

    def approach_lengths_required(self) -> tuple[float, float]:
        """Minimum left and right approach lengths, m.

        Left: the whole train at t = 0; right: the front wheelset at the end of the analysis
        (by default when the last wheelset leaves the bridge), at least one car (decisions.md).
        """
        offs = self.wheelset_offsets_m()
        if not offs:
            return 0.0, 0.0
        train_len = -min(offs)
        x_front0 = self.train.front_position_m
        v = self.train.speed_m_s
        # the run-in starts the train v·T earlier, further back on the left approach
        left = max(train_len - x_front0, 0.0) + v * self.analysis.run_in_s + 1.0
        if self.analysis.t_end_s is not None:
            x_front_end = x_front0 + v * self.analysis.t_end_s
        else:  # the analysis ends when the last wheelset leaves the bridge (+ margin)
            x_front_end = self.bridge.length_m + train_len + v * self.analysis.end_margin_s
        one_car = max(self.vehicles[c].length_over_wheelsets_m for c in self.train.cars)
        right = max(x_front_end - self.bridge.length_m, one_car) + 1.0
        return left, right

    def approach_lengths_m(self) -> tuple[float, float]:
        """Resolved left and right approach lengths, m ("auto": 5 m beyond the train)."""
        need_l, need_r = self.approach_lengths_required()
        left = self.track.left_approach_m
        right = self.track.right_approach_m
        return (
            need_l + 4.0 if left == "auto" else float(left),
            need_r + 4.0 if right == "auto" else float(right),
        )

    def plausibility_warnings(self) -> list[str]:
        """The warnings of :func:`plausibility_warnings` for this case."""
        return plausibility_warnings(self)

    # ---- overrides and serialisation --------------------------------------------------------
    def with_overrides(self, overrides: dict[str, Any]) -> Case:
        """A new case with dotted keys replaced, e.g. ``{"train.speed_kmh": 300}``.

        Raises
        ------
        CaseError
            If a key does not exist or a value is invalid; the message names the key.
        """
        data = self.model_dump(mode="python")
        for key, value in overrides.items():
            parts = key.split(".")
            node: Any = data
            for depth, part in enumerate(parts[:-1]):
                if not isinstance(node, dict) or part not in node:
                    raise CaseError(f"unknown case key {'.'.join(parts[: depth + 1])!r}", key=key)
                node = node[part]
            if not isinstance(node, dict) or (
                parts[-1] not in node and not _is_open_table(parts[:-1])
            ):
                raise CaseError(f"unknown case key {key!r}", key=key)
            node[parts[-1]] = value
        return case_from_dict(data)

    def to_toml(self) -> str:
        """The case as TOML text (loads back to an equal case)."""
        data = self.model_dump(mode="python", exclude_none=True)
        return tomli_w.dumps(_tomlable(data))

    def save(self, path: str | Path) -> None:
        Path(path).write_text(self.to_toml(), encoding="utf-8")


# ---- size of the analysis -----------------------------------------------------------------------
@dataclass(frozen=True)
class AnalysisSize:
    """Lower-bound estimates of what a run of a case integrates and holds in memory.

    The byte counts are of arrays that surely exist, at their smallest shape, so a case
    refused for its memory could not have run on a workstation. The structure DOFs are those of
    the beam nodes before the bearing constraints (≈ 1–2 % above the free DOFs).
    """

    #: the analysis window: t = 0 to the end of the analysis, s
    window_s: float
    #: integrated time steps, the run-in included where the track source is active
    time_steps: float
    #: rail degrees of freedom (2 rails × 4 DOFs per fastener node)
    rail_dofs: float
    #: girder and pier degrees of freedom (6 per node)
    bridge_dofs: float
    #: bytes: modal basis (structure DOFs × modes, float64)
    modal_bytes: float
    #: bytes: the dense coupled operator of one step ((modes + train DOFs)², float64)
    operator_bytes: float
    #: bytes: two state arrays of (system rows + outputs) × PEM columns, complex128
    column_bytes: float
    #: bytes: the variances per source, output and output time, float64
    result_bytes: float

    @property
    def structure_dofs(self) -> float:
        return self.rail_dofs + self.bridge_dofs

    @property
    def memory_bytes(self) -> float:
        return self.modal_bytes + self.operator_bytes + self.column_bytes + self.result_bytes


def analysis_window_s(case: Case) -> float:
    """End of the analysis (t = 0 to it), s, as the engine computes it from the case alone.

    ``analysis.t_end_s`` if set; else the time the last wheelset leaves the bridge (+ margin);
    with no train, the time the modulation of the last support falls below 1 % (+ margin).
    ``inf`` where the window is unbounded (a vanishing speed or decay rate).
    """
    a = case.analysis
    if a.t_end_s is not None:
        return float(a.t_end_s)
    offs = case.wheelset_offsets_m()
    length = case.bridge.length_m
    if offs:
        v = case.train.speed_m_s
        if v <= 0.0:
            return math.inf
        x_last = case.train.front_position_m + min(offs)
        return (length - x_last) / v + a.end_margin_s
    s = case.seismic
    lag_last = 0.0 if math.isinf(s.v_app_m_s) else length / s.v_app_m_s
    return s.start_s + lag_last + s.tc_s + math.log(100.0) / s.c + a.end_margin_s


def effective_sources(case: Case) -> list[str]:
    """The sources of ``analysis.sources`` that excite anything, in their order: "track" needs
    a train (``train.cars``), "seismic" an earthquake (``seismic.intensity`` other than "0").
    The solvers build no excitation for the others."""
    return [
        src
        for src in case.analysis.sources
        if (src != "track" or case.train.cars)
        and (src != "seismic" or case.seismic.intensity != "0")
    ]


def _active_sources(case: Case) -> tuple[bool, bool]:
    """(track, seismic): whether each source excites anything (:func:`effective_sources`)."""
    eff = effective_sources(case)
    return "track" in eff, "seismic" in eff


def analysis_size(case: Case) -> AnalysisSize:
    """Lower-bound estimates of the time steps, structure size and memory of a run of ``case``.

    Mirrors the engine's window (:func:`analysis_window_s`), the rail nodes at the fasteners
    along both approaches and the bridge, girder and pier beam nodes, the modal basis, the
    dense operator of a step, the PEM columns (track: n_frequencies per irregularity
    component; seismic: n_frequencies per ground-motion component, one coherency vector) and
    the result variances (one per source, output and output time).
    """
    a = case.analysis
    dt = a.dt_s
    track_on, seismic_on = _active_sources(case)
    window = analysis_window_s(case)
    # as the engine's time grid: ceil(window / dt) output steps and round(run_in / dt) before
    raw = window / dt
    out_steps = float(max(1, math.ceil(raw - 1e-9))) if math.isfinite(raw) else raw
    run_in = float(round(a.run_in_s / dt)) if track_on else 0.0
    steps = out_steps + run_in

    br = case.bridge
    left, right = case.approach_lengths_m()
    rail_length = left + br.length_m + right
    rail_nodes = rail_length / case.track.fastener_spacing_m + 1.0
    rail_dofs = 2.0 * 4.0 * rail_nodes
    bridge_dofs = 6.0 * (
        br.n_spans * (br.elements_per_span + 1) + (br.n_spans - 1) * (br.pier.elements + 1)
    )
    dofs = rail_dofs + bridge_dofs

    n_cars = len(case.train.cars)
    n_wheelsets = 4 * n_cars
    n_modes = min(float(a.n_modes), dofs)
    n_sys = n_modes + 15.0 * n_cars + 3.0 * n_wheelsets  # modal + car DOFs + contact rows
    n_out = 4.0 * br.n_spans + 2.0 * n_cars + 4.0 * n_wheelsets
    columns = 0.0
    if a.method == "pem":
        if track_on:
            columns += a.n_frequencies * len(case.track.irregularity.components)
        if seismic_on:
            n_dirs = 2 if case.seismic.direction == "lateral+vertical" else 1
            columns += a.n_frequencies * n_dirs
    n_sources = int(track_on) + int(seismic_on)
    return AnalysisSize(
        window_s=window,
        time_steps=steps,
        rail_dofs=rail_dofs,
        bridge_dofs=bridge_dofs,
        modal_bytes=8.0 * dofs * n_modes,
        operator_bytes=8.0 * n_sys * n_sys,
        column_bytes=2.0 * 16.0 * (n_sys + n_out) * columns,
        result_bytes=8.0 * (out_steps + 1.0) * n_out * n_sources,
    )


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB"


def _window_culprit(case: Case) -> tuple[str, str]:
    """The key (and its value, as text) to blame for too many time steps: ``analysis.dt_s``
    if the window is ordinary (its steps at the preset's 2 ms are within MAX_TIME_STEPS),
    else what makes the window long."""
    a = case.analysis
    dt_ref = 0.002
    if analysis_window_s(case) / dt_ref <= MAX_TIME_STEPS:
        return "analysis.dt_s", f"{a.dt_s:g}"
    if a.t_end_s is not None:
        return "analysis.t_end_s", f"{a.t_end_s:g}"
    if a.end_margin_s / dt_ref > MAX_TIME_STEPS:
        return "analysis.end_margin_s", f"{a.end_margin_s:g}"
    length = case.bridge.length_m
    tr = case.train
    if tr.cars:
        # the window is the distance the last wheelset travels to leave the bridge over V
        train_len = -min(case.wheelset_offsets_m())
        distances: dict[str, tuple[float, str]] = {
            "bridge.n_spans": (length, f"{case.bridge.n_spans}"),
            "train.front_position_m": (max(-tr.front_position_m, 0.0), f"{tr.front_position_m:g}"),
            "train.cars": (train_len, f"{len(tr.cars)} cars"),
        }
        total = sum(d for d, _ in distances.values())
        if total / (210.0 / 3.6) / dt_ref <= MAX_TIME_STEPS:  # ordinary at the paper's speed
            return "train.speed_kmh", f"{tr.speed_kmh:g}"
        key = max(distances, key=lambda k: distances[k][0])
        return key, distances[key][1]
    s = case.seismic
    lag = 0.0 if math.isinf(s.v_app_m_s) else length / s.v_app_m_s
    terms: dict[str, tuple[float, str]] = {
        "seismic.v_app_m_s": (lag, f"{s.v_app_m_s:g}"),
        "seismic.start_s": (s.start_s, f"{s.start_s:g}"),
        "seismic.tc_s": (s.tc_s, f"{s.tc_s:g}"),
        "seismic.c": (math.log(100.0) / s.c, f"{s.c:g}"),
    }
    key = max(terms, key=lambda k: terms[k][0])
    return key, terms[key][1]


def _check_size(case: Case) -> None:
    """Refuse a case whose run would exceed the limits MAX_TIME_STEPS, MAX_STRUCTURE_DOFS or
    MAX_MEMORY_BYTES; the CaseError names the key to reduce."""
    s = analysis_size(case)
    a = case.analysis
    if not s.time_steps <= MAX_TIME_STEPS:  # also catches inf and nan
        key, value = _window_culprit(case)
        if key == "analysis.dt_s":
            fix = "raise analysis.dt_s"
        else:
            fix = f"change {key}={value}, which makes the window long, or raise analysis.dt_s"
        raise CaseError(
            f"analysis.dt_s={a.dt_s:g} s over an analysis window of {s.window_s:.4g} s "
            f"(+ analysis.run_in_s={a.run_in_s:g} s) gives {s.time_steps:.3g} time steps, more "
            f"than {MAX_TIME_STEPS:,}: {fix}",
            key=key,
        )
    if not s.structure_dofs <= MAX_STRUCTURE_DOFS:
        br = case.bridge
        left, right = case.approach_lengths_m()
        if s.rail_dofs >= s.bridge_dofs:
            key = "track.fastener_spacing_m"
            what = (
                f"{left + br.length_m + right:.4g} m of rail (approaches {left:.4g} m and "
                f"{right:.4g} m) at track.fastener_spacing_m="
                f"{case.track.fastener_spacing_m:g} m"
            )
            fix = (
                "raise track.fastener_spacing_m or shorten the rail (bridge.n_spans, "
                "bridge.span_m, the approaches: train.speed_kmh, analysis.run_in_s, "
                "train.front_position_m, the train length)"
            )
        else:
            key = "bridge.elements_per_span"
            what = (
                f"bridge.n_spans={br.n_spans} × bridge.elements_per_span="
                f"{br.elements_per_span} girder elements and "
                f"bridge.pier.elements={br.pier.elements} per pier"
            )
            fix = "reduce bridge.elements_per_span, bridge.pier.elements or bridge.n_spans"
        raise CaseError(
            f"the structure would have {s.structure_dofs:.3g} degrees of freedom ({what}), "
            f"more than {MAX_STRUCTURE_DOFS:,}: {fix}",
            key=key,
        )
    if not s.memory_bytes <= MAX_MEMORY_BYTES:
        parts: dict[str, tuple[float, str, float]] = {
            "modal basis": (s.modal_bytes, "analysis.n_modes", a.n_modes),
            "step operator": (s.operator_bytes, "analysis.n_modes", a.n_modes),
            "PEM columns": (s.column_bytes, "analysis.n_frequencies", a.n_frequencies),
            "results": (s.result_bytes, "analysis.dt_s", a.dt_s),
        }
        worst = max(parts, key=lambda k: parts[k][0])
        _, mem_key, mem_value = parts[worst]
        shares = ", ".join(f"{k} {_gib(v[0])}" for k, v in parts.items())
        raise CaseError(
            f"the run would need at least {_gib(s.memory_bytes)} ({shares}), more than "
            f"{_gib(MAX_MEMORY_BYTES)}; the largest part is the {worst}: "
            f"{'raise' if mem_key == 'analysis.dt_s' else 'reduce'} {mem_key}={mem_value:g}",
            key=mem_key,
        )


# ---- plausibility ---------------------------------------------------------------------------
def plausibility_warnings(case: Case) -> list[str]:
    """Warnings for values that run but defeat the model, each naming the key and value.

    - **Time step against the excitation band.** The highest frequency a source excites is
      f = V / λ_min for the track (``train.speed_kmh`` / 3.6 over
      ``track.irregularity.wavelength_m[0]``) and ω_max / 2π for the seismic source
      (``seismic.band_rad_s[1]``). The average-acceleration (trapezoidal) integrator is
      unconditionally stable and does not damp, so its error is the period elongation
      ΔT/T ≈ (2π f dt)² / 12 (below 2 steps per period the frequency is aliased altogether).
      The rule: warn when a period of f has fewer than ``MIN_STEPS_PER_PERIOD`` = 4 steps,
      twice the Nyquist rate, where the elongation reaches ≈ 21 %. The FRA spectra fall as
      Ω⁻⁴ at short wavelengths, so the band's top carries little of the variance and a
      coarser resolution there is tolerable: the paper case (dt = 2 ms, λ_min = 1.11 m) has
      4.8 steps per period at 420 km/h, the top of its speed study, and does not warn;
      ``dt_s = 0.1`` warns for either source.
    - **An empty train with the track source.** ``train.cars = []`` while
      ``analysis.sources`` has ``"track"``: no wheelset meets the irregularity, so the track
      source contributes nothing.
    - **No earthquake and nothing else.** ``seismic.intensity = "0"`` and no other source
      excites the model (:func:`effective_sources` is empty). With the track source and a
      train beside it, intensity 0 is the paper's no-earthquake point and does not warn.

    Pure: returns the list and logs nothing (:func:`log_plausibility_warnings` logs).
    """
    out: list[str] = []
    a = case.analysis
    dt = a.dt_s
    track_on, seismic_on = _active_sources(case)
    if "track" in a.sources and not case.train.cars:
        out.append(
            f"train.cars=[] while analysis.sources={list(a.sources)} contains 'track': "
            "with no wheelset on the track the irregularity excites nothing and the track "
            "source contributes no variance; add cars or drop 'track' from analysis.sources"
        )
    if "seismic" in a.sources and case.seismic.intensity == "0" and not effective_sources(case):
        out.append(
            f"seismic.intensity='0' (no earthquake) and no other source of analysis.sources="
            f"{list(a.sources)} excites the model: every standard deviation is zero; set "
            "seismic.intensity, or add 'track' to analysis.sources with a train"
        )
    checks: list[tuple[float, str]] = []
    if track_on:
        lam = case.track.irregularity.wavelength_m[0]
        v = case.train.speed_m_s
        checks.append(
            (
                v / lam,
                f"the track source's highest frequency V / λ_min = train.speed_kmh="
                f"{case.train.speed_kmh:g} km/h ({v:.4g} m/s) / "
                f"track.irregularity.wavelength_m[0]={lam:g} m",
            )
        )
    if seismic_on:
        w_hi = case.seismic.band_rad_s[1]
        checks.append(
            (
                w_hi / (2.0 * math.pi),
                f"the seismic source's highest frequency seismic.band_rad_s[1]={w_hi:.6g} "
                "rad/s / 2π",
            )
        )
    for f, what in checks:
        steps = 1.0 / (dt * f)
        if steps < MIN_STEPS_PER_PERIOD * (1.0 - 1e-9):
            error = (
                "below 2 the frequency is aliased"
                if steps < 2.0
                else f"the period error (2π f dt)²/12 is {(2 * math.pi * f * dt) ** 2 / 12:.0%}"
            )
            out.append(
                f"analysis.dt_s={dt:g} s gives {steps:.3g} steps per period of {what} = "
                f"{f:.4g} Hz, fewer than {MIN_STEPS_PER_PERIOD:g} ({error}): use analysis.dt_s "
                f"<= {1.0 / (MIN_STEPS_PER_PERIOD * f):.3g} s"
            )
    return out


def log_plausibility_warnings(case: Case) -> list[str]:
    """Log every :func:`plausibility_warnings` message on the ``vbipem.config`` logger (level
    WARNING) and return them: the one call the run path makes."""
    warnings = plausibility_warnings(case)
    for w in warnings:
        log.warning("%s", w)
    return warnings


# ---- the key listing (vbipem.case_keys) -----------------------------------------------------
def case_keys(case: Case | None = None) -> list[dict[str, Any]]:
    """One row per leaf case key: see :func:`vbipem.case_keys.case_keys`."""
    from vbipem.case_keys import case_keys as _case_keys

    return _case_keys(case)


def format_case_keys(rows: list[dict[str, Any]], fmt: str = "text", width: int = 0) -> str:
    """The rows of :func:`case_keys` as text, markdown or JSON: see
    :func:`vbipem.case_keys.format_case_keys`."""
    from vbipem.case_keys import format_case_keys as _format

    return _format(rows, fmt, width)


# ---- reading and writing ----------------------------------------------------------------------
def _is_open_table(path: list[str]) -> bool:
    """Tables whose keys are user names (new entries may be added)."""
    return path == ["vehicles"]


def _tomlable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _tomlable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_tomlable(v) for v in obj]
    return obj


def _case_loc(loc: tuple[Any, ...], data: Any) -> tuple[list[str], list[int]]:
    """The case-key part of an error location, as (names, list indices): the names that lead
    through the input ``data`` (a missing key included), then the indices into a list value.
    What follows (pydantic's tags of union members) is not part of the key."""
    names: list[str] = []
    indices: list[int] = []
    node: Any = data
    for part in loc:
        if isinstance(node, dict) and isinstance(part, str) and not indices:
            names.append(part)
            node = node.get(part)
        elif isinstance(node, (list, tuple)) and isinstance(part, int):
            indices.append(part)
            node = node[part] if 0 <= part < len(node) else None
        else:
            break
    return names, indices


def _format_validation_error(exc: ValidationError, data: Any) -> tuple[str, str | None]:
    """One message for all errors and the dotted case key of the first.

    The errors of one value (one per member of a union type) are merged into one part. A
    validator that raised a :class:`CaseError` with a key (relative to where it ran) gives
    that key and its own message.
    """
    # (location, shown input) → messages; a keyed CaseError's message stands alone as
    # (message, None)
    parts: dict[tuple[str, str | None], list[str]] = {}
    first_key: str | None = None
    for err in exc.errors():
        names, indices = _case_loc(tuple(err["loc"]), data)
        cause = (err.get("ctx") or {}).get("error")
        inner = cause.key if isinstance(cause, CaseError) and cause.key else None
        key = ".".join([*names, inner] if inner else names)
        if first_key is None:
            first_key = key or None
        msg = err["msg"].removeprefix("Value error, ")
        if inner:  # its message names the value; a nested validator names the key relatively
            parts.setdefault((msg if key in msg else f"{key}: {msg}", None), [])
            continue
        inp = err.get("input")
        shown = repr(inp) if not isinstance(inp, dict) else "{...}"
        if len(shown) > 60:
            shown = shown[:57] + "..."
        msgs = parts.setdefault((key + "".join(f"[{i}]" for i in indices), shown), [])
        if msg not in msgs:
            msgs.append(msg)
    out = []
    for (where, got), msgs in parts.items():
        if got is None:
            out.append(where)
        else:
            text = f"{' or '.join(msgs)} (got {got})"
            out.append(f"{where}: {text}" if where else text)
    return "; ".join(out), first_key


def case_from_dict(data: dict[str, Any]) -> Case:
    """Validate a nested dict into a :class:`Case`, raising :class:`CaseError` on bad input."""
    try:
        return Case.model_validate(data)
    except ValidationError as exc:
        msg, key = _format_validation_error(exc, data)
        raise CaseError(msg, key=key) from None


PRESETS = ("paper",)


def _read_text(path: Path, source: str) -> str:
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise CaseError(
            f"case file {source!r} cannot be read: {exc.strerror}", key="case"
        ) from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise CaseError(
            f"case file {source!r} is not UTF-8 text (byte {exc.start}: {raw[exc.start]:#04x})",
            key="case",
        ) from None


def load_case(name_or_path: str | Path = "paper") -> Case:
    """Load a preset by name (``"paper"``) or a case TOML file (UTF-8).

    A case file may be partial: it is laid over the ``paper`` preset unless it sets
    ``base = "none"`` (then it must be complete).
    """
    text: str
    source = str(name_or_path)
    if source in PRESETS:
        text = resources.files("vbipem.presets").joinpath(f"{source}.toml").read_text("utf-8")
        base: dict[str, Any] | None = None
    else:
        path = Path(source)
        if not path.is_file():
            raise CaseError(
                f"case {source!r} is neither a preset ({', '.join(PRESETS)}) nor a file",
                key="case",
            )
        text = _read_text(path, source)
        base = _preset_dict("paper")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"case file {source!r} is not valid TOML: {exc}", key="case") from None
    if base is not None:
        mode = data.pop("base", "paper")
        if mode == "paper":
            data = _deep_merge(base, data)
        elif mode != "none":
            raise CaseError(f"base = {mode!r}: must be 'paper' or 'none'", key="base")
    return case_from_dict(data)


def _preset_dict(name: str) -> dict[str, Any]:
    text = resources.files("vbipem.presets").joinpath(f"{name}.toml").read_text("utf-8")
    return tomllib.loads(text)


def _deep_merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict) and k != "vehicles":
            out[k] = _deep_merge(out[k], v)
        elif k == "vehicles" and isinstance(v, dict) and isinstance(out.get(k), dict):
            merged = dict(out[k])
            for name, params in v.items():
                if isinstance(params, dict) and isinstance(merged.get(name), dict):
                    merged[name] = {**merged[name], **params}
                else:
                    merged[name] = params
            out[k] = merged
        else:
            out[k] = v
    return out


def parse_set_option(item: str) -> tuple[str, Any]:
    """Parse one ``--set key=value`` with a TOML literal value.

    A value that is not a TOML literal is taken as a bare string (``--set
    track.irregularity.spectrum=FRA``).
    """
    if "=" not in item:
        raise CaseError(f"--set {item!r}: expected key=value", key=item)
    key, _, raw = item.partition("=")
    key = key.strip()
    raw = raw.strip()
    if not key:
        raise CaseError(f"--set {item!r}: empty key", key=item)
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value

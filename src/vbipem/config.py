"""The case file: a validated, fully explicit description of one analysis.

A :class:`Case` is read from TOML (a preset name such as ``"paper"`` or a file path), may be
changed with dotted overrides (``case.with_overrides({"train.speed_kmh": 300})``) and written
back to TOML. All quantities are SI; the unit is part of every key name.
"""

from __future__ import annotations

import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import tomli_w
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from vbipem.errors import CaseError

G_ACC = 9.80665
"""Standard gravity, m s-2 (conventions.md)."""

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]

Component = Literal["alignment", "vertical", "cross_level"]
Source = Literal["seismic", "track"]


def _all_components() -> list[Component]:
    return ["alignment", "vertical", "cross_level"]


def _all_sources() -> list[Source]:
    return ["seismic", "track"]


INTENSITIES = ("0", "VI", "VII", "VIII", "IX")
SOURCES = ("seismic", "track")
IRREGULARITY_COMPONENTS = ("alignment", "vertical", "cross_level")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False, validate_default=True)


class VehicleParams(_Model):
    """One car type (Table 2). Suspension values are per spring (conventions.md)."""

    body_mass_kg: PositiveFloat
    bogie_mass_kg: PositiveFloat
    wheelset_mass_kg: PositiveFloat
    body_roll_inertia_kg_m2: PositiveFloat
    bogie_roll_inertia_kg_m2: PositiveFloat
    wheelset_roll_inertia_kg_m2: PositiveFloat
    body_pitch_inertia_kg_m2: PositiveFloat
    bogie_pitch_inertia_kg_m2: PositiveFloat
    body_yaw_inertia_kg_m2: PositiveFloat
    bogie_yaw_inertia_kg_m2: PositiveFloat
    primary_lateral_stiffness_n_m: PositiveFloat
    primary_vertical_stiffness_n_m: PositiveFloat
    primary_lateral_damping_ns_m: NonNegFloat
    primary_vertical_damping_ns_m: NonNegFloat
    secondary_lateral_stiffness_n_m: PositiveFloat
    secondary_vertical_stiffness_n_m: PositiveFloat
    secondary_lateral_damping_ns_m: NonNegFloat
    secondary_vertical_damping_ns_m: NonNegFloat
    half_bogie_spacing_m: PositiveFloat
    half_wheelbase_m: PositiveFloat
    primary_half_span_m: PositiveFloat
    secondary_half_span_m: PositiveFloat
    body_cg_above_secondary_m: NonNegFloat
    secondary_above_bogie_cg_m: FiniteFloat
    bogie_cg_above_wheelset_m: NonNegFloat

    @model_validator(mode="after")
    def _geometry(self) -> VehicleParams:
        if self.half_wheelbase_m >= self.half_bogie_spacing_m:
            raise ValueError(
                f"half_wheelbase_m={self.half_wheelbase_m} must be smaller than "
                f"half_bogie_spacing_m={self.half_bogie_spacing_m}"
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
    cars: list[str]
    speed_kmh: PositiveFloat
    front_position_m: FiniteFloat = 0.0
    car_spacing_m: PositiveFloat = 25.0

    @property
    def speed_m_s(self) -> float:
        return self.speed_kmh / 3.6


class IrregularityParams(_Model):
    spectrum: str = "FRA"
    grade: int = 6  # FRA only; ignored by the other spectra
    k: PositiveFloat = 0.25  # FRA only; ignored by the other spectra
    wavelength_m: tuple[PositiveFloat, PositiveFloat] = (1.11, 120.0)
    components: list[Component] = Field(default_factory=_all_components)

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
    rail_mass_per_length_kg_m: PositiveFloat
    rail_elastic_modulus_pa: PositiveFloat
    rail_vertical_inertia_m4: PositiveFloat
    rail_lateral_inertia_m4: PositiveFloat
    fastener_spacing_m: PositiveFloat
    fastener_lateral_stiffness_n_m: PositiveFloat
    fastener_lateral_damping_ns_m: NonNegFloat
    fastener_vertical_stiffness_n_m: PositiveFloat
    fastener_vertical_damping_ns_m: NonNegFloat
    gauge_m: PositiveFloat
    rail_height_m: FiniteFloat = 1.5
    left_approach_m: PositiveFloat | Literal["auto"] = "auto"
    right_approach_m: PositiveFloat | Literal["auto"] = "auto"
    approach_ground: Literal["abutment", "fixed"] = "abutment"
    irregularity: IrregularityParams = Field(default_factory=IrregularityParams)


class GirderParams(_Model):
    area_m2: PositiveFloat
    density_kg_m3: PositiveFloat
    elastic_modulus_pa: PositiveFloat
    torsion_m4: PositiveFloat
    vertical_inertia_m4: PositiveFloat
    lateral_inertia_m4: PositiveFloat


class PierParams(_Model):
    height_m: PositiveFloat
    elements: Annotated[int, Field(ge=1, le=100)] = 4
    area_m2: PositiveFloat
    density_kg_m3: PositiveFloat
    elastic_modulus_pa: PositiveFloat
    torsion_m4: PositiveFloat
    longitudinal_inertia_m4: PositiveFloat
    lateral_inertia_m4: PositiveFloat


class BridgeParams(_Model):
    n_spans: Annotated[int, Field(ge=1, le=200)]
    span_m: PositiveFloat
    elements_per_span: Annotated[int, Field(ge=2, le=200)] = 8
    damping_ratio: Annotated[float, Field(ge=0, lt=1)] = 0.02
    poisson_ratio: Annotated[float, Field(gt=-1, lt=0.5)] = 0.25
    bearing_offset_m: FiniteFloat = 0.0
    girder: GirderParams
    pier: PierParams

    @property
    def length_m(self) -> float:
        return self.n_spans * self.span_m


class SeismicParams(_Model):
    intensity: Literal["0", "VI", "VII", "VIII", "IX"] = "VI"
    # ground-motion components (docs/_pending/components_decisions.md): "lateral" (the
    # paper), "vertical", or both ("lateral+vertical"), each on its own Clough–Penzien PSD
    direction: Literal["lateral", "vertical", "lateral+vertical"] = "lateral"
    # r = PGA_v / PGA_h, –: the vertical PSD is the Clough–Penzien PSD of PGA r · PGA_h (Eq. 2),
    # i.e. S_v = r² S_h when the vertical filter keys below are unset (Newmark–Hall ≈ 2/3)
    vertical_ratio: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 0.65
    # ρ, –: correlation coefficient of the lateral and vertical components (same coherency)
    component_correlation: Annotated[float, Field(ge=-1, le=1, allow_inf_nan=False)] = 0.0
    # Clough–Penzien filter of the vertical component; None = the horizontal value
    vertical_omega_g_rad_s: PositiveFloat | None = None
    vertical_zeta_g: PositiveFloat | None = None
    vertical_omega_f_rad_s: PositiveFloat | None = None
    vertical_zeta_f: PositiveFloat | None = None
    v_app_m_s: Annotated[float, Field(gt=0)] = math.inf
    coherency: str = "wave_passage"
    # constructor parameters of the coherency model other than v_app (which is v_app_m_s),
    # e.g. {a = 0.736, k = 5210.0} for harichandran_vanmarcke_1986; a list gives one value
    # per support (der_kiureghian_1996 site_omega / site_zeta). Units: the model's docstring.
    coherency_params: dict[str, float | list[float]] = Field(default_factory=dict)
    # ε of the eigen truncation of S(ω): the dropped variance is <= ε · tr S(ω) at every ω
    # (= vbipem.excitation.coherency.DEFAULT_EIGEN_TOLERANCE; pure wave passage keeps 1 vector)
    eigen_tolerance: Annotated[float, Field(ge=0, lt=1)] = 1e-6
    start_s: FiniteFloat = 0.0
    omega_g_rad_s: PositiveFloat = 25.13
    zeta_g: PositiveFloat = 0.64
    omega_f_rad_s: PositiveFloat = 2.513
    zeta_f: PositiveFloat = 0.64
    peak_factor: PositiveFloat = 3.45
    tb_s: PositiveFloat = 0.5
    tc_s: PositiveFloat = 5.5
    c: PositiveFloat = 0.45
    band_rad_s: tuple[PositiveFloat, PositiveFloat] = (0.2 * math.pi, 100 * math.pi)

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
        if not self.tb_s <= self.tc_s:
            raise ValueError(f"tb_s={self.tb_s} must not exceed tc_s={self.tc_s}")
        if not self.band_rad_s[0] < self.band_rad_s[1]:
            raise ValueError(
                f"band_rad_s must be [low, high] with low < high, got {self.band_rad_s}"
            )
        return self

    @model_validator(mode="after")
    def _coherency_params(self) -> SeismicParams:
        """Every key must be a parameter of the chosen model; the model must build."""
        from vbipem.excitation.coherency import coherency_parameters, make_coherency_model

        accepted = [p for p in coherency_parameters(self.coherency) if p != "v_app"]
        for key in self.coherency_params:
            if key == "v_app":
                raise ValueError(
                    "coherency_params.v_app: the apparent velocity is seismic.v_app_m_s"
                )
            if key not in accepted:
                raise ValueError(
                    f"coherency_params.{key}: not a parameter of coherency model "
                    f"{self.coherency!r}; accepted: {accepted}"
                )
        try:
            make_coherency_model(self.coherency, v_app=self.v_app_m_s, **self.coherency_params)
        except ValueError as exc:
            raise ValueError(f"coherency_params ({self.coherency}): {exc}") from None
        return self


class AnalysisParams(_Model):
    method: Literal["pem", "mcm"] = "pem"
    sources: list[Source] = Field(default_factory=_all_sources)
    dt_s: Annotated[float, Field(gt=0, le=0.1)] = 0.002
    n_modes: Annotated[int, Field(ge=1, le=20000)] = 500
    #: Hz; if set, the structure keeps every mode below it (at most n_modes) instead of the
    #: lowest n_modes, so the basis does not change with the modelled approach length (D-28)
    max_mode_frequency_hz: PositiveFloat | None = None
    n_frequencies: Annotated[int, Field(ge=2, le=100000)] = 200
    #: frequency grid of the track source: "hybrid" (log below a crossover set by the train
    #: length, uniform above; docs/validation.md), "log" or "uniform"; seismic is always log
    track_grid: Literal["hybrid", "log", "uniform"] = "hybrid"
    #: processes one PEM run splits its columns over (1 = in-process); each repeats the
    #: per-step operator work, so 2 workers on 2 cores give ≈ 1.7× (docs/performance.md)
    workers: Annotated[int, Field(ge=1, le=256)] = 1
    #: seconds the train runs on the left approach before t = 0 with the track irregularity
    #: tapered in by a C² smootherstep (the weight acts from −T), so that t = 0 finds it in
    #: motion instead of at rest; outputs are kept for t ≥ 0 only; the "auto" left approach
    #: grows by v·T. 0 = start at rest. Default 1 s from the convergence study in
    #: docs/validation.md "Run-in" (decisions.md D-24).
    run_in_s: Annotated[float, Field(ge=0, le=60)] = 1.0
    t_end_s: PositiveFloat | None = None
    end_margin_s: NonNegFloat = 0.0
    seismic_formulation: Literal["decomposition", "absolute"] = "decomposition"
    seismic_damping_term: bool = False
    contact: Literal["perfect", "static_correction"] = "perfect"
    samples: Annotated[int, Field(ge=2)] = 1000
    seed: Annotated[int, Field(ge=0)] = 1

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

    offload_limit: Annotated[float, Field(gt=0, le=1)] = 0.6
    derailment_limit: PositiveFloat = 0.8
    lateral_force_a_kn: NonNegFloat = 10.0
    lateral_force_b: NonNegFloat = 1.0 / 3.0
    method: Literal["vanmarcke", "poisson"] = "vanmarcke"
    nonstationary: bool = True
    self_weight_mean: bool = True


class Case(_Model):
    """A fully explicit analysis case. See ``vbipem case show paper``."""

    name: str = "case"
    description: str = ""
    train: TrainParams
    vehicles: dict[str, VehicleParams]
    track: TrackParams
    bridge: BridgeParams
    seismic: SeismicParams = Field(default_factory=SeismicParams)
    analysis: AnalysisParams = Field(default_factory=AnalysisParams)
    safety: SafetyParams = Field(default_factory=SafetyParams)

    @model_validator(mode="after")
    def _cars_known(self) -> Case:
        for i, car in enumerate(self.train.cars):
            if car not in self.vehicles:
                raise ValueError(
                    f"train.cars[{i}] = {car!r} is not a vehicle type; "
                    f"defined: {sorted(self.vehicles)}"
                )
        if self.train.cars and self.train.car_spacing_m < max(
            self.vehicles[c].length_over_wheelsets_m for c in self.train.cars
        ):
            raise ValueError(
                f"train.car_spacing_m={self.train.car_spacing_m} is shorter than a car's "
                "wheelset span"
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
                    raise ValueError(
                        f"track.{key}={val} m is too short: the train needs {need:.2f} m{extra}"
                    )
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
        Path(path).write_text(self.to_toml())


def _is_open_table(path: list[str]) -> bool:
    """Tables whose keys are user names (new entries may be added)."""
    return path == ["vehicles"]


def _tomlable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _tomlable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_tomlable(v) for v in obj]
    return obj


def _format_validation_error(exc: ValidationError) -> str:
    msgs = []
    for err in exc.errors():
        loc = ".".join(str(p) for p in err["loc"])
        inp = err.get("input")
        shown = repr(inp) if not isinstance(inp, dict) else "{...}"
        if len(shown) > 60:
            shown = shown[:57] + "..."
        msg = err["msg"].removeprefix("Value error, ")
        msgs.append(f"{loc}: {msg} (got {shown})" if loc else f"{msg}")
    return "; ".join(msgs)


def case_from_dict(data: dict[str, Any]) -> Case:
    """Validate a nested dict into a :class:`Case`, raising :class:`CaseError` on bad input."""
    try:
        return Case.model_validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]["loc"] if exc.errors() else ()
        key = ".".join(str(p) for p in first)
        raise CaseError(_format_validation_error(exc), key=key or None) from None


PRESETS = ("paper",)


def load_case(name_or_path: str | Path = "paper") -> Case:
    """Load a preset by name (``"paper"``) or a case TOML file.

    A case file may be partial: it is laid over the ``paper`` preset unless it sets
    ``base = "none"`` (then it must be complete).
    """
    text: str
    source = str(name_or_path)
    if source in PRESETS:
        text = resources.files("vbipem.presets").joinpath(f"{source}.toml").read_text()
        base: dict[str, Any] | None = None
    else:
        path = Path(source)
        if not path.is_file():
            raise CaseError(
                f"case {source!r} is neither a preset ({', '.join(PRESETS)}) nor a file",
                key="case",
            )
        text = path.read_text()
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
    text = resources.files("vbipem.presets").joinpath(f"{name}.toml").read_text()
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

"""The tables of the case that describe the excitation and the analysis: the seismic ground
motion (Eqs. 1–3 and 11–16, Table 1), the analysis settings and the running-safety limits."""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import Field, field_validator, model_validator

from vbipem.config.limits import (
    MIN_DT_S,
    Bool,
    FiniteFloat,
    Float,
    Int,
    NonNegFloat,
    PositiveFloat,
    Source,
    _all_sources,
    _Model,
)
from vbipem.config.registry import (
    build_coherency_model,
    coherency_models,
    coherency_parameters,
)
from vbipem.config.spectra import (
    EC8Params,
    GB50011Params,
    TableSpectrumParams,
    check_spectrum,
)
from vbipem.errors import CaseError


class SeismicParams(_Model):
    intensity: Literal["0", "VI", "VII", "VIII", "IX"] = Field(
        default="VI",
        description="Seismic intensity setting the PGA (Table 1: VI 0.05 g, VII 0.10 g, VIII "
        "0.20 g, IX 0.40 g); 0 = no earthquake.",
    )
    spectrum: Literal["clough_penzien", "ec8", "gb50011", "table"] = Field(
        default="clough_penzien",
        description="Spectrum of the stationary ground acceleration: the paper's Clough–Penzien "
        "(intensity or pga_g), or the PSD compatible with a design response spectrum: ec8, "
        "gb50011, or a table of (period, S_a).",
    )
    ec8: EC8Params = Field(default_factory=EC8Params, description="EC8 spectrum parameters.")
    gb50011: GB50011Params = Field(
        default_factory=GB50011Params, description="GB 50011 spectrum parameters."
    )
    table: TableSpectrumParams = Field(
        default_factory=TableSpectrumParams, description="A user's response spectrum."
    )
    pga_g: PositiveFloat | None = Field(
        default=None,
        description="Expected peak ground acceleration in g of the Clough–Penzien spectrum "
        "(scales S0; replaces the intensity's level); unset = from intensity.",
    )
    duration_s: PositiveFloat | None = Field(
        default=None,
        description="Strong-motion duration t_c − t_b of the modulation; when set, "
        "tc_s = tb_s + duration_s.",
    )
    # ground-motion components (docs/decisions.md D-335): "lateral" (the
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
    propagation: Literal["with_train", "against_train"] = Field(
        default="with_train",
        description="Direction the seismic wave travels along the track: with the train (it "
        "reaches support 1 first) or against it (it reaches the last support first).",
    )
    ground_motion: Literal["consistent", "paper"] = Field(
        default="consistent",
        description="Ground displacement and velocity: exact integrals of the modulated "
        "acceleration, baseline-corrected (consistent), or the paper's Eqs. 43–44 "
        "(acceleration / (iω) and / (−ω²), for reproducing the paper).",
    )
    start_s: FiniteFloat = Field(
        default=0.0,
        description="Time the seismic wave reaches the first bridge support it meets (support "
        "1 with the train, the last support against it).",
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

    @model_validator(mode="before")
    @classmethod
    def _duration(cls, data: Any) -> Any:
        """``duration_s`` sets the strong phase: tc_s = tb_s + duration_s (D-124)."""
        if isinstance(data, dict) and data.get("duration_s") is not None:
            dur, tb = data["duration_s"], data.get("tb_s", 0.5)
            real = (float, int)
            if all(isinstance(v, real) and not isinstance(v, bool) for v in (dur, tb)):
                if math.isfinite(dur) and dur > 0:
                    data = {**data, "tc_s": float(tb) + float(dur)}
        return data

    @model_validator(mode="after")
    def _spectrum(self) -> SeismicParams:
        """The keys of the chosen spectrum are complete, those of the others unset (D-125)."""
        check_spectrum(self)
        return self

    @field_validator("v_app_m_s")
    @classmethod
    def _vapp(cls, v: float) -> float:
        if math.isnan(v):
            raise ValueError("v_app_m_s must be a positive number or inf")
        return v

    @field_validator("coherency")
    @classmethod
    def _known_coherency(cls, v: str) -> str:
        models = coherency_models()
        if v not in models:
            raise ValueError(f"unknown coherency model {v!r}; known: {sorted(models)}")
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
            build_coherency_model(self.coherency, self.v_app_m_s, self.coherency_params)
        except ValueError as exc:
            raise CaseError(
                f"seismic.coherency_params ({self.coherency}): {exc}", key="coherency_params"
            ) from None
        return self


#: Zhai's contact constant G = 4.57e-8 R^-0.149 m N^-2/3 for a worn conical tread of radius
#: R = 0.43 m (Zhai, Vehicle–Track Coupled Dynamics, §2): P = (δ/G)^(3/2)
HERTZ_CONSTANT_M_N23 = 5.18e-8


#: the keys that only contact = "creep" reads
CREEP_KEYS = (
    "creep_conicity",
    "creep_rolling_radius_m",
    "creep_rail_head_radius_m",
    "creep_coefficients",
)


#: Hz: n_modes = "auto"'s band where max_mode_frequency_hz is unset: the paper case's 250
#: modes (123.97 Hz; the 251st at 124.02 Hz), converged there (docs/decisions.md D-260)
DEFAULT_MODE_BAND_HZ = 124.0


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
    #: "auto": every mode below mode_band_hz (D-260); a count: the lowest n_modes (D-28)
    n_modes: Annotated[Int, Field(ge=1, le=20000)] | Literal["auto"] = Field(
        default="auto",
        description="Modes kept: auto (every mode below max_mode_frequency_hz, or below "
        f"{DEFAULT_MODE_BAND_HZ:g} Hz where that is unset, so that a longer bridge keeps the "
        "same band) or a count (the lowest n_modes). Bridge modes under the residual rail (at "
        "most those below the structure's lowest rail mode), modes of the whole structure "
        "under the modal rail (paper: 500).",
    )
    #: Hz; if set, the structure keeps every mode below it (at most n_modes) instead of the
    #: lowest n_modes, so the basis does not change with the modelled approach length (D-28)
    max_mode_frequency_hz: PositiveFloat | None = Field(
        default=None,
        description="If set, keep every mode below this frequency (at most n_modes, where "
        f"that is a count); n_modes = auto with this unset keeps those below "
        f"{DEFAULT_MODE_BAND_HZ:g} Hz.",
    )
    #: "auto": selected to frequency_tolerance (D-46); "rule": the grid rule's count (D-63);
    #: an integer: that many per source, warned about where the rule asks for more
    n_frequencies: Annotated[Int, Field(ge=2, le=100000)] | Literal["auto", "rule"] = Field(
        default="auto",
        description="Frequency points per source of the PSD integral: auto (chosen per "
        "source until the SDs meet frequency_tolerance), rule (a fixed grid per source "
        "sized by what the case's longest input lag and lightest modal damping ask for) or "
        "a fixed count (kept, and warned about where the rule asks for more).",
    )
    #: relative, in the norm max_o max_t |σ_fine − σ_coarse| / max_t σ (D-46)
    frequency_tolerance: Annotated[Float, Field(gt=0.0, lt=1.0)] = Field(
        default=0.01,
        description="n_frequencies auto: the relative error estimate every output's SD (per "
        "source and in total, at every time, relative to its largest SD) must meet.",
    )
    #: frequency grid of the track source: "hybrid" (log below a crossover set by the train
    #: length, uniform above; docs/validation.md), "log" or "uniform"; the seismic source is
    #: always hybrid on its support lags (the log grid for a coherent wave, D-63)
    track_grid: Literal["hybrid", "log", "uniform"] = Field(
        default="hybrid",
        description="Frequency grid of the track source: hybrid (log below a crossover set by "
        "the train length, uniform above), log or uniform; the seismic source's is hybrid on "
        "its support lags (log for a wave at V_app = inf).",
    )
    #: processes a run splits its columns (samples) over; they share the operator (D-23)
    workers: Annotated[Int, Field(ge=1, le=256)] | Literal["auto"] = Field(
        default="auto",
        description="Processes one run splits its frequency columns (or samples) over: auto "
        "(one per core, at most 4; one per point inside a parallel sweep) or a count (1 = "
        "in-process).",
    )
    #: one PEM run's columns on a Dask cluster (D-266)
    scheduler: str | None = Field(
        default=None,
        description="PEM: run the case's frequency columns on a Dask cluster, dask:ADDRESS "
        "(dask:tcp://HOST:PORT, or dask:local:N for N worker processes on this machine); "
        "unset = this machine's analysis.workers.",
    )
    #: vbipem.forked.blas_threads decides "auto" (decisions.md D-240)
    blas_threads: Annotated[Int, Field(ge=1, le=256)] | Literal["auto"] = Field(
        default="auto",
        description="BLAS threads of each process's time stepping: auto (VBIPEM_THREADS if "
        "set, else the cores per process where there are at least 3, else 1) or a count.",
    )
    #: seconds the train runs on the left approach before t = 0, from rest, the track input
    #: tapered in over the first second, outputs kept for t ≥ 0; "auto": from the slowest
    #: vehicle mode's decay (config/run_in.py, D-69, D-70; validation.md "Run-in")
    run_in_s: Annotated[FiniteFloat, Field(ge=0, le=60)] | Literal["auto"] = Field(
        default="auto",
        description="Time the train runs before t = 0 from rest, the irregularity tapered in "
        "over its first second: auto (1 s + ln(100)/(ζω) of the train's slowest vehicle "
        "mode, so that the start transient is below 1 % of each output's SD at t = 0), "
        "or seconds (0 = start at rest); outputs are kept for t ≥ 0.",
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
    frequency_prewarp: Bool = Field(
        default=True,
        description="PEM: drive every track pseudo-excitation column at the prewarped "
        "frequency (2/dt) arctan(ω dt/2), so that the time integration returns the "
        "continuous system's steady response at ω (removes the time step's frequency error "
        "of the track source; MCM samples are not prewarped; the paper's method: false).",
    )
    contact: Literal["perfect", "hertz_linear", "paper", "static_correction", "creep"] = Field(
        default="perfect",
        description="Wheel–rail contact: perfect (Eqs. 30–32), hertz_linear (a linearized "
        "Hertzian spring at each wheel), paper (the paper's method: perfect contact on the "
        "modal rail, whatever rail_model says; with n_modes = 500), static_correction "
        "(the modal rail plus the static flexibility its modes miss; modal rail only) or "
        "creep (linear Kalker creep forces on the wheelsets' lateral and yaw motion, "
        "Hertzian springs vertically; residual rail only).",
    )
    creep_conicity: PositiveFloat = Field(
        default=0.05,
        description="contact = creep: equivalent conicity λ_e of the wheel and rail profiles "
        "(decisions.md D-201).",
    )
    creep_rolling_radius_m: PositiveFloat = Field(
        default=0.43, description="contact = creep: nominal rolling radius r₀ of the wheels."
    )
    creep_rail_head_radius_m: PositiveFloat = Field(
        default=0.3,
        description="contact = creep: transverse radius of the rail head at the contact "
        "(the wheel tread is conical).",
    )
    creep_coefficients: list[FiniteFloat] | Literal["hertz"] = Field(
        default="hertz",
        description="contact = creep: Kalker's coefficients per wheel [f11 N, f22 N, f23 N m, "
        "f33 N m^2], or hertz = from the Hertz ellipse under each static wheel load and "
        "Kalker's table.",
    )
    rail_model: Literal["modal", "residual"] = Field(
        default="residual",
        description="The rails under the wheels: modal (the lowest n_modes modes of the "
        "whole structure, the paper) or residual (the bridge's modes plus one moving "
        "residual coordinate per wheelset DOF with the exact static flexibility and mass "
        "of what they miss).",
    )
    residual_order: Annotated[Int, Field(ge=1, le=2)] | Literal["auto"] = Field(
        default="auto",
        description="rail_model residual: residual vectors per wheelset DOF, 1 (the static "
        "one: exact statics and mass), 2 (also the damping's Krylov direction, which keeps "
        "the damped rail receptance exact where the fasteners' c ω/k nears 1; about 1.6 "
        "times the cost) or auto (2 where the fasteners' loss factor c ω/k at the track "
        "band's top frequency V/λ_min exceeds 0.7, else 1).",
    )
    hertz_constant: PositiveFloat = Field(
        default=HERTZ_CONSTANT_M_N23,
        description="hertz_linear: contact constant G of P = (δ/G)^(3/2), m N^-2/3 (Zhai: "
        "4.57e-8 R^-0.149 for a worn conical tread, R = 0.43 m).",
    )
    #: Hz; the bridge accelerations are low-passed here (EN 1990 A2.4.4.2.1(4): the deck's
    #: acceleration counts "for frequencies up to" max(30 Hz, 1.5 f0, f3); D-43)
    bridge_acceleration_cutoff_hz: PositiveFloat | Literal["none"] = Field(
        default=30.0,
        description="Bridge accelerations pass a 4th-order Butterworth low-pass with this "
        "-3 dB frequency (design codes judge the deck up to max(30 Hz, 1.5 f0, f3)); none = "
        "unfiltered, as the paper.",
    )
    samples: Annotated[Int, Field(ge=2)] = Field(
        default=1000, description="MCM: number of samples."
    )
    seed: Annotated[Int, Field(ge=0)] = Field(
        default=1, description="MCM: random seed, 0 <= seed < 2**63."
    )

    @property
    def mode_band_hz(self) -> float | None:
        """The frequency below which every mode is kept, Hz, or None (the lowest n_modes):
        max_mode_frequency_hz, or for n_modes = "auto" where it is unset
        :data:`DEFAULT_MODE_BAND_HZ` (D-260)."""
        if self.max_mode_frequency_hz is not None:
            return float(self.max_mode_frequency_hz)
        return DEFAULT_MODE_BAND_HZ if self.n_modes == "auto" else None

    def mode_cap(self, n_free: int) -> int:
        """The most modes kept of ``n_free`` DOFs: n_modes, or for "auto" all of them."""
        return n_free if self.n_modes == "auto" else min(int(self.n_modes), n_free)

    @property
    def effective_rail_model(self) -> str:
        """The rail model that runs: ``"modal"`` under the paper's contact, else
        ``rail_model``."""
        return "modal" if self.contact == "paper" else self.rail_model

    @property
    def bridge_acceleration_low_pass_hz(self) -> float | None:
        """The bridge accelerations' low-pass cutoff, Hz, or None (unfiltered: ``"none"``, or a
        cutoff at or above the time grid's Nyquist frequency 1/(2 dt): the grid carries
        nothing above it to cut)."""
        c = self.bridge_acceleration_cutoff_hz
        if c == "none" or float(c) >= 0.5 / self.dt_s:  # at or above Nyquist: nothing to cut
            return None
        return float(c)

    @property
    def effective_contact(self) -> str:
        """The contact model that runs: the paper's is perfect contact (on the modal rail)."""
        return "perfect" if self.contact == "paper" else self.contact

    @model_validator(mode="after")
    def _contact_settings(self) -> AnalysisParams:
        """A contact setting that the chosen contact does not use is refused (a case written
        out in full carries the default, which is accepted)."""
        if (
            self.contact not in ("hertz_linear", "creep")
            and self.hertz_constant != HERTZ_CONSTANT_M_N23
        ):
            raise CaseError(
                f'analysis.hertz_constant applies to analysis.contact = "hertz_linear" or '
                f'"creep" only; the case has contact = {self.contact!r}',
                key="hertz_constant",
            )
        if self.contact == "creep":
            self._creep_settings()
        else:
            defaults = {k: type(self).model_fields[k].default for k in CREEP_KEYS}
            for k in CREEP_KEYS:
                if getattr(self, k) != defaults[k]:
                    raise CaseError(
                        f'analysis.{k} applies to analysis.contact = "creep" only; the case '
                        f"has contact = {self.contact!r}",
                        key=k,
                    )
        if self.effective_rail_model != "residual" and self.residual_order == 2:
            raise CaseError(
                "analysis.residual_order applies to the residual rail only; the case has "
                f"rail_model = {self.rail_model!r}, contact = {self.contact!r} (the modal rail)",
                key="residual_order",
            )
        if self.rail_model == "residual" and self.contact == "static_correction":
            raise CaseError(
                'analysis.contact = "static_correction" is a correction of the modal rail; '
                'with analysis.rail_model = "residual" the residual coordinates carry the '
                'static flexibility: use contact = "perfect" or "hertz_linear"',
                key="contact",
            )
        return self

    def _creep_settings(self) -> None:
        """contact = creep: the residual rail, and creep coefficients that can be."""
        if self.effective_rail_model != "residual":
            raise CaseError(
                'analysis.contact = "creep" runs on the residual rail only (the creep forces '
                "act on the rail's lateral motion under each wheel, which the modal rail "
                f"leaves to its modes); the case has rail_model = {self.rail_model!r}",
                key="contact",
            )
        c = self.creep_coefficients
        if c != "hertz":
            if len(c) != 4:
                raise CaseError(
                    f"analysis.creep_coefficients must be 4 numbers [f11, f22, f23, f33] or "
                    f'"hertz", got {len(c)} numbers',
                    key="creep_coefficients",
                )
            if min(c) < 0 or c[0] <= 0 or c[1] <= 0:
                raise CaseError(
                    f"analysis.creep_coefficients = {list(c)}: creep coefficients must not be "
                    "negative (f11, f22 > 0)",
                    key="creep_coefficients",
                )

    @model_validator(mode="after")
    def _scheduler(self) -> AnalysisParams:
        """dask:ADDRESS, and only for PEM (D-266)."""
        v = self.scheduler
        if v is not None and (not v.startswith("dask:") or not v[5:].strip()):
            msg = f"analysis.scheduler = {v!r}: expected dask:tcp://HOST:PORT or dask:local:N"
            raise CaseError(msg, key="scheduler")
        if v is not None and self.method != "pem":
            msg = f"analysis.scheduler splits PEM's columns; the case has method = {self.method!r}"
            raise CaseError(msg, key="scheduler")
        return self

    @field_validator("seed")
    @classmethod
    def _seed_int64(cls, v: int) -> int:
        # the random generator takes any integer >= 0, the result file's int64 attribute not
        if v >= 2**63:
            raise ValueError("must be below 2**63 = 9223372036854775808 (an int64)")
        return v

    @field_validator("sources")
    @classmethod
    def _sources(cls, v: list[str]) -> list[str]:
        if not v:
            raise ValueError("sources must name at least one of 'seismic', 'track'")
        if len(set(v)) != len(v):
            raise ValueError(f"sources repeat: {v}")
        return v


class SafetyParams(_Model):
    """Running-safety limits and the first-passage method (PEM results; docs/conventions.md
    "Running safety by first passage", docs/decisions.md D-320 … D-331).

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

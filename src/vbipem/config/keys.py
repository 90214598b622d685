"""The listing behind ``vbipem case keys``: every case key with unit, default, range, meaning.

The rows are derived from the pydantic models of :mod:`vbipem.config` (field types, their
constraints and their ``description``), so the listing follows the validation; the unit comes
from the key's suffix (``_kmh`` km/h, ``_m`` m, ``_s`` s, …) with a few keys set by hand.
"""

from __future__ import annotations

import json
import math
import shutil
import textwrap
import types
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import annotated_types as at
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from vbipem.config.case import Case
from vbipem.config.checks import CHECK_UNITS
from vbipem.config.limits import MAX_MEMORY_BYTES, MAX_STRUCTURE_DOFS, MAX_TIME_STEPS
from vbipem.config.loading import load_case
from vbipem.config.registry import coherency_models, track_spectra
from vbipem.config.system import VehicleParams

#: key suffix → unit, longest suffixes first
SUFFIX_UNITS: tuple[tuple[str, str], ...] = (
    ("_kg_m2", "kg m2"),
    ("_kg_m3", "kg m-3"),
    ("_kg_m", "kg/m"),
    ("_ns_m", "N s/m"),
    ("_n_m", "N/m"),
    ("_rad_s", "rad/s"),
    ("_m_s", "m/s"),
    ("_kmh", "km/h"),
    ("_m4", "m4"),
    ("_m2", "m2"),
    ("_pa", "Pa"),
    ("_hz", "Hz"),
    ("_kn", "kN"),
    ("_kg", "kg"),
    ("_m", "m"),
    ("_s", "s"),
)

#: keys whose unit the suffix rule does not give (the last dotted part is matched)
UNIT_BY_NAME: dict[str, str] = {
    # dimensionless ratios and factors
    "damping_ratio": "1",
    "poisson_ratio": "1",
    "zeta_g": "1",
    "zeta_f": "1",
    "vertical_zeta_g": "1",
    "vertical_zeta_f": "1",
    "vertical_ratio": "1",
    "component_correlation": "1",
    "eigen_tolerance": "1",
    "frequency_tolerance": "1",
    "peak_factor": "1",
    "importance": "1",
    "alpha_max": "1",
    # accelerations in units of standard gravity (9.80665 m s-2)
    "ag_g": "g",
    "pga_g": "g",
    "sa_g": "g",
    "design_acceleration_g": "g",
    # labels of the design spectra
    "type": "-",
    "group": "-",
    "ground_type": "-",
    "site_class": "-",
    "earthquake": "-",
    "spectrum": "-",
    "k": "1",
    "offload_limit": "1",
    "derailment_limit": "1",
    "lateral_force_b": "1",
    # counts
    "n_spans": "1",
    "elements_per_span": "1",
    "rail_elements_per_spacing": "1",
    "elements": "1",
    "n_modes": "1",
    "n_frequencies": "1",
    "residual_order": "1",
    "workers": "1",
    "blas_threads": "1",
    "samples": "1",
    "units": "1",
    # labels that are integers
    "grade": "-",
    "fixed_bearing": "-",
    "span_girder": "-",
    "pier_type": "-",
    # the imported bridge model (docs/imported.md): labels, files, node tags
    "model": "-",
    "imported": "-",
    "script": "-",
    "mass": "-",
    "stiffness": "-",
    "dofs": "-",
    "ties": "-",
    "deck_nodes": "-",
    "ground_nodes": "-",
    "pier_top_nodes": "-",
    "damping": "1",
    # tables of named sections (their fields carry their own units)
    "girder_types": "-",
    "pier_types": "-",
    "seed": "-",
    # exp[-c (t - t_c)]: a rate
    "c": "s-1",
    "hertz_constant": "m N-2/3",
    "creep_conicity": "1",
    # [f11 N, f22 N, f23 N m, f33 N m2] per wheel: mixed units, stated in the description
    "creep_coefficients": "-",
    # parameters in the units of the chosen coherency model
    "coherency_params": "-",
    # dask:ADDRESS
    "scheduler": "-",
}

#: keys whose unit depends on more than the last dotted part: the limits of the code checks
UNIT_BY_KEY: dict[str, str] = {
    "checks.target_probability": "1",
    **{f"checks.{name}.limit": unit.replace(" s-2", "/s2") for name, unit in CHECK_UNITS.items()},
}

#: what the field types cannot say: cross-field rules and the names that validators check
NOTES: dict[str, str] = {
    "name": "not starting with .",
    "train.cars": "names of [vehicles]",
    "train.speed_kmh": "(size limits)",
    "train.car_spacing_m": ">= a car's wheelset span",
    "track.fastener_spacing_m": "(size limits)",
    "track.left_approach_m": ">= what the train needs",
    "track.right_approach_m": ">= what the train needs",
    "track.irregularity.grade": "(FRA)",
    "track.irregularity.wavelength_m": "min < max",
    "track.irregularity.components": "no repeats, defined by the spectrum",
    "bridge.n_spans": "(size limits)",
    "bridge.spans_m": "each >= 4 fastener spacings",
    "bridge.units": "sum = number of spans",
    "bridge.fixed_bearing": "one per unit, 0 ... spans in the unit",
    "bridge.pier_heights_m": "n_spans - 1 values",
    "bridge.span_girder": "names in girder_types or default",
    "bridge.pier_type": "names in pier_types or default",
    "bridge.elements_per_span": "(size limits)",
    "bridge.pier.elements": "(size limits)",
    "seismic.tb_s": "<= tc_s",
    "seismic.tc_s": ">= tb_s",
    "seismic.band_rad_s": "low < high",
    "seismic.coherency_params": "the model's parameters",
    "seismic.ec8.ground_type": "with spectrum = ec8",
    "seismic.ec8.ag_g": "with spectrum = ec8",
    "seismic.gb50011.site_class": "with spectrum = gb50011",
    "seismic.gb50011.alpha_max": "or design_acceleration_g",
    "seismic.gb50011.design_acceleration_g": "0.05, 0.1, 0.15, 0.2, 0.3 or 0.4",
    "seismic.table.period_s": "strictly increasing; with spectrum = table",
    "seismic.table.sa_g": "one per period",
    "seismic.pga_g": "only with spectrum = clough_penzien",
    "seismic.duration_s": "sets tc_s = tb_s + duration_s",
    "analysis.sources": "non-empty, no repeats",
    "analysis.dt_s": "(size limits)",
    "analysis.n_modes": "auto: every mode below the band; (size limits)",
    "analysis.n_frequencies": "or auto, rule; (size limits)",
    "analysis.frequency_tolerance": "used with n_frequencies = auto",
    "analysis.workers": "or auto (one per core, at most 4)",
    "analysis.blas_threads": "or auto (VBIPEM_THREADS, else cores per process if >= 3)",
    "analysis.max_mode_frequency_hz": "at most n_modes modes below it; unset: auto's 124 Hz",
    "analysis.t_end_s": "(size limits)",
    "analysis.end_margin_s": "(size limits)",
    "analysis.run_in_s": "(size limits)",
    "seismic.c": "(size limits without a train)",
    "seismic.v_app_m_s": "above the train's speed when the wave travels with it",
    "analysis.hertz_constant": "set only with contact = hertz_linear or creep",
    "analysis.rail_model": "residual: contact perfect, hertz_linear or creep",
    "analysis.creep_conicity": "set only with contact = creep",
    "analysis.creep_rolling_radius_m": "set only with contact = creep",
    "analysis.creep_rail_head_radius_m": "set only with contact = creep",
    "analysis.creep_coefficients": "or hertz; 4 numbers, f11, f22 > 0, f23, f33 >= 0",
    "analysis.residual_order": "or auto; 2 only with the residual rail",
    "analysis.bridge_acceleration_cutoff_hz": "or none; from 1/(2 dt) up: none",
}
_VEHICLE_NOTES = {
    "half_wheelbase_m": "< half_bogie_spacing_m",
    "half_bogie_spacing_m": "> half_wheelbase_m",
}

#: footnote of the "(size limits)" note
SIZE_NOTE = (
    f"(size limits): the whole analysis must stay within {MAX_TIME_STEPS:,} time steps, "
    f"{MAX_STRUCTURE_DOFS:,} structure degrees of freedom and {MAX_MEMORY_BYTES / 2**30:g} GiB "
    "of memory (vbipem.config.analysis_size)."
)


def unit_of(key: str, annotation: Any = None) -> str:
    """The SI unit of a case key: by name (UNIT_BY_NAME), by suffix, or ``-`` for text,
    choices, booleans and lists of names."""
    if key in UNIT_BY_KEY:
        return UNIT_BY_KEY[key]
    leaf = key.rsplit(".", 1)[-1]
    if leaf in UNIT_BY_NAME:
        return UNIT_BY_NAME[leaf]
    for suffix, unit in SUFFIX_UNITS:
        if leaf.endswith(suffix):
            return unit
    if annotation is not None and _is_textual(annotation):
        return "-"
    raise KeyError(f"no unit for case key {key!r}: add it to UNIT_BY_NAME")


def _is_textual(tp: Any) -> bool:
    """str, bool, a Literal, or a list of those."""
    origin = get_origin(tp)
    if origin is Annotated:
        return _is_textual(get_args(tp)[0])
    if origin is Literal or tp in (str, bool):
        return True
    if origin is list:
        return _is_textual(get_args(tp)[0])
    return False


# ---- allowed values from the field types -----------------------------------------------------
def _num(v: float) -> str:
    if isinstance(v, int) and not isinstance(v, bool):
        return str(v)
    s = f"{v:g}"
    return s if float(s) == v else repr(float(v))


def _bounds(meta: list[Any]) -> dict[str, Any]:
    """gt/ge/lt/le and allow_inf_nan from pydantic field metadata (nested FieldInfo too)."""
    out: dict[str, Any] = {}
    for m in meta:
        if isinstance(m, FieldInfo):
            out.update(_bounds(list(m.metadata)))
        elif isinstance(m, at.Gt):
            _tighter(out, "gt", m.gt, lower=True)
        elif isinstance(m, at.Ge):
            _tighter(out, "ge", m.ge, lower=True)
        elif isinstance(m, at.Lt):
            _tighter(out, "lt", m.lt, lower=False)
        elif isinstance(m, at.Le):
            _tighter(out, "le", m.le, lower=False)
        elif hasattr(m, "allow_inf_nan") and m.allow_inf_nan is not None:
            out["allow_inf_nan"] = m.allow_inf_nan
    return out


def _tighter(out: dict[str, Any], name: str, value: Any, lower: bool) -> None:
    """Keep the tighter of two lower (gt, ge) or two upper (lt, le) bounds."""
    strict, loose = ("gt", "ge") if lower else ("lt", "le")
    other = loose if name == strict else strict
    if other in out:
        old = out[other]
        tighter = value > old if lower else value < old
        if not (tighter or (value == old and name == strict)):
            return
        del out[other]
    out[name] = value


def _range(b: dict[str, Any], integer: bool) -> str:
    lo = ("<", b["gt"]) if "gt" in b else ("<=", b["ge"]) if "ge" in b else None
    hi = ("<", b["lt"]) if "lt" in b else ("<=", b["le"]) if "le" in b else None
    if lo and hi:
        if lo[0] == "<=" and hi[0] == "<=":
            text = f"{_num(lo[1])} … {_num(hi[1])}"
        else:
            text = f"{_num(lo[1])} {lo[0]} x {hi[0]} {_num(hi[1])}"
    elif lo:
        text = f"{'>' if lo[0] == '<' else '>='} {_num(lo[1])}"
    elif hi:
        text = f"{hi[0]} {_num(hi[1])}"
    else:
        text = "" if integer else "finite" if b.get("allow_inf_nan") is False else "any number"
    if not integer and hi is None and lo is not None and b.get("allow_inf_nan") is not False:
        text += " or inf"
    return f"integer {text}".strip() if integer else text


def describe_type(tp: Any, meta: list[Any] | None = None) -> str:
    """The values a field type accepts, in words ("> 0", "1 … 200", "pem | mcm", …)."""
    meta = list(meta or [])
    origin = get_origin(tp)
    if origin is Annotated:
        base, *extra = get_args(tp)
        return describe_type(base, meta + list(extra))
    if origin in (Union, types.UnionType):
        args = get_args(tp)
        parts = [describe_type(a) for a in args if a is not type(None)]
        text = " or ".join(parts)
        return f"{text} or unset" if type(None) in args else text
    if origin is Literal:
        return " | ".join(str(a) for a in get_args(tp))
    if origin is tuple:
        items = [describe_type(a) for a in get_args(tp)]
        if len(set(items)) == 1:
            return f"{len(items)} values, each {items[0]}"
        return "[" + ", ".join(items) + "]"
    if origin is list:
        return f"list of {describe_type(get_args(tp)[0])}"
    if origin is dict:
        return f"table of {describe_type(get_args(tp)[1])}"
    if tp is bool:
        return "true | false"
    if tp is str:
        return "text"
    if tp is int:
        return _range(_bounds(meta), integer=True)
    if tp is float:
        return _range(_bounds(meta), integer=False)
    return getattr(tp, "__name__", str(tp))


def _allowed(key: str, field: FieldInfo) -> str:
    leaf = key.rsplit(".", 1)[-1]
    if key == "track.irregularity.spectrum":
        text = " | ".join(sorted(track_spectra()))
    elif key == "seismic.coherency":
        text = " | ".join(sorted(coherency_models()))
    elif key == "name":
        text = "1–100 of A-Z a-z 0-9 . _ -"
    elif key == "track.irregularity.grade":
        text = "integer 1 … 6"
    elif key == "seismic.v_app_m_s":
        text = "> 0 or inf"
    elif key == "seismic.coherency_params":
        text = "table of name = number or list of numbers"
    else:
        text = describe_type(field.annotation, list(field.metadata))
    note = NOTES.get(key)
    if note is None and key.startswith("vehicles."):
        note = _VEHICLE_NOTES.get(leaf)
    if not note:
        return text
    return f"{text} {note}" if note.startswith("(") else f"{text}, {note}"


# ---- the rows -----------------------------------------------------------------------------
def _leaf_rows(model: type[BaseModel], value: BaseModel, prefix: str) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for name, field in model.model_fields.items():
        key = f"{prefix}{name}"
        tp = field.annotation
        current = getattr(value, name)
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            rows.extend(_leaf_rows(tp, current, f"{key}."))
        elif model is Case and name == "vehicles":
            for vname, params in current.items():
                rows.extend(_leaf_rows(VehicleParams, params, f"{key}.{vname}."))
        else:
            rows.append(
                {
                    "key": key,
                    "unit": unit_of(key, tp),
                    "default": _plain(current),
                    "allowed": _allowed(key, field),
                    "meaning": field.description or "",
                }
            )
    return rows


def _plain(v: Any) -> Any:
    """A value as TOML/with_overrides takes it: tuples as lists."""
    if isinstance(v, tuple | list):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


def case_keys(case: Case | None = None) -> list[dict[str, Any]]:
    """One row per leaf case key, in the order of the case file.

    Parameters
    ----------
    case : Case, optional
        Whose values fill ``default`` and whose vehicle types give the ``vehicles.<name>.*``
        rows; the paper preset when None.

    Returns
    -------
    list of dict
        ``key`` (dotted, as ``--set`` and :meth:`Case.with_overrides` take it), ``unit`` (SI;
        ``1`` dimensionless, ``-`` text or choices), ``default`` (the value in ``case``: the
        paper preset's value by default; None = unset), ``allowed`` (range or choices, from the
        validation) and ``meaning`` (one line).
    """
    case = load_case("paper") if case is None else case
    return _leaf_rows(Case, case, "")


# ---- formatting ---------------------------------------------------------------------------
def format_value(v: Any) -> str:
    """A default as a TOML literal; ``unset`` for None."""
    if v is None:
        return "unset"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return f"{v:.6g}"
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(format_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {format_value(x)}" for k, x in v.items()) + "}"
    return str(v)


def _jsonable(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)  # "inf": JSON has no infinity
    if isinstance(v, list):
        return [_jsonable(x) for x in v]
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    return v


#: widest key column of the text listing; longer keys stand on a line of their own
TEXT_KEY_WIDTH = 40


def _text(rows: list[dict[str, Any]], width: int) -> str:
    heads = ("KEY", "UNIT", "DEFAULT", "ALLOWED")
    cells = [(r["key"], r["unit"], format_value(r["default"]), r["allowed"]) for r in rows]
    w_key = min(TEXT_KEY_WIDTH, max(len(heads[0]), *(len(c[0]) for c in cells)))
    w_unit = max(len(heads[1]), *(len(c[1]) for c in cells))
    w_def = 16
    w_all = max(20, width - w_key - w_unit - w_def - 6)
    indent = " " * 4
    lines = [f"{heads[0]:<{w_key}}  {heads[1]:<{w_unit}}  {heads[2]:<{w_def}}  {heads[3]}"]
    for (key, unit, default, allowed), row in zip(cells, rows, strict=True):
        if len(default) > 4 * w_def:
            default = default[: 4 * w_def - 1] + "…"
        d = textwrap.wrap(default, w_def, break_on_hyphens=False, break_long_words=False)
        a = textwrap.wrap(allowed, w_all, break_on_hyphens=False, break_long_words=False)
        d, a = d or [""], a or [""]
        if len(key) > w_key:
            lines.append(key)
            key = ""
        for i in range(max(len(d), len(a))):
            k = key if i == 0 else ""
            u = unit if i == 0 else ""
            dd = d[i] if i < len(d) else ""
            aa = a[i] if i < len(a) else ""
            lines.append(f"{k:<{w_key}}  {u:<{w_unit}}  {dd:<{w_def}}  {aa}".rstrip())
        lines.extend(
            textwrap.wrap(row["meaning"], width, initial_indent=indent, subsequent_indent=indent)
        )
    lines.append("")
    lines.extend(textwrap.wrap(SIZE_NOTE, width))
    return "\n".join(lines)


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("<", "&lt;")


def _markdown(rows: list[dict[str, Any]]) -> str:
    lines = ["| key | unit | default | allowed | meaning |", "|---|---|---|---|---|"]
    for r in rows:
        cells = [
            f"`{r['key']}`",
            _md_cell(r["unit"]),
            f"`{_md_cell(format_value(r['default']))}`",
            _md_cell(r["allowed"]),
            _md_cell(r["meaning"]),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    lines.extend(["", SIZE_NOTE])
    return "\n".join(lines)


def format_case_keys(rows: list[dict[str, Any]], fmt: str = "text", width: int = 0) -> str:
    """The rows of :func:`case_keys` for a terminal, a docs page or a program.

    ``text``: aligned KEY, UNIT, DEFAULT, ALLOWED columns with the meaning indented below,
    wrapped to ``width`` (0: the terminal's width, at most 100). ``markdown``: one table.
    ``json``: a list of objects (``inf`` as the string "inf"). No trailing newline.
    """
    if fmt == "json":
        return json.dumps([_jsonable(r) for r in rows], indent=2, ensure_ascii=False)
    if fmt == "markdown":
        return _markdown(rows)
    if fmt == "text":
        if width <= 0:
            width = min(100, shutil.get_terminal_size((100, 24)).columns)
        return _text(rows, width)
    raise ValueError(f"fmt {fmt!r}: must be 'text', 'markdown' or 'json'")

"""Reading cases: the presets (package data under ``vbipem/presets``), case files laid over
the ``paper`` preset, the ``--set key=value`` options of the command line, and how a case
that differs from a preset says so (its overrides, display name, result file stem and
description)."""

from __future__ import annotations

import hashlib
import json
import tomllib
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

from vbipem.config.bridge import unlink_span_keys
from vbipem.config.case import Case, case_from_dict
from vbipem.errors import CaseError

PRESETS = ("paper",)

#: the overrides that turn the paper preset's converged defaults into the paper's own method
#: (docs/decisions.md D-39, D-43): perfect contact on the lowest 500 modes of the whole
#: structure, 8 girder elements per span, rail nodes at the fasteners only, unfiltered bridge
#: accelerations, the track's pseudo-excitation at its own frequency (D-48)
PAPER_METHOD: dict[str, object] = {
    "analysis.contact": "paper",
    "analysis.n_modes": 500,
    "bridge.elements_per_span": 8,
    "track.rail_elements_per_spacing": 1,
    "analysis.bridge_acceleration_cutoff_hz": "none",
    "analysis.frequency_prewarp": False,
}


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
            bridge = data.get("bridge")
            given = dict(bridge) if isinstance(bridge, dict) else {}
            data = _deep_merge(base, data)
            if isinstance(data.get("bridge"), dict):
                unlink_span_keys(data["bridge"], given)
        elif mode != "none":
            raise CaseError(f"base = {mode!r}: must be 'paper' or 'none'", key="base")
    if base is not None:
        _imported_paths(data, Path(source).resolve().parent)
    return case_from_dict(data)


def _imported_paths(data: dict[str, Any], folder: Path) -> None:
    """The files of ``[bridge.imported]`` taken relative to the case file's folder."""
    bridge = data.get("bridge")
    imp = bridge.get("imported") if isinstance(bridge, dict) else None
    if not isinstance(imp, dict):
        return
    for key in ("script", "mass", "stiffness", "dofs", "ties"):
        value = imp.get(key)
        if isinstance(value, str) and not Path(value).is_absolute():
            imp[key] = str(folder / value)


def _preset_dict(name: str) -> dict[str, Any]:
    text = resources.files("vbipem.presets").joinpath(f"{name}.toml").read_text("utf-8")
    return tomllib.loads(text)


@lru_cache(maxsize=len(PRESETS))
def _preset(name: str) -> Case:
    return load_case(name)


#: the line :func:`described_case` adds to a preset's description
OVERRIDES_LINE = "with overrides: "


def _description_base(description: str) -> str:
    """The description without the overrides line :func:`described_case` added."""
    return description.split(f"\n{OVERRIDES_LINE}", 1)[0]


def case_preset(case: Case) -> str | None:
    """The preset a case presents itself as: the one whose name it has, else the one whose
    description it carries (a case file laid over the preset that renamed it only); None
    for a case of its own."""
    if case.name in PRESETS:
        return case.name
    base = _description_base(case.description)
    return next((p for p in PRESETS if _preset(p).description == base), None)


def case_overrides(case: Case) -> dict[str, Any]:
    """The dotted keys whose values differ from the preset's (:func:`case_preset`), with the
    case's values as JSON writes them (``inf`` as ``"inf"``), sorted by key; ``name`` and
    ``description`` are not counted. Empty for the preset itself and for a case of its own.

    Whatever made the difference (``--set``, a shorthand option, :meth:`Case.with_overrides`,
    a case file laid over the preset) counts, and a value equal to the preset's does not."""
    preset = case_preset(case)
    if preset is None:
        return {}
    base = _preset(preset)
    values = case.key_values()
    return {k: values.get(k) for k in case.differing_keys(base, ignore=("name", "description"))}


def _overrides_text(overrides: dict[str, Any]) -> str:
    return ", ".join(f"{k} = {json.dumps(v, ensure_ascii=False)}" for k, v in overrides.items())


def case_display_name(case: Case) -> str:
    """The name results and progress lines give a case: its ``name``, and when that is a
    preset's name but the case differs from the preset, how many keys differ
    (``paper+3 overrides``; ``paper+1 override``)."""
    over = case_overrides(case) if case.name in PRESETS else {}
    if not over:
        return case.name
    return f"{case.name}+{len(over)} override{'s' if len(over) != 1 else ''}"


def case_file_stem(case: Case) -> str:
    """The stem of the case's default result file: ``name`` for a preset itself or a case
    of its own; for a preset with overrides ``paper+3-overrides-<hash>``, the hash (8 hex
    digits of the SHA-256 of the overrides as JSON) telling different override sets apart."""
    over = case_overrides(case) if case.name in PRESETS else {}
    if not over:
        return case.name
    digest = hashlib.sha256(json.dumps(over, sort_keys=True).encode("utf-8")).hexdigest()
    return f"{case_display_name(case).replace(' ', '-')}-{digest[:8]}"


def described_case(case: Case) -> Case:
    """The case with a description that does not claim the preset's bridge and train: a
    description that is the preset's (:func:`case_preset`) gets a line naming the
    overrides (``with overrides: bridge.n_spans = 2, ...``), and a stale such line is
    replaced; any other description is the user's and stays."""
    preset = case_preset(case)
    if preset is None:
        return case
    base = _description_base(case.description)
    if base != _preset(preset).description:
        return case
    over = case_overrides(case)
    text = f"{base}\n{OVERRIDES_LINE}{_overrides_text(over)}" if over else base
    if text == case.description:
        return case
    return case.model_copy(update={"description": text})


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

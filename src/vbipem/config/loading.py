"""Reading cases: the presets (package data under ``vbipem/presets``), case files laid over
the ``paper`` preset, and the ``--set key=value`` options of the command line."""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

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

"""What the command line reads: the case that ``--case``, the shorthand options and ``--set``
resolve to (a key given once, options that apply; decisions.md D-54), and the examples that
end each command's help."""

from __future__ import annotations

from typing import Any

from vbipem.config import Case, load_case, parse_set_option
from vbipem.errors import CaseError


def resolve_case(
    case: str,
    sets: list[str] | None,
    shorthands: dict[str, tuple[str, Any]] | None = None,
) -> Case:
    """The case named by ``--case`` with shorthands and ``--set`` overrides applied.

    ``shorthands`` maps a case key to (the option as typed, its value). A key given twice
    (a shorthand and a ``--set``, or two ``--set``) with different values, or a table set
    beside one of its keys, is refused naming both options: which would win is not the
    user's to guess. Equal values pass."""
    c = load_case(case)
    given: dict[str, tuple[str, Any]] = {}
    items = list((shorthands or {}).items())
    for item in sets or []:
        key, value = parse_set_option(item)
        items.append((key, (f"--set {item}", value)))
    for key, (typed, value) in items:
        for other, (other_typed, other_value) in given.items():
            if other == key and not _same_value(c, key, value, other_value):
                raise CaseError(
                    f"{other_typed} and {typed} give {key} two different values; give one",
                    key=key,
                )
            if other.startswith(f"{key}.") or key.startswith(f"{other}."):
                table, inner = (key, other) if len(key) < len(other) else (other, key)
                raise CaseError(
                    f"{other_typed} and {typed} both set {inner} (one sets the table "
                    f"{table}); give one",
                    key=inner,
                )
        given.setdefault(key, (typed, value))
    overrides = {k: v for k, (_, v) in given.items()}
    return c.with_overrides(overrides) if overrides else c


def _same_value(c: Case, key: str, a: Any, b: Any) -> bool:
    """Whether two values of ``key`` are the same once the case has read them (``0`` and
    ``"0"`` for ``seismic.intensity``, ``300`` and ``300.0`` for a speed)."""
    if type(a) is type(b) and a == b:
        return True

    def read(value: Any) -> dict[str, Any] | None:
        try:
            values = c.with_overrides({key: value}).key_values()
        except CaseError:
            return None
        return {k: v for k, v in values.items() if k == key or k.startswith(f"{key}.")}

    ra = read(a)
    return ra is not None and ra == read(b)


def _parse_vapp(text: str | None) -> float | None:
    if text is None:
        return None
    if text.strip().lower() in ("inf", "infinity", "+inf"):
        return float("inf")
    try:
        return float(text)
    except ValueError:
        raise CaseError(
            f"--vapp {text!r}: expected a velocity in m/s or 'inf'", key="seismic.v_app_m_s"
        ) from None


def parse_number(text: str | None, option: str, key: str, integer: bool = False) -> Any:
    """A number given on the command line, or a :class:`CaseError` naming option and key."""
    if text is None:
        return None
    try:
        return int(text) if integer else float(text)
    except ValueError:
        kind = "an integer" if integer else "a number"
        raise CaseError(f"{option} {text!r}: expected {kind} ({key})", key=key) from None


def _parse_sources(text: str | None) -> list[str] | None:
    if text is None:
        return None
    names = [s.strip() for s in text.split(",")]
    if not any(names):
        raise CaseError(
            f"--sources {text!r}: name at least one source: seismic, track or seismic,track "
            "(analysis.sources)",
            key="analysis.sources",
        )
    if not all(names):
        raise CaseError(
            f"--sources {text!r}: an empty name in the list; expected e.g. seismic,track "
            "(analysis.sources)",
            key="analysis.sources",
        )
    return names


def run_shorthands(
    method: str | None,
    samples: str | None,
    seed: str | None,
    speed: str | None,
    intensity: str | None,
    vapp: str | None,
    sources: str | None,
) -> dict[str, tuple[str, Any]]:
    """The shorthand options given, as case key → (the option as typed, its value)."""
    given = {
        "analysis.method": ("--method", method, method),
        "analysis.samples": (
            "--samples",
            samples,
            parse_number(samples, "--samples", "analysis.samples", integer=True),
        ),
        "analysis.seed": (
            "--seed",
            seed,
            parse_number(seed, "--seed", "analysis.seed", integer=True),
        ),
        "train.speed_kmh": ("--speed", speed, parse_number(speed, "--speed", "train.speed_kmh")),
        "seismic.intensity": ("--intensity", intensity, intensity),
        "seismic.v_app_m_s": ("--vapp", vapp, _parse_vapp(vapp)),
        "analysis.sources": ("--sources", sources, _parse_sources(sources)),
    }
    return {
        key: (f"{option} {text}", value)
        for key, (option, text, value) in given.items()
        if text is not None
    }


def check_mcm_options(methods: set[str], samples: str | None, seed: str | None) -> None:
    """``--samples`` and ``--seed`` set what only Monte Carlo uses: refused where no run of
    the command is MCM (``methods``: the methods its runs use)."""
    if "mcm" in methods:
        return
    for option, text in (("--samples", samples), ("--seed", seed)):
        if text is not None:
            raise CaseError(
                f"{option} {text}: applies to --method mcm only (the case's analysis.method "
                f"is {' and '.join(sorted(methods))!r})",
                key=option.removeprefix("--"),
            )


# ---- the examples of the help ---------------------------------------------------------------


#: the examples that end each command's help (tests/test_cli_input.py runs them)
RUN_EXAMPLES = (
    "vbipem run                                # the paper case by PEM -> results/paper.nc",
    "vbipem run --speed 300 --intensity VII --vapp 500 --out results/v300.nc",
    "vbipem run --method mcm --samples 200 --seed 7 --out results/mcm.nc",
    "vbipem run --set bridge.n_spans=3 --set 'train.cars=[\"motor\"]'",
    "vbipem run --set bridge.n_spans=30 --dry-run  # sizes, time and memory; nothing run",
)

SWEEP_EXAMPLES = (
    "vbipem sweep --vary train.speed_kmh=110:420:10 --out results/speed",
    "vbipem sweep --vary train.speed_kmh=110:420:10 --out results/speed --resume",
    "vbipem sweep --vary train.speed_kmh=110:420:10 --scheduler pool:2 --out results/speed",
    'vbipem sweep --vary \'seismic.intensity="VI","VII"\' --sources seismic '
    "--out results/intensity",
)

COMPARE_EXAMPLES = (
    "vbipem compare results/v300.nc results/paper.nc                  # the second is B",
    "vbipem compare results/mcm.nc results/paper.nc --out results/cmp   # + CSV and figures",
)

PLOT_EXAMPLES = (
    "vbipem plot results/paper.nc                 # -> results/paper/figures",
    "vbipem plot results/paper.nc --element car=1 --out results/car1",
    "vbipem plot results/intensity                # a sweep's folder",
)

MODES_EXAMPLES = (
    "vbipem modes --n 10",
    "vbipem modes --part structure --n 5 --json",
    "vbipem modes --set bridge.n_spans=1 --set bridge.pier.height_m=20",
    "vbipem modes --n 6 --plot --out results/modes.png   # the mode shapes along the deck",
)

CASE_SHOW_EXAMPLES = (
    "vbipem case show",
    "vbipem case show --set bridge.n_spans=3 > three-spans.toml",
    "vbipem run --case three-spans.toml",
)

CASE_KEYS_EXAMPLES = (
    "vbipem case keys",
    "vbipem case keys --format markdown",
)


def examples(*lines: str) -> str:
    """The "Examples:" block that ends a command's help (its epilog), kept line by line
    (the ``\\b`` line: no rewrapping)."""
    return "\b\nExamples:\n" + "\n".join(f"  {ln}" for ln in lines)

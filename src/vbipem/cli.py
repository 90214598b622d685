"""The ``vbipem`` command line: parse, check, call the library, write. No physics here.

Exit codes: 0 success; 2 bad input or a usage error (one line naming the key or option,
nothing written); 1 an internal failure, or a result the file system refused (a full disk
or quota: one line naming the file, no partial output); 130 interrupted (Ctrl-C), 143
terminated (SIGTERM), both leaving no partial output. Logging goes to stderr: ``-v`` (INFO)
/ ``-vv`` (DEBUG) or the environment variable ``VBIPEM_LOG`` (a level name) set it; ``-q``
drops the progress.
"""

from __future__ import annotations

import json
import logging
import os
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from vbipem import cli_check, cli_signals
from vbipem.cli_draw import DRAW_EXAMPLES, draw, figure_target, write_mode_shapes
from vbipem.cli_files import check_comparable, open_result, parse_element, sweep_files
from vbipem.cli_history import HISTORY_EXAMPLES, history_command
from vbipem.cli_input import (
    CASE_KEYS_EXAMPLES,
    CASE_SHOW_EXAMPLES,
    COMPARE_EXAMPLES,
    MODES_EXAMPLES,
    PLOT_EXAMPLES,
    RUN_EXAMPLES,
    SWEEP_EXAMPLES,
    check_mcm_options,
    examples,
    parse_number,
    resolve_case,
    run_shorthands,
)
from vbipem.cli_signals import raise_if_signalled, watched
from vbipem.config import Case, case_file_stem, described_case, load_case
from vbipem.errors import CaseError, NotAvailableError, WriteError

#: -h beside --help on every command (subcommands inherit the context settings)
CONTEXT = {"help_option_names": ["-h", "--help"]}


app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    context_settings=CONTEXT,
    help=(
        "Random vibration of train-track-bridge systems by the pseudo-excitation method.\n\n"
        "Logging: -v / -vv, or VBIPEM_LOG=INFO|DEBUG.\n\n"
        "Exit codes: 0 ok; 2 bad input or a usage error (one line naming the key or option, "
        "nothing written); 1 internal failure; 130 interrupted (Ctrl-C) and 143 terminated "
        "(SIGTERM), both leaving no partial output."
    ),
    epilog=examples(
        "vbipem run                      # the paper case by PEM -> results/paper.nc",
        "vbipem run --speed 300 --intensity VII --out results/v300.nc",
        "vbipem sweep --vary train.speed_kmh=110:420:10 --out results/speed",
        "vbipem case show                # the paper case as TOML",
        "vbipem run -h                   # a command's options and examples",
    ),
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)
case_app = typer.Typer(
    help="Inspect cases and their keys.", no_args_is_help=True, context_settings=CONTEXT
)
app.add_typer(case_app, name="case")

log = logging.getLogger("vbipem")

CaseOpt = Annotated[str, typer.Option("--case", help="preset name (paper) or a case TOML file")]
SetOpt = Annotated[
    list[str] | None,
    typer.Option("--set", help="override a case key: --set analysis.dt_s=0.002 (TOML literal)"),
]
QuietOpt = Annotated[bool, typer.Option("--quiet", "-q", help="no progress output")]
VerboseOpt = Annotated[
    int, typer.Option("--verbose", "-v", count=True, help="log INFO (-v) or DEBUG (-vv)")
]
MethodOpt = Annotated[str | None, typer.Option(help="pem or mcm (analysis.method)")]
# numbers are parsed here (not by the option parser) so that a bad one is named with its key
SamplesOpt = Annotated[
    str | None, typer.Option(metavar="N", help="MCM sample count (analysis.samples)")
]
SeedOpt = Annotated[str | None, typer.Option(metavar="S", help="MCM random seed (analysis.seed)")]
SpeedOpt = Annotated[
    str | None, typer.Option(metavar="KMH", help="train speed, km/h (train.speed_kmh)")
]
IntensityOpt = Annotated[
    str | None, typer.Option(help="seismic intensity 0, VI, VII, VIII or IX (seismic.intensity)")
]
VappOpt = Annotated[
    str | None, typer.Option(help="apparent wave velocity, m/s, or inf (seismic.v_app_m_s)")
]
SourcesOpt = Annotated[
    str | None, typer.Option(help="random sources, e.g. seismic,track (analysis.sources)")
]
OverwriteOpt = Annotated[bool, typer.Option(help="replace existing results")]


def _err(msg: str) -> None:
    typer.echo(f"vbipem: error: {msg}", err=True)


# ---- logging and progress ------------------------------------------------------------------


_GLOBAL = {"verbose": 0}


def configure_logging(verbose: int = 0) -> None:
    """One stderr handler for vbipem and the libraries it drives (Dask), on the stderr of
    each record (:class:`vbipem.progress.StderrHandler`).
    ``VBIPEM_LOG`` gives the level unless ``-v`` (of the command or before it) says
    otherwise; ``-q`` (no progress) keeps warnings. While a live progress bar is shown the
    handler prints above it (:mod:`vbipem.progress`); the stages of the work
    (``vbipem.stages``) are the progress display's lines then, not log records."""
    verbose = max(verbose, _GLOBAL["verbose"])
    env = os.environ.get("VBIPEM_LOG", "WARNING").upper()
    level = getattr(logging, env, logging.WARNING)
    if not isinstance(level, int):
        level = logging.WARNING
    if verbose:
        level = logging.INFO if verbose == 1 else logging.DEBUG
    from vbipem.progress import StderrHandler

    root = logging.getLogger()
    if not any(isinstance(h, StderrHandler) for h in root.handlers):
        handler = StderrHandler()
        handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
        root.addHandler(handler)
    root.setLevel(level)
    # Dask sets up its own loggers; keep them at our level (no INFO flood under -q)
    for name in ("distributed", "dask", "tornado", "asyncio"):
        logging.getLogger(name).setLevel(max(level, logging.WARNING) if not verbose else level)


def _warn_plausibility(case: Case) -> list[str]:
    """Log the case's plausibility warnings (values that defeat the model) and return them."""
    from vbipem.config import log_plausibility_warnings

    return log_plausibility_warnings(case)


# ---- commands ------------------------------------------------------------------------------


def _print_version(value: bool) -> None:
    if value:
        from vbipem._version import __version__

        typer.echo(f"vbipem {__version__}")
        raise typer.Exit()


@app.callback()
def _global(
    verbose: VerboseOpt = 0,
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_print_version, is_eager=True, help="print the version and exit"
        ),
    ] = False,
) -> None:
    """Random vibration of train-track-bridge systems by the pseudo-excitation method."""
    _GLOBAL["verbose"] = verbose
    configure_logging(verbose=verbose)


@app.command(epilog=examples(*RUN_EXAMPLES))
def run(
    case: CaseOpt = "paper",
    method: MethodOpt = None,
    samples: SamplesOpt = None,
    seed: SeedOpt = None,
    speed: SpeedOpt = None,
    intensity: IntensityOpt = None,
    vapp: VappOpt = None,
    sources: SourcesOpt = None,
    set_: SetOpt = None,
    out: Annotated[
        str | None,
        typer.Option(
            metavar="FILE.nc",
            help="result netCDF file, a name ending in .nc (default results/<name>.nc, for "
            "a preset with overrides results/<name>+N-overrides-<hash>.nc); "
            "an existing file is kept unless --overwrite",
        ),
    ] = None,
    overwrite: OverwriteOpt = False,
    dry_run: Annotated[
        bool,
        typer.Option(
            "--dry-run", help="print the sizes and the estimated time and memory; compute nothing"
        ),
    ] = False,
    scheduler: Annotated[
        str | None,
        typer.Option(
            metavar="dask:ADDRESS",
            help="run the case's PEM columns on a Dask cluster (analysis.scheduler)",
        ),
    ] = None,
    quiet: QuietOpt = False,
    verbose: VerboseOpt = 0,
) -> None:
    """Run one case (default: the paper case by PEM) and write a netCDF result file.

    The file is reserved before the run starts: a second run writing the same file is
    refused at once, and an existing file is never replaced without --overwrite. A run
    whose memory estimate exceeds the machine's available memory is refused (exit 2)."""
    configure_logging(verbose)
    if scheduler is not None:
        set_ = [f"analysis.scheduler={json.dumps(scheduler)}", *(set_ or [])]
    c = resolve_case(
        case, set_, run_shorthands(method, samples, seed, speed, intensity, vapp, sources)
    )
    check_mcm_options({c.analysis.method}, samples, seed)
    from vbipem.solvers.sizing.run_estimate import check_fits, estimate_run

    if dry_run:  # sizes and estimates only: nothing computed, nothing written
        size = estimate_run(c)
        for line in size.lines():
            typer.echo(line)
        check_fits(size)
        return
    check_fits(estimate_run(c, measure=False))
    target = out if out is not None else str(Path("results") / f"{case_file_stem(c)}.nc")
    from vbipem.io import Reservation, check_writable

    check_writable(target, overwrite)  # before any computing
    from vbipem.api import case_label, run_case
    from vbipem.progress import bar

    # held from before the first time step until the file is in place, released on every
    # way out (an error, Ctrl-C, SIGTERM)
    with Reservation(target, overwrite=overwrite) as slot:
        unit = "samples" if c.analysis.method == "mcm" else "steps"
        with bar(case_label(c), unit, enabled=not quiet) as cb:
            ds = run_case(c, progress=watched(cb))
        raise_if_signalled()
        slot.write(ds)
    typer.echo(f"wrote {target}")


@app.command(epilog=examples(*SWEEP_EXAMPLES))
def sweep(
    vary: Annotated[
        list[str] | None,
        typer.Option(help="key=START:STOP:STEP or key=v1,v2,... (repeat for a product)"),
    ] = None,
    case: CaseOpt = "paper",
    method: MethodOpt = None,
    samples: SamplesOpt = None,
    seed: SeedOpt = None,
    speed: SpeedOpt = None,
    intensity: IntensityOpt = None,
    vapp: VappOpt = None,
    sources: SourcesOpt = None,
    set_: SetOpt = None,
    out: Annotated[Path, typer.Option(help="output folder")] = Path("results/sweep"),
    scheduler: Annotated[
        str | None,
        typer.Option(
            help="inprocess (default), pool:N, local:N (Dask) or tcp://HOST:PORT (a Dask "
            "scheduler, which must answer within 5 s)"
        ),
    ] = None,
    resume: Annotated[
        bool, typer.Option(help="keep the points already computed with the same case")
    ] = False,
    recompute: Annotated[
        bool, typer.Option(help="with --resume: recompute points computed with another case")
    ] = False,
    overwrite: OverwriteOpt = False,
    quiet: QuietOpt = False,
    verbose: VerboseOpt = 0,
) -> None:
    """Run a case for every combination of the varied keys (one file per point + index)."""
    configure_logging(verbose)
    if not vary:
        raise CaseError(
            "--vary is required: key=START:STOP:STEP or key=v1,v2,... "
            "(e.g. --vary train.speed_kmh=110:420:10)",
            "vary",
        )
    if recompute and not resume:
        raise CaseError("--recompute applies only with --resume", "recompute")
    if resume and overwrite:
        raise CaseError(
            "--resume and --overwrite exclude each other: --resume keeps the points already "
            "computed with the same case, --overwrite recomputes every point; give one",
            "resume",
        )
    from vbipem.studies.sweep import parse_scheduler, run_sweep, sweep_points

    c = resolve_case(
        case, set_, run_shorthands(method, samples, seed, speed, intensity, vapp, sources)
    )
    points = sweep_points(c, vary)  # every point validated before any work
    check_mcm_options(
        {c.with_overrides(p.overrides).analysis.method for p in points}, samples, seed
    )
    parse_scheduler(scheduler)  # run_sweep checks the folder before any point runs
    for p in points:
        _warn_plausibility(c.with_overrides(p.overrides))
    from vbipem.progress import bars

    labels = [(f"sweep {out}", "points"), ("time steps of the point", "steps")]
    try:
        with bars(labels, enabled=not quiet) as (pts, steps):
            files = run_sweep(
                c,
                vary,
                out,
                scheduler=scheduler,
                resume=resume,
                overwrite=overwrite,
                recompute=recompute,
                progress=watched(pts),
                step_progress=watched(steps),
            )
    except WriteError as exc:  # a full disk: the points written so far are kept
        exc.note = "the points already written are kept; free space and add --resume"
        raise
    typer.echo(f"wrote {len(files)} points, {out / 'sweep.csv'} and {out / 'sweep.nc'}")


@app.command(epilog=examples(*COMPARE_EXAMPLES))
def compare(
    a: Annotated[Path, typer.Argument(help="result file A")],
    b: Annotated[Path, typer.Argument(help="result file B (the reference)")],
    out: Annotated[Path | None, typer.Option(help="folder for the CSV report and figures")] = None,
) -> None:
    """Relative differences of the SD curves of two result files (B is the reference)."""
    from vbipem.compare import differences, report, write_csv

    if out is not None:
        from vbipem.io import check_writable_dir

        check_writable_dir(out, overwrite=True)
    dsa, dsb = open_result(a, "A"), open_result(b, "B")
    check_comparable(dsa, dsb, str(a), str(b))
    diffs = differences(dsa, dsb)
    typer.echo(report(diffs, str(a), str(b)))
    if out is not None:
        from vbipem.compare import figures
        from vbipem.plots import save

        write_csv(diffs, out / "compare.csv")
        for v, fig in figures(dsa, dsb, diffs, a.name, b.name).items():
            save(fig, out / f"compare_{v}")
        typer.echo(f"wrote {out / 'compare.csv'} and figures")


@app.command(epilog=examples(*PLOT_EXAMPLES))
def plot(
    path: Annotated[Path, typer.Argument(help="result file, or a folder of result files")],
    out: Annotated[Path | None, typer.Option(help="figure folder")] = None,
    element: Annotated[
        list[str] | None,
        typer.Option(
            help="element of the time curves: N for every dimension that has it, or "
            "span=N / car=N / wheelset=N (repeat); default: the one of largest SD"
        ),
    ] = None,
) -> None:
    """Figures of SD curves and max-SD profiles (PNG and PDF).

    Time curves show, per output, the span, car or wheelset of largest SD unless --element
    chooses one; each panel says which it shows and why."""
    chosen = parse_element(element)
    from vbipem.io import check_writable_dir
    from vbipem.plots import max_profiles, plot_result, save, study_time_curves

    if not path.exists():
        raise CaseError(f"path = {str(path)!r}: no such result file or folder", key="path")
    target = (
        out if out is not None else (path.with_suffix("") if path.is_file() else path) / "figures"
    )
    if path.is_dir():
        files = sweep_files(path)
        if not files:
            raise CaseError(f"{str(path)!r} holds no .nc result files", key="path")
        dss = [open_result(f, f.name) for f in files]
        check_writable_dir(target, overwrite=True)
        labels = [f.stem for f in files]
        written = save(max_profiles(dss, labels), target / "max_sd")
        written += save(study_time_curves(dss, labels, element=chosen), target / "sd_time_curves")
    else:
        ds = open_result(path, "path")
        check_writable_dir(target, overwrite=True)
        written = plot_result(ds, target, label=path.stem, element=chosen)
    typer.echo(f"wrote {len(written)} figure files to {target}")


@app.command(epilog=examples(*MODES_EXAMPLES))
def modes(
    case: CaseOpt = "paper",
    set_: SetOpt = None,
    part: Annotated[str, typer.Option(help="bridge, track or structure")] = "bridge",
    n: Annotated[str, typer.Option(metavar="N", help="number of modes")] = "20",
    as_json: Annotated[bool, typer.Option("--json", help="print JSON")] = False,
    plot: Annotated[
        bool, typer.Option("--plot", help="also draw the lowest bridge modes along the deck")
    ] = False,
    out: Annotated[
        Path | None, typer.Option(help="figure file of --plot (.png, .pdf, .svg)")
    ] = None,
) -> None:
    """Natural frequencies (Hz) and character of the structure's modes; --plot draws the
    lowest ones (at most 8) of the bridge along the deck."""
    if part not in ("bridge", "track", "structure"):
        raise CaseError(f"--part {part!r}: must be bridge, track or structure", key="part")
    count = parse_number(n, "--n", "n", integer=True)
    if count < 1:
        raise CaseError(f"--n {n}: must be at least 1", key="n")
    c = resolve_case(case, set_)
    from vbipem.structure import modes_table

    target = figure_target(out, c, "modes") if plot else None
    rows = modes_table(c, part, count)
    if target is not None:
        write_mode_shapes(c, min(count, 8), target)
    if as_json:
        typer.echo(json.dumps(rows, indent=1))
        return
    typer.echo(f"{'mode':>5} {'f (Hz)':>10}  character")
    for r in rows:
        typer.echo(f"{r['mode']:>5} {r['frequency_hz']:>10.4f}  {r['character']}")
    if target is not None:
        typer.echo(f"wrote {target}")


app.command(epilog=examples(*DRAW_EXAMPLES))(draw)


@case_app.command("show", epilog=examples(*CASE_SHOW_EXAMPLES))
def case_show(
    name: Annotated[str, typer.Argument(help="preset name or case file")] = "paper",
    set_: SetOpt = None,
) -> None:
    """Print the fully resolved case as TOML (a preset's description with overrides names
    them)."""
    typer.echo(described_case(resolve_case(name, set_)).to_toml(), nl=False)


@case_app.command("keys", epilog=examples(*CASE_KEYS_EXAMPLES))
def case_keys_cmd(
    case: CaseOpt = "paper",
    fmt: Annotated[str, typer.Option("--format", help="text, markdown or json")] = "text",
) -> None:
    """Every case key with its unit, default (the case's value), allowed range and meaning."""
    from vbipem.config import case_keys, format_case_keys

    if fmt not in ("text", "markdown", "json"):
        raise CaseError(f"--format {fmt!r}: must be text, markdown or json", key="format")
    typer.echo(format_case_keys(case_keys(load_case(case)), fmt=fmt))


app.command("history", epilog=examples(*HISTORY_EXAMPLES))(history_command(configure_logging))
cli_check.register(app)  # vbipem check, vbipem safety-map


# ---- entry point ---------------------------------------------------------------------------


def _is_usage_error(exc: BaseException) -> bool:
    # typer's vendored click and click itself name the class alike; match on the name so that
    # neither needs importing (click is not a dependency)
    return any(c.__name__ == "UsageError" for c in type(exc).__mro__)


def _show_usage_error(exc: Any) -> None:
    ctx = getattr(exc, "ctx", None)
    if type(exc).__name__ == "NoArgsIsHelpError":
        if ctx is not None:
            typer.echo(ctx.get_help(), err=True)
        return
    hint = ""
    if ctx is not None:
        typer.echo(ctx.get_usage(), err=True)
        hint = f" (see '{ctx.command_path} --help')"
    message = exc.format_message() if hasattr(exc, "format_message") else str(exc)
    _err(" ".join(str(message).split()) + hint)


def main(argv: list[str] | None = None) -> int:
    """Entry point: maps errors to exit codes (2 bad input, 1 internal failure or a result
    that could not be written, 130/143 interrupted/terminated)."""
    _GLOBAL["verbose"] = 0
    configure_logging()
    with cli_signals.handled():
        code = _dispatch(argv)
    if code == 130 and cli_signals.STATE["terminated"]:
        _err("terminated; no partial output was kept")
        return 143
    if code == 130:
        _err("interrupted; no partial output was kept")
    return code


def _dispatch(argv: list[str] | None) -> int:
    """The command, its errors mapped to exit codes (130 for either signal)."""
    try:
        rv = app(args=argv, standalone_mode=False, prog_name="vbipem")
        raise_if_signalled()  # a signal whose exception was lost on the way
    except CaseError as exc:
        _err(str(exc))
        return 2
    except NotAvailableError as exc:
        _err(str(exc))
        return 1
    except WriteError as exc:  # a full disk or quota: the message names the file
        _err(str(exc))
        return 1
    except typer.Exit as exc:
        rv = int(exc.exit_code or 0)
    except (typer.Abort, KeyboardInterrupt):
        rv = 130
    except MemoryError:
        _err("out of memory: reduce the case (spans, modes, frequencies, time steps)")
        return 1
    except Exception as exc:
        if _is_usage_error(exc):
            _show_usage_error(exc)
            return 2
        code = getattr(exc, "exit_code", None)
        if isinstance(code, int) and hasattr(exc, "format_message"):
            _err(exc.format_message())
            return code
        log.debug("internal failure", exc_info=True)
        _err(f"internal failure: {type(exc).__name__}: {exc} (run with VBIPEM_LOG=DEBUG or -vv)")
        return 1
    return rv if isinstance(rv, int) else 0


def entry() -> None:
    """The ``vbipem`` program: :func:`main`, then exit with its code. An interrupted or
    terminated run leaves at once (``os._exit`` once the streams and logs are flushed): its
    outputs are already removed, and a library thread still waiting on a stopped worker
    must not hold the process up in the interpreter's exit."""
    code = main()
    if code in (130, 143):
        logging.shutdown()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    entry()

"""What a user types is taken as typed or refused: option values checked before any work,
a key given twice with two values refused, options that do not apply refused; a result of a
preset with overrides says so in its name, title, attributes and file name; and the help
tells the truth (exit codes, version, examples that run). Every test runs the real program
(:func:`vbipem.cli.main`, in this process)."""

from __future__ import annotations

import json
import re
import shlex
import tomllib
from importlib import metadata, resources
from pathlib import Path

import pytest
from tests._cli import cli
from tests.test_cli import TINY

from vbipem.cli import main
from vbipem.config import load_case, parse_set_option
from vbipem.io import read_dataset

#: TINY in one process: a run takes a few seconds
ONE = [*TINY, "--set", "analysis.workers=1"]


def error_of(capsys: pytest.CaptureFixture[str], rc: int) -> str:
    """The one error line of a refused command (exit 2, no traceback)."""
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "Traceback" not in err and "internal failure" not in err, err
    lines = [ln for ln in err.splitlines() if ln.startswith("vbipem: error:")]
    assert len(lines) == 1, err
    assert " steps" not in err and " samples" not in err, err  # refused before computing
    return lines[0]


def tiny_without(args: list[str]) -> list[str]:
    """ONE less the ``--set`` of keys that ``args`` sets itself."""
    keys = {parse_set_option(a)[0] for a in args if "=" in a and not a.startswith("-")}
    out: list[str] = []
    for flag, item in zip(ONE[::2], ONE[1::2], strict=True):
        if parse_set_option(item)[0] not in keys:
            out += [flag, item]
    return out


# ---- values refused before any work ---------------------------------------------------------


def test_seed_beyond_int64_refused_before_computing(tmp_path, capsys):
    out = tmp_path / "r.nc"
    big = "99999999999999999999999"
    rc = main(["run", *ONE, "--method", "mcm", "--samples", "4", "--seed", big, "--out", str(out)])
    line = error_of(capsys, rc)
    assert "analysis.seed" in line and big in line
    assert list(tmp_path.iterdir()) == []


def test_largest_int64_seed_runs_and_is_written(tmp_path, capsys):
    """The bound is the int64 attribute's: 2**63 - 1 computes and is stored as given."""
    out = tmp_path / "r.nc"
    seed = str(2**63 - 1)
    mcm = ["--method", "mcm", "--samples", "2", "--seed", seed]
    rc = main(["run", *ONE, *mcm, "-q", "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    ds = read_dataset(out)
    assert int(ds.attrs["seed"]) == 2**63 - 1 and int(ds.attrs["n_samples"]) == 2


@pytest.mark.parametrize("text", ["", " ", ",", "seismic,"])
def test_sources_without_a_source_refused(tmp_path, capsys, text):
    rc = main(["run", *ONE, "--sources", text, "--out", str(tmp_path / "r.nc")])
    assert "--sources" in error_of(capsys, rc)
    assert list(tmp_path.iterdir()) == []


# ---- one key, two values ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "first", "second"),
    [
        (["--speed", "200", "--set", "train.speed_kmh=300"], "--speed", "train.speed_kmh=300"),
        (["--method", "mcm", "--set", 'analysis.method="pem"'], "--method", "analysis.method"),
        (
            ["--method", "mcm", "--samples", "10", "--set", "analysis.samples=20"],
            "--samples",
            "analysis.samples=20",
        ),
        (
            ["--method", "mcm", "--seed", "3", "--set", "analysis.seed=4"],
            "--seed",
            "analysis.seed=4",
        ),
        (["--intensity", "VII", "--set", 'seismic.intensity="IX"'], "--intensity", "IX"),
        (["--vapp", "500", "--set", "seismic.v_app_m_s=inf"], "--vapp", "v_app_m_s=inf"),
        (["--sources", "seismic", "--set", 'analysis.sources=["track"]'], "--sources", "track"),
        (["--set", "bridge.n_spans=2", "--set", "bridge.n_spans=3"], "n_spans=2", "n_spans=3"),
        (
            ["--set", "bridge.pier.height_m=12", "--set", "bridge.pier={height_m=14}"],
            "height_m=12",
            "bridge.pier={",
        ),
    ],
)
@pytest.mark.parametrize("command", ["run", "sweep"])
def test_a_key_given_two_values_is_refused(tmp_path, capsys, args, first, second, command):
    out = tmp_path / "r"
    cmd = [command, *tiny_without(args), *args, "--out", str(out)]
    if command == "sweep":
        cmd += ["--vary", "train.front_position_m=0,1"]
    line = error_of(capsys, main(cmd))
    assert first in line and second in line, line
    assert list(tmp_path.iterdir()) == []


def test_equal_values_of_one_key_pass(tmp_path, capsys):
    out = tmp_path / "r.nc"
    same = [
        "--speed", "200", "--set", "train.speed_kmh=200.0",
        "--intensity", "VII", "--set", 'seismic.intensity="VII"',
        "--vapp", "inf", "--set", "seismic.v_app_m_s=inf",
        "--sources", "seismic", "--set", 'analysis.sources=["seismic"]',
        "--set", "bridge.n_spans=1",
    ]  # fmt: skip
    rc = main(["run", *ONE, *same, "-q", "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    ds = read_dataset(out)
    assert ds.attrs["speed_kmh"] == 200 and ds.attrs["intensity"] == "VII"
    assert ds.attrs["sources"] == "seismic"
    # 0 and "0" are one intensity once the case has read them
    capsys.readouterr()
    rc = main(["case", "show", "--set", "seismic.intensity=0", "--set", 'seismic.intensity="0"'])
    assert rc == 0, capsys.readouterr().err


# ---- options that do not apply -----------------------------------------------------------------


@pytest.mark.parametrize("option", [["--samples", "10"], ["--seed", "5"]])
@pytest.mark.parametrize("command", ["run", "sweep"])
def test_mcm_options_refused_for_pem(tmp_path, capsys, option, command):
    cmd = [command, *ONE, *option, "--out", str(tmp_path / "r")]
    if command == "sweep":
        cmd += ["--vary", "train.speed_kmh=150,200"]
    line = error_of(capsys, main(cmd))
    assert option[0] in line and "--method mcm" in line, line
    assert list(tmp_path.iterdir()) == []


def test_mcm_options_pass_where_a_sweep_point_is_mcm(tmp_path, capsys):
    out = tmp_path / "s"
    vary = ["--vary", 'analysis.method="pem","mcm"', "--samples", "2", "--sources", "seismic"]
    rc = main(["sweep", *ONE, *vary, "-q", "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    mcm = [read_dataset(f) for f in out.glob("*mcm*.nc")]
    assert len(mcm) == 1 and int(mcm[0].attrs["n_samples"]) == 2


def test_sweep_resume_with_overwrite_refused(tmp_path, capsys):
    out = tmp_path / "s"
    cmd = ["sweep", *ONE, "--vary", "train.speed_kmh=150", "--out", str(out)]
    line = error_of(capsys, main([*cmd, "--resume", "--overwrite"]))
    assert "--resume" in line and "--overwrite" in line
    assert not out.exists()


# ---- a preset with overrides says so ---------------------------------------------------------


def _differing(args: list[str]) -> dict[str, object]:
    """The ``--set`` of ``args`` whose values differ from the paper preset's."""
    preset = load_case("paper").key_values()
    pairs = dict(parse_set_option(a) for a in args[1::2])
    return {k: v for k, v in pairs.items() if preset.get(k) != v}


def _preset_description() -> str:
    text = resources.files("vbipem.presets").joinpath("paper.toml").read_text("utf-8")
    return str(tomllib.loads(text)["description"])


def test_result_of_a_preset_with_overrides_names_them(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    over = _differing(ONE)
    assert "bridge.n_spans" in over and "train.cars" in over
    n = len(over)
    # the preset's own speed: not an override
    assert main(["run", *ONE, "--speed", "210", "-q"]) == 0, capsys.readouterr().err
    [first] = list((tmp_path / "results").iterdir())
    assert re.fullmatch(rf"paper\+{n}-overrides-[0-9a-f]{{8}}\.nc", first.name), first.name
    ds = read_dataset(first)
    assert ds.attrs["title"].endswith(f": paper+{n} overrides"), ds.attrs["title"]
    assert json.loads(ds.attrs["overrides"]) == over
    description = tomllib.loads(ds.attrs["case_toml"])["description"]
    assert description != _preset_description()
    assert "with overrides: " in description and "bridge.n_spans = 1" in description
    assert load_case("paper").description == _preset_description()  # the preset unchanged
    # another set of overrides: another file, the first kept
    assert main(["run", *ONE, "--speed", "250", "-q"]) == 0, capsys.readouterr().err
    second = sorted(set((tmp_path / "results").iterdir()) - {first})
    assert len(second) == 1 and second[0].name.startswith(f"paper+{n + 1}-overrides-")
    assert json.loads(read_dataset(second[0]).attrs["overrides"])["train.speed_kmh"] == 250


def test_python_overrides_and_partial_case_files_say_so(tmp_path, capsys):
    import vbipem

    over = _differing(ONE)
    case = vbipem.load_case("paper").with_overrides(over)
    ds = vbipem.run_pem(case, progress=False)
    assert ds.attrs["title"].endswith(f"paper+{len(over)} overrides"), ds.attrs["title"]
    assert json.loads(ds.attrs["overrides"]) == over
    # a partial case file laid over the preset, keeping its name
    partial = tmp_path / "small.toml"
    partial.write_text("[bridge]\nn_spans = 2\n[train]\ncars = ['motor']\n")
    out = tmp_path / "r.nc"
    tiny = tiny_without(["bridge.n_spans=2", "train.cars=[]"])
    assert main(["run", "--case", str(partial), *tiny, "-q", "--out", str(out)]) == 0
    ds = read_dataset(out)
    assert re.search(r": paper\+\d+ overrides$", ds.attrs["title"]), ds.attrs["title"]
    assert json.loads(ds.attrs["overrides"])["bridge.n_spans"] == 2
    # renamed but still carrying the preset's description: the description names them
    renamed = tmp_path / "mine.toml"
    renamed.write_text('name = "mine"\n[bridge]\nn_spans = 2\n')
    capsys.readouterr()
    assert main(["case", "show", str(renamed)]) == 0
    shown = tomllib.loads(capsys.readouterr().out)
    assert shown["name"] == "mine"
    assert shown["description"] == f"{_preset_description()}\nwith overrides: bridge.n_spans = 2"


# ---- help, version, examples -----------------------------------------------------------------


COMMANDS = [["run"], ["sweep"], ["compare"], ["plot"], ["modes"], ["draw"], ["case", "show"],
            ["case", "keys"]]  # fmt: skip


def help_of(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    rc = main([*args])
    text = capsys.readouterr().out
    assert rc == 0, text
    return text


def examples(text: str) -> list[str]:
    """The example command lines of a help text."""
    _, found, block = text.partition("Examples:\n")
    assert found, text
    lines = []
    for ln in block.splitlines():
        if not ln.strip():
            break
        lines.append(ln.strip())
    return lines


def test_top_help_names_every_exit_code_and_version(capsys):
    text = help_of(capsys, "--help")
    for code in ("0 ok", "2 bad input", "1 internal failure", "130 interrupted", "143"):
        assert code in text, code
    assert "SIGTERM" in text and help_of(capsys, "-h") == text
    version = cli("--version")
    assert version.returncode == 0, version.stderr
    assert version.stdout == f"vbipem {metadata.version('vbipem')}\n"


@pytest.mark.parametrize("command", COMMANDS, ids=" ".join)
def test_every_command_has_h_and_examples(capsys, command):
    text = help_of(capsys, *command, "-h")
    assert text == help_of(capsys, *command, "--help")
    lines = examples(text)
    assert len(lines) >= 2, lines
    used = [ln for ln in lines if ln.startswith(f"vbipem {' '.join(command)} ")]
    assert used or f"vbipem {' '.join(command)}" in lines, lines


#: examples that are the heavy paper-size jobs (MCM samples, 32-point sweeps): their commands
#: are run by the others and by tests/test_cli.py
HEAVY = ("--method mcm", "mcm.nc", "110:420:10")


def test_examples_run(tmp_path, monkeypatch, capsys):
    """Every example that is not heavy runs as typed, on the tiny case where it takes one,
    in the order of the commands (compare and plot read what run and sweep wrote)."""
    monkeypatch.chdir(tmp_path)
    assert main(["run", *ONE, "-q", "--out", "results/paper.nc"]) == 0  # what `vbipem run` writes
    capsys.readouterr()
    lines = [ln for command in COMMANDS for ln in examples(help_of(capsys, *command, "-h"))]
    ran = 0
    for line in lines:
        if any(h in line for h in HEAVY):
            continue
        args = shlex.split(line, comments=True)[1:]
        target = None
        if ">" in args:
            args, target = args[: args.index(">")], args[args.index(">") + 1]
        if args[0] in ("run", "sweep", "modes"):
            args += tiny_without(args) + (["-q"] if args[0] != "modes" else [])
        if args[0] == "run":  # on the tiny case two examples are one case, one file
            args.append("--overwrite")
        rc = main(args)
        out = capsys.readouterr()
        assert rc == 0, (line, out.err)
        if target is not None:
            Path(target).write_text(out.out)
        ran += 1
    assert ran >= 12, ran
    assert (tmp_path / "results" / "v300.nc").is_file()
    assert read_dataset(tmp_path / "results" / "v300.nc").attrs["intensity"] == "VII"


# ---- the Python sweep ----------------------------------------------------------------------


def test_run_sweep_takes_a_str_folder_and_refuses_resume_with_overwrite(tmp_path):
    from vbipem.errors import CaseError
    from vbipem.studies.sweep import run_sweep

    over = dict(parse_set_option(a) for a in ONE[1::2])
    case = load_case("paper").with_overrides(over)
    folder = str(tmp_path / "s")
    with pytest.raises(CaseError, match="resume and overwrite"):
        run_sweep(case, ["train.speed_kmh=150"], folder, resume=True, overwrite=True)
    assert not Path(folder).exists()
    files = run_sweep(case, ["train.speed_kmh=150"], folder)
    assert [Path(f).name for f in files] == ["speed_kmh=150.nc"]
    assert (Path(folder) / "sweep.csv").is_file()

"""The command line as a user meets it. Arguments, exit codes, messages and the files a
command writes are tested in this process (:func:`tests._cli.cli`: the program's
:func:`vbipem.cli.main` under typer's ``CliRunner``), on the tiny case in one process
(:data:`ONE`). What only a separate process shows runs the real ``vbipem`` program in a
subprocess: Ctrl-C and SIGTERM, a killed pool sweep, and the tests that take ``py_any``,
which run it with this interpreter (the test extras) and with the one that the environment
variable ``VBIPEM_BARE_PYTHON`` names, which has only ``pip install -e .`` (no click, no
Dask: ``.ci/run`` makes it): help, usage errors, a run that writes its file, and the
schedulers that need Dask."""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from tests._cli import cli

from vbipem.io import read_dataset

BARE = os.environ.get("VBIPEM_BARE_PYTHON")
PYTHONS = [pytest.param(sys.executable, id="extras")]
if BARE:
    PYTHONS.append(pytest.param(BARE, id="bare"))
elif os.environ.get("CI"):
    raise RuntimeError("CI must set VBIPEM_BARE_PYTHON (an interpreter without the extras)")

#: a reduced case that runs in a few seconds: one span, one motor car, few modes
TINY = [
    "--set",
    "bridge.n_spans=1",
    "--set",
    "bridge.elements_per_span=4",
    "--set",
    'analysis.rail_model="modal"',
    "--set",
    'train.cars=["motor"]',
    "--set",
    "analysis.n_modes=20",
    "--set",
    "analysis.n_frequencies=6",
    "--set",
    "analysis.dt_s=0.004",
    "--set",
    "analysis.run_in_s=0",
]


#: TINY in one process (no forked workers): the in-process tests' case
ONE = [*TINY, "--set", "analysis.workers=1"]
#: ONE over half a second, for the tests of options, files and folders, not of responses
SHORT = [*ONE, "--set", "analysis.t_end_s=0.5"]


def tiny(*items: str) -> list[str]:
    """TINY with each ``key=value`` of ``items`` in place of TINY's ``--set`` of that key, or
    added: the command line takes one value per key."""
    keys = {item.partition("=")[0]: item for item in items}
    out = [keys.pop(a.partition("=")[0], a) for a in TINY]
    for item in keys.values():
        out += ["--set", item]
    return out


@pytest.fixture(params=PYTHONS)
def py_any(request):
    """Each interpreter: with the test extras, and the bare install where CI makes one."""
    return request.param


def vbipem(py: str, *args: str, cwd: Path | None = None, timeout: float = 300):
    env = {k: v for k, v in os.environ.items() if k != "VBIPEM_LOG"}
    return subprocess.run(
        [py, "-m", "vbipem", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=timeout,
        check=False,
    )


def assert_usage_error(r, *needles: str) -> None:
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr and "internal failure" not in r.stderr
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("vbipem: error:")]
    assert len(errors) == 1, r.stderr
    for n in needles:
        assert n in r.stderr, (n, r.stderr)


# ---- usage errors --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["run", "--bogus"], ["Usage: vbipem run", "--bogus"]),
        (["run", "--speed", "fast"], ["--speed", "fast", "train.speed_kmh"]),
        (["sweep"], ["--vary"]),
        (["frobnicate"], ["Usage: vbipem", "frobnicate"]),
        (["case", "keys", "--format", "yaml"], ["--format", "yaml"]),
        (["modes", "--n", "many"], ["--n", "many"]),
    ],
)
def test_usage_errors_exit_2_with_usage_line(py_any, args, needles):
    assert_usage_error(vbipem(py_any, *args), *needles)


def test_bare_command_prints_help_and_exits_2(py_any):
    r = vbipem(py_any)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "Usage: vbipem" in r.stdout + r.stderr and "run" in r.stdout + r.stderr
    assert "vbipem: error" not in r.stderr


def test_help_names_logging_and_exit_codes(py_any):
    r = vbipem(py_any, "--help")
    assert r.returncode == 0
    assert "VBIPEM_LOG" in r.stdout and "-v" in r.stdout


# ---- values and files refused before any work ---------------------------------------------


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--set", "train.speed_kmh=true"], ["train.speed_kmh"]),
        (["--set", 'bridge.n_spans="3"'], ["bridge.n_spans"]),
        (["--set", 'name="/srv/x"'], ["name", "/srv/x"]),
        (["--set", 'name=""'], ["name"]),
        (["--speed", "1e9"], ["train.speed_kmh"]),
        (["--set", "analysis.dt_s=1e-9"], ["analysis.dt_s"]),
        (["--set", "bridge.span_m=1e5"], ["bridge.span_m"]),
    ],
)
def test_impossible_values_exit_2(args, needles, tmp_path):
    r = cli("run", *args, "--out", str(tmp_path / "r.nc"), "-q")
    assert_usage_error(r, *needles)
    assert not list(tmp_path.iterdir())


def test_case_file_not_utf8(tmp_path):
    f = tmp_path / "latin1.toml"
    f.write_bytes('name = "caf\xe9"\n'.encode("latin-1"))
    assert_usage_error(cli("case", "show", str(f)), "UTF-8")


@pytest.mark.parametrize("kind", ["parent_is_file", "out_is_dir", "exists"])
def test_unwritable_output_refused_before_computing(tmp_path, kind):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    if kind == "parent_is_file":
        out, extra = blocker / "r.nc", []
    elif kind == "out_is_dir":
        (tmp_path / "d").mkdir()
        out, extra = tmp_path / "d", ["--overwrite"]
    else:
        out, extra = blocker, []
    t0 = time.monotonic()
    r = cli("run", *ONE, "--out", str(out), *extra)
    assert_usage_error(r, "out")
    assert "steps" not in r.stderr  # refused before the first time step
    assert time.monotonic() - t0 < 60
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["file", *(["d"] if kind == "out_is_dir" else [])]
    )


def test_run_writes_a_readable_file_with_progress_lines(py_any, tmp_path):
    out = tmp_path / "r.nc"
    old = os.umask(0o022)
    try:
        # one process: its progress lines come at every tenth of the steps; forked workers
        # are polled every 0.5 s, so a run of about a second may show only its last line
        one = ["--set", "analysis.workers=1"]
        r = vbipem(py_any, "run", *TINY, *one, "--speed", "250", "--out", str(out))
    finally:
        os.umask(old)
    assert r.returncode == 0, r.stderr
    assert out.stat().st_mode & 0o777 == 0o644
    # no terminal: plain progress lines on stderr, labelled with what the case is (after
    # the lines of the model build's stages)
    lines = [
        ln for ln in r.stderr.splitlines() if ln.startswith("vbipem: PEM") and " steps (" in ln
    ]
    assert 2 <= len(lines) <= 12, r.stderr
    assert "250 km/h" in lines[0] and "100 %" in lines[-1]
    ds = read_dataset(out)
    assert ds.attrs["speed_kmh"] == 250


def test_quiet_and_verbose(tmp_path):
    q = cli("run", *ONE, "-q", "--out", str(tmp_path / "q.nc"))
    # nothing but the warnings (TINY's 6 frequencies are below the grid rule's, D-63)
    assert q.returncode == 0, q.stderr
    assert all(ln.startswith("WARNING ") for ln in q.stderr.splitlines()), q.stderr
    # a count of the case's own below the rule's: the key, the count and the rule's count,
    # on stderr and in the result's warnings (decisions.md D-66)
    said = "analysis.n_frequencies=6 is below the "
    assert said in q.stderr and "frequencies the grid rule asks for" in q.stderr, q.stderr
    assert said in read_dataset(tmp_path / "q.nc").attrs["warnings"]
    v = cli("-v", "run", *SHORT, "-q", "--out", str(tmp_path / "v.nc"))
    assert v.returncode == 0 and "INFO vbipem" in v.stderr
    v2 = cli("run", *SHORT, "-v", "--out", str(tmp_path / "v2.nc"))
    assert "INFO vbipem" in v2.stderr


def test_warnings_for_values_that_defeat_the_model(tmp_path):
    out = tmp_path / "w.nc"
    r = cli(
        "run",
        *tiny("analysis.dt_s=0.02", "train.cars=[]", "bridge.n_spans=2", "analysis.workers=1"),
        "-q",
        "--out",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    assert "analysis.dt_s" in r.stderr and "train.cars" in r.stderr
    ds = read_dataset(out)
    assert "analysis.dt_s" in ds.attrs["warnings"] and "train.cars" in ds.attrs["warnings"]
    assert ds.attrs["sources"] == "seismic"  # the track source had nothing to excite


def test_a_bridge_basis_stopping_at_the_rail_modes_is_no_warning(tmp_path):
    """A reduced case on the residual rail keeps fewer bridge modes than it asks for (one
    span: 11 of 20, as every reduced case of the preset's 250): the basis stops at the
    lowest rail mode by design (D-49, D-62), so this is said at INFO (with -v), not warned
    about, and the count kept is the result's n_modes attribute."""
    out = tmp_path / "r.nc"
    i = ONE.index('analysis.rail_model="modal"')
    residual = [*ONE[: i - 1], *ONE[i + 1 :]]  # the default rail model
    r = cli(
        "-v", "run", *residual, "--set", "analysis.t_end_s=0.5", "-q",
        "--out", str(out),
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if "vbipem.structure.residual_band" in ln]
    stop = [ln for ln in lines if "bridge modes lie below" in ln]
    assert stop and all(ln.startswith("INFO ") for ln in stop), r.stderr
    assert not [ln for ln in lines if ln.startswith("WARNING")], r.stderr
    ds = read_dataset(out)
    assert f": {ds.attrs['n_modes']} bridge modes lie below" in stop[0]
    assert "residual" not in ds.attrs.get("warnings", "")


def test_a_command_in_this_process_leaves_the_process_as_it_found_it(tmp_path, monkeypatch):
    """What :func:`tests._cli.cli` promises, so that in-process tests cannot change each
    other: ``VBIPEM_LOG`` unset for the command and set again after it, the working folder,
    the root logger's level and handlers, and the signal handlers as they were."""
    monkeypatch.setenv("VBIPEM_LOG", "DEBUG")
    root = logging.getLogger()
    before = (os.getcwd(), root.level, list(root.handlers))
    handlers = (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM))
    r = cli("-v", "run", *SHORT, "-q", "--out", "r.nc", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "INFO vbipem" in r.stderr and "DEBUG " not in r.stderr  # -v, VBIPEM_LOG unset
    assert (tmp_path / "r.nc").is_file() and r.stdout == "wrote r.nc\n"
    assert os.environ["VBIPEM_LOG"] == "DEBUG"
    assert (os.getcwd(), root.level, list(root.handlers)) == before
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == handlers


# ---- interruption ----------------------------------------------------------------------------


def _default_sigint() -> None:
    """In the child before exec: Ctrl-C at its default, so that Python installs its handler
    even when the suite itself runs as a background job (which inherits SIGINT ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(py: str, args: list[str], cwd: Path) -> subprocess.Popen[str]:
    env = {k: v for k, v in os.environ.items() if k != "VBIPEM_LOG"}
    return subprocess.Popen(
        [py, "-m", "vbipem", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=cwd,
        env=env,
        preexec_fn=_default_sigint,
    )


def _wait_for_line(proc: subprocess.Popen[str], needle: str, timeout: float = 120) -> None:
    assert proc.stderr is not None
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        line = proc.stderr.readline()
        if needle in line:
            return
        if not line and proc.poll() is not None:
            break
    raise AssertionError(f"no {needle!r} from the program (rc {proc.poll()})")


#: a case long enough to interrupt (about a minute of time steps)
SLOW = tiny("analysis.dt_s=0.0005", "analysis.n_frequencies=60")


@pytest.mark.parametrize(
    ("sig", "code", "workers"),
    [(signal.SIGINT, 130, 1), (signal.SIGINT, 130, 2), (signal.SIGTERM, 143, 2)],
)
def test_interrupt_exits_promptly_and_leaves_nothing(tmp_path, sig, code, workers):
    out = tmp_path / "r.nc"
    args = ["run", *SLOW, "--set", f"analysis.workers={workers}", "--out", str(out)]
    proc = _start(sys.executable, args, tmp_path)
    _wait_for_line(proc, "vbipem: PEM")
    time.sleep(1.0)
    t0 = time.monotonic()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert time.monotonic() - t0 < 5, "slow to stop"
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            status = (d / "status").read_text()
        except OSError:
            continue
        ppid = [ln for ln in status.splitlines() if ln.startswith("PPid:")]
        if ppid and int(ppid[0].split()[1]) == pid:
            out.append(int(d.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    return "State:\tZ" not in state


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_killed_pool_sweep_takes_its_workers_along(tmp_path):
    case = tmp_path / "slow.toml"
    r = cli("case", "show", *SLOW)
    assert r.returncode == 0, r.stderr
    case.write_text(r.stdout)
    args = ["sweep", "--case", str(case), "--vary", "train.speed_kmh=150,175,200,225"]
    proc = _start(sys.executable, [*args, "--scheduler", "pool:2", "--out", "s"], tmp_path)
    t0 = time.monotonic()
    workers: list[int] = []
    while time.monotonic() - t0 < 60 and len(workers) < 2:
        workers = _children(proc.pid)
        time.sleep(0.2)
    assert len(workers) >= 2
    time.sleep(1.0)
    proc.kill()
    proc.wait()
    t0 = time.monotonic()
    while any(_alive(w) for w in workers) and time.monotonic() - t0 < 10:
        time.sleep(0.2)
    assert not any(_alive(w) for w in workers), "orphaned sweep workers"


# ---- sweeps ----------------------------------------------------------------------------------


def test_sweep_takes_the_run_options_and_guards_its_folder(tmp_path):
    out = tmp_path / "s"
    base = ["sweep", *SHORT, "--vary", "train.speed_kmh=150,200", "--out", str(out), "-q"]
    r = cli(*base, "--sources", "seismic", "--intensity", "VII")
    assert r.returncode == 0, r.stderr
    files = sorted(out.glob("*.nc"))
    assert [f.name for f in files] == ["speed_kmh=150.nc", "speed_kmh=200.nc", "sweep.nc"]
    ds = read_dataset(files[0])
    assert ds.attrs["sources"] == "seismic" and ds.attrs["intensity"] == "VII"
    mtimes = {f: f.stat().st_mtime_ns for f in files[:2]}
    # an existing folder is not overwritten without being told
    assert_usage_error(cli(*base, "--sources", "seismic", "--intensity", "VII"), "--resume")
    # --resume with another case is refused, naming the way out; nothing recomputed
    r = cli(*base, "--sources", "seismic", "--intensity", "IX", "--resume")
    assert_usage_error(r, "--recompute", "different case")
    assert {f: f.stat().st_mtime_ns for f in files[:2]} == mtimes
    # --resume with the same case keeps both points
    r = cli(*base, "--sources", "seismic", "--intensity", "VII", "--resume")
    assert r.returncode == 0, r.stderr
    assert {f: f.stat().st_mtime_ns for f in files[:2]} == mtimes
    # --recompute does what it says
    r = cli(*base, "--sources", "seismic", "--intensity", "IX", "--resume", "--recompute")
    assert r.returncode == 0, r.stderr
    assert read_dataset(files[0]).attrs["intensity"] == "IX"
    # --overwrite recomputes every point
    r = cli(*base, "--sources", "seismic", "--intensity", "VII", "--overwrite")
    assert r.returncode == 0, r.stderr
    assert read_dataset(files[1]).attrs["intensity"] == "VII"


def test_second_sweep_into_a_locked_folder_is_refused(tmp_path):
    from vbipem.studies.sweep import SweepLock

    out = tmp_path / "s"
    out.mkdir()
    with SweepLock(out):
        r = cli("sweep", *ONE, "--vary", "train.speed_kmh=150", "--out", str(out))
    assert_usage_error(r, "another sweep", str(os.getpid()))
    assert not list(out.glob("*.nc"))


@pytest.mark.parametrize("spec", ["pool:0", "pool:x", "dask", "tcp://host"])
def test_bad_scheduler_exit_2(spec, tmp_path):
    r = cli(
        "sweep", *ONE, "--vary", "train.speed_kmh=150", "--scheduler", spec,
        "--out", str(tmp_path / "s"),
    )  # fmt: skip
    assert_usage_error(r, "--scheduler")
    assert not (tmp_path / "s").exists()


def test_sweep_of_lists_and_close_values(tmp_path):
    out = tmp_path / "s"
    r = cli(
        "sweep", *SHORT, "--set", "train.speed_kmh=200",
        "--vary", 'train.cars=["motor"],["trailer"]',
        "--vary", "seismic.v_app_m_s=500.0000001,500.0000002",
        "--sources", "seismic", "--out", str(out), "-q",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    points = sorted(f.name for f in out.glob("*=*.nc"))
    assert len(points) == 4, points  # no two points share a file
    idx = read_dataset(out / "sweep.nc")
    assert sorted(set(idx["train.cars"].values)) == ['["motor"]', '["trailer"]']


def test_local_dask_is_quiet_under_q(py_any, tmp_path):
    r = vbipem(
        py_any, "sweep", *SHORT, "--vary", "train.speed_kmh=150,200", "--scheduler", "local:2",
        "-q", "--out", str(tmp_path / "s"),
    )  # fmt: skip
    if py_any == BARE:  # no Dask without the extras: a clear error, exit 2
        assert_usage_error(r, "dask")
        return
    assert r.returncode == 0, r.stderr
    assert "INFO" not in r.stderr, r.stderr


# ---- compare and plot ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def two_models(tmp_path_factory):
    d = tmp_path_factory.mktemp("models")
    for n in (1, 2):
        r = cli("run", *tiny(f"bridge.n_spans={n}", "analysis.workers=1"), "-q",
                "--out", str(d / f"n{n}.nc"))  # fmt: skip
        assert r.returncode == 0, r.stderr
    r = cli("sweep", *SHORT, "--vary", "train.speed_kmh=150,200", "-q", "--out", str(d / "s"))
    assert r.returncode == 0, r.stderr
    return d


def test_compare_refuses_different_models_and_sweep_indexes(two_models):
    d = two_models
    assert_usage_error(cli("compare", str(d / "n1.nc"), str(d / "n2.nc")), "span")
    r = cli("compare", str(d / "s" / "sweep.nc"), str(d / "n1.nc"))
    assert_usage_error(r, "sweep index")
    assert_usage_error(cli("plot", str(d / "s" / "sweep.nc")), "sweep index")
    ok = cli("compare", str(d / "n1.nc"), str(d / "n1.nc"))
    assert ok.returncode == 0, ok.stderr


# ---- case keys and figures -------------------------------------------------------------------


def _leaves(d: dict, prefix: str = "") -> set[str]:
    out: set[str] = set()
    for k, v in d.items():
        if isinstance(v, dict) and v:
            out |= _leaves(v, f"{prefix}{k}.")
        else:
            out.add(f"{prefix}{k}")
    return out


def test_case_keys_lists_every_key_of_the_case():
    import json

    from vbipem.config import load_case

    r = cli("case", "keys", "--format", "json")
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)
    listed = {row["key"] for row in rows}
    expected = _leaves(load_case("paper").model_dump(mode="json"))
    assert expected <= listed, sorted(expected - listed)
    assert all(row["unit"] and row["meaning"] for row in rows)
    text = cli("case", "keys")
    assert text.returncode == 0 and "bridge.span_m" in text.stdout and " m " in text.stdout


def test_plot_element_choice(two_models, tmp_path):
    f = str(two_models / "n2.nc")
    ok = cli("plot", f, "--element", "span=2", "--out", str(tmp_path / "a"))
    assert ok.returncode == 0, ok.stderr
    assert list((tmp_path / "a").glob("*.png"))
    assert_usage_error(cli("plot", f, "--element", "span=9"), "element")
    assert_usage_error(cli("plot", f, "--element", "pier=1"), "element")

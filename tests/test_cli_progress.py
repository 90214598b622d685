"""What the program says while it works, as a user sees it: the program's
:func:`vbipem.cli.main` in this process, with stderr a pipe (:func:`tests._cli.cli`) or a
forced terminal.

Batch (stderr not a terminal): a line per stage of the model build before the first time
step, and progress lines at every tenth of the work (MCM in samples). Terminal: the live
bar never shows an unknown total as "None", and a warning logged while it is shown gets a
line of its own. A sweep of an absurd point count is refused at once."""

from __future__ import annotations

import re
import time

import pytest
from tests._cli import cli
from tests.test_cli import TINY
from tests.test_progress import terminal_lines

import vbipem
from vbipem import forked, progress
from vbipem.cli import main

ONE = ["--set", "analysis.workers=1"]


def _without(args: list[str], key: str) -> list[str]:
    """``args`` without the ``--set`` of ``key``."""
    out: list[str] = []
    for a, b in zip(args[::2], args[1::2], strict=True):
        if not b.startswith(f"{key}="):
            out += [a, b]
    return out


def test_batch_run_reports_the_stages_of_the_model_build(tmp_path):
    """On the residual rail (the default): structure, eigen solution and residual band, each
    a line labelled with the case (its start and its end with the time taken), all before
    the first time step."""
    case = _without(TINY, "analysis.rail_model")
    r = cli("run", *case, *ONE, "--out", str(tmp_path / "r.nc"))
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("vbipem: PEM ")]
    first_step = next(i for i, ln in enumerate(lines) if re.search(r"\d+/\d+ steps \(", ln))
    build = "\n".join(lines[:first_step])
    for pattern in (
        r"mesh: 1 span\(s\) and the approaches: assembling the structure",
        r"mesh: \d+ free DOFs \(\d+ rail, \d+ girder, \d+ pier\), in [\d.]+ s",
        r"eigen solution: the lowest 20 modes of \d+ DOFs",
        r"eigen solution: 20 modes, [\d.]+-[\d.]+ Hz, in [\d.]+ s",
        r"residual band: \d+ rail nodes x \d+ neighbours, order \d, 1 worker\(s\)",
        r"residual band: done in [\d.]+ s",
    ):
        assert re.search(pattern, build), (pattern, r.stderr)
    # the stage lines are lines of the display, not log records
    assert "vbipem.stages" not in r.stderr


def test_mcm_progress_counts_samples_at_every_tenth_within_one_block(tmp_path):
    """20 samples are one block (of up to 100) in one process: the count still moves with
    the block's time steps, labelled in samples, through every tenth."""
    r = cli(
        "run", *TINY, *ONE, "--method", "mcm", "--samples", "20", "--out", str(tmp_path / "m.nc")
    )
    assert r.returncode == 0, r.stderr
    counts = re.findall(r"^vbipem: MCM .*: (\d+)/20 (\w+) \((\d+) %", r.stderr, re.M)
    assert counts and {unit for _, unit, _ in counts} == {"samples"}, r.stderr
    tenths = {int(pct) // 10 for _, _, pct in counts}
    assert set(range(1, 11)) <= tenths, r.stderr


def test_forked_mcm_workers_report_samples_within_their_blocks(small_case, monkeypatch):
    """Two forked workers with a block of 20 samples each: the parent's polls of the shared
    counter (every 5 ms here, so that a fast machine cannot finish a block between two
    polls) see counts between the blocks' ends."""
    monkeypatch.setattr(forked, "POLL_S", 0.005)
    case = small_case.with_overrides(
        {
            "bridge.n_spans": 1,
            "bridge.elements_per_span": 4,
            "analysis.rail_model": "modal",
            "analysis.n_modes": 20,
            "analysis.n_frequencies": 6,
            "analysis.dt_s": 0.002,
            "analysis.workers": 2,
        }
    )
    seen: list[int] = []
    vbipem.run_mcm(case, samples=40, block_size=20, progress=lambda d, n: seen.append(d))
    assert seen[-1] == 40 and seen == sorted(seen)
    assert set(seen) - {0, 20, 40}, seen


def test_live_bar_shows_the_stages_no_none_and_warnings_on_their_own_lines(
    tmp_path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
):
    """A run on a terminal (forced: rich draws the live bar into the captured stderr) with a
    time step too coarse for the band, which is warned about while the bar is shown."""
    monkeypatch.setattr(progress, "interactive", lambda: True)
    monkeypatch.setenv("TTY_COMPATIBLE", "1")
    monkeypatch.delenv("VBIPEM_LOG", raising=False)
    coarse = [*_without(TINY, "analysis.dt_s"), "--set", "analysis.dt_s=0.02"]
    assert main(["run", *coarse, *ONE, "--out", str(tmp_path / "t.nc")]) == 0
    shown = terminal_lines(capsys.readouterr().err)
    assert not any("None" in seg for seg in shown), shown
    warned = [seg for seg in shown if "analysis.dt_s" in seg]
    assert warned and all(seg.startswith("WARNING ") for seg in warned), warned
    assert any(re.match(r"(mesh|eigen solution): .* \(\d+ s\)$", s) for s in shown), shown
    assert any(re.search(r"\d+/\d+ steps", seg) for seg in shown), shown


def test_sweep_of_a_million_points_is_refused_at_once(tmp_path):
    out = tmp_path / "huge"
    t0 = time.monotonic()
    r = cli("sweep", "--vary", "train.speed_kmh=1:1000:0.001", "--out", str(out))
    assert time.monotonic() - t0 < 20
    assert r.returncode == 2, r.stderr
    assert "--vary" in r.stderr and "999001" in r.stderr and "1000" in r.stderr
    assert "Traceback" not in r.stderr and not out.exists()
    # the product of several keys is bounded too
    r = cli(
        "sweep", "--vary", "train.speed_kmh=100:500:1", "--vary",
        "seismic.v_app_m_s=500,1000,inf", "--out", str(out),
    )  # fmt: skip
    assert r.returncode == 2 and "401 x 3 = 1203 points" in r.stderr, r.stderr
    assert not out.exists()


def test_build_model_reports_its_stages_when_asked(small_case, capsys, monkeypatch):
    """``vbipem.build_model(case, progress=True)`` in a batch job: the build's stage lines;
    by default (no terminal, not Jupyter) none."""
    monkeypatch.setattr(progress, "interactive", lambda: False)
    case = small_case.with_overrides(
        {"bridge.n_spans": 1, "analysis.rail_model": "modal", "analysis.n_modes": 20}
    )
    vbipem.build_model(case, progress=True)
    err = capsys.readouterr().err
    assert re.search(r"^vbipem: model of \w+: eigen solution: 20 modes, .* Hz, in ", err, re.M)
    vbipem.build_model(case)
    assert "eigen solution" not in capsys.readouterr().err

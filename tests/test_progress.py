"""The progress lines of a batch job (stderr not a terminal): every tenth of the work, and a
further pass (a total that grows while the count goes on, as PEM's automatic frequencies
report) named and reported from the point reached."""

from __future__ import annotations

import logging
import re
import sys
import time

import pytest

from vbipem import progress


def test_lines_every_tenth_and_each_further_pass_named(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(progress, "interactive", lambda: False)
    with progress.bar("PEM case", "steps") as cb:
        assert cb is not None
        for k in range(0, 101):  # pass 1: 100 steps
            cb(k, 100)
        for k in range(100, 161):  # pass 2 adds 60 steps: the total grows to 160
            cb(k, 160)
    lines = capsys.readouterr().err.splitlines()
    first = [ln for ln in lines if "pass 2" not in ln]
    second = [ln for ln in lines if "pass 2" in ln]
    assert len(first) == 11  # 0 %, 10 %, …, 100 %
    assert all(ln.startswith("vbipem: PEM case: ") for ln in first)
    assert first[-1].startswith("vbipem: PEM case: 100/100 steps (100 %")
    # the second pass starts where the first ended (62 % of the new total) and reaches 100 %
    assert second[0].startswith("vbipem: PEM case, pass 2: 100/160 steps (62 %")
    assert second[-1].startswith("vbipem: PEM case, pass 2: 160/160 steps (100 %")
    assert len(second) == 5  # 62, 70, 80, 90, 100 %


def test_passes_restart_when_the_count_falls() -> None:
    """A new stream (the count falls: the next point of a sweep) is pass 1 again; a total
    that changes at the start of a stream is no further pass."""
    p = progress.Passes()
    assert not p.update(0, 100)
    assert not p.update(100, 100)
    assert p.update(100, 150) and p.label("x") == "x, pass 2"
    assert not p.update(0, 80)
    assert p.label("x") == "x"
    assert not p.update(10, 90)  # grew, but the count had not reached the old total
    assert p.label("x") == "x"


# ---- stages and the live bar ---------------------------------------------------------------

ANSI = re.compile(r"\x1b\[[0-9;?]*[A-Za-z]")


def terminal_lines(text: str) -> list[str]:
    """What a terminal shows line by line, roughly: control sequences dropped, every carriage
    return or newline a break (a live bar redraws its line after a carriage return)."""
    return [seg.strip() for seg in re.split(r"[\r\n]", ANSI.sub("", text))]


def test_stage_lines_in_batch_and_none_when_disabled(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A stage record (the logger ``vbipem.stages``) is a line of its own while a bar is
    shown, and not a log record; with the bar disabled (``-q``) it is not shown."""
    monkeypatch.setattr(progress, "interactive", lambda: False)
    stages = logging.getLogger("vbipem.stages")
    with progress.bar("PEM case", "steps") as cb:
        assert cb is not None
        stages.info("mesh: %d free DOFs", 2031)
        cb(1, 2)
    with progress.bar("PEM case", "steps", enabled=False):
        stages.info("eigen solution: the lowest 20 modes")
    lines = capsys.readouterr().err.splitlines()
    assert lines[0] == "vbipem: PEM case: mesh: 2031 free DOFs (0 s)"
    assert lines[1].startswith("vbipem: PEM case: 1/2 steps (50 %")
    assert not any("eigen" in ln for ln in lines)
    assert not logging.getLogger("vbipem.stages").handlers  # left as it was


def test_live_bar_shows_no_none_and_prints_warnings_above_it(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """On a terminal (forced: ``TTY_COMPATIBLE=1`` makes rich draw the live bar into the
    captured stderr) a bar whose total is not known shows no "None", the stage follows the
    label, and a warning logged through a stderr handler (as the command line's) while the
    bar is shown gets a line of its own instead of running into the bar's line."""
    monkeypatch.setattr(progress, "interactive", lambda: True)
    monkeypatch.setenv("TTY_COMPATIBLE", "1")
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.addHandler(handler)
    try:
        with progress.bar("PEM case", "steps") as cb:
            assert cb is not None
            logging.getLogger("vbipem.stages").info("eigen solution: 20 modes")
            time.sleep(0.25)  # a redraw with the stage, the total still unknown
            logging.getLogger("vbipem.test").warning("a value that defeats the model")
            for k in range(1, 5):
                cb(k, 4)
                time.sleep(0.05)
    finally:
        root.removeHandler(handler)
    shown = terminal_lines(capsys.readouterr().err)
    assert not any("None" in seg for seg in shown), [s for s in shown if "None" in s]
    assert "WARNING vbipem.test: a value that defeats the model" in shown, shown
    assert any(seg.startswith("eigen solution: 20 modes (") for seg in shown), shown
    assert any("4/4 steps" in seg for seg in shown), shown
    assert handler.stream is sys.stderr  # given back

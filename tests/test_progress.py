"""The progress lines of a batch job (stderr not a terminal): every tenth of the work, and a
further pass (a total that grows while the count goes on, as PEM's automatic frequencies
report) named and reported from the point reached."""

from __future__ import annotations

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

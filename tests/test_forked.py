"""Forked workers (vbipem.forked): results in order, failures reported, no worker left."""

from __future__ import annotations

import os
import sys
import time

import pytest

from vbipem.forked import fork_available, map_forked, shared_counter

pytestmark = pytest.mark.skipif(not fork_available(), reason="needs fork")


def _square_and_count(j: int) -> tuple[int, int]:
    counter = _STATE["counter"]
    with counter.get_lock():
        counter.value += 1
    return j * j, os.getpid()


_STATE: dict[str, object] = {}


def test_results_come_back_in_worker_order_from_separate_processes():
    _STATE["counter"] = shared_counter()
    seen: list[tuple[int, int]] = []
    out = map_forked(_square_and_count, 3, _STATE["counter"], 3, lambda k, n: seen.append((k, n)))
    assert [v for v, _ in out] == [0, 1, 4]
    pids = {pid for _, pid in out}
    assert len(pids) == 3 and os.getpid() not in pids
    assert _STATE["counter"].value == 3  # type: ignore[attr-defined]


def _fail_or_sleep(j: int) -> int:
    if j == 0:
        raise ValueError("bad column 0")
    time.sleep(60)
    return j


def _die_or_sleep(j: int) -> int:
    if j == 0:
        os._exit(7)
    time.sleep(60)
    return j


def _children() -> list[int]:
    import multiprocessing as mp

    return [p.pid for p in mp.active_children() if p.pid is not None]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize(
    ("fn", "error", "match"),
    [(_fail_or_sleep, ValueError, "bad column 0"), (_die_or_sleep, RuntimeError, "exit code 7")],
)
def test_a_failed_worker_is_reported_and_the_others_end_at_once(fn, error, match):
    t0 = time.monotonic()
    with pytest.raises(error, match=match):
        map_forked(fn, 3)
    assert time.monotonic() - t0 < 10, "the sleeping workers were waited for"
    assert _children() == []

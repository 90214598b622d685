"""The public MCM options and the single-sample run (vbipem.run_mcm, Model.run_mcm,
vbipem.simulate_sample, Model.simulate_sample): each option does what it says and nothing
else. Block size: the blocks integrated are the ones asked for (seen through the progress
callback) and the result does not change. Nested counts: equal separate runs. Peaks: one
per sample, shifted by the offset, between the discrete maximum of that sample's history and
its parabolic refinement. One sample: the MCM run's sample of that seed and index."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

import vbipem

OUTPUTS = ("bridge_lateral_acceleration", "car_vertical_acceleration", "wheel_lateral_force")


@pytest.fixture(scope="module")
def case(small_case):
    return small_case.with_overrides(
        {
            "analysis.n_modes": 20,
            "analysis.n_frequencies": 6,
            "analysis.samples": 5,
            "analysis.seed": 7,
            # in one process: the progress calls of its blocks are asserted (forked workers
            # report progress by polling a shared counter)
            "analysis.workers": 1,
        }
    )


@pytest.fixture(scope="module")
def model(case):
    return vbipem.build_model(case)


def _recorder() -> tuple[list[tuple[int, int]], Callable[[int, int], None]]:
    calls: list[tuple[int, int]] = []

    def progress(done: int, total: int) -> None:
        calls.append((done, total))

    return calls, progress


def _close(a, b, rtol: float) -> None:
    for v in OUTPUTS:
        x, y = np.asarray(a[v].values), np.asarray(b[v].values)
        np.testing.assert_allclose(x, y, rtol=rtol, atol=rtol * float(np.abs(y).max()), err_msg=v)


def _block_recorder(monkeypatch: pytest.MonkeyPatch) -> list[tuple[int, int]]:
    """(first sample, samples) of every block integrated from now on."""
    from vbipem.solvers.drivers import mcm

    blocks: list[tuple[int, int]] = []
    inner = mcm._block_sums

    def record(case, sys_, times, rngs, n_terms, start, *args, **kwargs):
        blocks.append((start, len(rngs)))
        return inner(case, sys_, times, rngs, n_terms, start, *args, **kwargs)

    monkeypatch.setattr(mcm, "_block_sums", record)
    return blocks


def test_block_size_is_honoured_and_does_not_change_the_result(case, model, monkeypatch):
    """The blocks integrated are those asked for; the progress callback counts samples up
    to all of them, in steps of one (a block's samples advance together)."""
    blocks = _block_recorder(monkeypatch)
    calls2, progress2 = _recorder()
    two = model.run_mcm(block_size=2, progress=progress2)
    assert blocks == [(0, 2), (2, 2), (4, 1)]
    blocks.clear()
    five = model.run_mcm(block_size=5)
    assert blocks == [(0, 5)]
    assert calls2 == [(k, 5) for k in range(1, 6)]
    _close(two, five, 1e-10)
    blocks.clear()
    top = vbipem.run_mcm(case, block_size=3)
    assert blocks == [(0, 3), (3, 2)]
    _close(top, five, 1e-10)


def test_nested_counts_equal_separate_runs(case, model):
    runs = model.run_mcm(nested=[3, 5], block_size=2)
    assert sorted(runs) == [3, 5]
    for n in (3, 5):
        assert runs[n].attrs["n_samples"] == n
        _close(runs[n], model.run_mcm(samples=n), 1e-9)
    # the first three samples are not the whole ensemble
    v = "bridge_lateral_acceleration"
    assert float(np.abs(runs[3][v] - runs[5][v]).max()) > 1e-3 * float(runs[5][v].max())
    top = vbipem.run_mcm(case, nested=[3, 5])
    _close(top[3], runs[3], 1e-9)


def test_peaks_per_sample_with_offset(model):
    plain = model.run_mcm()
    assert "wheel_lateral_force_sample_max" not in plain
    n_t, n_w = plain.sizes["time"], plain.sizes["wheelset"]
    peaks = model.run_mcm(peaks=True)
    shifted = model.run_mcm(
        peaks=True, peak_offset={"wheel_lateral_force": np.full((n_t, n_w), 1000.0)}
    )
    assert peaks["wheel_lateral_force_sample_max"].dims == ("sample", "wheelset")
    assert peaks.sizes["sample"] == 5
    for key in ("max", "min"):
        base = peaks[f"wheel_lateral_force_sample_{key}"].values
        np.testing.assert_allclose(
            shifted[f"wheel_lateral_force_sample_{key}"].values, base + 1000.0, rtol=0, atol=1e-6
        )
        other = f"bridge_lateral_acceleration_sample_{key}"
        np.testing.assert_allclose(shifted[other].values, peaks[other].values, rtol=1e-12)
    _close(peaks, plain, 1e-12)  # tracking the peaks leaves the moments alone


def test_contradicting_options_are_refused(case, model):
    with pytest.raises(ValueError, match="samples or nested"):
        model.run_mcm(samples=4, nested=[2, 4])
    with pytest.raises(ValueError, match="peaks=True"):
        vbipem.run_mcm(case, peak_offset={})
    with pytest.raises(ValueError, match="block_size"):
        model.run_mcm(block_size=0)
    with pytest.raises(ValueError, match="sample"):
        model.simulate_sample(sample=-1)


def test_one_sample_is_the_mcm_runs_sample(model):
    """The SD of two samples is |y0 − y1|/√2; the tracked peaks of each sample lie between the
    discrete maximum of its history and that plus 1/8 of its largest second difference."""
    ys = [model.simulate_sample(seed=11, sample=k) for k in (0, 1)]
    mc = model.run_mcm(samples=2, seed=11, peaks=True)
    assert ys[0]["wheel_lateral_force"].dims == ("time", "wheelset")
    assert list(ys[0]["span"].values) == list(mc["span"].values) == [1, 2]
    assert (ys[1].attrs["seed"], ys[1].attrs["sample"]) == (11, 1)
    for v in OUTPUTS:
        sd = np.abs(ys[0][v].values - ys[1][v].values) / np.sqrt(2.0)
        scale = float(mc[v].max())
        assert scale > 0
        np.testing.assert_allclose(sd, mc[v].values, rtol=0, atol=1e-7 * scale, err_msg=v)
        for k, y in enumerate(ys):
            h = y[v].values
            top = h.max(axis=0)
            bend = np.abs(np.diff(h, 2, axis=0)).max(axis=0) / 8.0
            peak = mc[f"{v}_sample_max"].values[k]
            assert np.all(peak >= top - 1e-9 * scale), v
            assert np.all(peak <= top + bend + 1e-9 * scale), v


def test_one_sample_seed_and_self_weight(case, model):
    """The weight's response is deterministic: the same is added to any sample."""
    base, other = model.simulate_sample(seed=11), model.simulate_sample(seed=12)
    w_base = model.simulate_sample(seed=11, self_weight=True)
    w_other = model.simulate_sample(seed=12, self_weight=True)
    assert w_base.attrs["self_weight"] == 1 and base.attrs["self_weight"] == 0
    for v in ("wheel_left_load", "bridge_vertical_displacement"):
        d_base = (w_base[v] - base[v]).values
        d_other = (w_other[v] - other[v]).values
        scale = float(np.abs(d_base).max())
        assert scale > 0
        np.testing.assert_allclose(d_other, d_base, rtol=0, atol=1e-9 * scale, err_msg=v)
        change = float(np.abs(base[v] - other[v]).max())
        assert change > 1e-3 * float(np.abs(base[v]).max()), v
    assert model.simulate_sample().attrs["seed"] == case.analysis.seed
    _close(vbipem.simulate_sample(case, seed=11), base, 1e-10)

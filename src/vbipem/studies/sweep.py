"""Parameter sweeps: one case per point, each written atomically as it finishes.

``vary`` specs: ``key=START:STOP:STEP`` (inclusive of STOP when it falls on the grid) or
``key=v1,v2,...`` (TOML literals). Several keys give the Cartesian product. Points run
in-process, in a local process pool, or on a Dask cluster (``scheduler``); the result of a
point does not depend on where it ran. ``resume`` skips points whose file exists.
"""

from __future__ import annotations

import contextlib
import csv
import io
import itertools
import json
import logging
import math
import os
import re
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vbipem.config import Case, parse_set_option
from vbipem.errors import CaseError
from vbipem.forked import share_cores
from vbipem.io import check_writable_dir, make_folders, remove_reservations
from vbipem.response.outputs import ON_BRIDGE_OUTPUTS, SD_VARIABLES, on_bridge_max_name
from vbipem.studies.backends import (
    SweepLock,
    close_dask,
    dask_client,
    holds_only_lock,
    run_dask,
    run_pool,
)

log = logging.getLogger(__name__)

#: the most points one sweep runs (the product of the ``--vary`` value counts): each point is
#: checked before any runs (a few ms each) and takes minutes, so a larger count is a typo
#: (a STEP too fine) more often than a plan; it is refused at once, before the points are
#: made
MAX_SWEEP_POINTS = 1000


@dataclass(frozen=True)
class Point:
    """One sweep point: its overrides and file name."""

    index: int
    overrides: dict[str, Any]

    @property
    def stem(self) -> str:
        """File stem from the point's values only (``speed_kmh=210``), not its index: a
        sweep over a finer list with ``--resume`` reuses the points a coarser one made."""
        parts = [f"{k.split('.')[-1]}={_fmt(v)}" for k, v in self.overrides.items()]
        return _safe_stem("_".join(parts))


_UNSAFE = re.compile(r"[^A-Za-z0-9._=+,-]")


def _safe_stem(text: str) -> str:
    return _UNSAFE.sub("-", text).lstrip(".") or "point"


def _fmt(v: Any) -> str:
    """A value as it appears in a point's file name: exact (shortest round-trip repr for
    floats, so two different values never share a name), lists joined by ``+``."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return str(int(v)) if v.is_integer() and abs(v) < 1e15 else repr(v)
    if isinstance(v, (list, tuple)):
        return "+".join(_fmt(x) for x in v) or "none"
    if isinstance(v, dict):
        return "+".join(f"{k}-{_fmt(x)}" for k, x in v.items()) or "none"
    return str(v)


def _literal(v: Any) -> str:
    """A value as a one-line TOML literal (the index's text column for non-numbers)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)  # a JSON string is a TOML basic string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_literal(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_literal(x)}" for k, x in v.items()) + "}"
    return json.dumps(str(v))


def parse_vary(spec: str) -> tuple[str, list[Any]]:
    """``key=START:STOP:STEP`` or ``key=v1,v2,...`` → (key, values)."""
    if "=" not in spec:
        raise CaseError(f"--vary {spec!r}: expected key=START:STOP:STEP or key=v1,v2,...", "vary")
    key, _, raw = spec.partition("=")
    key, raw = key.strip(), raw.strip()
    if raw.count(":") == 2 and "," not in raw:
        try:
            a, b, c = (float(p) for p in raw.split(":"))
        except ValueError:
            raise CaseError(f"--vary {spec!r}: START:STOP:STEP must be numbers", key) from None
        if c <= 0 or b < a:
            raise CaseError(f"--vary {spec!r}: need STEP > 0 and STOP >= START", key)
        n = math.floor((b - a) / c + 1e-9) + 1
        if n > MAX_SWEEP_POINTS:  # before the list is made: a huge range answers at once
            raise CaseError(
                f"--vary {spec!r}: {n} values, more than the {MAX_SWEEP_POINTS} points a "
                "sweep runs; take a coarser STEP or split the study into several sweeps",
                key,
            )
        vals: list[Any] = [a + i * c for i in range(n)]
        if all(float(v).is_integer() for v in (a, b, c)):
            vals = [round(v) for v in vals]
        return key, vals
    try:  # TOML literals separated by commas, lists and tables included
        out: list[Any] = tomllib.loads(f"v = [{raw}]")["v"]
    except tomllib.TOMLDecodeError:  # bare words: --vary track.irregularity.spectrum=FRA,x
        out = [parse_set_option(f"{key}={item}")[1] for item in raw.split(",")]
    if not out or any(isinstance(v, str) and not v for v in out):
        raise CaseError(f"--vary {spec!r}: no values", key)
    return key, out


def sweep_points(case: Case, vary: list[str]) -> list[Point]:
    """All points of the Cartesian product, each validated against the case; more than
    :data:`MAX_SWEEP_POINTS` are refused before any is made or checked."""
    if not vary:
        raise CaseError("--vary: give at least one key=START:STOP:STEP or key=v1,v2,...", "vary")
    specs = [parse_vary(v) for v in vary]
    keys = [k for k, _ in specs]
    if len(set(keys)) != len(keys):
        raise CaseError(f"--vary names a key twice: {keys}", "vary")
    sizes = [len(vals) for _, vals in specs]
    if math.prod(sizes) > MAX_SWEEP_POINTS:
        raise CaseError(
            f"--vary: {' x '.join(map(str, sizes))} = {math.prod(sizes)} points, more than "
            f"the {MAX_SWEEP_POINTS} a sweep runs; take fewer values or split the study into "
            "several sweeps",
            "vary",
        )
    points = []
    for i, combo in enumerate(itertools.product(*[vals for _, vals in specs])):
        over = dict(zip(keys, combo, strict=True))
        case.with_overrides(over)  # validate now: bad values fail before any work
        points.append(Point(i, over))
    seen: dict[str, Point] = {}
    for p in points:
        if p.stem in seen:
            raise CaseError(
                f"--vary: points {seen[p.stem].overrides} and {p.overrides} would share the "
                f"file name {p.stem!r}.nc; use values that differ in letters or digits",
                "vary",
            )
        seen[p.stem] = p
    return points


def resolve_for_sweep(case: Case, points: list[Point]) -> Case:
    """The case with its model-changing ``"auto"`` settings resolved once for every point
    (decisions.md D-65): ``analysis.residual_order = "auto"`` takes 1 or 2 residual vectors
    by the train's speed (D-50), so a speed sweep would change the model at 222.6 km/h and
    show the switch as a step in the wheel forces. Where the points resolve it differently,
    every point takes the highest order any point asks for (the sweep's extreme: its highest
    speed), written into the case each point runs and records (``case_toml``, and the
    result's ``residual_order`` attribute). Kept as it is where the sweep varies the key
    itself, where every point resolves it alike, or where a point cannot take the order (the
    modal rail)."""
    from vbipem.coupling.residual_coordinates import residual_order

    key = "analysis.residual_order"
    if case.analysis.residual_order != "auto" or any(key in p.overrides for p in points):
        return case
    orders = {residual_order(case.with_overrides(p.overrides)) for p in points}
    if len(orders) < 2:
        return case
    fixed = case.with_overrides({key: max(orders)})
    try:
        for p in points:
            fixed.with_overrides(p.overrides)
    except CaseError:  # a point on the modal rail: the order does not apply to it
        return case
    log.info(
        "sweep: %s = auto resolves to %s over the points; every point takes %d",
        key,
        " or ".join(str(o) for o in sorted(orders)),
        max(orders),
    )
    return fixed


def parse_scheduler(scheduler: str | None) -> tuple[str, int | str]:
    """``None``/``"inprocess"``, ``"pool:N"``, ``"local:N"`` or ``"tcp://HOST:PORT"`` →
    (kind, workers or address); anything else is a :class:`CaseError` naming ``scheduler``."""
    if scheduler is None or scheduler == "inprocess":
        return "inprocess", 1
    if scheduler.startswith("tcp://"):
        host, _, port = scheduler.removeprefix("tcp://").rpartition(":")
        if not host or not port.isdigit():
            raise CaseError(f"--scheduler {scheduler!r}: expected tcp://HOST:PORT", "scheduler")
        return "tcp", scheduler
    kind, sep, num = scheduler.partition(":")
    if kind in ("pool", "local"):
        if not sep:
            return kind, 2
        if num.isdigit() and 1 <= int(num) <= 256:
            return kind, int(num)
        raise CaseError(
            f"--scheduler {scheduler!r}: the worker count must be an integer 1 … 256", "scheduler"
        )
    raise CaseError(
        f"--scheduler {scheduler!r}: expected inprocess, pool:N, local:N or tcp://HOST:PORT",
        "scheduler",
    )


def _run_point(
    case_toml: str,
    overrides: dict[str, Any],
    path: str,
    progress: Callable[[int, int], None] | None = None,
    share: bool = False,
    overwrite: bool = False,
) -> str:
    """Worker: run one point and write it atomically (top-level, so it pickles).

    ``progress(done, total)`` over the point's time steps (in-process sweeps); ``share``: the
    process runs beside the sweep's other point workers, so ``analysis.workers = "auto"``
    means one process (:func:`vbipem.forked.share_cores`). The point's file is reserved
    (:class:`vbipem.io.Reservation`) before the point runs and replaced only where
    ``overwrite``; a full disk raises :class:`vbipem.errors.WriteError`."""
    from vbipem.config import case_from_dict
    from vbipem.io import Reservation
    from vbipem.solvers.drivers.case_runner import case_driver

    if share:
        share_cores()
    case = case_from_dict(tomllib.loads(case_toml)).with_overrides(overrides)
    with Reservation(path, overwrite=overwrite) as slot:
        ds = case_driver(case, progress=progress)
        ds.attrs["sweep_overrides"] = repr(overrides)
        slot.write(ds)
    return path


def case_differences(stored: Case, wanted: Case) -> list[str]:
    """Dotted keys whose values differ between two cases (``name`` and ``description``
    excluded: they do not change a result)."""
    return stored.differing_keys(wanted, ignore=("name", "description"))


def _stored_case(path: Path) -> Case | None:
    """The case a result file was computed with (its ``case_toml``), None if unreadable."""
    import xarray as xr

    from vbipem.config import case_from_dict

    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            text = ds.attrs.get("case_toml")
        return case_from_dict(tomllib.loads(str(text))) if text else None
    except (OSError, ValueError, CaseError, tomllib.TOMLDecodeError):
        return None


def check_resume(case: Case, points: list[Point], out: Path) -> list[Point]:
    """The points whose file in ``out`` was computed with a different case than the sweep
    would use now (or cannot be read), with the first difference logged."""
    bad = []
    for p in points:
        f = out / f"{p.stem}.nc"
        if not f.is_file():
            continue
        stored = _stored_case(f)
        diff = (
            ["(unreadable file)"]
            if stored is None
            else case_differences(stored, case.with_overrides(p.overrides))
        )
        if diff:
            log.warning("%s: computed with a different case (%s)", f.name, ", ".join(diff[:5]))
            bad.append(p)
    return bad


def run_sweep(
    case: Case,
    vary: list[str],
    out: str | os.PathLike[str],
    scheduler: str | None = None,
    resume: bool = False,
    workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    step_progress: Callable[[int, int], None] | None = None,
    overwrite: bool = False,
    recompute: bool = False,
) -> list[Path]:
    """Run every point; write ``out/<point>.nc`` and the index ``out/sweep.csv``.

    ``scheduler``: None (in-process), ``"pool:N"`` (local process pool), ``"local:N"``
    (a Dask LocalCluster with N workers) or ``"tcp://HOST:PORT"`` (a Dask scheduler).
    ``progress(done, total)`` is called over points, ``step_progress(done, total)`` over the
    time steps of the running point (in-process only: other backends report whole points).

    A folder that already holds results is refused unless ``resume`` (keep the points whose
    file was computed with the same case; a point computed with another case is refused
    unless ``recompute``, which recomputes it) or ``overwrite`` (recompute every point);
    ``resume`` and ``overwrite`` together are refused. The folder (``out``, a path or its
    text) is locked for the sweep: a second sweep into it is refused.
    """
    if resume and overwrite:
        raise CaseError(
            "resume and overwrite exclude each other: resume keeps the points already "
            "computed with the same case, overwrite recomputes every point",
            "resume",
        )
    out = Path(out)
    points = sweep_points(case, vary)
    case = resolve_for_sweep(case, points)  # one model across the sweep (D-65)
    kind, arg = parse_scheduler(scheduler)
    if workers is not None and kind == "pool" and scheduler == "pool":
        arg = workers
    check_writable_dir(out, overwrite=resume or overwrite)  # writable, and not used unasked
    # a Dask scheduler is reached (or a local cluster started) before the folder is made, so
    # that an unreachable one leaves nothing behind
    dask = dask_client(kind, arg) if kind in ("local", "tcp") else None
    try:
        created = make_folders(out)
        try:
            with SweepLock(out) as lock:
                try:
                    _sweep_locked(
                        case, points, out, kind, arg, dask, resume, overwrite, recompute,
                        progress, step_progress,
                    )  # fmt: skip
                except BaseException:
                    if created and holds_only_lock(out):  # nothing of this sweep's to keep
                        lock.remove()
                    raise
        except BaseException:
            for folder in reversed(created):
                with contextlib.suppress(OSError):  # not empty: kept
                    folder.rmdir()
            raise
    finally:
        if dask is not None:
            close_dask(*dask)
    return [out / f"{p.stem}.nc" for p in points]


def _sweep_locked(
    case: Case,
    points: list[Point],
    out: Path,
    kind: str,
    arg: int | str,
    dask: tuple[Any, Any] | None,
    resume: bool,
    overwrite: bool,
    recompute: bool,
    progress: Callable[[int, int], None] | None,
    step_progress: Callable[[int, int], None] | None,
) -> None:
    """The body of :func:`run_sweep`, in the locked folder ``out``."""
    for stale in out.glob(".*.part"):  # left by a killed run: never a result (locked)
        stale.unlink(missing_ok=True)
    remove_reservations(out)  # of point writers that no longer run
    redo: set[int] = set()
    if resume and not overwrite:
        mismatched = check_resume(case, points, out)
        if mismatched and not recompute:
            raise CaseError(
                f"--resume: {len(mismatched)} point file(s) in {str(out)!r} were computed "
                f"with a different case (first: {mismatched[0].stem}.nc; the log names the "
                "keys); pass --recompute to recompute them, or choose another --out",
                "resume",
            )
        redo = {p.index for p in mismatched}
        todo = [p for p in points if p.index in redo or not (out / f"{p.stem}.nc").is_file()]
    else:
        todo = list(points)
    toml = case.to_toml()
    done = len(points) - len(todo)
    log.info("sweep %s: %d points, %d to compute (%s)", out, len(points), len(todo), kind)
    if progress:
        progress(done, len(points))
    # a point's file is replaced only where asked: --overwrite, or --recompute of a point
    # computed with another case
    replace = {p.index for p in todo} if overwrite else redo
    calls = [
        (toml, p.overrides, str(out / f"{p.stem}.nc"), None, True, p.index in replace) for p in todo
    ]
    if kind == "inprocess":
        for p in todo:
            path = str(out / f"{p.stem}.nc")
            _run_point(toml, p.overrides, path, step_progress, False, p.index in replace)
            done += 1
            if progress:
                progress(done, len(points))
    elif kind == "pool":
        run_pool(int(arg), _run_point, calls, progress, done, len(points))
    else:
        assert dask is not None
        run_dask(dask[0], _run_point, calls, progress, done, len(points))
    write_index(points, out)


def _key_unit(key: str) -> str | None:
    """The UDUNITS-2 unit of a numeric case key (``vbipem case keys``), None for a label."""
    from vbipem.config.keys import unit_of

    try:
        unit = unit_of(key)
    except KeyError:
        return None
    return None if unit == "-" else unit


def write_index(points: list[Point], out: Path) -> Path:
    """``sweep.csv`` and ``sweep.nc``: per point, its values and the max over time of every
    SD per span/car/wheelset, and for cars and wheelsets also the max over the time each is
    on the bridge (``<name>_max_on_bridge``, NaN where an element is never on it)."""
    from vbipem.io import read_dataset, write_bytes, write_dataset

    rows = []
    maxima: dict[str, list[Any]] = {}
    done: list[Point] = []
    for p in points:
        f = out / f"{p.stem}.nc"
        if not f.is_file():
            continue
        ds = read_dataset(f)
        done.append(p)
        row: dict[str, Any] = {"point": p.index, "file": f.name}
        for k, val in p.overrides.items():
            plain = isinstance(val, (int, float, str)) and not isinstance(val, bool)
            row[k] = val if plain else _literal(val)
        for v in SD_VARIABLES:
            if v not in ds:
                continue
            # the deck output points' own dimension beside the sweep's points
            mx_da = ds[v].max("time")
            if "point" in mx_da.dims:
                mx_da = mx_da.rename({"point": "deck_point"})
            maxima.setdefault(v, []).append(mx_da)
            mx = ds[v].max("time").values
            for j, val in enumerate(np.atleast_1d(mx), start=1):
                row[f"{v}[{j}]"] = float(val)
        for v in ON_BRIDGE_OUTPUTS:
            name = on_bridge_max_name(v)
            if name not in ds:
                continue
            maxima.setdefault(name, []).append(ds[name])
            for j, val in enumerate(np.atleast_1d(ds[name].values), start=1):
                row[f"{name}[{j}]"] = float(val)
        rows.append(row)
    path = out / "sweep.csv"
    cols: list[str] = []
    for r in rows:
        cols += [c for c in r if c not in cols]
    table = io.StringIO(newline="")
    w = csv.DictWriter(table, fieldnames=cols)
    w.writeheader()
    w.writerows(rows)
    write_bytes(table.getvalue().encode(), path, overwrite=True)  # the folder is locked
    if done:
        import xarray as xr

        data = {v: xr.concat(das, dim="point") for v, das in maxima.items()}
        idx = xr.Dataset(data).assign_coords(point=[p.index for p in done])
        idx["point"].attrs.update(units="1", long_name="sweep point number")
        for key in done[0].overrides:
            vals = [p.overrides[key] for p in done]
            numeric = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in vals)
            attrs = {"long_name": f"case key {key}"}
            if numeric:
                unit = _key_unit(key)
                idx[key] = ("point", np.asarray(vals, dtype=float), attrs)
                if unit is not None:
                    idx[key].attrs["units"] = unit
            else:  # strings as they are; lists, tables and booleans as TOML literals
                text = [x if isinstance(x, str) else _literal(x) for x in vals]
                idx[key] = ("point", np.asarray(text, dtype=str), attrs)
        idx.attrs.update(
            title="vbipem sweep index: maxima of the standard deviations per point",
            Conventions="CF-1.8",
        )
        for v in maxima:
            if v.endswith("_max_on_bridge"):  # already a maximum, with its own attributes
                continue
            idx[v].attrs["statistic"] = "maximum over time of the standard deviation"
            if "long_name" in idx[v].attrs:
                idx[v].attrs["long_name"] = "maximum over time of the " + idx[v].attrs["long_name"]
        write_dataset(idx, out / "sweep.nc", overwrite=True)
    return path

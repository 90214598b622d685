"""Parameter sweeps: one case per point, each written atomically as it finishes.

``vary`` specs: ``key=START:STOP:STEP`` (inclusive of STOP when it falls on the grid) or
``key=v1,v2,...`` (TOML literals). Several keys give the Cartesian product. Points run
in-process, in a local process pool, or on a Dask cluster (``scheduler``); the result of a
point does not depend on where it ran. ``resume`` skips points whose file exists.
"""

from __future__ import annotations

import csv
import itertools
import json
import logging
import math
import os
import re
import tomllib
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vbipem.config import Case, parse_set_option
from vbipem.errors import CaseError
from vbipem.forked import share_cores, stop_pool, worker_init
from vbipem.io import check_writable_dir
from vbipem.response.outputs import ON_BRIDGE_OUTPUTS, SD_VARIABLES, on_bridge_max_name

log = logging.getLogger(__name__)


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
    """All points of the Cartesian product, each validated against the case."""
    if not vary:
        raise CaseError("--vary: give at least one key=START:STOP:STEP or key=v1,v2,...", "vary")
    specs = [parse_vary(v) for v in vary]
    keys = [k for k, _ in specs]
    if len(set(keys)) != len(keys):
        raise CaseError(f"--vary names a key twice: {keys}", "vary")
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
    from vbipem.coupling.residual import residual_order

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
) -> str:
    """Worker: run one point and write it atomically (top-level, so it pickles).

    ``progress(done, total)`` over the point's time steps (in-process sweeps); ``share``: the
    process runs beside the sweep's other point workers, so ``analysis.workers = "auto"``
    means one process (:func:`vbipem.forked.share_cores`)."""
    from vbipem.config import case_from_dict
    from vbipem.io import write_dataset
    from vbipem.solvers.run import run_case

    if share:
        share_cores()
    case = case_from_dict(tomllib.loads(case_toml)).with_overrides(overrides)
    ds = run_case(case, progress=progress)
    ds.attrs["sweep_overrides"] = repr(overrides)
    write_dataset(ds, path)
    return path


LOCK_NAME = ".sweep.lock"


class SweepLock:
    """An exclusive lock on a sweep folder (``flock`` on ``DIR/.sweep.lock``), held for the
    whole sweep; the kernel releases it when the process ends, however it ends."""

    def __init__(self, folder: Path) -> None:
        self.path = folder / LOCK_NAME
        self._fh: Any = None

    def __enter__(self) -> SweepLock:
        import os

        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX: no lock
            return self
        fh = self.path.open("a+")
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.seek(0)
            holder = fh.read().strip() or "another process"
            fh.close()
            raise CaseError(
                f"--out {str(self.path.parent)!r}: another sweep (pid {holder}) is writing to "
                "this folder; wait for it or choose another --out",
                "out",
            ) from None
        fh.seek(0)
        fh.truncate()
        fh.write(str(os.getpid()))
        fh.flush()
        self._fh = fh
        return self

    def __exit__(self, *exc: object) -> None:
        if self._fh is not None:
            self._fh.close()  # closing releases the flock
            self._fh = None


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
    out.mkdir(parents=True, exist_ok=True)
    with SweepLock(out):
        for stale in out.glob(".*.part"):  # left by a killed run: never a result (locked)
            stale.unlink()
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
        if kind == "inprocess":
            for p in todo:
                _run_point(toml, p.overrides, str(out / f"{p.stem}.nc"), step_progress)
                done += 1
                if progress:
                    progress(done, len(points))
        elif kind == "pool":
            _run_pool(int(arg), toml, todo, out, progress, done, len(points))
        else:
            _run_dask(kind, arg, toml, todo, out, progress, done, len(points))
        write_index(points, out)
    return [out / f"{p.stem}.nc" for p in points]


def _collect(
    finished: Iterable[Any], progress: Callable[[int, int], None] | None, done: int, total: int
) -> None:
    """Wait for the points' futures as they finish (re-raising a point's error), counting."""
    for f in finished:
        f.result()
        done += 1
        if progress:
            progress(done, total)


def _run_pool(
    n: int,
    toml: str,
    todo: list[Point],
    out: Path,
    progress: Callable[[int, int], None] | None,
    done: int,
    total: int,
) -> None:
    ex = ProcessPoolExecutor(max_workers=n, initializer=worker_init)
    try:
        futs = [
            ex.submit(_run_point, toml, p.overrides, str(out / f"{p.stem}.nc"), None, True)
            for p in todo
        ]
        _collect(as_completed(futs), progress, done, total)
    except BaseException:
        # interrupted or a point failed: stop the workers now instead of letting them finish
        # the queue (their half-written files are removed by the next sweep into the folder)
        stop_pool(ex)
        raise
    ex.shutdown(wait=True)


def _run_dask(
    kind: str,
    arg: int | str,
    toml: str,
    todo: list[Point],
    out: Path,
    progress: Callable[[int, int], None] | None,
    done: int,
    total: int,
) -> None:
    try:
        from dask.distributed import Client, LocalCluster
        from dask.distributed import as_completed as d_completed
    except ImportError:
        raise CaseError(
            "--scheduler needs dask.distributed: pip install 'vbipem[distributed]'", "scheduler"
        ) from None
    quiet = logging.getLogger("vbipem").getEffectiveLevel() > logging.INFO
    if quiet:  # Dask's own logging config (INFO) is applied at import: lower it again
        for name in list(logging.root.manager.loggerDict):
            if name.split(".")[0] in ("distributed", "dask", "tornado", "bokeh"):
                logging.getLogger(name).setLevel(logging.WARNING)
    if kind == "local":
        cluster = LocalCluster(
            n_workers=int(arg),
            threads_per_worker=1,
            processes=True,
            silence_logs=logging.WARNING if quiet else logging.INFO,
            dashboard_address=None,
        )
        client = Client(cluster)
    else:
        cluster = None
        client = Client(str(arg))
    futs: list[Any] = []
    try:
        futs = [
            client.submit(
                _run_point, toml, p.overrides, str(out / f"{p.stem}.nc"), None, True, pure=False
            )
            for p in todo
        ]
        _collect(d_completed(futs), progress, done, total)
    except BaseException:
        client.cancel(futs)
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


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
    from vbipem.io import read_dataset, write_dataset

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
            maxima.setdefault(v, []).append(ds[v].max("time"))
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
    tmp = path.with_suffix(".csv.part")
    cols: list[str] = []
    for r in rows:
        cols += [c for c in r if c not in cols]
    with tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
    tmp.replace(path)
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
        write_dataset(idx, out / "sweep.nc")
    return path

"""One case's PEM columns on a Dask cluster (``analysis.scheduler = "dask:ADDRESS"``).

The columns (frequencies × sources) are independent right-hand sides of one per-step
operator, so a run's group sums are the sums of those of any split of its columns (exactly,
up to round-off). :func:`accumulate_dask` deals them round-robin into one block per worker
thread of the cluster, as :func:`vbipem.solvers.columns.accumulate.accumulate_split` deals them to
forked workers, ships the built coupled system to every worker once (its sparse LU cache
left behind), and runs :func:`vbipem.solvers.columns.accumulate.accumulate_groups` on each block:
each worker computes every step's operator itself (no memory is shared across machines;
docs/decisions.md D-267 measures that against rebuilding the system per worker). The parts
are summed here as they arrive; a block whose worker dies is run again once (Dask's task
retry), and a run that still fails raises, so that no partial result is ever returned.

``ADDRESS`` is a Dask scheduler's address (``tcp://HOST:PORT``, or any address
``distributed.Client`` takes), or ``local:N`` for a cluster of N single-thread worker
processes on this machine. A scheduler that does not answer within
:data:`CONNECT_TIMEOUT_S` seconds is a :class:`~vbipem.errors.CaseError` naming
``analysis.scheduler``.
"""

from __future__ import annotations

import copy
import logging
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from vbipem.coupling.system import CoupledSystem
from vbipem.errors import CaseError

log = logging.getLogger(__name__)

#: seconds to wait for a Dask scheduler to answer
CONNECT_TIMEOUT_S = 5
#: times a block is run again after its worker died or it failed
BLOCK_RETRIES = 1
#: the clients opened in this process, by address (one per scheduler, reused by the runs)
_CLIENTS: dict[str, Any] = {}


def parse_address(scheduler: str) -> str:
    """The Dask address of an ``analysis.scheduler`` value ``"dask:ADDRESS"``."""
    kind, sep, address = scheduler.partition(":")
    if kind != "dask" or not sep or not address:
        raise CaseError(
            f"analysis.scheduler = {scheduler!r}: expected dask:ADDRESS (dask:tcp://HOST:PORT "
            "or dask:local:N)",
            key="analysis.scheduler",
        )
    return address


def connect(scheduler: str) -> Any:
    """A Dask client for ``analysis.scheduler`` (``"dask:ADDRESS"``), reused within the
    process; a scheduler that does not answer within :data:`CONNECT_TIMEOUT_S` s, a local
    cluster that does not start or a missing dask.distributed is a :class:`CaseError`."""
    address = parse_address(scheduler)
    client = _CLIENTS.get(address)
    if client is not None and client.status == "running":
        return client
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise CaseError(
            "analysis.scheduler needs dask.distributed: pip install 'vbipem[distributed]'",
            key="analysis.scheduler",
        ) from None
    _quiet_dask()
    if not _CLIENTS:
        import atexit

        atexit.register(close_all)  # before distributed's own exit handlers (LIFO)
    if address.startswith("local:"):
        n = address.removeprefix("local:")
        if not n.isdigit() or not 1 <= int(n) <= 256:
            raise CaseError(
                f"analysis.scheduler = {scheduler!r}: local:N takes a worker count 1 … 256",
                key="analysis.scheduler",
            )
        try:
            cluster = LocalCluster(
                n_workers=int(n),
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.WARNING,
            )
        except (OSError, TimeoutError, RuntimeError) as exc:
            raise CaseError(
                f"analysis.scheduler = {scheduler!r}: the local Dask cluster did not start "
                f"({type(exc).__name__}: {exc})",
                key="analysis.scheduler",
            ) from None
        client = Client(cluster)
    else:
        try:
            client = Client(address, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as exc:
            log.debug("connecting to %s: %s", address, exc)
            raise CaseError(
                f"analysis.scheduler = {scheduler!r}: cannot reach the Dask scheduler (no "
                f"answer within {CONNECT_TIMEOUT_S} s)",
                key="analysis.scheduler",
            ) from None
    _CLIENTS[address] = client
    return client


def _quiet_dask() -> None:
    """Dask applies its own logging configuration (INFO) at import: keep its loggers at
    WARNING unless vbipem's own level shows INFO."""
    if logging.getLogger("vbipem").getEffectiveLevel() > logging.INFO:
        for name in list(logging.root.manager.loggerDict):
            if name.split(".")[0] in ("distributed", "dask", "tornado", "bokeh"):
                logging.getLogger(name).setLevel(logging.WARNING)


def close_all() -> None:
    """Close the clients (and the local clusters) this process opened; the shipped systems
    are released first, so that no worker leaves holding the only copy of live data."""
    for _, _, fut in _SHIPPED:
        fut.release()
    _SHIPPED.clear()
    for address, client in list(_CLIENTS.items()):
        cluster = client.cluster
        client.close()
        if cluster is not None:
            cluster.close()
        del _CLIENTS[address]


def worker_threads(client: Any) -> int:
    """The cluster's worker threads now (at least 1)."""
    info = client.scheduler_info()
    return max(1, sum(int(w.get("nthreads", 1)) for w in info.get("workers", {}).values()))


def shippable(system: CoupledSystem) -> CoupledSystem:
    """A shallow copy of the system that pickles: the structure without its cache (the
    sparse LU of K, which a worker forms again if it needs it)."""
    out = copy.copy(system)
    out.structure = system.structure.without_factorisation()
    return out


#: the system last shipped to each client: (client, a weak reference to the system, its
#: future), so that the passes of n_frequencies = "auto" ship it once
_SHIPPED: list[tuple[Any, Any, Any]] = []


def _shipped(client: Any, system: CoupledSystem) -> Any:
    """The future of ``system`` on every worker of ``client``: scattered once per system
    (broadcast), reused while the same system object runs."""
    import weakref

    for c, ref, fut in _SHIPPED:
        if c is client and ref() is system and fut.status == "finished":
            return fut
    [fut] = client.scatter([shippable(system)], broadcast=True, hash=False)
    _SHIPPED[:] = [(client, weakref.ref(system), fut)]
    return fut


def _block(
    accumulate: Callable[..., tuple[Any, Any]],
    system: Any,
    blocks: list[Any],
    groups: list[Any],
    sw: Any,
    times: Any,
    n_out: int,
    dtype: Any,
) -> tuple[Any, Any, float]:
    """One block on a worker: its group sums, its mean (or None) and its wall time, s."""
    t0 = time.perf_counter()
    acc, mean = accumulate(system, blocks, groups, sw, times, n_out, None, dtype)
    return acc, mean, time.perf_counter() - t0


def split_columns(
    blocks: list[Any], groups: list[Any], parts: int
) -> tuple[list[list[Any]], list[list[Any]]]:
    """The columns dealt round-robin into ``parts`` lists of blocks and their group rows
    (every part gets every source and frequency range); empty parts are dropped."""
    parts_b: list[list[Any]] = [[] for _ in range(parts)]
    parts_g: list[list[Any]] = [[] for _ in range(parts)]
    for b, g in zip(blocks, groups, strict=True):
        for j in range(parts):
            idx = np.arange(j, b.m, parts)
            if idx.size:
                parts_b[j].append(b.subset(idx))
                parts_g[j].append(g[idx])
    keep = [j for j in range(parts) if parts_b[j]]
    return [parts_b[j] for j in keep], [parts_g[j] for j in keep]


def reach_cluster(case: Any) -> None:
    """Connect to the case's scheduler now if it has one (a bad address fails in seconds,
    before the model is built)."""
    if case.analysis.scheduler is not None:
        connect(case.analysis.scheduler)


def accumulate_dask(
    accumulate: Callable[..., tuple[Any, Any]],
    sys_: CoupledSystem,
    blocks: list[Any],
    groups: list[Any],
    sw: Any,
    times: Any,
    n_out: int,
    progress: Callable[[int, int], None] | None,
    dtype: Any = np.float64,
) -> tuple[Any, Any]:
    """``accumulate`` (:func:`vbipem.solvers.columns.accumulate.accumulate_groups`) with the
    columns split over the worker threads of the case's Dask cluster (module docstring)."""
    from distributed import as_completed

    client = connect(str(sys_.case.analysis.scheduler))
    n_blocks = min(worker_threads(client), sum(b.m for b in blocks))
    parts_b, parts_g = split_columns(blocks, groups, n_blocks)
    t0 = time.perf_counter()
    shipped = _shipped(client, sys_)
    t_ship = time.perf_counter() - t0
    log.info(
        "Dask: %d column blocks of %d columns on %s (system shipped in %.1f s)",
        len(parts_b),
        sum(b.m for b in blocks),
        client.scheduler.address,
        t_ship,
    )
    futures = [
        client.submit(
            _block,
            accumulate,
            shipped,
            pb,
            pg,
            sw if j == 0 else None,
            times,
            n_out,
            dtype,
            pure=False,
            retries=BLOCK_RETRIES,
        )
        for j, (pb, pg) in enumerate(zip(parts_b, parts_g, strict=True))
    ]
    acc: Any = None
    mean: Any = None
    total = times.size - 1
    done = 0
    try:
        for fut in as_completed(futures):
            part, m, wall = fut.result()
            acc = part if acc is None else acc + part
            mean = m if m is not None else mean
            done += 1
            log.info("Dask: block %d/%d done (%.1f s on its worker)", done, len(futures), wall)
            if progress is not None:
                progress(total * done // len(futures), total)
    except BaseException:
        client.cancel(futures)
        raise
    return acc, mean

"""The trapezoidal step's two routes (vbipem.solvers.integration.factored, decisions.md
D-243 – D-247): time per step of the dense operator (T formed and multiplied into the
columns) and of the factored one (T's pieces applied to the columns), alternated in one run.

    python benchmarks/bench_factored.py [--spans 10 30 100] [--columns 800] [--reps 3]
        [--real 10] [--paper] [--paper-rounds 3] [--json benchmarks/out/factored.json]

Synthetic operators of the sizes of the preset's viaducts (every mode below 124 Hz:
250, 759 and 2,542 modes on 10, 30 and 100 spans; the two-car and the six-car train: 30 or
90 vehicle DOFs, 24 or 72 contact rows and as many residual coordinates), without the
structure's build: random blocks of those shapes, with P dense (``fullP``: the fastener
dashpots and Rayleigh damping on the bridge alone couple every mode) and with P diagonal
(``diagP``: modal damping).
Each route's step is timed with what it does and the other does not: on the residual rail
(the default) the dense route's A, its inverse, T and T R, the factored route's Woodbury
and Schur pieces and their application; on the modal rail, where both share the Woodbury
pieces, the dense route's T and T R against the factored application. The two routes'
results are compared (they are one linear solve), the best of ``--reps`` steps of each is
reported with the ratio dense / factored, and the exponent of the per-step time in the span
count is fitted over the spans given.

``--real 10`` builds the ten-span system of benchmarks/bench_viaduct.py's case (two cars,
both sources, 100 frequencies per source, the residual rail) and times a 0.1 s window on
each route, alternated. ``--paper`` also measures the paper case reduced to four spans and two cars
(benchmarks/bench_stepper.py's case, a 0.4 s window) on both rails with each route forced,
one subprocess each, the cost per step from the progress ticks.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import scipy.linalg as sla
from _report import report

HERE = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(HERE / "src"))

from vbipem.solvers.integration import factored as fac  # noqa: E402

#: modes below 124 Hz on the preset's viaducts (docs/long-viaducts.md)
MODES = {10: 250, 30: 759, 100: 2542}
#: (vehicle DOFs, wheelsets) of the two-car and the six-car train
TRAINS = {"two-car": (30, 8), "six-car": (90, 24)}


def _output_rows(spans: int) -> int:
    """The engine's output rows on ``spans`` spans: deck y, z and the relative rows."""
    from vbipem.response.relative import relative_row_count

    return 2 * (spans + 1) + relative_row_count(spans)


def _residual(
    nq: int, nv: int, r: int, no: int, m: int, rng: Any, diagonal: bool
) -> tuple[Any, Any]:
    """The residual rail's step both ways: (dense, factored), each a function of nothing
    that returns [y; F_c; O y_q]; ``diagonal``: C_q diagonal (modal damping), P too."""
    nz = r
    ne, n = nv + nz, nq + nv + nz
    d = rng.uniform(1e3, 1e6, nq)
    C = 0.0 if diagonal else 1e-3 * rng.standard_normal((nq, nq))
    A0 = np.diag(d) + C + np.transpose(C)
    P = np.linalg.inv(A0)
    ps = fac.ModeSolve.of(A0, 0.5 * (P + P.T))
    Wq, Bq = rng.standard_normal((r, nq)), 1e2 * rng.standard_normal((r, nq))
    Awv = rng.standard_normal((r, nv))
    A_ee = rng.standard_normal((ne, ne)) + 1e4 * np.eye(ne)
    A_eq = rng.standard_normal((ne, nq))
    A_qe = np.hstack([Wq.T @ Awv, rng.standard_normal((nq, nz))])
    Ws = np.hstack([np.eye(r, nz), Wq])
    Bhat = rng.standard_normal((r, n))
    O = rng.standard_normal((no, nq))
    R = rng.standard_normal((n + r, m))

    def dense() -> Any:
        A = np.empty((n, n))
        A[:ne, :ne], A[:ne, ne:], A[ne:, :ne] = A_ee, A_eq, A_qe
        A[ne:, ne:] = A0 + Wq.T @ Bq
        Ainv = sla.inv(A, overwrite_a=True, check_finite=False)
        AW = Ainv[:, nv:] @ Ws.T
        T = np.empty((n + r + no, n + r))
        T[:n, :n], T[:n, n:] = Ainv, -AW
        T[n : n + r, :n] = Bhat @ Ainv
        T[n : n + r, n:] = -(Bhat @ AW)
        T[n : n + r, n:][np.diag_indices(r)] += 1.0
        T[n + r :, :n] = O @ Ainv[ne:]
        T[n + r :, n:] = -(O @ AW[ne:])
        return T @ R

    def factored() -> Any:
        pieces = fac.residual_pieces(ps, (A_ee, A_eq, A_qe), Wq, Bq, Awv)
        f = SimpleNamespace(Aeq=A_eq, Bhat=Bhat, Ws=Ws, **pieces)
        return fac.apply_residual(f, ps, O, R, nz, outputs=True)

    return dense, factored


def _modal(nq: int, nv: int, r: int, no: int, m: int, rng: Any, diagonal: bool) -> tuple[Any, Any]:
    """The modal rail's step both ways from the same Woodbury pieces (dense: T of
    ``modal_trapezoid._assemble_operator`` and T R; factored: ``factored.apply_modal``)."""
    n = nq + nv
    C = 0.0 if diagonal else 1e-3 * rng.standard_normal((nq, nq))
    A0 = np.diag(rng.uniform(1e3, 1e6, nq)) + C + np.transpose(C)
    P = np.linalg.inv(A0)
    ps = fac.ModeSolve.of(A0, 0.5 * (P + P.T))
    f = SimpleNamespace(
        Q=rng.standard_normal((r, n + r)),
        S_inv=rng.standard_normal((nv, nv)),
        SY=rng.standard_normal((nv, nq)),
        V=rng.standard_normal((nv, r)),
        Uc=rng.standard_normal((nq, r)),
        ci=rng.standard_normal((r, r)),
    )
    O = rng.standard_normal((no, nq))
    OP = O @ P
    R = rng.standard_normal((n + r, m))

    def dense() -> Any:
        T = np.empty((n + r + no, n + r))
        T[:nv, :nv], T[:nv, nv:n], T[:nv, n:] = f.S_inv, -f.SY, f.V
        np.matmul(-f.Uc, f.Q, out=T[nv:n])
        T[nv:n, nv:n] += P
        np.matmul(f.ci, f.Q, out=T[n : n + r])
        np.matmul(-(O @ f.Uc), f.Q, out=T[n + r :])
        T[n + r :, nv:n] += OP
        return T @ R

    def factored() -> Any:
        out = np.empty((n + r + no, m))
        fac.apply_modal(f, ps, O, R, out, nv, outputs=True)
        return out

    return dense, factored


def _alternate(routes: tuple[Any, Any], reps: int) -> tuple[float, float, float]:
    """Best time of each route over ``reps`` alternated steps, and their results' largest
    difference relative to the dense one's largest value."""
    best = [np.inf, np.inf]
    out: list[Any] = [None, None]
    for _ in range(reps):
        for i, fn in enumerate(routes):
            t0 = time.perf_counter()
            out[i] = fn()
            best[i] = min(best[i], time.perf_counter() - t0)
    diff = float(np.abs(out[0] - out[1]).max() / np.abs(out[0]).max())
    return best[0], best[1], diff


PAPER_CHILD = r"""
import json, sys, time, warnings
warnings.simplefilter("ignore")
from vbipem import api
from vbipem.config import load_case
from vbipem.solvers.integration import factored as fac
over, route = json.loads(sys.argv[1]), json.loads(sys.argv[2])
fac.FACTORED = route
taken = []
for name in ("apply_modal", "apply_residual"):
    def spy(*a, _f=getattr(fac, name), **k):
        taken.append(True)
        return _f(*a, **k)
    setattr(fac, name, spy)
ticks = []
api.run_pem(load_case("paper").with_overrides(over),
            progress=lambda k, total: ticks.append((time.perf_counter(), k)))
(ta, ka), (tb, kb) = ticks[0], ticks[-1]
print(json.dumps({"per_step_s": (tb - ta) / max(kb - ka, 1), "steps": kb, "factored": bool(taken)}))
"""


def _paper(rounds: int) -> dict[str, Any]:
    """The paper-like case's cost per step on both rails and routes, alternated."""
    from bench_stepper import CASE, RAILS

    env = dict(os.environ, PYTHONPATH=str(HERE / "src"), MPLBACKEND="Agg")
    for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        env[v] = "1"
    best: dict[str, Any] = {}
    for k in range(rounds):
        for rail in RAILS:
            over = {**CASE, "analysis.rail_model": rail, "analysis.t_end_s": 0.4}
            routes = [("dense", False), ("factored", True), *([("chosen", None)] if k == 0 else [])]
            for name, route in routes:
                args = [sys.executable, "-c", PAPER_CHILD, json.dumps(over), json.dumps(route)]
                run = subprocess.run(args, env=env, check=True, capture_output=True, text=True)
                got = json.loads(run.stdout.strip().splitlines()[-1])
                if route is None:  # the route the rule takes by itself
                    best[f"paper_{rail}_chosen"] = "factored" if got["factored"] else "dense"
                    continue
                key = f"paper_{rail}_{name}_ms"
                best[key] = min(best.get(key, np.inf), 1e3 * got["per_step_s"])
                print(f"paper {rail:8s} {name:8s} {1e3 * got['per_step_s']:.2f} ms/step")
    for rail in RAILS:
        best[f"paper_{rail}_ratio"] = (
            best[f"paper_{rail}_dense_ms"] / best[f"paper_{rail}_factored_ms"]
        )
    return best


#: benchmarks/bench_viaduct.py's case with a short window (overrides of the "paper" preset)
REAL = {
    "train.cars": ["motor", "trailer"],
    "analysis.sources": ["seismic", "track"],
    "seismic.v_app_m_s": 500.0,
    "analysis.t_end_s": 0.1,
    "analysis.run_in_s": 0.0,
    "analysis.n_frequencies": 100,
    "analysis.workers": 1,
}


def _real(spans: int, rounds: int) -> dict[str, Any]:
    """The per-step cost of a real system of ``spans`` spans (built once, the residual
    rail), each route forced in turn, ``rounds`` alternated runs, from the progress ticks."""
    import warnings

    from vbipem import api
    from vbipem.config import load_case

    warnings.simplefilter("ignore")
    case = load_case("paper").with_overrides({**REAL, "bridge.n_spans": spans})
    t0 = time.perf_counter()
    model = api.build_model(case, progress=False)
    out: dict[str, Any] = {f"real_{spans}_build_s": time.perf_counter() - t0}
    for _ in range(rounds):
        for name, route in (("dense", False), ("factored", True)):
            fac.FACTORED = route
            ticks: list[tuple[float, int]] = []
            model.run_pem(progress=lambda k, total, t=ticks: t.append((time.perf_counter(), k)))
            (ta, ka), (tb, kb) = ticks[0], ticks[-1]
            ms = 1e3 * (tb - ta) / max(kb - ka, 1)
            key = f"real_{spans}_{name}_ms"
            out[key] = min(out.get(key, np.inf), ms)
            print(f"real {spans} spans {name:8s} {ms:.1f} ms/step ({kb} steps)")
    fac.FACTORED = None
    out[f"real_{spans}_ratio"] = out[f"real_{spans}_dense_ms"] / out[f"real_{spans}_factored_ms"]
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spans", type=int, nargs="*", default=[10, 30, 100])
    ap.add_argument("--columns", type=int, default=800, help="real columns of the step")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--paper", action="store_true")
    ap.add_argument("--paper-rounds", type=int, default=3)
    ap.add_argument("--real", type=int, nargs="*", default=[], help="span counts, built")
    ap.add_argument("--json", default="benchmarks/out/factored.json")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    res: dict[str, Any] = {"columns": args.columns, "load_before": os.getloadavg()[0]}
    cases = [(a, b, c) for a in ("residual", "modal") for b in TRAINS for c in ("fullP", "diagP")]
    for rail, train, pk in cases:
        build = _residual if rail == "residual" else _modal
        nv, nws = TRAINS[train]
        per: dict[str, list[float]] = {"dense": [], "factored": []}
        for spans in args.spans:
            nq, r, no = MODES[spans], 3 * nws, _output_rows(spans)
            routes = build(nq, nv, r, no, args.columns, rng, pk == "diagP")
            td, tf, diff = _alternate(routes, args.reps if spans < 100 else 2)
            per["dense"].append(td)
            per["factored"].append(tf)
            key = f"{rail}_{train}_{pk}_{spans}"
            res[f"{key}_dense_ms"], res[f"{key}_factored_ms"] = 1e3 * td, 1e3 * tf
            res[f"{key}_ratio"], res[f"{key}_difference"] = td / tf, diff
            print(f"{key}: dense {1e3 * td:.1f} ms, factored {1e3 * tf:.1f} ms, {td / tf:.2f}")
        if len(args.spans) > 1:
            x = np.log(np.asarray(args.spans, dtype=float))
            for name, ts in per.items():
                slope = float(np.polyfit(x, np.log(ts), 1)[0])
                res[f"{rail}_{train}_{pk}_{name}_exponent"] = slope
    for spans in args.real:
        res.update(_real(spans, args.paper_rounds))
    if args.paper:
        res.update(_paper(args.paper_rounds))
    res["load_after"] = os.getloadavg()[0]
    report(res, args.json, width=36)


if __name__ == "__main__":
    main()

"""Two parts of the residual rail's per-step operator, each timed against its alternative,
alternating on the same matrices (so that both forms share the machine's load).

    python benchmarks/bench_operator.py [--case paper] [--times 40] [--rounds 3]
                                        [--json benchmarks/out/operator.json]

- the inverse of A = K + c1 C + c2 M (``solvers/integration/residual_trapezoid.py``):
  ``scipy.linalg.inv`` (LAPACK getrf + getri) against ``numpy.linalg.inv`` (a solve of A X = I);
- the residual matrices (``coupling.residual_coordinates.residual_matrices``) with the band's pair
  blocks as batched matrix products (``ResidualBand.pair_blocks``) against a three-operand einsum;
- A itself, assembled directly (``coupling.residual_coordinates.OperatorMatrix``: one contact
  product) against K + c1 C + c2 M from ``CoupledSystem.matrices_at`` (both build the step's
  structure blocks and contact rows).

One BLAS thread (as the engine). Prints medians and minima (ms) and the largest relative
difference of the two forms' results.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np
import scipy.linalg as sla
from _report import report
from threadpoolctl import threadpool_limits

import vbipem
from vbipem.coupling.residual_coordinates import OperatorMatrix, residual_matrices
from vbipem.solvers.columns.engine import time_grid
from vbipem.structure.residual_band import ResidualBand


def einsum_pair_blocks(
    self: ResidualBand,
    dofs: Any,
    coef: Any,
    pairs: Any,
    bands: Any = None,
    coef_right: Any = None,
) -> list[Any]:
    """:meth:`ResidualBand.pair_blocks` with its product as a three-operand einsum."""
    left, right, values = self.pair_values(dofs, coef, pairs, bands, coef_right)
    return [np.einsum("pra,pab,psb->prs", left, vals, right) for vals in values]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--case", default="paper")
    ap.add_argument("--times", type=int, default=40)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", default="benchmarks/out/operator.json")
    args = ap.parse_args(argv)
    case = vbipem.load_case(args.case)
    system = vbipem.build_model(case).system
    if system.residual is None:
        raise SystemExit("the case has no residual rail (track.rail_model = 'residual')")
    dt = case.analysis.dt_s
    c1, c2 = 2.0 / dt, 4.0 / dt**2
    grid = time_grid(system)
    times = np.linspace(grid[0], grid[-1], args.times + 2)[1:-1]
    matmul_form = ResidualBand.pair_blocks
    ms: dict[str, list[float]] = {k: [] for k in ("numpy.linalg.inv", "scipy.linalg.inv")}
    ms.update({"residual matrices, einsum": [], "residual matrices, matmul": []})
    ms.update({"A from matrices_at": [], "A assembled directly": []})
    worst = {"inverse": 0.0, "residual matrices": 0.0, "A": 0.0}
    direct = OperatorMatrix(system, c1, c2)

    def timed(key: str, f: Any) -> Any:
        t0 = time.perf_counter()
        out = f()
        ms[key].append(1e3 * (time.perf_counter() - t0))
        return out

    def rel(a: Any, b: Any) -> float:
        return float(np.abs(a - b).max() / max(float(np.abs(a).max()), 1e-300))

    with threadpool_limits(limits=1, user_api="blas"):
        for _ in range(args.rounds):
            for t in times:
                M, C, K, _ = system.matrices_at(float(t))
                A = K + c1 * C + c2 * M
                x1 = timed("numpy.linalg.inv", lambda A=A: np.linalg.inv(A))
                x2 = timed(
                    "scipy.linalg.inv",
                    lambda A=A: sla.inv(A.copy(), overwrite_a=True, check_finite=False),
                )
                worst["inverse"] = max(worst["inverse"], rel(x1, x2))
                W, Wd, _ = system.contact_rows(float(t), system.modes.phi)
                try:
                    ResidualBand.pair_blocks = einsum_pair_blocks  # type: ignore[method-assign]
                    r1 = timed(
                        "residual matrices, einsum",
                        lambda t=t, W=W, Wd=Wd: residual_matrices(system, float(t), W, Wd),
                    )
                finally:
                    ResidualBand.pair_blocks = matmul_form  # type: ignore[method-assign]
                r2 = timed(
                    "residual matrices, matmul",
                    lambda t=t, W=W, Wd=Wd: residual_matrices(system, float(t), W, Wd),
                )
                worst["residual matrices"] = max(
                    worst["residual matrices"], *(rel(a, b) for a, b in zip(r1, r2, strict=True))
                )

                def summed(t: float = float(t)) -> Any:
                    M, C, K, _ = system.matrices_at(t)
                    return K + c1 * C + c2 * M

                a1 = timed("A from matrices_at", summed)
                a2 = timed("A assembled directly", lambda t=t: direct(float(t))[0])
                worst["A"] = max(worst["A"], rel(a1, a2))
    res: dict[str, Any] = {"case": case.name, "operator size": int(system.n)}
    for k, v in ms.items():
        res[f"{k}: median ms"] = float(np.median(v))
        res[f"{k}: min ms"] = float(np.min(v))
    for k, v in worst.items():
        res[f"{k}: largest relative difference"] = v
    report(res, args.json, width=44)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

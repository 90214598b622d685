"""Benchmark and modal-convergence study of the paper's track–bridge structure.

Run from the repository root::

    python benchmarks/bench_structure.py [--max-modes 2000] [--out FILE.json] [--compare-solvers]

Prints Markdown tables (copied into docs/validation.md, "Structure") and writes them as JSON:

1. timings: assembly of the paper structure, extraction of 500 modes (spectrum-sliced
   shift-invert ARPACK), R (Eq. 36), residual flexibility, one rail interpolation call;
2. static rail deflection under a wheel against the number of retained modes, modal only
   (N Φ Ω⁻² Φᵀ Nᵀ P) and with the residual-flexibility correction, reference N K⁻¹ Nᵀ P;
3. driving-point receptance of the rail under a wheel, |H(ω)|, against the number of modes,
   with and without the static correction, reference the full FE model (K − ω²M)⁻¹;
4. mesh convergence of the lowest structure frequencies (elements per span).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse.linalg as spla

# times the structure internals by design, not the public API
from vbipem.config import load_case
from vbipem.structure import (
    build_structure,
    energy_shares,
    modal_basis,
    quasi_static_influence,
    residual_flexibility,
    residual_mass_flexibility,
)
from vbipem.structure.eigen import one_blas_thread as _one_blas_thread
from vbipem.structure.report import CHARACTERS

log = logging.getLogger("bench_structure")

P_WHEEL = 70.0e3  # N, roughly a static wheel load of the paper's motor car


def _timed(fn: Any, repeat: int = 1) -> tuple[Any, float]:
    best = np.inf
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, float(best)


def _table(header: list[str], rows: list[list[Any]]) -> str:
    def fmt(v: Any) -> str:
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(v) for v in r) + " |" for r in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-modes", type=int, default=2000)
    ap.add_argument("--out", default="benchmarks/results/bench_structure.json")
    ap.add_argument(
        "--compare-solvers",
        action="store_true",
        help="also time dense and single-shift ARPACK for 500 modes (slow: minutes)",
    )
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    logging.getLogger("vbipem").setLevel(logging.WARNING)
    case = load_case("paper")
    res: dict[str, Any] = {
        "command": "python benchmarks/bench_structure.py " + " ".join(argv or sys.argv[1:]),
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, python "
        f"{platform.python_version()}",
    }

    # ---- 1. timings ----------------------------------------------------------------------
    build_structure(case)  # warm imports
    st, t_build = _timed(lambda: build_structure(case), repeat=3)
    modes500, t_modes = _timed(lambda: modal_basis(st, 500))
    _, t_r = _timed(lambda: quasi_static_influence(st))
    xw = np.linspace(0.0, 200.0, 48)
    _, t_rf = _timed(lambda: residual_flexibility(st, modes500, xw))
    x24 = np.linspace(-100.0, 200.0, 24)
    _, t_it = _timed(lambda: [st.rail_interpolation(x24) for _ in range(1000)])
    timings = {
        "n_free": st.n_free,
        "n_rail_dofs": int(st.rail_dofs.size),
        "n_bridge_dofs": int(st.bridge_dofs.size),
        "rail_length_m": float(st.rail_x[-1] - st.rail_x[0]),
        "assembly_s": t_build,
        "modes_500_s": t_modes,
        "R_s": t_r,
        "residual_flexibility_48_positions_s": t_rf,
        "rail_interpolation_24_positions_us": t_it * 1e3,
    }
    if args.compare_solvers:
        _, timings["modes_500_dense_s"] = _timed(lambda: modal_basis(st, 500, method="dense"))
        _, timings["modes_500_arpack_single_shift_s"] = _timed(
            lambda: modal_basis(st, 500, method="arpack")
        )
    res["timings"] = timings
    print("\n### Size and timings (paper structure)\n")
    print(_table(["quantity", "value"], [[k, v] for k, v in timings.items()]))

    # ---- modes up to max -----------------------------------------------------------------
    modes_all, t_all = _timed(lambda: modal_basis(st, args.max_modes))
    shares = energy_shares(st, modes_all)
    char = np.array([CHARACTERS[i] for i in np.argmax(shares, axis=1)])
    e = modes_all.phi * np.asarray(st.M @ modes_all.phi)
    rail = st.dof_part == 0
    rail_z = rail & np.isin(st.dof_direction, (2, 4))
    vert_share = e[rail_z].sum(axis=0) / np.where(e[rail].sum(axis=0) == 0, 1, e[rail].sum(0))
    is_rail = char == "rail"
    counts = [n for n in (50, 100, 200, 300, 500, 1000, 1500, 2000) if n <= args.max_modes]
    census = []
    census_rows = []
    for n in counts:
        r = {
            "n_modes": n,
            "f_n_hz": float(modes_all.frequency_hz[n - 1]),
            "bridge_modes": int(np.sum(~is_rail[:n])),
            "rail_lateral_modes": int(np.sum(is_rail[:n] & (vert_share[:n] <= 0.5))),
            "rail_vertical_modes": int(np.sum(is_rail[:n] & (vert_share[:n] > 0.5))),
        }
        census.append(r)
        census_rows.append(list(r.values()))
    res["modes"] = {
        "max_modes": args.max_modes,
        "time_s": t_all,
        "f_hz_first_10": modes_all.frequency_hz[:10].tolist(),
        "census": census,
    }
    print(f"\n### Mode census ({args.max_modes} modes in {t_all:.1f} s)\n")
    print(_table(["modes", "f_n (Hz)", "bridge", "rail lateral", "rail vertical"], census_rows))

    # ---- 2. static deflection under a wheel ---------------------------------------------------
    positions = {
        "span 6 midpoint (x = 132.0 m)": 132.0,
        "left approach (x = -60.0 m)": -60.0,
    }
    lu = st.k_factor()
    static_rows = []
    static_json: list[dict[str, Any]] = []
    for label, x0 in positions.items():
        Nm = st.rail_interpolation([x0]).matrix(st.n_free)
        with _one_blas_thread():
            exact_flex = Nm @ lu.solve(Nm.T.toarray())  # (4, 4)
        for comp, name in ((1, "vertical z_L"), (0, "lateral y_L")):
            ref = exact_flex[comp, comp] * P_WHEEL
            p = np.asarray(Nm[comp] @ modes_all.phi).ravel()
            for n in [n for n in counts if n in (100, 200, 500, 1000, 1500, 2000)]:
                modal = float(np.sum(p[:n] ** 2 / modes_all.omega[:n] ** 2)) * P_WHEEL
                corr = (
                    modal
                    + residual_flexibility(st, modes_all.truncate(n), [x0])[0, comp, comp] * P_WHEEL
                )
                row = {
                    "position": label,
                    "component": name,
                    "n_modes": n,
                    "f_max_hz": float(modes_all.frequency_hz[n - 1]),
                    "exact_mm": ref * 1e3,
                    "modal_mm": modal * 1e3,
                    "modal_error_pct": 100 * (modal / ref - 1),
                    "corrected_error_pct": 100 * (corr / ref - 1),
                }
                static_json.append(row)
                static_rows.append(
                    [
                        label,
                        name,
                        n,
                        row["f_max_hz"],
                        row["exact_mm"],
                        row["modal_mm"],
                        row["modal_error_pct"],
                        row["corrected_error_pct"],
                    ]
                )
    res["static_deflection"] = static_json
    print(f"\n### Static rail deflection under a {P_WHEEL / 1e3:.0f} kN wheel vs modes\n")
    print(
        _table(
            [
                "position",
                "component",
                "modes",
                "f_max (Hz)",
                "exact (mm)",
                "modal (mm)",
                "modal error %",
                "corrected error %",
            ],
            static_rows,
        )
    )

    # ---- 3. receptance --------------------------------------------------------------------
    x0 = 132.0
    Nm = st.rail_interpolation([x0]).matrix(st.n_free)
    rec_rows = []
    rec_json = []
    K = st.K.tocsc()
    M = st.M.tocsc()
    for comp, name in ((1, "vertical"), (0, "lateral")):
        b = Nm[comp].toarray().ravel()
        p = modes_all.phi.T @ b
        for f in (10.0, 25.0, 50.0, 100.0):
            w2 = (2 * np.pi * f) ** 2
            with _one_blas_thread():
                h_ref = float(b @ spla.spsolve((K - w2 * M).tocsc(), b))
            for n in [n for n in counts if n in (100, 500, 1000, 2000)]:
                sub = modes_all.truncate(n)
                om2 = sub.omega**2
                h_modal = float(np.sum(p[:n] ** 2 / (om2 - w2)))
                f_res = residual_flexibility(st, sub, [x0])[0, comp, comp]
                g_res = residual_mass_flexibility(st, sub, [x0])[0, comp, comp]
                row = {
                    "component": name,
                    "f_hz": f,
                    "n_modes": n,
                    "H_ref_m_per_N": h_ref,
                    "modal_error_pct": 100 * (h_modal / h_ref - 1),
                    "static_corrected_error_pct": 100 * ((h_modal + f_res) / h_ref - 1),
                    "two_term_corrected_error_pct": 100
                    * ((h_modal + f_res + w2 * g_res) / h_ref - 1),
                }
                rec_json.append(row)
                rec_rows.append(
                    [
                        name,
                        f,
                        n,
                        h_ref,
                        row["modal_error_pct"],
                        row["static_corrected_error_pct"],
                        row["two_term_corrected_error_pct"],
                    ]
                )
    res["receptance"] = rec_json
    print("\n### Driving-point receptance of the left rail at x = 132.0 m (undamped)\n")
    print(
        _table(
            [
                "component",
                "f (Hz)",
                "modes",
                "H_ref (m/N)",
                "modal error %",
                "+F_res error %",
                "+F_res+ω²G_res error %",
            ],
            rec_rows,
        )
    )

    # ---- 4. mesh convergence ---------------------------------------------------------------
    mesh_rows = []
    mesh_json = []
    ref_f = None
    for ne in (16, 8, 4):
        c = case.with_overrides({"bridge.elements_per_span": ne})
        s2 = build_structure(c, "bridge")
        m2 = modal_basis(s2, 20)
        f2 = m2.frequency_hz
        if ref_f is None:
            ref_f = f2
        err = 100 * np.max(np.abs(f2 / ref_f - 1))
        mesh_json.append({"elements_per_span": ne, "f_hz": f2.tolist(), "max_diff_pct_vs_16": err})
        mesh_rows.append([ne, f2[0], f2[9], f2[19], err])
    res["bridge_mesh"] = mesh_json
    print("\n### Bridge frequencies vs girder mesh (first 20 modes)\n")
    print(
        _table(
            ["elements/span", "f1 (Hz)", "f10 (Hz)", "f20 (Hz)", "max |Δf| vs 16 (%)"], mesh_rows
        )
    )

    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1))
    log.info("wrote %s", out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

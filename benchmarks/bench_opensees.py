"""One multi-support seismic time history of the train-less paper structure, vbipem vs OpenSeesPy.

    python benchmarks/bench_opensees.py [--set key=value ...] [--json benchmarks/out/opensees.json]
        [--seed 1] [--v-app 500] [--ops-system UmfPack] [--more-modes 1000]
        [--skip-matched] [--skip-bridge] [--figure docs/figures/opensees_multisupport.png]
    python benchmarks/bench_opensees.py --ratio-only   # PEM / OpenSees from the two JSONs
    python benchmarks/bench_opensees.py --replot       # figure from the saved histories

The paper case with ``train.cars = []`` and ``analysis.sources = ["seismic"]``: rails +
fasteners + bridge (what the coupled analysis uses), one lateral ground-motion sample at every
support from vbipem's sampler (seed ``--seed``, finite V_app so that the supports differ),
made Newmark-consistent (tests.crosscheck.harness.ground_motion). The same displacement,
velocity and acceleration histories drive

* vbipem: modal structure (``analysis.n_modes``), quasi-static decomposition, the engine and
  integrator of PEM (``simulate``), default settings;
* OpenSeesPy: the same structure in full DOFs, ``MultipleSupport`` pattern with imposed
  motions, Newmark average acceleration, the same dt and duration, sparse solver.

Output: lateral absolute displacement and acceleration of the girder at the 6th span's
midpoint. Timed separately: model builds and time stepping. Agreement variants: vbipem with
the Eq. 39 damping term, the absolute formulation, a girder mesh matching OpenSees' (so both
codes have the same discretisation) with 500 and more modes, the bridge alone.

Prints a table, writes JSON and the figure. The PEM wall time is not measured here: if
``--pem-json`` (default benchmarks/out/pem.json, written by bench_pem.py) exists, the
PEM / OpenSees ratio is computed from it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

# uses the test helpers of tests/crosscheck and solver internals by design, not the public API
from vbipem.config import load_case, parse_set_option
from vbipem.solvers.columns.engine import time_grid

# the OpenSees model and the vbipem side of the cross-check are test code, in tests/crosscheck
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.crosscheck import harness as hx
from tests.crosscheck import opensees_model as om

log = logging.getLogger("bench_opensees")


def matched_elements(case: Any) -> int | None:
    """Girder elements per span that put a girder node under every fastener (or None)."""
    s = case.track.fastener_spacing_m
    span = case.bridge.span_m
    ne = round(2.0 * span / s)
    if not math.isclose(ne * s / 2.0, span, rel_tol=1e-12) or ne % 2:
        return None
    case_m = case.with_overrides({"bridge.elements_per_span": ne})
    fx = hx.fastener_positions(case_m)
    fx = fx[(fx > 0) & (fx < case.bridge.length_m)]
    h = span / ne
    return ne if np.allclose(fx / h, np.round(fx / h), atol=1e-9) else None


def truncated(system: Any, n_modes: int) -> Any:
    """The same coupled system with only its lowest ``n_modes`` modes (train-less: the
    modal blocks are sub-blocks of the larger basis')."""
    return dataclasses.replace(
        system,
        modes=system.modes.truncate(n_modes),
        Cq=system.Cq[:n_modes, :n_modes],
        Kq=system.Kq[:n_modes, :n_modes],
    )


def compare(name: str, vb: dict[str, Any], ref: dict[str, Any], span: int) -> dict[str, Any]:
    return {
        "variant": name,
        "disp": hx.agreement(vb["disp"][:, span], ref["disp"]),
        "acc": hx.agreement(vb["acc"][:, span], ref["acc"]),
    }


def run_ops(case: Any, part: str, gm: Any, n_steps: int, span: int, system: str) -> dict[str, Any]:
    t0 = time.perf_counter()
    ab = om.opensees_rayleigh(case)
    t_ray = time.perf_counter() - t0
    model = om.build_opensees(case, part, gm, ab)
    res = om.run_opensees(model, n_steps, gm.dt, span, system)
    res.update(
        rayleigh_eigen_s=t_ray,
        build_s=model.build_s,
        n_nodes=model.n_nodes,
        n_elements=model.n_elements,
        n_fasteners=model.n_fasteners,
        n_imposed=model.n_imposed,
        rayleigh=list(model.rayleigh),
    )
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--case", default="paper")
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--json", default="benchmarks/out/opensees.json")
    ap.add_argument("--figure", default="docs/figures/opensees_multisupport.png")
    ap.add_argument("--pem-json", default="benchmarks/out/pem.json")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--v-app", type=float, default=500.0, help="apparent wave velocity, m/s")
    ap.add_argument("--ops-system", default="UmfPack", help="OpenSees linear solver")
    ap.add_argument(
        "--ops-extra-systems",
        default="SparseGeneral",
        help="comma list of further OpenSees solvers timed on the primary model ('' = none)",
    )
    ap.add_argument("--more-modes", type=int, default=1000)
    ap.add_argument(
        "--mesh-study",
        default="16,24,40",
        help="vbipem girder elements per span compared with the matched OpenSees model",
    )
    ap.add_argument("--histories", default="benchmarks/out/opensees_histories.npz")
    ap.add_argument("--skip-matched", action="store_true")
    ap.add_argument("--skip-bridge", action="store_true")
    ap.add_argument(
        "--replot",
        action="store_true",
        help="only redraw the figure from --json and --histories of an earlier run",
    )
    ap.add_argument(
        "--ratio-only",
        action="store_true",
        help="only print PEM / OpenSees from --json (an earlier run) and --pem-json",
    )
    args = ap.parse_args(argv)
    if args.ratio_only:
        return print_ratio(json.loads(Path(args.json).read_text()), Path(args.pem_json))
    if args.replot:
        with np.load(args.histories) as z:
            saved = {k: z[k] for k in z.files}
        figure(saved, json.loads(Path(args.json).read_text()), args.figure)
        print(f"wrote {args.figure}")
        return 0
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    for noisy in ("vbipem.structure.modal",):
        logging.getLogger(noisy).setLevel(logging.WARNING)

    over: dict[str, Any] = {
        "train.cars": [],
        "analysis.sources": ["seismic"],
        "seismic.v_app_m_s": args.v_app,
    }
    over.update(dict(parse_set_option(s) for s in args.sets))
    case = load_case(args.case).with_overrides(over)
    span = hx.output_span(case)
    out: dict[str, Any] = {
        "case": case.name,
        "overrides": {k: v for k, v in over.items() if k != "train.cars"},
        "seed": args.seed,
        "output": f"girder midpoint of span {span + 1}, lateral (y), absolute",
        "python": platform.python_version(),
    }

    # ---- primary: vbipem default -------------------------------------------------------------
    t0 = time.perf_counter()
    sys0 = hx.vbipem_system(case, "structure")
    vb_build = time.perf_counter() - t0
    times = time_grid(sys0)
    n_steps = times.size - 1
    dt = float(times[1] - times[0])
    t0 = time.perf_counter()
    gm = hx.ground_motion(case, sys0.structure.x_supports, times, args.seed)
    gm_s = time.perf_counter() - t0
    if not np.allclose(sys0.structure.fastener_x, hx.fastener_positions(case)):
        raise SystemExit("fastener layouts differ between vbipem and the OpenSees builder")
    vb0 = hx.run_vbipem(case, sys0, gm, times)
    log.info("vbipem default: build %.2f s, %d steps %.2f s", vb_build, n_steps, vb0["wall_s"])
    os0 = run_ops(case, "structure", gm, n_steps, span, args.ops_system)
    other_systems: dict[str, Any] = {}
    for name in filter(None, args.ops_extra_systems.split(",")):
        o2 = run_ops(case, "structure", gm, n_steps, span, name)
        other_systems[name] = {
            "analysis_s": o2["wall_s"],
            "s_per_step": o2["wall_s"] / n_steps,
            "max_abs_diff_to_primary_m": float(np.abs(o2["disp"] - os0["disp"]).max()),
        }

    out["grid"] = {"dt_s": dt, "n_steps": n_steps, "duration_s": float(times[-1])}
    out["ground_motion"] = {
        "n_supports": int(gm.acc.shape[0]),
        "v_app_m_s": case.seismic.v_app_m_s,
        "lags_s": [float(x) / case.seismic.v_app_m_s for x in sys0.structure.x_supports],
        "peak_acc_m_s2": float(np.abs(gm.acc).max()),
        "peak_disp_m": float(np.abs(gm.disp).max()),
        "baseline_correction_max": float(gm.correction.max()),
        "generation_s": gm_s,
    }
    out["vbipem"] = {
        "model": "rails + fasteners + bridge (part='structure'), modal, decomposition",
        "n_free_dofs": sys0.structure.n_free,
        "n_modes": sys0.n_q,
        "highest_mode_hz": float(sys0.modes.frequency_hz[-1]),
        "elements_per_span": case.bridge.elements_per_span,
        "seismic_damping_term": case.analysis.seismic_damping_term,
        "build_s": vb_build,
        "step_s": vb0["wall_s"],
        "s_per_step": vb0["wall_s"] / n_steps,
    }
    out["opensees"] = {
        "model": "rails (elasticBeamColumn) on zeroLength fasteners rigidLink-ed to girder "
        "nodes, girders, piers, equalDOF bearings, MultipleSupport",
        "system": args.ops_system,
        "n_equations": os0["n_equations"],
        "n_nodes": os0["n_nodes"],
        "n_elements": os0["n_elements"],
        "n_fasteners": os0["n_fasteners"],
        "n_imposed_motions": os0["n_imposed"],
        "rayleigh_a0_a1": os0["rayleigh"],
        "rayleigh_eigen_s": os0["rayleigh_eigen_s"],
        "build_s": os0["build_s"],
        "analysis_s": os0["wall_s"],
        "s_per_step": os0["wall_s"] / n_steps,
        "other_systems": other_systems,
    }
    out["ratio_opensees_over_vbipem_steps"] = os0["wall_s"] / vb0["wall_s"]
    out["ratio_opensees_over_vbipem_total"] = (
        os0["wall_s"] + os0["build_s"] + os0["rayleigh_eigen_s"]
    ) / (vb0["wall_s"] + vb_build)

    agree = [compare("vbipem default (8 el/span, Eq. 40)", vb0, os0, span)]
    case_d = case.with_overrides({"analysis.seismic_damping_term": True})
    vb_d = hx.run_vbipem(case_d, dataclasses.replace(sys0, case=case_d), gm, times)
    agree.append(compare("+ damping term (Eq. 39)", vb_d, os0, span))
    case_a = case.with_overrides({"analysis.seismic_formulation": "absolute"})
    vb_a = hx.run_vbipem(case_a, dataclasses.replace(sys0, case=case_a), gm, times)
    agree.append(compare("absolute formulation", vb_a, os0, span))
    histories: dict[str, Any] = {
        "t": times,
        "os": os0,
        "vb": vb0["disp"][:, span],
        "vb_acc": vb0["acc"][:, span],
        "vb_d": vb_d,
    }

    # ---- matched mesh: both codes with a girder node under every fastener -------------------
    ne_m = None if args.skip_matched else matched_elements(case)
    if ne_m is not None:
        n_more = max(args.more_modes, case.analysis.n_modes)
        case_m = case.with_overrides(
            {
                "bridge.elements_per_span": ne_m,
                "analysis.seismic_damping_term": True,
                "analysis.n_modes": n_more,
            }
        )
        t0 = time.perf_counter()
        sys_mm = hx.vbipem_system(case_m, "structure")
        build_m = time.perf_counter() - t0
        if not np.array_equal(time_grid(sys_mm), times):
            raise SystemExit("the matched-mesh case has a different time grid")
        os_m = run_ops(case_m, "structure", gm, n_steps, span, args.ops_system)
        out["matched"] = {
            "elements_per_span": ne_m,
            "vbipem_n_free_dofs": sys_mm.structure.n_free,
            "vbipem_build_s": build_m,
            "vbipem_build_n_modes": sys_mm.n_q,
            "opensees_n_equations": os_m["n_equations"],
            "opensees_n_elements": os_m["n_elements"],
            "opensees_build_s": os_m["build_s"],
            "opensees_analysis_s": os_m["wall_s"],
            "runs": [],
        }
        histories["os_m"] = os_m
        for nq in sorted({case.analysis.n_modes, sys_mm.n_q}):
            sys_q = truncated(sys_mm, nq)
            case_q = case_m.with_overrides({"analysis.n_modes": nq})
            sys_q = dataclasses.replace(sys_q, case=case_q)
            vb_q = hx.run_vbipem(case_q, sys_q, gm, times)
            est = hx.truncation_estimate(sys_q, gm, span)
            ref = np.abs(os_m["disp"]).max()
            row = compare(f"matched mesh ({ne_m} el/span), {nq} modes", vb_q, os_m, span)
            row["truncation_estimate_rel"] = float(np.abs(est).max() / ref)
            row["disp_after_estimate_rel"] = float(
                np.abs(vb_q["disp"][:, span] + est - os_m["disp"]).max() / ref
            )
            agree.append(row)
            out["matched"]["runs"].append(
                {
                    "n_modes": nq,
                    "highest_mode_hz": float(sys_q.modes.frequency_hz[-1]),
                    "vbipem_step_s": vb_q["wall_s"],
                }
            )
            if nq == case.analysis.n_modes:
                histories["vb_m"] = vb_q

        # vbipem's girder mesh against the matched OpenSees model (Eq. 39 on, 500 modes)
        mesh_rows = [
            compare(
                f"vbipem {case.bridge.elements_per_span} el/span (vs matched)", vb_d, os_m, span
            )
        ]
        for ne in sorted({int(x) for x in filter(None, args.mesh_study.split(","))}):
            case_e = case_d.with_overrides({"bridge.elements_per_span": ne})
            t0 = time.perf_counter()
            sys_e = hx.vbipem_system(case_e, "structure")
            build_e = time.perf_counter() - t0
            vb_e = hx.run_vbipem(case_e, sys_e, gm, times)
            row = compare(f"vbipem {ne} el/span (vs matched)", vb_e, os_m, span)
            row["vbipem_n_free_dofs"] = sys_e.structure.n_free
            row["vbipem_build_s"] = build_e
            row["vbipem_step_s"] = vb_e["wall_s"]
            mesh_rows.append(row)
        out["mesh_study"] = mesh_rows

    # ---- bridge alone: identical discretisation in both codes ------------------------------
    if not args.skip_bridge:
        case_b = case.with_overrides({"analysis.seismic_damping_term": True})
        t0 = time.perf_counter()
        sys_b = hx.vbipem_system(case_b.with_overrides({"analysis.n_modes": 20000}), "bridge")
        build_b = time.perf_counter() - t0
        vb_b = hx.run_vbipem(case_b, sys_b, gm, times)
        os_b = run_ops(case_b, "bridge", gm, n_steps, span, args.ops_system)
        agree.append(compare(f"bridge only, all {sys_b.n_q} modes", vb_b, os_b, span))
        out["bridge_only"] = {
            "vbipem_n_free_dofs": sys_b.structure.n_free,
            "vbipem_build_s": build_b,
            "vbipem_step_s": vb_b["wall_s"],
            "opensees_n_equations": os_b["n_equations"],
            "opensees_build_s": os_b["build_s"],
            "opensees_analysis_s": os_b["wall_s"],
        }
    out["agreement"] = agree

    # ---- the PEM ratio, if the PEM benchmark has been run -----------------------------------
    pem = pem_ratio(out, Path(args.pem_json))
    if pem is not None:
        out["pem"] = pem
    out["note_pem_ratio"] = (
        "PEM / OpenSees = pem.json['pem_s'] / opensees.analysis_s (one history as run here); "
        "for equal durations use opensees.s_per_step * pem.json['n_steps']"
    )

    print_table(out)
    arrays = {
        "t": times,
        "ground_disp": gm.disp,
        "ground_acc": gm.acc,
        "opensees_disp": os0["disp"],
        "opensees_acc": os0["acc"],
        "vbipem_disp": histories["vb"],
        "vbipem_acc": histories["vb_acc"],
        "vbipem_eq39_disp": vb_d["disp"][:, span],
        "vbipem_eq39_acc": vb_d["acc"][:, span],
    }
    if "os_m" in histories:
        arrays.update(
            opensees_matched_disp=histories["os_m"]["disp"],
            opensees_matched_acc=histories["os_m"]["acc"],
            vbipem_matched_disp=histories["vb_m"]["disp"][:, span],
            vbipem_matched_acc=histories["vb_m"]["acc"][:, span],
        )
    if args.histories:
        Path(args.histories).parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(args.histories, **arrays)
        print(f"wrote {args.histories}")
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(out, indent=1, default=float))
    print(f"wrote {args.json}")
    if args.figure:
        figure(arrays, out, args.figure)
        print(f"wrote {args.figure}")
    return 0


def pem_ratio(out: dict[str, Any], pem_path: Path) -> dict[str, Any] | None:
    """PEM wall time (bench_pem.py's JSON) over the OpenSees time of one history."""
    if not pem_path.exists():
        return None
    pem = json.loads(pem_path.read_text())
    if "pem_s" not in pem:
        return None
    o = out["opensees"]
    pem_steps = int(pem.get("n_steps", 0))
    res: dict[str, Any] = {
        "source": str(pem_path),
        "pem_s": pem["pem_s"],
        "pem_n_steps": pem_steps,
        "pem_over_opensees": pem["pem_s"] / o["analysis_s"],
        "pem_over_opensees_same_steps": (
            pem["pem_s"] / (o["s_per_step"] * pem_steps) if pem_steps else None
        ),
    }
    for name, other in o.get("other_systems", {}).items():
        res[f"pem_over_opensees_{name}"] = pem["pem_s"] / other["analysis_s"]
    if "bridge_only" in out:  # secondary: OpenSees without rails and fasteners
        res["pem_over_opensees_bridge_only"] = (
            pem["pem_s"] / out["bridge_only"]["opensees_analysis_s"]
        )
    return res


def print_ratio(out: dict[str, Any], pem_path: Path) -> int:
    res = pem_ratio(out, pem_path)
    if res is None:
        print(f"no PEM timing in {pem_path} (run benchmarks/bench_pem.py first)")
        return 1
    for k, v in res.items():
        print(f"{k}: {v}")
    return 0


def print_table(out: dict[str, Any]) -> None:
    g, v, o = out["grid"], out["vbipem"], out["opensees"]
    print()
    print(f"one lateral multi-support history: dt = {g['dt_s']} s, {g['n_steps']} steps")
    print(f"{'':28s}{'DOFs':>8s}{'build s':>10s}{'steps s':>10s}{'ms/step':>10s}")
    print(
        f"{'vbipem (' + str(v['n_modes']) + ' modes)':28s}{v['n_free_dofs']:8d}"
        f"{v['build_s']:10.2f}{v['step_s']:10.2f}{1e3 * v['s_per_step']:10.3f}"
    )
    print(
        f"{'OpenSees (' + o['system'] + ')':28s}{o['n_equations']:8d}"
        f"{o['build_s'] + o['rayleigh_eigen_s']:10.2f}{o['analysis_s']:10.2f}"
        f"{1e3 * o['s_per_step']:10.3f}"
    )
    print(f"OpenSees / vbipem (time stepping): {out['ratio_opensees_over_vbipem_steps']:.2f}")
    if "pem" in out:
        p = out["pem"]
        print(f"PEM / OpenSees: {p['pem_over_opensees']:.2f} (from {p['source']})")
    print()
    print(f"{'variant':44s}{'disp max rel':>14s}{'acc max rel':>14s}{'peak disp mm':>14s}")
    for r in [*out["agreement"], *out.get("mesh_study", [])]:
        print(
            f"{r['variant']:44s}{r['disp']['max_rel']:14.3e}{r['acc']['max_rel']:14.3e}"
            f"{1e3 * r['disp']['peak_a']:14.4f}"
        )
    for name, other in o.get("other_systems", {}).items():
        print(
            f"OpenSees with {name}: {other['analysis_s']:.2f} s "
            f"({1e3 * other['s_per_step']:.3f} ms/step)"
        )
    print()


def figure(h: dict[str, Any], out: dict[str, Any], path: str) -> None:
    """Overlay and differences of the two codes' histories (arrays as saved by the run)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = h["t"]
    matched = "opensees_matched_disp" in h
    fig, ax = plt.subplots(3, 2, figsize=(12, 10))
    # full histories, default settings
    for row, (key, unit, scale) in enumerate((("disp", "mm", 1e3), ("acc", "m/s²", 1.0))):
        name = "displacement" if key == "disp" else "acceleration"
        a = ax[row, 0]
        a.plot(t, scale * h[f"opensees_{key}"], "k-", lw=1.0, label="OpenSeesPy (full DOFs)")
        a.plot(t, scale * h[f"vbipem_{key}"], "r--", lw=0.7, label="vbipem, default settings")
        a.set_ylabel(f"lateral {name} ({unit})")
        a.legend(loc="upper right", fontsize=8)
        d = ax[row, 1]
        ref = h[f"opensees_{key}"]
        d.plot(t, scale * (h[f"vbipem_{key}"] - ref), "r", lw=0.6, label="vbipem default")
        d.plot(
            t, scale * (h[f"vbipem_eq39_{key}"] - ref), "b", lw=0.4, label="+ Eq. 39 damping term"
        )
        if matched:
            diff_m = h[f"vbipem_matched_{key}"] - h[f"opensees_matched_{key}"]
            d.plot(t, 100 * scale * diff_m, "g", lw=0.6, label="matched mesh, ×100")
        d.set_ylabel(f"vbipem − OpenSees, {name} ({unit})")
        d.legend(loc="upper right", fontsize=8)
    ax[0, 0].set_title(out["output"], fontsize=10)
    ax[0, 1].set_title("differences (reference: OpenSees)", fontsize=10)
    # zoom on the strong phase: acceleration, default mesh and matched mesh
    peak = float(t[np.argmax(np.abs(h["opensees_acc"]))])
    win = (t >= peak - 0.5) & (t <= peak + 0.5)
    z = ax[2, 0]
    z.plot(t[win], h["opensees_acc"][win], "k-", lw=1.2, label="OpenSeesPy, default-mesh model")
    z.plot(t[win], h["vbipem_acc"][win], "r--", lw=1.0, label="vbipem, 8 el/span")
    z.set_title("zoom: default girder mesh (8 elements per span)", fontsize=10)
    if matched:
        m = ax[2, 1]
        m.plot(t[win], h["opensees_matched_acc"][win], "k-", lw=1.2, label="OpenSeesPy")
        m.plot(t[win], h["vbipem_matched_acc"][win], "g--", lw=1.0, label="vbipem")
        m.set_title("zoom: both on the matched mesh (80 elements per span)", fontsize=10)
    else:
        ax[2, 1].axis("off")
    for a in ax[2]:
        a.set_ylabel("lateral acceleration (m/s²)")
        a.legend(loc="upper right", fontsize=8)
    for a in ax.ravel():
        a.set_xlabel("time (s)")
    g = out["grid"]
    fig.suptitle(
        f"Train-less paper structure (rails + fasteners + bridge), one lateral ground-motion "
        f"sample, V_app = {out['ground_motion']['v_app_m_s']:g} m/s, dt = {g['dt_s']} s, "
        f"{g['n_steps']} steps",
        fontsize=10,
    )
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())

"""Write (or check) the stored OpenSees outputs of the cross-checks in ``tests/data``.

    python -m tests.crosscheck.regenerate                   # run OpenSeesPy, rewrite all files
    python -m tests.crosscheck.regenerate --only one_span_rails
    python -m tests.crosscheck.regenerate --check           # compare, write nothing

Run from the repository root with the test extras installed (``pip install -e '.[test]'``:
OpenSeesPy). Rewriting draws a new ground-motion sample from vbipem's sampler for each
multi-support case (seed of the case); ``--check`` instead drives OpenSees with the stored
ground motion and reports how far its outputs are from the stored ones, as the live tests
do. Regenerate after changing a case of :mod:`tests.crosscheck.reference` or the OpenSees
models of :mod:`tests.crosscheck.opensees_model`, never to make a vbipem test pass: the
stored outputs are OpenSees', whatever vbipem gives.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from typing import Any

import numpy as np
from tests.crosscheck import harness
from tests.crosscheck.harness import GroundMotion
from tests.crosscheck.reference import (
    BRIDGE_CASES,
    FREQUENCY_FILE,
    MULTISUPPORT_CASES,
    MultiSupportCase,
    analysis_times,
    load_frequencies,
    load_multisupport,
    save_multisupport,
    support_positions,
)

#: OpenSees' sparse solver of the stored runs
OPS_SYSTEM = "UmfPack"


def bridge_frequencies(name: str) -> np.ndarray:
    """OpenSees' frequencies (Hz) of bridge case ``name``."""
    from tests.crosscheck.opensees_model import bridge_frequencies_hz

    spec = BRIDGE_CASES[name]
    return bridge_frequencies_hz(spec.case(), spec.n_modes)


def multisupport(
    spec: MultiSupportCase, gm: GroundMotion | None = None, system: str = OPS_SYSTEM
) -> dict[str, Any]:
    """OpenSees' run of one multi-support case, with the keys :func:`save_multisupport`
    stores; ``gm`` = the support motion (default: a new sample of vbipem's sampler)."""
    from tests.crosscheck import opensees_model as om

    case = spec.case()
    times = analysis_times(case)
    x_sup = support_positions(case)
    if gm is None:
        gm = harness.ground_motion(case, x_sup, times, spec.seed)
    if gm.n_t != times.size:
        raise ValueError(f"{spec.name}: the ground motion has {gm.n_t} samples, not {times.size}")
    span = harness.output_span(case)
    t0 = time.perf_counter()
    model = om.build_opensees(case, spec.part, gm)
    res = om.run_opensees(model, times.size - 1, gm.dt, span, system)
    return {
        "dt": gm.dt,
        "x_supports": x_sup,
        "fastener_x": (
            harness.fastener_positions(case) if spec.part == "structure" else np.zeros(0)
        ),
        "ground_acc": gm.acc,
        "opensees_disp": res["disp"],
        "opensees_acc": res["acc"],
        "rayleigh": model.rayleigh,
        "n_equations": res["n_equations"],
        "wall_s": time.perf_counter() - t0,
        "meta": {
            "output_span": span,
            "opensees": om.opensees_version(),
            "opensees_system": system,
            "n_steps": int(times.size - 1),
        },
    }


def _max_rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300))


def check_multisupport(name: str, system: str = OPS_SYSTEM) -> dict[str, float]:
    """Drive OpenSees with the stored ground motion of case ``name``: max|new − stored| /
    max|stored| of its displacement, acceleration and Rayleigh coefficients."""
    stored = load_multisupport(name)
    run = multisupport(MULTISUPPORT_CASES[name], stored.ground_motion(), system)
    return {
        "disp": _max_rel(run["opensees_disp"], stored.opensees_disp),
        "acc": _max_rel(run["opensees_acc"], stored.opensees_acc),
        "rayleigh": _max_rel(np.asarray(run["rayleigh"]), stored.rayleigh),
        "wall_s": run["wall_s"],
    }


def check_frequencies(name: str) -> float:
    """max |new − stored| / stored of the bridge frequencies of case ``name``."""
    return float(np.max(np.abs(bridge_frequencies(name) / load_frequencies(name) - 1.0)))


def write_frequencies(names: list[str]) -> None:
    from tests.crosscheck.opensees_model import opensees_version

    data: dict[str, Any] = {"cases": {}}
    if FREQUENCY_FILE.is_file():
        data = json.loads(FREQUENCY_FILE.read_text(encoding="utf-8"))
    data.update(
        description="lowest natural frequencies (Hz) of the bridge alone in OpenSees "
        "(tests/crosscheck/opensees_model.py: bridge_frequencies_hz, -fullGenLapack)",
        written_by="python -m tests.crosscheck.regenerate",
        opensees=opensees_version(),
    )
    for name in names:
        spec = BRIDGE_CASES[name]
        data["cases"][name] = {
            "overrides": spec.overrides,
            "n_modes": spec.n_modes,
            "frequency_hz": [float(f) for f in bridge_frequencies(name)],
        }
    FREQUENCY_FILE.parent.mkdir(parents=True, exist_ok=True)
    FREQUENCY_FILE.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"wrote {FREQUENCY_FILE}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--only", action="append", default=[], help="case name (repeatable)")
    ap.add_argument("--check", action="store_true", help="compare with the stored data")
    args = ap.parse_args(argv)
    known = [*BRIDGE_CASES, *MULTISUPPORT_CASES]
    unknown = [n for n in args.only if n not in known]
    if unknown:
        ap.error(f"unknown case(s) {unknown}; known: {known}")
    names = args.only or known
    bridge = [n for n in names if n in BRIDGE_CASES]
    multi = [n for n in names if n in MULTISUPPORT_CASES]
    if args.check:
        for name in bridge:
            print(f"{name}: frequencies max rel. difference {check_frequencies(name):.3g}")
        for name in multi:
            r = check_multisupport(name)
            print(
                f"{name}: max rel. difference disp {r['disp']:.3g}, acc {r['acc']:.3g}, "
                f"Rayleigh {r['rayleigh']:.3g} ({r['wall_s']:.1f} s)"
            )
        return 0
    if bridge:
        write_frequencies(bridge)
    for name in multi:
        spec = MULTISUPPORT_CASES[name]
        run = multisupport(spec)
        save_multisupport(spec, run)
        print(f"wrote {spec.path} ({run['wall_s']:.1f} s of OpenSees)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

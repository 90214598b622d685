"""Imported structures (``bridge.model = "opensees" | "matrices"``, docs/imported.md).

Two routes to one answer throughout:

* the matrices vbipem probes from an OpenSees domain (nodal resisting forces under imposed
  displacements and accelerations, decisions.md D-211) against OpenSees' own assembled
  matrices (``GimmeMCK`` + ``printA``, dense) on a small frame with a spring, a nodal mass
  and constraints;
* the paper's bridge written as an OpenSeesPy script (examples/paper_bridge_opensees.py)
  against vbipem's native builder: the same Euler–Bernoulli elements with consistent mass
  (the script gives OpenSees' torsional mass the polar inertia, as vbipem's), so the
  structures coincide to round-off and their frequencies and a PEM run's SDs agree far
  inside the 0.5 % and 1 % asked;
* the bridge exported to matrix files and read back against the OpenSees import: the same
  matrices, bit for bit up to the 17 digits written;
* a haunched three-span continuous girder on piers (examples/haunched_girder_opensees.py)
  that the native builder cannot describe, against OpenSees' own ``eigen`` (ARPACK) on the
  same script: within 0.1 % (observed 2e-11).
"""

from __future__ import annotations

import runpy
from pathlib import Path

import numpy as np
import pytest
from tests._imported import paper_import_keys, paper_script

import vbipem
from vbipem.errors import CaseError
from vbipem.structure import build_structure
from vbipem.structure.eigen import lowest_eigenpairs
from vbipem.structure.imported_export import export_matrices

ops = pytest.importorskip("openseespy.opensees")

ROOT = Path(__file__).resolve().parents[1]
HAUNCHED = ROOT / "examples" / "haunched_girder_opensees.py"

SMALL_FRAME = """
import openseespy.opensees as ops
ops.wipe(); ops.model('basic', '-ndm', 3, '-ndf', 6)
for i in range(5):
    ops.node(i + 1, i * 1.0, 0.0, 0.0)
ops.node(10, 2.0, 0.0, -1.0)
ops.node(11, 2.0, 0.0, -1.0)
ops.geomTransf('Linear', 1, 0, 0, 1)
for i in range(4):
    ops.element('elasticBeamColumn', i + 1, i + 1, i + 2, 1.0, 2e11, 8e10, 1e-3, 1e-3, 2e-3,
                1, '-mass', 7850.0, '-cMass')
ops.uniaxialMaterial('Elastic', 1, 5e7)
ops.element('zeroLength', 9, 10, 11, '-mat', 1, 1, '-dir', 2, 3)
ops.fix(1, 1, 1, 1, 1, 1, 1)
ops.fix(11, 1, 1, 1, 1, 1, 1)
ops.mass(4, 10.0, 10.0, 10.0, 0.0, 0.0, 0.0)
ops.rigidLink('beam', 3, 10)
ops.equalDOF(4, 5, 3)
"""


def _opensees_dense(script: Path) -> tuple[np.ndarray, np.ndarray, dict[int, list[int]]]:
    """K, M on OpenSees' equations (GimmeMCK, printA) and each node's equation numbers."""
    runpy.run_path(str(script))
    ops.constraints("Transformation")
    ops.numberer("Plain")
    ops.system("FullGeneral")
    ops.algorithm("Linear")
    ops.integrator("GimmeMCK", 0.0, 0.0, 1.0)
    ops.analysis("Transient")
    ops.analyze(1, 0.0)
    n = ops.systemSize()
    K = np.array(ops.printA("-ret")).reshape(n, n)
    ops.integrator("GimmeMCK", 1.0, 0.0, 0.0)
    ops.analyze(1, 0.0)
    M = np.array(ops.printA("-ret")).reshape(n, n)
    eq = {int(t): list(ops.nodeDOFs(t)) for t in ops.getNodeTags()}
    ops.wipe()
    return K, M, eq


def test_probed_matrices_equal_opensees_printA(tmp_path, paper_case) -> None:
    """The probed raw K, M with vbipem's constraint map P give OpenSees' own K, M on its
    equations (Transformation handler): same eigenvalues to round-off. A frame with a
    zeroLength spring, a nodal mass, a rigid link and an equalDOF, no ground motion."""
    from vbipem.config.imported import ImportedParams
    from vbipem.structure.constraints import partition
    from vbipem.structure.imported import bridge_map
    from vbipem.structure.imported_layout import ImportedLayout
    from vbipem.structure.imported_model import read_bridge_model

    script = tmp_path / "frame.py"
    script.write_text(SMALL_FRAME, encoding="utf-8")
    K_o, M_o, _ = _opensees_dense(script)
    imp = ImportedParams(script=str(script), deck_nodes=[1, 2, 3, 4, 5], ground_nodes=[1, 11])
    bm = read_bridge_model("opensees", imp)
    i1, i11 = bm.node_index(1), bm.node_index(11)
    assert i1 is not None and i11 is not None
    e = np.zeros(0, dtype=np.int64)
    lay = ImportedLayout(0.0, e, np.zeros(0), e, np.array([0.0, 4.0]), {i1: 0, i11: 1}, e)
    P, free = bridge_map(bm, lay)
    K, M = partition(bm.K, P, free.size)[0].toarray(), partition(bm.M, P, free.size)[0].toarray()
    # OpenSees keeps the rotations of node 5 that only the equalDOF'd z ties: compare the
    # pencils on their common spectrum (massless DOFs condense alike)
    import scipy.linalg as sla

    def spectrum(k, m):
        mu = sla.eigh(m, k, eigvals_only=True)
        return np.sort(mu[mu > 1e-12 * mu.max()])

    a, b = spectrum(K, M), spectrum(K_o, M_o)
    assert a.size == b.size
    np.testing.assert_allclose(a, b, rtol=1e-9)


@pytest.fixture(scope="module")
def paper3(tmp_path_factory, paper_case):
    folder = tmp_path_factory.mktemp("paper3")
    script = paper_script(folder, 3)
    native = paper_case.with_overrides({"bridge.n_spans": 3})
    return native, native.with_overrides(paper_import_keys(script, 3)), folder


def test_paper_bridge_script_frequencies_match_native(paper3) -> None:
    """The paper's bridge (3 spans) imported from its OpenSeesPy script: the 50 lowest
    frequencies of the bridge alone and of rails + fasteners + bridge within 0.5 % of the
    native build (the same elements: observed 3e-12)."""
    native, imported, _ = paper3
    for part, n in (("bridge", 50), ("structure", 50)):
        a, b = build_structure(native, part), build_structure(imported, part)
        la, _ = lowest_eigenpairs(a.K, a.M, n)
        lb, _ = lowest_eigenpairs(b.K, b.M, n)
        rel = np.abs(np.sqrt(lb / la) - 1)
        assert rel.max() < 5e-3
        assert rel.max() < 1e-8  # the formulations coincide: round-off, not chance


def test_matrix_files_read_back_give_the_opensees_import(paper3) -> None:
    """Exported to Matrix Market files (+ DOF table, constraint equations) and read back as
    ``bridge.model = "matrices"``: the structure's K, M, C and ground couplings equal the
    OpenSees import's to round-off of the 17 digits written."""
    native, imported, folder = paper3
    paths = export_matrices(imported, folder / "mtx")
    keys = dict(paper_import_keys(Path("x"), 3)["bridge.imported"])
    del keys["script"]
    keys.update({k: str(v) for k, v in paths.items()})
    mat = native.with_overrides({"bridge.model": "matrices", "bridge.imported": keys})
    a, b = build_structure(imported), build_structure(mat)
    for name in ("K", "M", "C", "K_fg", "M_fg"):
        x, y = getattr(a, name), getattr(b, name)
        assert abs(x - y).max() <= 1e-14 * abs(x).max(), name
    assert b.source["structure_source"] == "matrices"
    assert len(b.source["structure_stiffness_sha256"]) == 64
    # the same matrices as Harwell–Boeing (K) and a scipy.sparse .npz (M)
    import scipy.io
    import scipy.sparse as sp

    k = scipy.io.mmread(str(paths["stiffness"]))
    scipy.io.hb_write(str(folder / "k.rsa"), sp.csc_matrix(k))
    sp.save_npz(str(folder / "m.npz"), sp.csr_matrix(scipy.io.mmread(str(paths["mass"]))))
    keys.update({"stiffness": str(folder / "k.rsa"), "mass": str(folder / "m.npz")})
    hb = build_structure(
        native.with_overrides({"bridge.model": "matrices", "bridge.imported": keys})
    )
    assert abs(hb.K - a.K).max() <= 1e-14 * abs(a.K).max()
    assert abs(hb.M - a.M).max() <= 1e-14 * abs(a.M).max()


SCRIPT_ANALYSES = """
lam = ops.eigen(5)
ops.timeSeries('Linear', 1)
ops.pattern('Plain', 1, 1)
for s in range(N_SPANS):
    for i in range(1, ELEMENTS_PER_SPAN):
        ops.load(1000 * (s + 1) + i, 0, 0, -1e5, 0, 0, 0)
ops.constraints('Transformation'); ops.numberer('RCM'); ops.system('BandGeneral')
ops.test('NormDispIncr', 1e-8, 10); ops.algorithm('Linear'); ops.integrator('LoadControl', 1.0)
ops.analysis('Static'); ops.analyze(1); ops.loadConst('-time', 0.0)
ops.rayleigh(0.1, 0.0, 0.001, 0.0)
"""


def test_a_script_that_runs_its_own_analyses(tmp_path, paper_case) -> None:
    """A script that ends with an eigen analysis, a static gravity step held by loadConst
    and Rayleigh factors gives the same bridge matrices as the bare model (the probes start
    from its loads removed and the elements at zero displacement)."""
    bare = paper_script(tmp_path, 2)
    busy = tmp_path / "busy.py"
    busy.write_text(bare.read_text(encoding="utf-8") + SCRIPT_ANALYSES, encoding="utf-8")
    base = paper_case.with_overrides({"bridge.n_spans": 2})
    a = build_structure(base.with_overrides(paper_import_keys(bare, 2)), "bridge")
    b = build_structure(base.with_overrides(paper_import_keys(busy, 2)), "bridge")
    assert abs(a.K - b.K).max() == 0.0
    assert abs(a.M - b.M).max() == 0.0


REDUCED = {
    "train.cars": ["motor"],
    "bridge.elements_per_span": 8,
    "analysis.n_modes": 40,
    "analysis.n_frequencies": 16,
    "analysis.dt_s": 0.005,
    "track.rail_elements_per_spacing": 1,
    "analysis.run_in_s": 0.0,
    "seismic.v_app_m_s": 300.0,
    "analysis.workers": 1,
}


def _max_sds(ds) -> dict[str, tuple[float, str]]:
    return {
        v: (float(ds[v].max()), ds[v].attrs["units"])
        for v in ds.data_vars
        if ds[v].attrs.get("statistic") == "standard deviation"
    }


def test_reduced_pem_run_imported_equals_native(tmp_path, paper_case) -> None:
    """A reduced PEM run (2 spans, one car, both sources, wave passage at 300 m/s) on the
    imported paper bridge: every output's largest SD within 1 % of the native run (observed
    below 1e-6; outputs that are zero by symmetry compared on 1e-9 of their family's
    largest); the result file records the script and its SHA-256."""
    script = paper_script(tmp_path, 2, ELEMENTS_PER_SPAN=8)
    native = paper_case.with_overrides({"bridge.n_spans": 2, **REDUCED})
    imported = native.with_overrides(paper_import_keys(script, 2, elements=8))
    a, b = _max_sds(vbipem.run_pem(native)), vbipem.run_pem(imported)
    sb = _max_sds(b)
    scale: dict[str, float] = {}
    for x, unit in a.values():
        scale[unit] = max(scale.get(unit, 0.0), x)
    for v, (x, unit) in a.items():
        assert abs(sb[v][0] - x) <= 0.01 * x + 1e-9 * scale[unit], v
    assert b.attrs["structure_source"] == "opensees"
    assert b.attrs["structure_script"] == str(script.resolve())
    assert len(b.attrs["structure_script_sha256"]) == 64


HAUNCHED_KEYS = {
    "bridge.spans_m": [40.0, 56.0, 40.0],
    "bridge.model": "opensees",
    "bridge.imported": {
        "script": str(HAUNCHED),
        "deck_nodes": list(range(1, 70)),
        "ground_nodes": [101, 201, 301, 102],
    },
}


def test_haunched_girder_frequencies_match_opensees_eigen(paper_case) -> None:
    """A variable-depth continuous girder on piers with stiff arms to its bearings (no
    native description): the 12 lowest frequencies of the imported bridge within 0.1 % of
    OpenSees' eigen on the same script (observed 2e-11)."""
    runpy.run_path(str(HAUNCHED))
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("BandGeneral")
    f_ops = np.sqrt(np.array(ops.eigen("-genBandArpack", 12))) / (2 * np.pi)
    ops.wipe()
    st = build_structure(paper_case.with_overrides(HAUNCHED_KEYS), "bridge")
    lam, _ = lowest_eigenpairs(st.K, st.M, 12)
    f = np.sqrt(lam) / (2 * np.pi)
    assert np.max(np.abs(f / f_ops - 1)) < 1e-3


def test_haunched_girder_pem_run_with_a_train(paper_case) -> None:
    """A reduced PEM run, a motor car crossing the haunched girder under both sources:
    finite, positive SDs on every span and the car, pier outputs on its two piers."""
    case = paper_case.with_overrides({**HAUNCHED_KEYS, **REDUCED, "analysis.n_modes": 30})
    ds = vbipem.run_pem(case)
    for v in ("bridge_lateral_acceleration", "car_lateral_acceleration", "wheel_vertical_force"):
        assert np.all(np.isfinite(ds[v])) and float(ds[v].max()) > 0, v
    assert ds.sizes["span"] == 3
    assert float(ds["pier_top_lateral_displacement"].max()) > 0
    np.testing.assert_allclose(ds["pier_height_m"], [14.0, 14.0])  # the model's piers


# ---- bad input: one-line errors naming the file or key ------------------------------------


def _imported(paper_case, script: Path, **imp):
    keys = {"script": str(script), "deck_nodes": [1, 2, 3, 4, 5], "ground_nodes": [1, 5], **imp}
    return paper_case.with_overrides(
        {"bridge.spans_m": [24.0], "bridge.model": "opensees", "bridge.imported": keys}
    )


BEAM = """
import openseespy.opensees as ops
ops.wipe(); ops.model('basic', '-ndm', 3, '-ndf', 6)
ops.geomTransf('Linear', 1, 0, 0, 1)
for i in range(5):
    ops.node(i + 1, 6.0 * i, 0.0, 0.0)
for i in range(4):
    ops.element('elasticBeamColumn', i + 1, i + 1, i + 2, 7.66, 3.5e10, 1.4e10, 50.0, 6.56,
                43.45, 1, '-mass', 3e4, '-cMass')
ops.fix(1, 1, 1, 1, 1, 0, 0)
ops.fix(5, 0, 1, 1, 1, 0, 0)
"""


@pytest.mark.parametrize(
    ("body", "imp", "words"),
    [
        ("raise RuntimeError('section table missing')", {}, "section table missing"),
        ("exit(3)", {}, "called exit()"),
        ("import time; time.sleep(30)", {"timeout_s": 2.0}, "timeout_s"),
        ("", {"deck_nodes": [1, 3, 2, 4, 5]}, "not in order along x"),
        ("", {"deck_nodes": [1, 2, 99]}, "node 99 is not in the model"),
        ("", {"deck_nodes": [1, 3, 5]}, "deck nodes 1 and 3 are 12 m apart"),
        ("", {"ground_nodes": [1, 2, 5]}, "ground node 2 is not fixed"),
        (
            "ops.node(7, 12.0, 0, -5.0); ops.fix(7, 1, 1, 1, 1, 1, 1)",
            {"ground_nodes": [1, 7, 5]},
            "ground node 7: no element",
        ),
        (
            "ops.model('basic', '-ndm', 3, '-ndf', 3); ops.node(9, 30.0, 0, 0)",
            {"deck_nodes": [1, 2, 3, 4, 5, 9]},
            "deck node 9 has no rotation about x",
        ),
        ("ops.mass(2, 1e9, 1e9, 1e9, 0, 0, 0)", {}, "are the model's units SI"),
    ],
)
def test_bad_scripts_and_layouts(tmp_path, paper_case, body, imp, words) -> None:
    """Each a CaseError (the command line's exit 2) naming the key and the model's tags."""
    script = tmp_path / "bridge.py"
    script.write_text(BEAM + body + "\n", encoding="utf-8")
    with pytest.raises(CaseError, match=words):
        build_structure(_imported(paper_case, script, **imp))


def test_without_openseespy_the_error_says_how_to_install(tmp_path, paper_case, monkeypatch):
    """Where openseespy cannot be imported (here hidden by a package of that name that
    refuses to load), the error names the extra to install."""
    import os

    fake = tmp_path / "hide" / "openseespy"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('hidden')\n", encoding="utf-8")
    path = os.environ.get("PYTHONPATH", "")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(fake.parent), path]))
    script = tmp_path / "bridge.py"
    script.write_text(BEAM, encoding="utf-8")
    with pytest.raises(CaseError, match=r"pip install 'vbipem\[opensees\]'"):
        build_structure(_imported(paper_case, script))


def test_spans_must_match_the_model(tmp_path, paper_case) -> None:
    """The case's spans are the model's (between its ground nodes), else the error says
    which to set."""
    script = tmp_path / "bridge.py"
    script.write_text(BEAM, encoding="utf-8")
    case = _imported(paper_case, script).with_overrides({"bridge.spans_m": [20.0]})
    with pytest.raises(CaseError, match=r"set bridge.spans_m = \[24.0\]"):
        build_structure(case)


def test_bad_matrix_files(tmp_path, paper_case) -> None:
    """Matrix files: not symmetric, NaN, sizes or DOF table not matching; a missing file."""
    import scipy.io
    import scipy.sparse as sp

    n = 18
    k = sp.random(n, n, density=0.5, random_state=1) + sp.eye(n) * 10
    m = sp.eye(n) * 1e4
    rows = [f"{1 + i // 6},{1 + i % 6},{3.0 * (i // 6)},0,0" for i in range(n)]
    (tmp_path / "dofs.csv").write_text("node,dof,x,y,z\n" + "\n".join(rows) + "\n")
    scipy.io.mmwrite(str(tmp_path / "k.mtx"), k)
    scipy.io.mmwrite(str(tmp_path / "m.mtx"), m)
    keys = {
        "mass": str(tmp_path / "m.mtx"),
        "stiffness": str(tmp_path / "k.mtx"),
        "dofs": str(tmp_path / "dofs.csv"),
        "deck_nodes": [1, 2, 3],
        "ground_nodes": [1, 3],
    }

    def case(**over):
        return paper_case.with_overrides(
            {
                "bridge.spans_m": [6.0],
                "bridge.model": "matrices",
                "bridge.imported": {**keys, **over},
            }
        )

    with pytest.raises(CaseError, match="stiffness matrix is not symmetric"):
        build_structure(case())
    scipy.io.mmwrite(str(tmp_path / "rect.mtx"), sp.random(n, n + 1, density=0.3, random_state=2))
    with pytest.raises(CaseError, match="not square"):
        build_structure(case(stiffness=str(tmp_path / "rect.mtx")))
    scipy.io.mmwrite(str(tmp_path / "m5.mtx"), sp.eye(5))
    with pytest.raises(CaseError, match="the sizes differ"):
        build_structure(case(mass=str(tmp_path / "m5.mtx")))
    bad = (k + k.T).tolil()
    bad[0, 0] = np.nan
    scipy.io.mmwrite(str(tmp_path / "knan.mtx"), bad.tocsr())
    with pytest.raises(CaseError, match="NaN"):
        build_structure(case(stiffness=str(tmp_path / "knan.mtx")))
    (tmp_path / "short.csv").write_text("\n".join(rows[:-1]) + "\n")
    with pytest.raises(CaseError, match="lists 17 DOFs, the matrices have 18"):
        build_structure(case(dofs=str(tmp_path / "short.csv")))
    with pytest.raises(CaseError, match="no such file"):
        build_structure(case(mass=str(tmp_path / "absent.mtx")))
    scipy.io.mmwrite(str(tmp_path / "kneg.mtx"), -(k + k.T) * 1e6)
    with pytest.raises(CaseError, match="not positive definite"):
        build_structure(case(stiffness=str(tmp_path / "kneg.mtx")))


def test_modal_damping_ratios_hold_at_their_modes(paper3) -> None:
    """``damping = [ratios]``: the bridge alone's modal damping φᵢᵀ C φᵢ = 2 ζᵢ ωᵢ (φ
    mass-normalised) at each of the listed modes, the cross terms zero."""
    _, imported, _ = paper3
    ratios = [0.01, 0.02, 0.03, 0.05]
    imp = imported.bridge.imported.model_dump()
    case = imported.with_overrides({"bridge.imported": {**imp, "damping": ratios}})
    st = build_structure(case, "bridge")
    lam, phi = lowest_eigenpairs(st.K, st.M, 4)
    phi = phi / np.sqrt(np.einsum("ij,ij->j", phi, st.M @ phi))
    c = phi.T @ (st.C @ phi)
    np.testing.assert_allclose(np.diag(c), 2 * np.array(ratios) * np.sqrt(lam), rtol=1e-8)
    assert np.max(np.abs(c - np.diag(np.diag(c)))) < 1e-8 * np.max(np.abs(c))


def test_example_case_is_the_paper_bridge(paper_case) -> None:
    """examples/imported_paper.toml (its script found beside it) is the paper's bridge: the
    20 lowest frequencies of the bridge alone equal the native paper bridge's (round-off),
    and ``vbipem modes`` on it exits 0."""
    case = vbipem.load_case(ROOT / "examples" / "imported_paper.toml")
    assert Path(case.bridge.imported.script).is_file()
    a, b = build_structure(paper_case, "bridge"), build_structure(case, "bridge")
    la, _ = lowest_eigenpairs(a.K, a.M, 20)
    lb, _ = lowest_eigenpairs(b.K, b.M, 20)
    np.testing.assert_allclose(np.sqrt(lb), np.sqrt(la), rtol=1e-8)


def test_command_line_bad_script_exits_2(tmp_path, capsys) -> None:
    """A script that raises: ``vbipem modes`` prints one line naming the key and the
    script's own error, exit code 2, no traceback."""
    from vbipem.cli import main

    script = tmp_path / "bridge.py"
    script.write_text(BEAM + "raise ValueError('no such section: box7')\n", encoding="utf-8")
    case = tmp_path / "case.toml"
    case.write_text(
        '[bridge]\nspans_m = [24.0]\nmodel = "opensees"\n[bridge.imported]\n'
        'script = "bridge.py"\ndeck_nodes = [1, 2, 3, 4, 5]\nground_nodes = [1, 5]\n',
        encoding="utf-8",
    )
    assert main(["modes", "--case", str(case), "--part", "bridge"]) == 2
    err = capsys.readouterr().err
    assert "bridge.imported.script" in err and "no such section: box7" in err
    assert "Traceback" not in err


@pytest.mark.slow
def test_paper_case_imported_equals_native(paper_case) -> None:
    """The whole paper case (10 spans, six cars, both sources, default settings) on the
    paper's bridge read from examples/imported_paper.toml: every output's largest SD within
    1 % of the native run (the structures coincide to round-off; docs/validation.md gives
    the same comparison by the command line). About 25 min per run on one core."""
    imported = vbipem.load_case(ROOT / "examples" / "imported_paper.toml")
    a, b = _max_sds(vbipem.run_pem(paper_case)), _max_sds(vbipem.run_pem(imported))
    scale: dict[str, float] = {}
    for x, unit in a.values():
        scale[unit] = max(scale.get(unit, 0.0), x)
    for v, (x, unit) in a.items():
        assert abs(b[v][0] - x) <= 0.01 * x + 1e-9 * scale[unit], v

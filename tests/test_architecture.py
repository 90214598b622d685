"""The package's layers, enforced: no module imports a layer above its own, and no import cycles.

Every module under ``src/vbipem`` is parsed with :mod:`ast` (nothing is imported) and all its
``import`` statements are collected: module-level ones and those inside functions, methods
and classes, which run as late as the call but are imports all the same (a function-level
import that goes the wrong way usually hides a cycle).

The layers, lowest first (:data:`LAYERS`; a module belongs to the component whose dotted
name is the longest prefix of its own, the root ``vbipem`` only to itself):

==========  ==================================================================================
base        ``errors``, ``_version``, ``kinematics`` (wheelset positions x = x_w0 + V t, the
            end of the analysis), ``linalg`` (real operators on complex blocks), ``io``
            (result files: atomic netCDF write and read; it needs only ``errors``), ``forked``
            (one job split over forked worker processes)
excitation  the stochastic models (track spectra, seismic spectra, coherency, samples); they
            take plain numbers, never a case, so the case schema can check its names and
            parameters against their registries
case        ``config`` (the case schema, its limits and size estimate) and ``case_keys``
models      ``structure`` and ``vehicle``, each built from a case; independent of each other
coupling    Eq. 32's operator: M, C, K, F and the contact forces of the coupled system, no
            integrator coefficients
response    what is computed about the response: the output definitions and their stacked
            layout, and the first-passage statistics of PEM's spectral moments (``run_pem``
            applies them to its result, decisions.md D-331)
solvers     the one stepping loop (``solvers.integration.stepper``) and its formulations, the
            engine, the PEM and MCM drivers, the result datasets
studies     sweeps and source combinations over many runs
edge        ``vbipem`` itself, ``api``, ``cli``, ``cli_input`` (what it reads),
            ``cli_signals``, ``__main__``, ``compare``, ``plots``, ``progress``
==========  ==================================================================================

Rules checked:

- an import of a module of a higher layer fails, naming the importing module, its line and
  the imported module;
- two components of one layer may import each other only where the layer allows it
  (``peers``): base, case and edge do, structure and vehicle do not;
- imports inside ``if TYPE_CHECKING:`` blocks obey the layer rule too (annotations must not
  point upwards either), but they never run, so the cycle check leaves them out: a
  typing-only import back into a module's importer is how a runtime cycle is avoided;
- the module graph of the imports that run (module- and function-level, ``TYPE_CHECKING``
  blocks left out) has no cycle: its strongly connected components are single modules.
  Only the named module counts as imported (``from a.b import c`` imports ``a.b.c`` where
  that is a module, else ``a.b``), not the parent packages Python initialises on the way;
- every module of the package is in the table, and every component of the table exists;
- no module imports a private name (a leading underscore) of another package of vbipem,
  and the scripts and benchmarks import none (the tests may).
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
ROOT = "vbipem"


@dataclass(frozen=True)
class Layer:
    name: str
    #: dotted names of the components (packages or modules) of this layer
    components: tuple[str, ...]
    #: whether the components of this layer may import each other
    peers: bool = False


#: lowest first; a module may import its own component, the layers below it, and its layer's
#: other components where ``peers`` is set
LAYERS: tuple[Layer, ...] = (
    Layer(
        "base",
        (
            "vbipem.errors",
            "vbipem._version",
            "vbipem.kinematics",
            "vbipem.linalg",
            "vbipem.io",
            "vbipem.forked",
        ),
        peers=True,
    ),
    Layer("excitation", ("vbipem.excitation",)),
    Layer("case", ("vbipem.config", "vbipem.case_keys"), peers=True),
    Layer("models", ("vbipem.structure", "vbipem.vehicle")),
    Layer("coupling", ("vbipem.coupling",)),
    Layer("response", ("vbipem.response",)),
    Layer("solvers", ("vbipem.solvers",)),
    Layer("studies", ("vbipem.studies",)),
    Layer(
        "edge",
        (
            "vbipem",
            "vbipem.__main__",
            "vbipem.api",
            "vbipem.check_report",
            "vbipem.cli",
            "vbipem.cli_history",
            "vbipem.cli_draw",
            "vbipem.cli_files",
            "vbipem.cli_check",
            "vbipem.cli_input",
            "vbipem.cli_signals",
            "vbipem.compare",
            "vbipem.drawing",
            "vbipem.plots",
            "vbipem.progress",
        ),
        peers=True,
    ),
)


@dataclass(frozen=True)
class Import:
    """One imported module of a module: where, and whether only under TYPE_CHECKING."""

    target: str
    line: int
    typing_only: bool


def _modules() -> dict[str, Path]:
    """Every module of the package by dotted name (a package by its ``__init__``)."""
    out: dict[str, Path] = {}
    for path in sorted((SRC / ROOT).rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    """The absolute module named by a ``from … import`` (relative ones resolved)."""
    if not node.level:
        return node.module or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join([*base, *([node.module] if node.module else [])])


def _imports(module: str) -> list[Import]:
    """The package modules that ``module`` imports (see the module docstring)."""
    path = MODULES[module]
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_package = path.name == "__init__.py"
    found: list[Import] = []

    def add(name: str, line: int, typing_only: bool) -> None:
        imp = Import(name, line, typing_only)
        if (name == ROOT or name.startswith(ROOT + ".")) and imp not in found:
            found.append(imp)

    def visit(node: ast.AST, typing_only: bool) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.body:
                visit(child, True)
            for child in node.orelse:
                visit(child, typing_only)
            return
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name, node.lineno, typing_only)
        elif isinstance(node, ast.ImportFrom):
            parent = _resolve(module, is_package, node)
            for alias in node.names:
                sub = f"{parent}.{alias.name}"
                add(sub if sub in MODULES else parent, node.lineno, typing_only)
        for child in ast.iter_child_nodes(node):
            visit(child, typing_only)

    visit(tree, False)
    return found


IMPORTS = {m: _imports(m) for m in MODULES}


def _component(module: str) -> str | None:
    """The table component that ``module`` belongs to (longest dotted prefix)."""
    best = None
    for layer in LAYERS:
        for comp in layer.components:
            if module == comp or (comp != ROOT and module.startswith(comp + ".")):
                if best is None or len(comp) > len(best):
                    best = comp
    return best


def _layer_of(component: str) -> tuple[int, Layer]:
    for i, layer in enumerate(LAYERS):
        if component in layer.components:
            return i, layer
    raise KeyError(component)


def test_every_module_is_in_the_layer_table() -> None:
    missing = sorted(m for m in MODULES if _component(m) is None)
    assert not missing, f"modules in no layer of tests/test_architecture.py LAYERS: {missing}"


def test_every_component_of_the_table_exists() -> None:
    stale = [c for layer in LAYERS for c in layer.components if c not in MODULES]
    assert not stale, f"LAYERS names components that are not modules of the package: {stale}"


def _violation(module: str, imp: Import) -> str | None:
    """Why ``module`` may not make the import ``imp``, or None where it may."""
    src_comp, dst_comp = _component(module), _component(imp.target)
    if src_comp is None or dst_comp is None or src_comp == dst_comp:
        return None
    (i, src), (j, dst) = _layer_of(src_comp), _layer_of(dst_comp)
    kind = " (under TYPE_CHECKING)" if imp.typing_only else ""
    path = MODULES[module].relative_to(SRC.parent) if module in MODULES else module
    where = f"{path}:{imp.line}: {module} imports {imp.target}"
    if j > i:
        return f"{where}{kind}: layer {src.name!r} imports the higher layer {dst.name!r}"
    if j == i and not src.peers:
        return f"{where}{kind}: {src_comp} and {dst_comp} are independent parts of {src.name!r}"
    return None


def test_no_module_imports_a_higher_layer() -> None:
    problems = [
        why
        for module, imps in IMPORTS.items()
        for imp in imps
        if (why := _violation(module, imp)) is not None
    ]
    assert not problems, "wrong-way imports:\n" + "\n".join(problems)


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    out: list[list[str]] = []
    counter = 0
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, it = work[-1]
            nxt = next(it, None)
            if nxt is not None:
                if nxt not in index:
                    index[nxt] = low[nxt] = counter
                    counter += 1
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(sorted(graph[nxt]))))
                elif nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                scc = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    scc.append(w)
                    if w == node:
                        break
                if len(scc) > 1:
                    out.append(sorted(scc))
    return out


def _runtime_graph() -> dict[str, set[str]]:
    return {
        m: {i.target for i in imps if not i.typing_only and i.target != m and i.target in MODULES}
        for m, imps in IMPORTS.items()
    }


def test_no_import_cycles() -> None:
    graph = _runtime_graph()
    cycles = _cycles(graph)
    lines = []
    for scc in cycles:
        members = set(scc)
        edges = [
            f"    {m}:{i.line} imports {i.target}"
            for m in scc
            for i in IMPORTS[m]
            if i.target in members and not i.typing_only and i.target != m
        ]
        lines.append("  " + " <-> ".join(scc) + "\n" + "\n".join(edges))
    assert not cycles, "import cycles:\n" + "\n".join(lines)


# ---- the checker itself -----------------------------------------------------------------------
def test_the_cycle_finder_finds_cycles() -> None:
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert _cycles(g) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


@pytest.mark.parametrize(
    ("module", "target", "bad"),
    [
        ("vbipem.coupling.system", "vbipem.solvers.columns.engine", True),
        ("vbipem.solvers.columns.engine", "vbipem.coupling.system", False),
        ("vbipem.structure.modal", "vbipem.vehicle.train", True),
        ("vbipem.config", "vbipem.kinematics", False),
        ("vbipem.kinematics", "vbipem.config", True),
        ("vbipem.studies.sweep", "vbipem.compare", True),
        ("vbipem.cli", "vbipem.api", False),
    ],
)
def test_the_layer_rule(module: str, target: str, bad: bool) -> None:
    assert (_violation(module, Import(target, 1, False)) is not None) is bad


def test_function_level_and_type_checking_imports_are_seen() -> None:
    """The parser sees imports inside functions and marks TYPE_CHECKING ones."""
    assert any(not i.typing_only for i in IMPORTS["vbipem.api"])  # function-level ones
    typing_only = {i.target for m in MODULES for i in IMPORTS[m] if i.typing_only}
    assert any(t.startswith("vbipem.config") for t in typing_only)


# ---- sizes: functions and modules -------------------------------------------------------------
#: the packages whose functions are held to :data:`MAX_FUNCTION_LINES`
SIZE_CHECKED = ("solvers", "coupling", "structure", "excitation", "vehicle", "response")
#: lines of a function or method, from its ``def`` line to its last line (docstring included)
MAX_FUNCTION_LINES = 80
#: lines of any module of the package
MAX_MODULE_LINES = 600
#: the functions allowed over the limit, as ``<path under src/vbipem>::<qualified name>``;
#: each must still exceed it, so the list shrinks as they are split
LONG_FUNCTIONS: frozenset[str] = frozenset()


def _function_lengths(path: Path) -> dict[str, int]:
    """Lines of every function and method of a module by qualified name (``Class.method``,
    ``outer.inner``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    out: dict[str, int] = {}

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                name = f"{prefix}{child.name}"
                if not isinstance(child, ast.ClassDef):
                    out[name] = (child.end_lineno or child.lineno) - child.lineno + 1
                visit(child, name + ".")
            else:
                visit(child, prefix)

    visit(tree, "")
    return out


def _long_functions() -> dict[str, int]:
    found: dict[str, int] = {}
    for package in SIZE_CHECKED:
        for path in sorted((SRC / ROOT / package).rglob("*.py")):
            rel = path.relative_to(SRC / ROOT).as_posix()
            for name, n in _function_lengths(path).items():
                if n > MAX_FUNCTION_LINES:
                    found[f"{rel}::{name}"] = n
    return found


def test_no_function_exceeds_the_line_limit() -> None:
    found = _long_functions()
    over = {k: n for k, n in found.items() if k not in LONG_FUNCTIONS}
    assert not over, (
        f"functions over {MAX_FUNCTION_LINES} lines (split them along what they compute): "
        + ", ".join(f"{k} ({n})" for k, n in sorted(over.items()))
    )


def test_the_long_function_list_is_current() -> None:
    stale = sorted(LONG_FUNCTIONS - set(_long_functions()))
    assert not stale, (
        f"no longer over {MAX_FUNCTION_LINES} lines (or gone): remove from LONG_FUNCTIONS: "
        + ", ".join(stale)
    )


def test_no_module_exceeds_the_line_limit() -> None:
    over = {
        m: n
        for m, path in MODULES.items()
        if (n := len(path.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES
    }
    assert not over, f"modules over {MAX_MODULE_LINES} lines: {over}"


def test_the_size_checks_measure_what_they_say(tmp_path: Path) -> None:
    body = "\n".join(f"    x{i} = {i}" for i in range(3))
    nested = "class C:\n    def m(self):\n        def inner():\n            pass\n"
    path = tmp_path / "m.py"
    path.write_text(f"def f():\n{body}\n\n\n{nested}")
    assert _function_lengths(path) == {"f": 4, "C.m": 3, "C.m.inner": 2}


# ---- private names ------------------------------------------------------------------------------
def _package_of(module: str) -> str:
    """The package a module of vbipem belongs to for the private-name rule: its first two
    dotted parts (``vbipem.solvers``), or the module itself at the top (``vbipem.api``)."""
    return ".".join(module.split(".")[:2])


def _private_imports(path: Path, module: str | None) -> list[str]:
    """``from vbipem… import _name`` in ``path`` where ``_name`` is a private name of another
    package than ``module``'s (any vbipem package where ``module`` is None: code outside the
    package). A private name imported under a public alias counts too."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_package = path.name == "__init__.py"
    out = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.ImportFrom):
            continue
        parent = _resolve(module, is_package, node) if module else (node.module or "")
        if not (parent == ROOT or parent.startswith(ROOT + ".")):
            continue
        for alias in node.names:
            name = alias.name
            if not name.startswith("_") or name.startswith("__"):
                continue
            target = f"{parent}.{name}" if f"{parent}.{name}" in MODULES else parent
            if module is not None and _package_of(target) == _package_of(module):
                continue
            where = path.relative_to(SRC.parent) if path.is_relative_to(SRC.parent) else path
            out.append(f"{where}:{node.lineno}: {parent} import {name}")
    return out


def test_no_private_name_is_imported_across_packages() -> None:
    """A name with a leading underscore is its package's own: other packages of vbipem, the
    scripts and the benchmarks use public names only (the tests may reach inside)."""
    found = [p for m, path in MODULES.items() for p in _private_imports(path, m)]
    for folder in ("scripts", "benchmarks"):
        for path in sorted((SRC.parent / folder).rglob("*.py")):
            found += _private_imports(path, None)
    assert not found, "private names imported across packages:\n" + "\n".join(found)


def test_the_private_name_check_sees_them(tmp_path: Path) -> None:
    path = tmp_path / "m.py"
    path.write_text(
        "from vbipem.solvers.drivers.mcm import _ground_grid\n"
        "from vbipem.solvers.drivers.mcm import mcm_driver\n"
    )
    assert len(_private_imports(path, None)) == 1  # a script
    assert len(_private_imports(path, "vbipem.structure.modal")) == 1  # another package
    assert _private_imports(path, "vbipem.solvers.drivers.history") == []  # its own package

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
solvers     five rooms, lowest first: ``solvers.integration`` (the one stepping loop, its
            formulations, the step's inputs, the shared per-step operator),
            ``solvers.blocks`` (the excitation blocks: their contract, the sources' blocks,
            the approach ground), ``solvers.columns`` (the engine, the PEM column sums in
            one process, forked or on Dask), ``solvers.sizing`` (the frequency grids and
            the dry run's estimate) and ``solvers.drivers`` (PEM, MCM, the deterministic
            and recorded histories, one case by its method, a model built once)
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
  point upwards either);
- the module graph of all imports (module- and function-level and those under
  ``TYPE_CHECKING``: a typing-only import back into a module's importer is a cycle of the
  design all the same) has no cycle: its strongly connected components are single modules,
  and the test names the modules of a cycle and the import lines that close it.
  ``from a.b import c`` imports ``a.b`` (it reads that namespace) and ``a.b.c`` where that
  is a module; ``import a.b.c`` imports ``a.b.c``; the parent packages Python initialises on
  the way do not count. So a package whose ``__init__`` re-exports its submodules is in a
  cycle only where a submodule imports the package back (``from pkg import _helpers`` in
  ``pkg.sub``), directly or through other modules;
- every module of the package is in the table, and every component of the table exists;
- no module imports or reaches a private name (a leading underscore) of another package of
  vbipem (``from vbipem.x import _name``, ``import vbipem.x._name``, ``vbipem.x._name`` or
  ``m._name`` for a module ``m`` of vbipem), and the scripts and benchmarks none at all (the
  tests may). A module's package is the sub-package that holds it (``vbipem.solvers.drivers``
  for ``vbipem.solvers.drivers.mcm``), a module directly under ``vbipem`` its own.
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
    # the solvers' rooms, lowest first; the ``vbipem.solvers`` namespace itself holds nothing
    Layer("solvers.integration", ("vbipem.solvers", "vbipem.solvers.integration")),
    Layer("solvers.blocks", ("vbipem.solvers.blocks",)),
    Layer("solvers.columns", ("vbipem.solvers.columns",)),
    Layer("solvers.sizing", ("vbipem.solvers.sizing",)),
    Layer("solvers.drivers", ("vbipem.solvers.drivers",)),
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


def _modules(src: Path = SRC) -> dict[str, Path]:
    """Every module of the package under ``src`` by dotted name (a package by its
    ``__init__``)."""
    out: dict[str, Path] = {}
    for path in sorted((src / ROOT).rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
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


def _imports(module: str, modules: dict[str, Path] | None = None) -> list[Import]:
    """The package modules that ``module`` imports (see the module docstring); ``modules``:
    the package's modules (default :data:`MODULES`)."""
    modules = MODULES if modules is None else modules
    path = modules[module]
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
            add(parent, node.lineno, typing_only)  # its namespace is read
            for alias in node.names:
                sub = f"{parent}.{alias.name}"
                if sub in modules:
                    add(sub, node.lineno, typing_only)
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


def _import_graph(imports: dict[str, list[Import]]) -> dict[str, set[str]]:
    """Every module's imported modules of the package, typing-only ones included."""
    return {
        m: {i.target for i in imps if i.target != m and i.target in imports}
        for m, imps in imports.items()
    }


def _cycle_report(imports: dict[str, list[Import]]) -> list[str]:
    """Each cycle of the import graph: its modules and the imports between them."""
    lines = []
    for scc in _cycles(_import_graph(imports)):
        members = set(scc)
        edges = [
            f"    {m}:{i.line} imports {i.target}"
            + (" (under TYPE_CHECKING)" if i.typing_only else "")
            for m in scc
            for i in imports[m]
            if i.target in members and i.target != m
        ]
        lines.append("  " + " <-> ".join(scc) + "\n" + "\n".join(edges))
    return lines


def test_no_import_cycles() -> None:
    lines = _cycle_report(IMPORTS)
    assert not lines, "import cycles:\n" + "\n".join(lines)


# ---- the checker itself -----------------------------------------------------------------------
def test_the_cycle_finder_finds_cycles() -> None:
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert _cycles(g) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def _parsed(tmp_path: Path, files: dict[str, str]) -> dict[str, list[Import]]:
    """The imports of a throwaway package ``vbipem`` of ``files`` (path → source)."""
    root = tmp_path / "src"
    for rel, text in files.items():
        path = root / ROOT / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    modules = _modules(root)
    return {m: _imports(m, modules) for m in modules}


def test_the_cycle_check_sees_typing_only_and_package_cycles(tmp_path: Path) -> None:
    """A typing-only import back is a cycle, and so is a submodule that imports its package
    back; a package that only re-exports its submodules is none."""
    tc = "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from vbipem.a import A\n"
    files = {
        "__init__.py": "",
        "a.py": "from vbipem.b import f\n",
        "b.py": tc,
        "p/__init__.py": "from vbipem.p.s import g\nfrom vbipem.p.t import h\n",
        "p/s.py": "def g(): ...\n",
        "p/t.py": "from vbipem.p import s\ndef h(): ...\n",
    }
    report = _cycle_report(_parsed(tmp_path, files))
    assert len(report) == 2, report
    assert "vbipem.a <-> vbipem.b" in report[0]
    assert "vbipem.b:3 imports vbipem.a (under TYPE_CHECKING)" in report[0]
    assert "vbipem.p <-> vbipem.p.t" in report[1]  # p.s, re-exported only, is in none
    fixed = {**files, "b.py": "", "p/t.py": "import vbipem.p.s as s\ndef h(): ...\n"}
    assert _cycle_report(_parsed(tmp_path / "fixed", fixed)) == []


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
        ("vbipem.solvers.integration.stepper", "vbipem.solvers.columns.engine", True),
        ("vbipem.solvers.blocks.source_blocks", "vbipem.solvers.integration.newmark", False),
        ("vbipem.solvers.columns.engine", "vbipem.solvers.drivers.pem", True),
        ("vbipem.solvers.sizing.frequency_rule", "vbipem.solvers.blocks.source_blocks", False),
        ("vbipem.solvers.sizing.auto_frequencies", "vbipem.solvers.drivers.mcm", True),
        ("vbipem.solvers.drivers.pem", "vbipem.solvers.sizing.frequency_rule", False),
        ("vbipem.response.outputs", "vbipem.solvers.integration.stepper", True),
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
    """The package a module of vbipem belongs to for the private-name rule: the sub-package
    that holds it (``vbipem.solvers.drivers`` for ``vbipem.solvers.drivers.mcm``; a package
    is its own), or the module itself directly under the root (``vbipem.api``)."""
    parts = module.split(".")
    if len(parts) <= 2 or (module in MODULES and MODULES[module].name == "__init__.py"):
        return module
    return ".".join(parts[:-1])


def _is_private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def _owner(target: str, name: str | None) -> str | None:
    """The package whose own ``name`` of module ``target`` is (``name`` None: the module
    itself), or None where nothing private is reached. A private module below a package
    (``vbipem.excitation._checks``) is that package's."""
    if name is not None and _is_private(name):
        return _package_of(target)
    parts = target.split(".")
    for k in range(2, len(parts)):  # below the root's own modules (``vbipem._version``)
        if _is_private(parts[k]):
            return ".".join(parts[:k])
    return None


def _dotted(node: ast.expr) -> str | None:
    """``a.b.c`` of a chain of attributes on a name, or None."""
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        base = _dotted(node.value)
        return None if base is None else f"{base}.{node.attr}"
    return None


def _private_uses(path: Path, module: str | None) -> list[str]:
    """Where ``path`` imports or reaches a private name of a vbipem package other than
    ``module``'s (any, where ``module`` is None: code outside the package): ``from vbipem.x
    import _name`` (under any alias), ``import vbipem.x._m``, ``from vbipem.x._m import y``,
    ``vbipem.x._name`` and ``m._name`` for a module ``m`` of vbipem bound by an import."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_package = path.name == "__init__.py"
    where = path.relative_to(SRC.parent) if path.is_relative_to(SRC.parent) else path
    out: list[str] = []
    aliases: dict[str, str] = {}  # local name → module of vbipem

    def check(target: str, name: str | None, line: int, text: str) -> None:
        owner = _owner(target, name)
        if owner is not None and (module is None or _package_of(module) != owner):
            out.append(f"{where}:{line}: {text}")

    def ours(name: str) -> bool:
        return name == ROOT or name.startswith(ROOT + ".")

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if ours(alias.name):
                    check(alias.name, None, node.lineno, f"import {alias.name}")
                    if alias.asname:
                        aliases[alias.asname] = alias.name
        elif isinstance(node, ast.ImportFrom):
            parent = _resolve(module, is_package, node) if module else (node.module or "")
            if not ours(parent):
                continue
            for alias in node.names:
                sub = f"{parent}.{alias.name}"
                if sub in MODULES:
                    aliases[alias.asname or alias.name] = sub
                check(parent, alias.name, node.lineno, f"{parent} import {alias.name}")
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _is_private(node.attr):
            base = _dotted(node.value)
            if base is None:
                continue
            head, _, rest = base.partition(".")
            target = aliases.get(head, head if head == ROOT else "")
            target = f"{target}.{rest}" if target and rest else target
            if target in MODULES:
                check(target, node.attr, node.lineno, f"{target}.{node.attr}")
    return out


def test_no_private_name_is_used_across_packages() -> None:
    """A name with a leading underscore is its package's own: other packages of vbipem, the
    scripts and the benchmarks use public names only (the tests may reach inside)."""
    found = [p for m, path in MODULES.items() for p in _private_uses(path, m)]
    for folder in ("scripts", "benchmarks"):
        for path in sorted((SRC.parent / folder).rglob("*.py")):
            found += _private_uses(path, None)
    assert not found, "private names used across packages:\n" + "\n".join(found)


def test_the_private_name_check_sees_them(tmp_path: Path) -> None:
    path = tmp_path / "m.py"
    path.write_text(
        "from vbipem.solvers.drivers.mcm import _ground_grid\n"
        "from vbipem.solvers.drivers.mcm import mcm_driver\n"
    )
    assert len(_private_uses(path, None)) == 1  # a script
    assert len(_private_uses(path, "vbipem.structure.modal")) == 1  # another package
    assert len(_private_uses(path, "vbipem.solvers.columns.engine")) == 1  # another room
    assert _private_uses(path, "vbipem.solvers.drivers.history") == []  # its own package
    path.write_text(
        "import vbipem.solvers.drivers.mcm\n"
        "import vbipem.coupling.system as cs\n"
        "from vbipem.solvers.drivers import pem\n"
        "import vbipem.excitation._checks as checks\n"
        "from vbipem.excitation._checks import positive\n"
        "a = vbipem.solvers.drivers.mcm._ground_grid\n"
        "b = cs._gather(pem._private, pem.public)\n"
        "c = vbipem.solvers.drivers.mcm.mcm_driver\n"
    )
    found = _private_uses(path, "vbipem.structure.modal")
    assert [f.split(": ", 1)[1] for f in found] == [
        "import vbipem.excitation._checks",
        "vbipem.excitation._checks import positive",
        "vbipem.solvers.drivers.mcm._ground_grid",
        "vbipem.coupling.system._gather",
        "vbipem.solvers.drivers.pem._private",
    ], found
    assert [f for f in _private_uses(path, "vbipem.excitation.seismic") if "_checks" in f] == []

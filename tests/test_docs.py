"""The documentation site's sources: navigation, links, the tutorial notebook, the hook,
and the Python snippets of README.md and docs/*.md, which are run.

The site itself is built by ``mkdocs build --strict`` (``pip install -e '.[docs]'``), which
checks every link between pages and executes the notebook; these tests need none of the
documentation packages and catch the mistakes that are cheap to catch.

The snippets: every ```python block of a page runs, in the page's order and in one
namespace (a later block uses what an earlier one defined), in an empty folder holding
``results/paper.nc``. A block whose first line is ``# not run: <reason>`` is skipped, its
reason visible on the page. The snippets show usage, not results, so they run on cheap
numerics: every case that ``vbipem.load_case`` returns while they run has
:data:`CHEAP_NUMERICS` laid over it (a coarse mesh, the modal rail, few modes and
frequencies, one worker; the snippet's own overrides still apply on top), MCM sample
counts are capped at :data:`MAX_SAMPLES`, and ``results/paper.nc`` is such a run of the
paper case with one car.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
MKDOCS = ROOT / "mkdocs.yml"

#: files outside the repository, which no page may cite
OUTSIDE = ("_pending/", "paper-method.md", "coupled-system.md", "more-models.md", "INTERFACE.md")


def nav_files() -> list[str]:
    text = MKDOCS.read_text(encoding="utf-8")
    nav = text.split("\nnav:\n", 1)[1].split("\n\n", 1)[0]
    return re.findall(r"([\w/.-]+\.(?:md|ipynb))\s*$", nav, flags=re.MULTILINE)


def test_every_nav_entry_exists_and_every_page_is_in_the_nav() -> None:
    listed = nav_files()
    assert "index.md" in listed and "tutorial.ipynb" in listed
    for name in listed:
        assert (DOCS / name).is_file(), name
    pages = {p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.md")}
    pages |= {p.relative_to(DOCS).as_posix() for p in DOCS.rglob("*.ipynb")}
    assert pages - set(listed) == set(), "pages missing from the nav of mkdocs.yml"


@pytest.mark.parametrize("page", sorted(p.name for p in DOCS.glob("*.md")))
def test_pages_cite_only_files_of_the_repository(page: str) -> None:
    text = (DOCS / page).read_text(encoding="utf-8")
    for name in OUTSIDE:
        assert name not in text, f"{page} cites {name}"


#: phrases that tell how the software was made rather than what it is: work periods (numbered
#: or not), issue numbers, increments, changes and the code before them, helpers, the notes
#: folder, decision groups named by their issue's prefix
HISTORY = (
    r"\bsessions?\b",
    r"\bsittings?\b",
    r"\b(?:before|after|since) (?:the|this|that) (?:change|refactor(?:ing)?)\b",
    r"\b(?:earlier|older|previous|former) (?:code|version|sitting|session)s?\b",
    r"\bthe code before\b",
    r"\bhelpers?\b",
    r"\bissues?[ -]?#?\s*\d",
    r"\bincrements?\b",
    r"_pending",
    r"\bprefix (?-i:[A-Z]{1,3})\b",
    r"\bnot my file\b",
    r"\bsee the report\b",
    r"\bthis time\b",
)
#: legitimate uses of those words, removed before the search
HISTORY_ALLOWED = ("state increment", "time increment", "load increment", "increment of")


def _history(text: str) -> list[str]:
    for phrase in HISTORY_ALLOWED:
        text = re.sub(re.escape(phrase), "", text, flags=re.IGNORECASE)
    return [m.group(0) for p in HISTORY for m in re.finditer(p, text, flags=re.IGNORECASE)]


def _pages_and_readme() -> list[Path]:
    return [*sorted(DOCS.glob("*.md")), ROOT / "README.md"]


@pytest.mark.parametrize("page", _pages_and_readme(), ids=lambda p: p.name)
def test_pages_describe_the_software_not_its_history(page: Path) -> None:
    """No work periods ("session 3"), issue numbers ("issue 7") or increments: a reader of the
    project has none of them. A comparison is stated by what differs (the method, the
    setting, the code path), not by when."""
    found = _history(page.read_text(encoding="utf-8"))
    assert not found, f"{page.name}: {sorted(set(found))}"


def test_history_patterns_catch_what_they_should() -> None:
    assert _history("Since session 3 the default is 1 s (issue 9; prefix FP)") == [
        "session",
        "issue 9",
        "prefix FP",
    ]
    assert _history("the first increment") and _history("issue #12") and _history("issue-5")
    assert _history("in the seventh sitting") == ["sitting"]
    assert _history("measured before the change; earlier code") == [
        "before the change",
        "earlier code",
    ]
    assert _history("Sittings differ; the code before it; a helper") == [
        "Sittings",
        "the code before",
        "helper",
    ]
    assert not _history("first-passage running safety; the state increment y; an open issue")
    assert not _history("a change of the case; before the first time step; the code path")
    assert not _history("the prefix of a name")


#: code that states where a formula or convention is written down must point into the
#: repository: a docs page (docs/conventions.md sections, docs/decisions.md D-n,
#: docs/result-files.md, ...) or the paper's equation and table numbers
CODE_DIRS = ("src", "tests", "benchmarks", "scripts")
OUTSIDE_CODE = (*OUTSIDE, "shared/reference", "docs/_pending")


def _code_files() -> list[Path]:
    files = []
    for d in CODE_DIRS:
        for ext in ("*.py", "*.toml"):
            files += [p for p in (ROOT / d).rglob(ext) if p != Path(__file__).resolve()]
    return sorted(files)


def test_code_cites_only_files_of_the_repository() -> None:
    pages = {p.name for p in DOCS.rglob("*.md")} | {"README.md"}
    cited = re.compile(r"[\w./-]*?([\w-]+\.md)\b")
    bad = []
    for path in _code_files():
        text = path.read_text(encoding="utf-8")
        rel = path.relative_to(ROOT).as_posix()
        bad += [f"{rel}: {name}" for name in OUTSIDE_CODE if name in text]
        bad += [f"{rel}: {m.group(0)}" for m in cited.finditer(text) if m.group(1) not in pages]
    assert not bad, "citations of files outside the repository:\n" + "\n".join(bad)


def test_code_comments_name_no_sessions_or_issue_numbers() -> None:
    """Comments and docstrings: no numbered sessions, issue numbers, sittings, or "before the
    change" (the code states what it does; a reader has no earlier code)."""
    pattern = re.compile(
        r"\b[Ss]ession [0-9]|\b[Ii]ssues? ?#?[0-9]|\b[Ii]ssue-[0-9]|\b[Ss]ittings?\b"
        r"|\b(?:[Bb]efore|[Aa]fter) (?:the|this|that) change\b"
    )
    bad = []
    for path in _code_files():
        for k, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if pattern.search(line):
                bad.append(f"{path.relative_to(ROOT).as_posix()}:{k}: {line.strip()}")
    assert not bad, "\n".join(bad)


def test_relative_links_point_at_existing_files() -> None:
    link = re.compile(r"\]\(([^)\s#]+)(?:#[^)]*)?\)")
    for page in DOCS.rglob("*.md"):
        for target in link.findall(page.read_text(encoding="utf-8")):
            if re.match(r"[a-z]+:", target):
                continue
            assert (page.parent / target).exists(), f"{page.name}: {target}"


@pytest.mark.parametrize(
    ("package", "page"),
    [("excitation", "excitation.md"), ("response", "response.md"), ("studies", "studies.md")],
)
def test_api_pages_cover_every_public_module(package: str, page: str) -> None:
    """A new module of these packages needs its ``::: vbipem.<package>.<module>`` line."""
    text = (DOCS / "api" / page).read_text(encoding="utf-8")
    for module in sorted((ROOT / "src" / "vbipem" / package).glob("*.py")):
        if module.stem.startswith("_"):
            continue
        assert f"::: vbipem.{package}.{module.stem}" in text, f"api/{page}: {module.stem}"


def test_tutorial_notebook_is_stored_without_outputs() -> None:
    nb = json.loads((DOCS / "tutorial.ipynb").read_text(encoding="utf-8"))
    assert nb["metadata"]["kernelspec"]["name"] == "python3"
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert code, "the tutorial has no code"
    for cell in code:
        assert cell.get("outputs", []) == [], "outputs belong to the build, not the repository"
        assert cell.get("execution_count") is None


def test_generated_pages_keep_their_markers() -> None:
    hook = (DOCS / "hooks" / "generated.py").read_text(encoding="utf-8")
    assert "hooks/generated.py" in MKDOCS.read_text(encoding="utf-8")
    for page, marker in (
        ("case-keys.md", "<!-- vbipem:case-keys -->"),
        ("result-files.md", "<!-- vbipem:result-variables -->"),
    ):
        assert marker in hook
        assert marker in (DOCS / page).read_text(encoding="utf-8"), page


# ---- the Python snippets of the pages --------------------------------------------------------

#: laid over every case the snippets load: cheap numerics, the same keys and outputs
CHEAP_NUMERICS: dict[str, Any] = {
    "bridge.elements_per_span": 4,
    "analysis.rail_model": "modal",
    "analysis.n_modes": 20,
    "analysis.n_frequencies": 6,
    "analysis.dt_s": 0.005,
    "analysis.run_in_s": 0.0,
    "analysis.workers": 1,
}
#: MCM sample counts above this run with this many (nested counts are kept distinct)
MAX_SAMPLES = 20

NOT_RUN = re.compile(r"#\s*not run:\s*\S")


def python_blocks(page: Path) -> list[tuple[int, str]]:
    """The ```python blocks of ``page``: (line of the fence, code)."""
    text = page.read_text(encoding="utf-8")
    return [
        (text[: m.start()].count("\n") + 1, m.group(1))
        for m in re.finditer(r"^```python[^\n]*\n(.*?)^```", text, flags=re.S | re.M)
    ]


def _pages_with_code() -> list[Path]:
    return [p for p in _pages_and_readme() if python_blocks(p)]


def test_not_run_marker_needs_a_reason() -> None:
    for page in _pages_and_readme():
        for line, code in python_blocks(page):
            first = code.splitlines()[0] if code.strip() else ""
            if "not run" in first:
                assert NOT_RUN.match(first), f"{page.name}:{line}: say why it is not run"


@pytest.fixture(scope="module")
def docs_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with ``results/paper.nc``: the paper case on the cheap numerics, one car."""
    from vbipem.config import load_case
    from vbipem.io import write_dataset
    from vbipem.solvers.drivers.pem import pem_driver

    folder = tmp_path_factory.mktemp("docs")
    case = load_case("paper").with_overrides({**CHEAP_NUMERICS, "train.cars": ["motor"]})
    write_dataset(pem_driver(case), folder / "results" / "paper.nc")
    return folder


@pytest.fixture
def cheap_vbipem(monkeypatch: pytest.MonkeyPatch) -> None:
    """``vbipem.load_case`` with :data:`CHEAP_NUMERICS`, MCM counts capped."""
    import matplotlib

    matplotlib.use("Agg")
    import vbipem
    import vbipem.api

    real_load = vbipem.load_case

    def load_case(*args: Any, **kwargs: Any) -> Any:
        return real_load(*args, **kwargs).with_overrides(CHEAP_NUMERICS)

    def capped(run: Any) -> Any:
        def call(*args: Any, **kwargs: Any) -> Any:
            if kwargs.get("samples") is not None:
                kwargs["samples"] = min(kwargs["samples"], MAX_SAMPLES)
            if kwargs.get("nested") is not None:
                n = sorted(kwargs["nested"])
                kwargs["nested"] = [min(x, MAX_SAMPLES + i) for i, x in enumerate(n)]
            return run(*args, **kwargs)

        return call

    monkeypatch.setattr(vbipem, "load_case", load_case)
    monkeypatch.setattr(vbipem, "run_mcm", capped(vbipem.run_mcm))
    monkeypatch.setattr(vbipem.api.Model, "run_mcm", capped(vbipem.api.Model.run_mcm))


@pytest.mark.parametrize("page", _pages_with_code(), ids=lambda p: p.name)
def test_python_snippets_run(
    page: Path, docs_folder: Path, cheap_vbipem: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    import matplotlib.pyplot as plt

    monkeypatch.chdir(docs_folder)
    try:
        run_blocks(page.name, python_blocks(page))
    finally:
        plt.close("all")


def run_blocks(name: str, blocks: list[tuple[int, str]]) -> None:
    """Run ``blocks`` of page ``name`` in order in one namespace, skipping the not-run ones;
    a failing block is an AssertionError naming the page and the block's line."""
    namespace: dict[str, Any] = {"__name__": "docs_snippet"}
    for line, code in blocks:
        if NOT_RUN.match(code.lstrip()):
            continue
        try:
            exec(compile(code, f"{name}:{line}", "exec"), namespace)
        except Exception as exc:
            raise AssertionError(f"{name}, the block at line {line}: {exc!r}") from exc


def test_a_drifted_snippet_fails_and_a_marked_one_is_skipped() -> None:
    run_blocks("p.md", [(1, "x = 1\n"), (5, "# not run: needs a cluster\nraise SystemError\n")])
    with pytest.raises(AssertionError, match=r"p\.md, the block at line 9: .*renamed"):
        run_blocks("p.md", [(1, "import vbipem\n"), (9, "vbipem.renamed()\n")])


def test_decisions_have_one_numbering_and_every_citation_exists() -> None:
    """docs/decisions.md: every entry is a list item led by a bold ``D-n`` (one numbering,
    no other prefixes), each number once; every ``D-n`` cited by the pages, README and code
    is an entry, and none cites a decision by another prefix."""
    text = (DOCS / "decisions.md").read_text(encoding="utf-8")
    leads = re.findall(r"^\s*(?:[-*]\s+)?\*\*([A-Z]+)-(\d+)\b", text, flags=re.MULTILINE)
    assert leads and {prefix for prefix, _ in leads} == {"D"}, sorted({p for p, _ in leads})
    entries = re.findall(r"^- \*\*D-(\d+)\b", text, flags=re.MULTILINE)
    assert len(entries) == len(leads), "an entry that is not a list item"
    assert len(entries) == len(set(entries)), "a D-number used twice"
    cited = re.compile(r"(?<![\w-])D-(\d+)\b")
    #: decision numbers with a prefix other than D (one numbering only)
    other = re.compile(r"(?<![\w-])(?:TS|C|FP|K|O)-\d+\b")
    bad = []
    for path in [*_pages_and_readme(), *_code_files()]:
        rel = path.relative_to(ROOT).as_posix()
        text = path.read_text(encoding="utf-8")
        bad += [f"{rel}: D-{m.group(1)}" for m in cited.finditer(text) if m.group(1) not in entries]
        bad += [f"{rel}: {m.group(0)}" for m in other.finditer(text)]
    assert not bad, "citations of decisions that do not exist:\n" + "\n".join(bad)

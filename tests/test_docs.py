"""The documentation site's sources: navigation, links, the tutorial notebook, the hook.

The site itself is built by ``mkdocs build --strict`` (``pip install -e '.[docs]'``), which
checks every link between pages and executes the notebook; these tests need none of the
documentation packages and catch the mistakes that are cheap to catch.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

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


#: phrases that tell how the software was made rather than what it is: numbered work periods,
#: issue numbers, increments, the notes folder, decision groups named by their issue's prefix
HISTORY = (
    r"\bsessions?\b",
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
    assert not _history("first-passage running safety; the state increment y; an open issue")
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
    pattern = re.compile(r"\b[Ss]ession [0-9]|\b[Ii]ssues? ?#?[0-9]|\b[Ii]ssue-[0-9]")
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

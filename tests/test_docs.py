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

#: files that the pages once cited but that are not part of the repository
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

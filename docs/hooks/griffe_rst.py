"""Griffe extension: the reStructuredText bits of vbipem's docstrings, as Markdown.

The docstrings are numpydoc with a few Sphinx constructs that mkdocstrings would print
literally. This extension rewrites them when the API reference is built (the source is not
changed):

* ``.. math::`` blocks → ``$$ … $$`` and ``:math:`x``` → ``$x$`` (rendered by MathJax
  through ``pymdownx.arithmatex``);
* cross-reference roles (``:func:`~vbipem.excitation.modulation```, ``:class:`Case```) →
  inline code with the name as Sphinx would show it;
* a paragraph ending in ``::`` (a literal block follows) → ``:``;
* a doctest (``>>>`` lines) outside an Examples section → a fenced ``pycon`` block.
"""

from __future__ import annotations

import re
from typing import Any

import griffe

_ROLE = re.compile(
    r":(?:py:)?(?:func|class|meth|attr|data|mod|obj|exc|const|ref|term):`(~?)([^`<]+?)(?:\s*<[^>]+>)?`"
)
_MATH_ROLE = re.compile(r":math:`([^`]+)`")
_MATH_DIRECTIVE = re.compile(r"^(\s*)\.\. math::\s*(.*)$")


def _role(m: re.Match[str]) -> str:
    tilde, target = m.group(1), m.group(2).strip()
    shown = target.rsplit(".", 1)[-1] if tilde else target
    return f"`{shown}`"


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def _math_blocks(lines: list[str]) -> list[str]:
    out: list[str] = []
    i = 0
    while i < len(lines):
        m = _MATH_DIRECTIVE.match(lines[i])
        if not m:
            out.append(lines[i])
            i += 1
            continue
        pad, first = m.group(1), m.group(2).strip()
        body = [first] if first else []
        i += 1
        while i < len(lines) and (not lines[i].strip() or _indent(lines[i]) > len(pad)):
            body.append(lines[i].strip())
            i += 1
        while body and not body[-1]:
            body.pop()
        while body and not body[0]:
            body.pop(0)
        out += [f"{pad}$$", *(f"{pad}{b}" for b in body), f"{pad}$$", ""]
    return out


def _doctests(lines: list[str]) -> list[str]:
    out: list[str] = []
    i = 0
    fenced = examples = False
    while i < len(lines):
        line = lines[i]
        if line.lstrip().startswith("```"):
            fenced = not fenced
        if i + 1 < len(lines) and re.fullmatch(r"\s*-{3,}\s*", lines[i + 1]):
            examples = line.strip() in ("Examples", "Example")  # numpydoc parses these
        if fenced or examples or not line.lstrip().startswith(">>>"):
            out.append(line)
            i += 1
            continue
        pad = line[: _indent(line)]
        block = []
        while i < len(lines) and lines[i].strip():
            block.append(lines[i][len(pad) :] if lines[i].startswith(pad) else lines[i].strip())
            i += 1
        out += [f"{pad}```pycon", *(f"{pad}{b}" for b in block), f"{pad}```"]
    return out


def markdown(text: str) -> str:
    """The docstring ``text`` with the rewrites above applied."""
    lines = _math_blocks(text.split("\n"))
    lines = _doctests(lines)
    text = "\n".join(lines)
    text = _MATH_ROLE.sub(lambda m: f"${m.group(1)}$", text)
    text = _ROLE.sub(_role, text)
    return re.sub(r"(\S)::$", r"\1:", text, flags=re.MULTILINE)


class RstToMarkdown(griffe.Extension):
    """Rewrite every docstring once the object tree is complete."""

    def on_object(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.is_alias or obj.docstring is None:
            return
        obj.docstring.value = markdown(obj.docstring.value)

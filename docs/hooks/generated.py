"""MkDocs hook: pages whose tables are generated from the installed vbipem at build time.

* ``case-keys.md``: the marker ``<!-- vbipem:case-keys -->`` is replaced by the output of
  ``python -m vbipem case keys --format markdown`` (every case key with unit, default,
  allowed range and meaning).
* ``result-files.md``: the marker ``<!-- vbipem:result-variables -->`` is replaced by a table
  of the variables of a real PEM result of a one-span, one-car case (name, dimensions,
  units, long name), so the table cannot drift from the code that writes result files.

A failing command fails the build: a page that says less than the code would be wrong.
"""

from __future__ import annotations

import logging
import re
import subprocess
import sys
from typing import Any

from mkdocs.exceptions import PluginError

log = logging.getLogger("mkdocs.hooks.vbipem")

CASE_KEYS_MARKER = "<!-- vbipem:case-keys -->"
RESULT_VARIABLES_MARKER = "<!-- vbipem:result-variables -->"

#: the case behind the generated result-variable table: as small as the schema allows
#: (every dimension present, one element each), so it runs in about a second
SCHEMA_CASE = {
    "bridge.n_spans": 1,
    "train.cars": ["motor"],
    "analysis.n_modes": 20,
    "analysis.n_frequencies": 4,
    "analysis.dt_s": 0.004,  # fine enough for the band: no plausibility warning
    "analysis.run_in_s": 0.0,
}

_cache: dict[str, str] = {}


def case_keys_markdown() -> str:
    """The case-key table as the command line prints it."""
    if "case-keys" not in _cache:
        cmd = [sys.executable, "-m", "vbipem", "case", "keys", "--format", "markdown"]
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if proc.returncode != 0 or not proc.stdout.strip():
            raise PluginError(
                f"case-keys page: `{' '.join(cmd[1:])}` failed (exit {proc.returncode}): "
                f"{proc.stderr.strip() or 'no output'}"
            )
        _cache["case-keys"] = proc.stdout.strip()
    return _cache["case-keys"]


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def result_variables_markdown() -> str:
    """Tables of the coordinates and data variables of a PEM result (schema case)."""
    if "result-variables" not in _cache:
        import vbipem

        case = vbipem.load_case("paper").with_overrides(SCHEMA_CASE)
        ds = vbipem.run_pem(case, progress=False)
        coords = ["| coordinate | dims | units | long_name |", "|---|---|---|---|"]
        for name in ds.coords:
            da = ds.coords[name]
            coords.append(
                f"| `{name}` | {', '.join(map(str, da.dims))} | "
                f"{_cell(da.attrs.get('units', '–'))} | {_cell(da.attrs.get('long_name', ''))} |"
            )
        rows = ["| variable | dims | units | long_name |", "|---|---|---|---|"]
        moments = [
            "| variables | dims | units | long_name (of the variance) |",
            "|---|---|---|---|",
        ]
        for name in ds.data_vars:
            da = ds[name]
            dims = ", ".join(map(str, da.dims))
            if name.endswith(("_lambda1", "_lambda2")):
                continue
            if name.endswith("_variance"):
                stem = name.removesuffix("_variance")
                names = [name] + [f"{stem}_lambda{k}" for k in (1, 2) if f"{stem}_lambda{k}" in ds]
                units = " / ".join(_cell(ds[n].attrs.get("units", "–")) for n in names)
                listed = " / ".join(f"`{n}`" for n in names)
                moments.append(
                    f"| {listed} | {dims} | {units} | {_cell(da.attrs.get('long_name', ''))} |"
                )
                continue
            rows.append(
                f"| `{name}` | {dims} | "
                f"{_cell(da.attrs.get('units', '–'))} | {_cell(da.attrs.get('long_name', ''))} |"
            )
        attrs = ["| attribute | value in the generating run |", "|---|---|"]
        for key, value in ds.attrs.items():
            shown = "(the resolved case as TOML)" if key == "case_toml" else value
            if isinstance(shown, float):
                shown = f"{shown:.4g}"
            attrs.append(f"| `{key}` | {_cell(shown)} |")
        _cache["result-variables"] = "\n".join(
            [
                "### Coordinates",
                "",
                *coords,
                "",
                "### Data variables",
                "",
                *rows,
                "",
                "### Per-source variances and spectral moments",
                "",
                *moments,
                "",
                "### Global attributes (PEM)",
                "",
                *attrs,
            ]
        )
    return _cache["result-variables"]


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    src = page.file.src_uri
    if src == "case-keys.md":
        if CASE_KEYS_MARKER not in markdown:
            raise PluginError(f"case-keys.md has lost its marker {CASE_KEYS_MARKER}")
        markdown = markdown.replace(CASE_KEYS_MARKER, case_keys_markdown())
    elif src == "result-files.md":
        if RESULT_VARIABLES_MARKER not in markdown:
            raise PluginError(f"result-files.md has lost its marker {RESULT_VARIABLES_MARKER}")
        markdown = markdown.replace(RESULT_VARIABLES_MARKER, result_variables_markdown())
    return markdown


# ---- the tutorial notebook: its links to other pages ---------------------------------------
_MD_LINK = re.compile(r'href="(?!https?:|#|/)([^"#]+)\.md(#[^"]*)?"')


def on_post_page(output: str, page: Any, config: Any) -> str:
    """The notebook links pages by their file names (``results.md``), which is right when it
    is opened in Jupyter beside them; on the site its page is one level deeper and pages are
    folders, so ``results.md#x`` becomes ``../results/#x``. A link to a page that does not
    exist fails the build (mkdocs does not check links inside notebooks)."""
    if not page.file.src_uri.endswith(".ipynb"):
        return output
    known = {f.src_uri for f in _files}

    def fix(m: re.Match[str]) -> str:
        target, anchor = m.group(1), m.group(2) or ""
        if f"{target}.md" not in known:
            raise PluginError(f"{page.file.src_uri}: link to {target}.md, which is not a page")
        url = "../" if target == "index" else f"../{target}/"
        return f'href="{url}{anchor}"'

    return _MD_LINK.sub(fix, output)


_files: list[Any] = []


def on_files(files: Any, config: Any) -> Any:
    _files[:] = list(files)
    return files
